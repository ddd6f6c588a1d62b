// The orders CSV reader: a good file (grouping, sorting, optional columns),
// the documented range of every column at its bounds, and every kind of
// broken input with its exact message "file:line: column 'x': expected ...,
// got '...'".
#include <gtest/gtest.h>

#include <string>

#include "fleetpick/orders/stream.h"
#include "orders/orders_test_util.h"

namespace fleetpick {
namespace {

class OrdersCsv : public ::testing::Test {
 protected:
  Warehouse w_ = orderstest::warehouse_with_skus({{"SKU1", 1}, {"SKU2", 1}, {"SKU3", 1}});
  orderstest::TempFiles files_;

  Result<std::vector<Order>> read(const std::string& content) {
    files_.write("orders.csv", content);
    return read_orders_csv(path_, w_);
  }
  // The error of a file with the full header and one data row (line 2).
  std::string error_of_row(const std::string& row) {
    auto r = read("order_id,release_s,sku,quantity,function,priority,due_s\n" + row + "\n");
    EXPECT_FALSE(r.ok()) << "accepted: " << row;
    return r.ok() ? "" : r.error().message;
  }
  // Known before any read: expected messages are built before the call.
  const std::string path_ = files_.path("orders.csv");
};

TEST_F(OrdersCsv, ReadsGroupsAndSortsOrders) {
  auto r = read(
      "order_id,release_s,sku,quantity,function,priority,due_s\n"
      "B,20.5,SKU1,2,pick,1,100\n"
      "A,10,SKU2,1,place,0,\n"
      "B,20.5,SKU3,4,maintenance,1,100\n"
      "C,10,SKU1,1,pick,,0\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  const auto& orders = *r;
  ASSERT_EQ(orders.size(), 3u);
  // By release, ties in order of first appearance; ids dense in that order.
  EXPECT_EQ(orders[0].external_id, "A");
  EXPECT_EQ(orders[1].external_id, "C");
  EXPECT_EQ(orders[2].external_id, "B");
  for (uint32_t i = 0; i < 3; ++i) EXPECT_EQ(orders[i].id.value, i);
  EXPECT_EQ(orders[2].release, Millis{20'500});
  EXPECT_EQ(orders[2].due, Millis{100'000});
  EXPECT_EQ(orders[2].priority, 1);
  ASSERT_EQ(orders[2].lines.size(), 2u);
  EXPECT_EQ(orders[2].lines[0].sku, "SKU1");
  EXPECT_EQ(orders[2].lines[0].quantity, 2);
  EXPECT_EQ(orders[2].lines[1].function, LineFunction::kMaintenance);
  EXPECT_EQ(orders[0].lines[0].function, LineFunction::kPlace);
  EXPECT_EQ(orders[0].due, Millis{0});  // empty: none
  EXPECT_EQ(orders[1].due, Millis{0});  // 0: none
  EXPECT_EQ(orders[1].priority, 0);     // empty: 0
}

TEST_F(OrdersCsv, OptionalColumnsMayBeAbsent) {
  auto r = read("sku,quantity,order_id,release_s\nSKU1,3,X,0\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->size(), 1u);
  EXPECT_EQ((*r)[0].lines[0].function, LineFunction::kPick);
  EXPECT_EQ((*r)[0].priority, 0);
  EXPECT_EQ((*r)[0].due, Millis{0});
}

TEST_F(OrdersCsv, AcceptsTheBoundsOfEveryRange) {
  const std::string id(kMaxOrderIdLength, 'x');
  auto r = read("order_id,release_s,sku,quantity,function,priority,due_s\n" + id +
                ",31536000,SKU1,100000,pick,1000,31536000\n"
                "low,0,SKU2,1,pick,-1000,0\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)[1].release, Millis{31'536'000'000});
  EXPECT_EQ((*r)[1].lines[0].quantity, 100'000);
  EXPECT_EQ((*r)[0].priority, -1000);
}

TEST_F(OrdersCsv, MissingRequiredColumn) {
  for (const std::string column : {"order_id", "release_s", "sku", "quantity"}) {
    SCOPED_TRACE(column);
    std::string header = "order_id,release_s,sku,quantity";
    header.replace(header.find(column), column.size(), "other");
    auto r = read(header + "\nA,1,SKU1,1\n");
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().message, path_ + ":1: missing column '" + column +
                                     "' in header (expected a header row: "
                                     "order_id,release_s,sku,quantity[,function,priority,due_s])");
  }
}

// An optional column in another case would be an unknown column, ignored
// with all its values; a required one would be "missing".
TEST_F(OrdersCsv, AColumnNameInTheWrongCaseIsNamed) {
  auto r = read("order_id,release_s,sku,quantity,Priority\nA,1,SKU1,1,5\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, path_ +
                                   ":1: header column 'Priority': expected 'priority' (column "
                                   "names are exact, in lower case)");
  auto required = read("Order_ID,release_s,sku,quantity\nA,1,SKU1,1\n");
  ASSERT_FALSE(required.ok());
  EXPECT_NE(required.error().message.find("header column 'Order_ID': expected 'order_id'"),
            std::string::npos)
      << required.error().message;
  // A column of its own (a WMS export has more) is still ignored.
  EXPECT_TRUE(read("order_id,release_s,sku,quantity,zone\nA,1,SKU1,1,Z1\n").ok());
}

// A file that starts with data: the first row is read as the header and is
// reported as what it is, whatever its fields (numbers, repeats, blanks).
TEST_F(OrdersCsv, NoHeaderRowSaysWhatTheHeaderIs) {
  const std::string expected =
      ":1: expected a header row: order_id,release_s,sku,quantity[,function,priority,due_s]; got '";
  for (const auto& [first, problem] :
       {std::pair<std::string, std::string>{"A,0,SKU1,1", "header column '0' is a number"},
        {"A,A,SKU1,1", "duplicate header column 'A'"},
        {"A,,SKU1,1", "header column 2 is empty"}}) {
    SCOPED_TRACE(first);
    auto r = read(first + "\nB,1,SKU1,1\n");
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().message, path_ + expected + first + "' (" + problem + ")");
  }
}

TEST_F(OrdersCsv, ReleaseOutOfRange) {
  const std::string expected = ": column 'release_s': expected seconds in [0, 31536000], got '";
  // 1e300 s used to overflow to INT64_MIN ms: a negative cycle time, exit 0.
  for (const std::string bad : {"1e300", "-1", "31536000.001", "abc", "", "nan", "inf", "1e400"}) {
    SCOPED_TRACE(bad);
    EXPECT_EQ(error_of_row("A," + bad + ",SKU1,1,pick,0,"), path_ + ":2" + expected + bad + "'");
  }
}

TEST_F(OrdersCsv, QuantityOutOfRange) {
  const std::string expected = ": column 'quantity': expected an integer in [1, 100000], got '";
  // INT64_MAX units used to loop forever in the per-unit pick time draw.
  for (const std::string bad :
       {"9223372036854775807", "99999999999999999999", "100001", "0", "-3", "1.5", "x", ""}) {
    SCOPED_TRACE(bad);
    EXPECT_EQ(error_of_row("A,1,SKU1," + bad + ",pick,0,"), path_ + ":2" + expected + bad + "'");
  }
}

TEST_F(OrdersCsv, PriorityOutOfRange) {
  const std::string expected = ": column 'priority': expected an integer in [-1000, 1000], got '";
  // 4294967296 used to become 0 when narrowed to int.
  for (const std::string bad : {"4294967296", "1001", "-1001", "high", "0.5"}) {
    SCOPED_TRACE(bad);
    EXPECT_EQ(error_of_row("A,1,SKU1,1,pick," + bad + ","), path_ + ":2" + expected + bad + "'");
  }
}

TEST_F(OrdersCsv, DueOutOfRange) {
  for (const std::string bad : {"1e300", "-5", "soon", "31536001"}) {
    SCOPED_TRACE(bad);
    EXPECT_EQ(error_of_row("A,1,SKU1,1,pick,0," + bad),
              path_ + ":2: column 'due_s': expected seconds in [0, 31536000], got '" + bad + "'");
  }
  EXPECT_EQ(error_of_row("A,50,SKU1,1,pick,0,49.5"),
            path_ +
                ":2: column 'due_s': expected 0 (none) or seconds in [release_s = 50, 31536000], "
                "got '49.5'");
}

TEST_F(OrdersCsv, BadTextColumns) {
  EXPECT_EQ(error_of_row(",1,SKU1,1,pick,0,"),
            path_ + ":2: column 'order_id': expected a non-empty id of at most 256 bytes, got ''");
  const std::string long_id(kMaxOrderIdLength + 1, 'y');
  EXPECT_EQ(error_of_row(long_id + ",1,SKU1,1,pick,0,"),
            path_ + ":2: column 'order_id': expected a non-empty id of at most 256 bytes, got '" +
                long_id + "'");
  EXPECT_EQ(error_of_row("A,1,NOPE,1,pick,0,"),
            path_ + ":2: column 'sku': expected a SKU of the slotting table, got 'NOPE'");
  EXPECT_EQ(error_of_row("A,1,SKU1,1,fetch,0,"),
            path_ + ":2: column 'function': expected one of pick, place, maintenance, got 'fetch'");
}

TEST_F(OrdersCsv, LinesOfOneOrderMustShareTheRelease) {
  auto r = read("order_id,release_s,sku,quantity\nA,1,SKU1,1\nB,2,SKU1,1\nA,1.5,SKU2,1\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, path_ + ":4: order 'A' has lines with different release_s");
}

TEST_F(OrdersCsv, LaterRowsOfAnOrderAreCheckedToo) {
  auto r = read(
      "order_id,release_s,sku,quantity,function,priority,due_s\n"
      "A,1,SKU1,1,pick,1,100\n"
      "A,1,SKU2,1,pick,99999,100\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message,
            path_ + ":3: column 'priority': expected an integer in [-1000, 1000], got '99999'");
  // Valid but different priorities: the first row's is the order's.
  r = read(
      "order_id,release_s,sku,quantity,function,priority,due_s\n"
      "A,1,SKU1,1,pick,1,100\n"
      "A,1,SKU2,1,pick,0,100\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ((*r)[0].priority, 1);
}

TEST_F(OrdersCsv, ErrorsNameTheLineOfTheBadRow) {
  auto r = read("order_id,release_s,sku,quantity\nA,1,SKU1,1\nB,2,SKU1,1\nC,3,SKU1,-1\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message,
            path_ + ":4: column 'quantity': expected an integer in [1, 100000], got '-1'");
}

TEST_F(OrdersCsv, MissingFileAndRaggedRowsAreErrors) {
  auto r = read_orders_csv(path_ + ".does-not-exist", w_);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find(".does-not-exist"), std::string::npos);
  r = read("order_id,release_s,sku,quantity\nA,1,SKU1\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message.rfind(path_ + ":2", 0), 0u) << r.error().message;
}

TEST_F(OrdersCsv, TheShippedExportReads) {
  // scenarios/wms-orders.yaml reads it on a generated layout: its SKUs are
  // the generated slotting's; here only the format is checked.
  Warehouse any;
  for (int i = 0; i < 1000; ++i) {
    char sku[16];
    std::snprintf(sku, sizeof sku, "SKU%06d", i);
    std::string bin = "B";
    bin.append(std::to_string(i));
    ASSERT_TRUE(any.slotting.add(SlotEntry{sku, bin, 5}).ok());
  }
  auto r =
      read_orders_csv(std::string(FLEETPICK_SOURCE_DIR) + "/scenarios/orders/wms-export.csv", any);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_GT(r->size(), 100u);
}

}  // namespace
}  // namespace fleetpick
