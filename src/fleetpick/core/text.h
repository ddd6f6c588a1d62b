// Text helpers: escaping for the writers of markup (SVG maps, HTML reports),
// and the trimming of command-line values.
#pragma once

#include <string>
#include <string_view>

namespace fleetpick {

// Escapes & < > " ' for use in XML/HTML text and attribute values.
std::string markup_escape(std::string_view text);

// `text` without leading and trailing spaces and tabs.
std::string trim_blanks(std::string_view text);

}  // namespace fleetpick
