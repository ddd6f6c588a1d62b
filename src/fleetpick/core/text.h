// Text helpers: escaping for the writers of markup (SVG maps, HTML reports),
// the trimming of command-line values, and the UTF-8 check of the files we
// read (what we write, JSON above all, must be valid Unicode).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace fleetpick {

// Escapes & < > " ' for use in XML/HTML text and attribute values.
std::string markup_escape(std::string_view text);

// `text` without leading and trailing spaces and tabs.
std::string trim_blanks(std::string_view text);

// Where `text` stops being UTF-8 (RFC 3629: no overlong forms, no
// surrogates, nothing above U+10FFFF), nullopt when it is UTF-8 throughout.
struct InvalidByte {
  size_t line = 1, column = 1;  // 1-based; the column counts bytes
  size_t offset = 0;            // 0-based, from the start of the text
  unsigned char byte = 0;       // the first byte that is not UTF-8
};
std::optional<InvalidByte> invalid_utf8(std::string_view text);

}  // namespace fleetpick
