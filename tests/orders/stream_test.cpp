// The generated order stream: Poisson arrivals at the given rate and rate
// profile (counts within statistical bounds over long horizons, fixed
// seeds), the content of each order (distinct SKUs by popularity, function
// mix, priorities, due times), determinism per order, and its errors.
#include "fleetpick/orders/stream.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "fleetpick/core/rng.h"
#include "orders/orders_test_util.h"

namespace fleetpick {
namespace {

using orderstest::warehouse_with_skus;

constexpr int64_t kHour = 3'600'000;

Warehouse ten_skus() {
  std::vector<std::pair<std::string, double>> skus;
  for (int i = 0; i < 10; ++i)
    skus.emplace_back(std::string(1, 'S').append(std::to_string(i)), 1.0 + i);
  return warehouse_with_skus(skus);
}

std::vector<Order> generate(const OrderStreamDef& def, const Warehouse& w, int64_t horizon_ms,
                            uint64_t seed) {
  auto orders = generate_orders(def, w, Millis{horizon_ms}, seed);
  EXPECT_TRUE(orders.ok()) << orders.error().message;
  return orders.ok() ? *orders : std::vector<Order>{};
}

// |count - expected| within 5 standard deviations of a Poisson count.
void expect_poisson_count(size_t count, double expected) {
  EXPECT_NEAR(static_cast<double>(count), expected, 5 * std::sqrt(expected) + 1)
      << "expected about " << expected;
}

TEST(OrderStream, FlatRateGivesPoissonCountsAndExponentialGaps) {
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.orders_per_hour = 400;
  const auto orders = generate(def, w, 100 * kHour, 11);
  expect_poisson_count(orders.size(), 40'000);
  // Exponential gaps: mean 9 s, and P(gap > mean) = 1/e.
  double sum = 0;
  size_t above = 0;
  for (size_t i = 1; i < orders.size(); ++i) {
    const double gap = static_cast<double>((orders[i].release - orders[i - 1].release).count());
    sum += gap;
    if (gap > 9000) ++above;
  }
  const double n = static_cast<double>(orders.size() - 1);
  EXPECT_NEAR(sum / n, 9000, 5 * 9000 / std::sqrt(n));
  EXPECT_NEAR(static_cast<double>(above) / n, std::exp(-1.0), 5 * 0.5 / std::sqrt(n));
}

TEST(OrderStream, ReleasesAreOrderedInsideTheHorizonWithDenseIds) {
  const Warehouse w = ten_skus();
  const auto orders = generate(OrderStreamDef{}, w, 10 * kHour, 3);
  ASSERT_FALSE(orders.empty());
  for (size_t i = 0; i < orders.size(); ++i) {
    EXPECT_EQ(orders[i].id.value, i);
    EXPECT_GE(orders[i].release.count(), 0);
    EXPECT_LT(orders[i].release.count(), 10 * kHour);
    if (i > 0) {
      EXPECT_LE(orders[i - 1].release, orders[i].release);
    }
  }
  EXPECT_EQ(orders.front().external_id, "O0000001");
}

TEST(OrderStream, ProfilePiecesScaleTheRate) {
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.orders_per_hour = 300;
  // 0-20 h at 1x, 20-30 h at 3x, 30-35 h closed, 35-60 h at 0.5x.
  def.profile = {{Millis{0}, 1.0},
                 {Millis{20 * kHour}, 3.0},
                 {Millis{30 * kHour}, 0.0},
                 {Millis{35 * kHour}, 0.5}};
  const auto orders = generate(def, w, 60 * kHour, 5);
  size_t counts[4] = {0, 0, 0, 0};
  for (const Order& o : orders) {
    const int64_t t = o.release.count();
    ++counts[t < 20 * kHour ? 0 : t < 30 * kHour ? 1 : t < 35 * kHour ? 2 : 3];
  }
  expect_poisson_count(counts[0], 300 * 20);
  expect_poisson_count(counts[1], 900 * 10);
  EXPECT_EQ(counts[2], 0u);
  expect_poisson_count(counts[3], 150 * 25);
}

TEST(OrderStream, PiecesBeyondTheHorizonAreIgnored) {
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.orders_per_hour = 1000;
  def.profile = {{Millis{0}, 1.0}, {Millis{2 * kHour}, 50.0}};
  const auto orders = generate(def, w, 2 * kHour, 5);
  expect_poisson_count(orders.size(), 2000);
  for (const Order& o : orders) EXPECT_LT(o.release.count(), 2 * kHour);
}

TEST(OrderStream, SameSeedSameStreamOtherSeedOtherStream) {
  const Warehouse w = ten_skus();
  const auto a = generate(OrderStreamDef{}, w, 4 * kHour, 9);
  const auto b = generate(OrderStreamDef{}, w, 4 * kHour, 9);
  const auto c = generate(OrderStreamDef{}, w, 4 * kHour, 10);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].release, b[i].release);
    ASSERT_EQ(a[i].lines.size(), b[i].lines.size());
    for (size_t l = 0; l < a[i].lines.size(); ++l) EXPECT_EQ(a[i].lines[l].sku, b[i].lines[l].sku);
  }
  ASSERT_FALSE(c.empty());
  EXPECT_NE(a.front().release, c.front().release);
}

