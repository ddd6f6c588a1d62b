#include "fleetpick/core/csv.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fleetpick/core/rng.h"

namespace fleetpick {
namespace {

TEST(Csv, ParsesHeaderRowsAndQuotes) {
  auto t = parse_csv("id,name,x\n1,\"a, b\",2.5\r\n2,\"say \"\"hi\"\"\",3\n", "t.csv");
  ASSERT_TRUE(t.ok()) << t.error().message;
  ASSERT_EQ(t->rows.size(), 2u);
  EXPECT_EQ(t->rows[0].fields[1], "a, b");
  EXPECT_EQ(t->rows[1].fields[1], "say \"hi\"");
  EXPECT_EQ(t->rows[1].line, 3u);
  auto x = t->number(t->rows[0], 2);
  ASSERT_TRUE(x.ok());
  EXPECT_DOUBLE_EQ(*x, 2.5);
}

TEST(Csv, WrongFieldCountNamesFileAndLine) {
  auto t = parse_csv("a,b\n1,2\n3\n", "tables/fiducials.csv");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().message,
            "tables/fiducials.csv:3: expected 2 fields (as in the header), got 1");
}

TEST(Csv, BadNumberNamesColumn) {
  auto t = parse_csv("id,x\n1,abc\n", "f.csv");
  ASSERT_TRUE(t.ok());
  auto x = t->number(t->rows[0], 1);
  ASSERT_FALSE(x.ok());
  EXPECT_EQ(x.error().message, "f.csv:2: column 'x': expected a number, got 'abc'");
  auto i = t->integer(t->rows[0], 1);
  ASSERT_FALSE(i.ok());
}

TEST(Csv, BrokenInputsAreRejected) {
  EXPECT_FALSE(parse_csv("", "e.csv").ok());
  EXPECT_FALSE(parse_csv("a,b\n\"unterminated,1\n", "q.csv").ok());
  EXPECT_FALSE(parse_csv("a,a\n1,2\n", "d.csv").ok());
  EXPECT_FALSE(parse_csv("a,b\n1,x\"y\n", "s.csv").ok());
  EXPECT_FALSE(parse_csv("a,,b\n1,2,3\n", "h.csv").ok());
  auto missing = parse_csv("a\n1\n", "m.csv");
  ASSERT_TRUE(missing.ok());
  auto col = missing->column("pose_x");
  ASSERT_FALSE(col.ok());
  EXPECT_EQ(col.error().message, "m.csv:1: missing column 'pose_x' in header");
}

TEST(Csv, TextThatIsNotUtf8IsRefusedNamingTheLine) {
  auto t = parse_csv(
      "order_id,sku\nSO-1,SKU\xFF"
      "1\n",
      "orders.csv");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().message,
            "orders.csv:2: column 'sku': expected UTF-8 text, got the byte 0xFF at byte 4 of the "
            "field");
  auto header = parse_csv("order_id,s\xC3\n1,2\n", "orders.csv");
  ASSERT_FALSE(header.ok());
  EXPECT_EQ(header.error().message, "orders.csv:1: header column 2 is not UTF-8 (byte 0xC3 at 2)");
  EXPECT_TRUE(parse_csv("order_id,sku\nSO-1,caf\xC3\xA9\n", "orders.csv").ok());
  // A quoted field over two lines: the byte counts from the field's start.
  auto quoted = parse_csv("order_id,sku\nSO-1,\"ab\ncd\xFF\"\n", "orders.csv");
  ASSERT_FALSE(quoted.ok());
  EXPECT_NE(quoted.error().message.find("at byte 6 of the field"), std::string::npos)
      << quoted.error().message;
  // Only EF BB BF is a byte-order mark: another EF lead byte is text.
  auto not_a_bom = parse_csv("\xEF\xBF\xBDsku\nA\n", "s.csv");
  ASSERT_TRUE(not_a_bom.ok()) << not_a_bom.error().message;
  EXPECT_EQ(not_a_bom->header.at(0), "\xEF\xBF\xBDsku");
}

TEST(Csv, EscapeRoundTrips) {
  const std::string text = "v\n" + csv_escape("x,\"y\"") + "\n";
  auto t = parse_csv(text, "r.csv");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->rows[0].fields[0], "x,\"y\"");
}

}  // namespace
}  // namespace fleetpick

namespace fleetpick {
namespace {

// append_seconds against what it replaces: fmt's "{}" of ms / 1000.0, on
// edges and a million values at every magnitude a run's times take.
TEST(Csv, AppendSecondsWritesWhatFmtWritesForTheDouble) {
  std::vector<int64_t> cases = {0,
                                1,
                                9,
                                10,
                                99,
                                100,
                                999,
                                1000,
                                1001,
                                1010,
                                1100,
                                -1,
                                -1000,
                                -1234,
                                86'400'000,
                                604'800'000,
                                999'999'999'999'999,
                                -999'999'999'999'999};
  Rng rng(11);
  for (int i = 0; i < 1'000'000; ++i) {
    const int magnitude = static_cast<int>(rng.uniform_int(0, 14));
    int64_t limit = 1;
    for (int m = 0; m < magnitude; ++m) limit *= 10;
    cases.push_back(rng.uniform_int(-limit, limit));
  }
  size_t mismatches = 0;
  std::string first_mismatch;
  std::string got;
  for (const int64_t ms : cases) {
    got.clear();
    append_seconds(got, ms);
    const std::string want = fmt::format("{}", static_cast<double>(ms) / 1000.0);
    if (got != want && mismatches++ == 0)
      first_mismatch = fmt::format("{} ms: got '{}', fmt writes '{}'", ms, got, want);
  }
  EXPECT_EQ(mismatches, 0u) << first_mismatch;
}

}  // namespace
}  // namespace fleetpick
