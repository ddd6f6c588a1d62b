// core/text.h's UTF-8 check: RFC 3629's well-formed sequences pass, and the
// first byte of anything else is found with its line and column.
#include "fleetpick/core/text.h"

#include <gtest/gtest.h>

#include <string>

namespace fleetpick {
namespace {

TEST(InvalidUtf8, WellFormedTextPasses) {
  EXPECT_FALSE(invalid_utf8(""));
  EXPECT_FALSE(invalid_utf8("name: plain ASCII\n"));
  // 2, 3 and 4 bytes: é, €, the last code point before the surrogates, the
  // first after them, U+10FFFF, and a BOM.
  EXPECT_FALSE(invalid_utf8("\xC3\xA9 \xE2\x82\xAC \xED\x9F\xBF \xEE\x80\x80 \xF4\x8F\xBF\xBF"));
  EXPECT_FALSE(invalid_utf8("\xEF\xBB\xBFname: x"));
}

TEST(InvalidUtf8, TheFirstBadByteIsFoundWithItsLineAndColumn) {
  const auto at = [](const std::string& text) { return invalid_utf8(text); };
  struct Case {
    std::string text;
    size_t line, column;
    unsigned char byte;
  };
  const Case cases[] = {
      {"name: \"\xFF\xFE\"\n", 1, 8, 0xFF},        // not a lead byte
      {"a: 1\nb: \xC3\n", 2, 4, 0xC3},             // a sequence cut by the line end
      {"a: 1\nb: 2\nc: \xC0\xAF", 3, 4, 0xC0},     // overlong '/'
      {"\xE0\x80\xAF", 1, 1, 0xE0},                // overlong, 3 bytes
      {"x\xED\xA0\x80", 1, 2, 0xED},               // a surrogate
      {"\xF4\x90\x80\x80", 1, 1, 0xF4},            // above U+10FFFF
      {"\xF5\x80\x80\x80", 1, 1, 0xF5},            // no such lead byte
      {"ok \xE2\x82\xAC then \x80", 1, 13, 0x80},  // a lone continuation byte
      {"\xE2\x82", 1, 1, 0xE2},                    // cut by the end
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const auto bad = at(c.text);
    ASSERT_TRUE(bad);
    EXPECT_EQ(bad->line, c.line);
    EXPECT_EQ(bad->column, c.column);
    EXPECT_EQ(bad->byte, c.byte);
  }
}

}  // namespace
}  // namespace fleetpick