TEST(OrderStream, ContentOfTheKthOrderDoesNotDependOnTheRate) {
  const Warehouse w = ten_skus();
  OrderStreamDef slow, fast;
  slow.orders_per_hour = 200;
  fast.orders_per_hour = 900;
  fast.profile = {{Millis{0}, 1.0}, {Millis{kHour}, 2.0}};
  const auto a = generate(slow, w, 3 * kHour, 4);
  const auto b = generate(fast, w, 3 * kHour, 4);
  ASSERT_GT(a.size(), 100u);
  ASSERT_GT(b.size(), a.size());
  size_t differing_release = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(i);
    if (a[i].release != b[i].release) ++differing_release;
    EXPECT_EQ(a[i].priority, b[i].priority);
    ASSERT_EQ(a[i].lines.size(), b[i].lines.size());
    for (size_t l = 0; l < a[i].lines.size(); ++l) {
      EXPECT_EQ(a[i].lines[l].sku, b[i].lines[l].sku);
      EXPECT_EQ(a[i].lines[l].quantity, b[i].lines[l].quantity);
      EXPECT_EQ(a[i].lines[l].function, b[i].lines[l].function);
    }
  }
  EXPECT_GT(differing_release, a.size() / 2);  // the arrivals did change
}

TEST(OrderStream, OrdersHoldDistinctKnownSkus) {
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.lines_per_order = UniformCount{1, 30};  // more than the 10 SKUs at times
  const auto orders = generate(def, w, 5 * kHour, 8);
  ASSERT_FALSE(orders.empty());
  size_t max_lines = 0;
  for (const Order& o : orders) {
    std::set<std::string> seen;
    ASSERT_FALSE(o.lines.empty());
    for (const OrderLine& l : o.lines) {
      EXPECT_TRUE(w.slotting.sku_index(l.sku).has_value()) << l.sku;
      EXPECT_TRUE(seen.insert(l.sku).second) << "SKU " << l.sku << " twice in " << o.external_id;
      EXPECT_GE(l.quantity, 1);
    }
    max_lines = std::max(max_lines, o.lines.size());
  }
  EXPECT_LE(max_lines, 10u);
  EXPECT_GE(max_lines, 8u);
}

TEST(OrderStream, SkusFollowPopularityAndZeroWeightIsNeverDrawn) {
  const Warehouse w = warehouse_with_skus({{"A", 0.5}, {"B", 0.3}, {"C", 0.0}, {"D", 0.2}});
  OrderStreamDef def;
  def.orders_per_hour = 2000;
  def.lines_per_order = FixedCount{1};
  const auto orders = generate(def, w, 20 * kHour, 21);
  std::map<std::string, double> count;
  for (const Order& o : orders) ++count[o.lines.at(0).sku];
  const double n = static_cast<double>(orders.size());
  EXPECT_EQ(count["C"], 0);
  for (const auto& [sku, p] : std::map<std::string, double>{{"A", 0.5}, {"B", 0.3}, {"D", 0.2}})
    EXPECT_NEAR(count[sku] / n, p, 5 * std::sqrt(p * (1 - p) / n)) << sku;
}

