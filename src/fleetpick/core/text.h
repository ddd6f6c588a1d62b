// Text helpers shared by the writers of markup (SVG maps, HTML reports).
#pragma once

#include <string>
#include <string_view>

namespace fleetpick {

// Escapes & < > " ' for use in XML/HTML text and attribute values.
std::string markup_escape(std::string_view text);

}  // namespace fleetpick