TEST(OrderStream, FunctionMixPrioritiesAndDueTimes) {
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.orders_per_hour = 2000;
  def.lines_per_order = FixedCount{1};
  def.functions = {0.7, 0.2, 0.1};
  def.priority_share = 0.25;
  def.due_after = Millis{90'000};
  const auto orders = generate(def, w, 20 * kHour, 2);
  const double n = static_cast<double>(orders.size());
  double picks = 0, places = 0, maint = 0, rush = 0;
  for (const Order& o : orders) {
    EXPECT_EQ(o.due, o.release + Millis{90'000});
    rush += o.priority == 1;
    switch (o.lines.at(0).function) {
      case LineFunction::kPick:
        ++picks;
        break;
      case LineFunction::kPlace:
        ++places;
        break;
      case LineFunction::kMaintenance:
        ++maint;
        break;
    }
  }
  auto near = [n](double k, double p) {
    return std::abs(k / n - p) < 5 * std::sqrt(p * (1 - p) / n);
  };
  EXPECT_TRUE(near(picks, 0.7)) << picks / n;
  EXPECT_TRUE(near(places, 0.2)) << places / n;
  EXPECT_TRUE(near(maint, 0.1)) << maint / n;
  EXPECT_TRUE(near(rush, 0.25)) << rush / n;
}

TEST(OrderStream, NoDueTimeWhenDueAfterIsZero) {
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.due_after = Millis{0};
  for (const Order& o : generate(def, w, kHour, 1)) EXPECT_EQ(o.due, Millis{0});
}

TEST(OrderStream, ZeroRateGivesNoOrders) {
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.orders_per_hour = 0;
  EXPECT_TRUE(generate(def, w, 10 * kHour, 1).empty());
}

TEST(OrderStream, Errors) {
  const Warehouse w = ten_skus();
  OrderStreamDef negative;
  negative.orders_per_hour = -1;
  auto r = generate_orders(negative, w, Millis{kHour}, 1);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "orders.rate_per_hour: expected a number >= 0");
  r = generate_orders(OrderStreamDef{}, Warehouse{}, Millis{kHour}, 1);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "order generation: the slotting table has no SKUs");
}

TEST(OrderStream, DrawsAboveTheLineCeilingAreClippedNotAHang) {
  // A line of INT64_MAX units used to make the simulator's per-unit pick
  // time loop run forever; a long-tailed draw must not fail the run either.
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.orders_per_hour = 200;
  def.units_per_line = FixedCount{kMaxLineQuantity + 1};
  auto r = generate_orders(def, w, Millis{kHour}, 1);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_FALSE(r->empty());
  for (const Order& o : *r)
    for (const OrderLine& line : o.lines) EXPECT_EQ(line.quantity, kMaxLineQuantity);
  def.units_per_line = GeometricCount{kMaxLineQuantity / 2.0, 1};
  r = generate_orders(def, w, Millis{kHour}, 1);
  ASSERT_TRUE(r.ok()) << r.error().message;
  int64_t clipped = 0, lines = 0;
  for (const Order& o : *r) {
    for (const OrderLine& line : o.lines) {
      EXPECT_GE(line.quantity, 1);
      EXPECT_LE(line.quantity, kMaxLineQuantity);
      clipped += line.quantity == kMaxLineQuantity;
      ++lines;
    }
  }
  // P(geometric with mean C/2 > C) = (1 - 2/C)^C, about e^-2 = 13.5 %.
  EXPECT_GT(clipped, 0);
  EXPECT_LT(clipped, lines / 3);
}

// The generator draws each order when asked, yet gives exactly the orders of
// one pass (generate_orders), whatever is done between the calls.
TEST(OrderGenerator, OneAtATimeGivesTheOrdersOfOnePassThenNothing) {
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.orders_per_hour = 900;
  def.profile = {{Millis{0}, 1.0}, {Millis{1800'000}, 0.0}, {Millis{2400'000}, 2.5}};
  const Millis horizon{3 * 3600 * 1000};
  const auto all = generate_orders(def, w, horizon, 42);
  ASSERT_TRUE(all.ok()) << all.error().message;
  ASSERT_GT(all->size(), 100u);
  auto generator = OrderGenerator::create(def, w, horizon, 42);
  ASSERT_TRUE(generator.ok()) << generator.error().message;
  std::optional<OrderGenerator> copy;
  size_t k = 0;
  while (std::optional<Order> order = generator->next()) {
    // A copy taken midway goes on exactly as the original.
    if (k == all->size() / 2) copy = *generator;
    ASSERT_LT(k, all->size());
    const Order& expected = (*all)[k++];
    EXPECT_EQ(order->id, expected.id);
    EXPECT_EQ(order->release, expected.release);
    EXPECT_EQ(order->external_id, expected.external_id);
    ASSERT_EQ(order->lines.size(), expected.lines.size());
    for (size_t l = 0; l < order->lines.size(); ++l) {
      EXPECT_EQ(order->lines[l].sku, expected.lines[l].sku);
      EXPECT_EQ(order->lines[l].quantity, expected.lines[l].quantity);
    }
    // Nothing is released in the zero-rate piece.
    EXPECT_FALSE(order->release >= Millis{1800'000} && order->release < Millis{2400'000});
  }
  EXPECT_EQ(k, all->size());
  EXPECT_FALSE(generator->next().has_value());
  ASSERT_TRUE(copy.has_value());
  for (size_t j = all->size() / 2 + 1; j < all->size(); ++j) {
    const std::optional<Order> order = copy->next();
    ASSERT_TRUE(order.has_value());
    EXPECT_EQ(order->release, (*all)[j].release);
    EXPECT_EQ(order->lines.size(), (*all)[j].lines.size());
  }
  EXPECT_FALSE(copy->next().has_value());
}

// Each generated line carries its SKU's slotting index, so the order server
// need not look the string up.
TEST(OrderGenerator, LinesCarryTheirSkusSlottingIndex) {
  const Warehouse w = ten_skus();
  OrderStreamDef def;
  def.orders_per_hour = 2000;
  const auto orders = generate_orders(def, w, Millis{3600'000}, 7);
  ASSERT_TRUE(orders.ok());
  size_t lines = 0;
  for (const Order& order : *orders)
    for (const OrderLine& line : order.lines) {
      ASSERT_LT(line.sku_index, w.slotting.skus().size());
      EXPECT_EQ(w.slotting.skus()[line.sku_index], line.sku);
      ++lines;
    }
  EXPECT_GT(lines, 1000u);
}

// Written by hand for speed; the text is fmt's "O{:07}" of id + 1, also past
// seven digits and at the largest id.
TEST(OrderGenerator, GeneratedIdsReadAsFmtWritesThem) {
  std::vector<uint32_t> ids = {
      0, 8, 9, 99, 9'999'998, 9'999'999, 10'000'000, UINT32_MAX - 1, UINT32_MAX};
  Rng rng(3, StreamKind::kOrderContent, 0);
  for (int i = 0; i < 10'000; ++i) ids.push_back(static_cast<uint32_t>(rng.next_u64()));
  for (uint32_t id : ids)
    EXPECT_EQ(generated_order_id(id), fmt::format("O{:07}", uint64_t{id} + 1));
}

TEST(OrderGenerator, RefusesAnEmptySlottingAndANegativeRate) {
  Warehouse empty;
  EXPECT_FALSE(OrderGenerator::create(OrderStreamDef{}, empty, Millis{3600'000}, 1).ok());
  OrderStreamDef negative;
  negative.orders_per_hour = -1;
  EXPECT_FALSE(OrderGenerator::create(negative, ten_skus(), Millis{3600'000}, 1).ok());
}

}  // namespace
}  // namespace fleetpick
