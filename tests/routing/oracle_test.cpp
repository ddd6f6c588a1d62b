// DistanceOracle: values equal the fields, symmetry, unreachable sites, the
// LRU memory bound and parallel warm-up.

#include <gtest/gtest.h>

#include <cmath>

#include "fleetpick/core/rng.h"
#include "fleetpick/routing/routing.h"
#include "routing/layouts.h"

namespace fleetpick {
namespace {

// Two shelf rows with aisles; the room right of x = 16 is walled off.
OccupancyGrid test_floor() {
  Warehouse w;
  w.bounds = Rect{0, 0, 20, 12};
  w.shelves.push_back(Rect{2, 2, 3, 10});
  w.shelves.push_back(Rect{6, 2, 8, 10});
  w.shelves.push_back(Rect{11, 2, 12, 10});
  w.walls.push_back(Rect{16, 0, 16.5, 12});
  return OccupancyGrid::from_warehouse(w);
}

// Sites: aisle points, one in the walled-off room (index 10), one inside a
// shelf (11) and one outside the map (12).
std::vector<Point2> test_sites() {
  std::vector<Point2> s;
  s.reserve(13);
  for (int i = 0; i < 5; ++i) {
    s.push_back(Point2{1.0 + 0.2 * i, 2.5 + 1.7 * i});
  }
  for (int i = 0; i < 5; ++i) {
    s.push_back(Point2{9.0 + 0.4 * i, 9.5 - 1.9 * i});
  }
  s.push_back(Point2{18, 6});
  s.push_back(Point2{7, 5});
  s.push_back(Point2{25, 5});
  return s;
}

constexpr size_t kRoom = 10, kInShelf = 11, kOutside = 12;

TEST(DistanceOracle, EqualsTheDistanceFieldForEveryPair) {
  const OccupancyGrid g = test_floor();
  const std::vector<Point2> sites = test_sites();
  DistanceOracle oracle(g, sites);
  ASSERT_EQ(oracle.site_count(), sites.size());
  for (size_t a = 0; a < 10; ++a) {
    const std::vector<float> field = distance_field(g, *g.cell_of(sites[a]));
    for (size_t b = 0; b < 10; ++b) {
      const auto d = oracle.distance(a, b);
      ASSERT_TRUE(d.has_value()) << a << "->" << b;
      EXPECT_EQ(static_cast<float>(*d), field[g.index(*g.cell_of(sites[b]))]) << a << "->" << b;
    }
  }
}

TEST(DistanceOracle, UnreachableOrInvalidSitesGiveNullopt) {
  const OccupancyGrid g = test_floor();
  DistanceOracle oracle(g, test_sites());
  EXPECT_EQ(oracle.distance(0, kRoom), std::nullopt);
  EXPECT_EQ(oracle.distance(kRoom, 0), std::nullopt);
  EXPECT_EQ(oracle.distance(3, kInShelf), std::nullopt);
  EXPECT_EQ(oracle.distance(kOutside, 3), std::nullopt);
  EXPECT_EQ(oracle.distance(kInShelf, kInShelf), std::nullopt);
  EXPECT_EQ(oracle.distance(kRoom, kRoom), 0.0);
  EXPECT_EQ(oracle.distance(4, 4), 0.0);
}

TEST(DistanceOracle, SymmetricOnRandomPairsFromEitherRow) {
  const OccupancyGrid g = test_floor();
  const std::vector<Point2> sites = test_sites();
  Rng rng(7, StreamKind::kLayout, 2);
  for (int k = 0; k < 40; ++k) {
    const size_t a = static_cast<size_t>(rng.uniform_int(0, 9));
    const size_t b = static_cast<size_t>(rng.uniform_int(0, 9));
    // Fresh oracles, so d(a,b) comes from the row of a and d(b,a) from that of b.
    DistanceOracle from_a(g, sites), from_b(g, sites);
    const auto ab = from_a.distance(a, b);
    const auto ba = from_b.distance(b, a);
    ASSERT_TRUE(ab && ba);
    EXPECT_EQ(*ab, *ba) << a << "," << b;
  }
}

TEST(DistanceOracle, LruStaysWithinTheBudgetAndRecomputesEvictedRowsIdentically) {
  const OccupancyGrid g = test_floor();
  const std::vector<Point2> sites = test_sites();
  DistanceOracle probe(g, sites);
  const size_t row_bytes = probe.row_bytes();
  EXPECT_GE(row_bytes, sites.size() * sizeof(float));
  const size_t budget = 3 * row_bytes + row_bytes / 2;

  DistanceOracle oracle(g, sites, budget);
  EXPECT_EQ(oracle.max_rows(), 3u);
  // Reference values from an unbounded oracle.
  std::vector<std::vector<double>> reference(10, std::vector<double>(10));
  for (size_t a = 0; a < 10; ++a) {
    for (size_t b = 0; b < 10; ++b) {
      reference[a][b] = *probe.distance(a, b);
    }
  }

  Rng rng(11, StreamKind::kLayout, 3);
  for (int k = 0; k < 200; ++k) {
    const size_t a = static_cast<size_t>(rng.uniform_int(0, 9));
    const size_t b = static_cast<size_t>(rng.uniform_int(0, 9));
    const auto d = oracle.distance(a, b);
    ASSERT_TRUE(d.has_value());
    EXPECT_EQ(*d, reference[a][b]);
    EXPECT_LE(oracle.cached_rows(), 3u);
    EXPECT_LE(oracle.memory_bytes(), budget);
    EXPECT_EQ(oracle.memory_bytes(), oracle.cached_rows() * row_bytes);
  }
  EXPECT_EQ(oracle.cached_rows(), 3u);
  EXPECT_GT(oracle.rows_computed(), 10u);  // rows were evicted and recomputed
}

TEST(DistanceOracle, EvictsTheLeastRecentlyUsedRow) {
  const OccupancyGrid g = test_floor();
  const std::vector<Point2> sites = test_sites();
  DistanceOracle oracle(g, sites, 2 * DistanceOracle(g, sites).row_bytes());
  ASSERT_EQ(oracle.max_rows(), 2u);
  ASSERT_TRUE(oracle.distance(0, 5));  // computes row 0
  ASSERT_TRUE(oracle.distance(1, 5));  // computes row 1
  ASSERT_TRUE(oracle.distance(0, 6));  // row 0 is used again: row 1 is now the oldest
  EXPECT_EQ(oracle.rows_computed(), 2u);
  ASSERT_TRUE(oracle.distance(2, 6));  // computes row 2, evicting row 1
  EXPECT_EQ(oracle.rows_computed(), 3u);
  ASSERT_TRUE(oracle.distance(0, 7));  // row 0 survived
  EXPECT_EQ(oracle.rows_computed(), 3u);
  ASSERT_TRUE(oracle.distance(1, 8));  // row 1 was evicted: computed again
  EXPECT_EQ(oracle.rows_computed(), 4u);
  EXPECT_EQ(oracle.cached_rows(), 2u);
}

TEST(DistanceOracle, UsesTheCachedRowOfEitherSite) {
  const OccupancyGrid g = test_floor();
  DistanceOracle oracle(g, test_sites());
  ASSERT_TRUE(oracle.distance(3, 7));
  EXPECT_EQ(oracle.rows_computed(), 1u);
  ASSERT_TRUE(oracle.distance(7, 3));  // row 7 is not cached, row 3 is
  ASSERT_TRUE(oracle.distance(8, 3));
  EXPECT_EQ(oracle.rows_computed(), 1u);
}

TEST(DistanceOracle, WarmFillsRowsSoQueriesComputeNothing) {
  const OccupancyGrid g = test_floor();
  DistanceOracle oracle(g, test_sites());
  oracle.warm({0, 1, 2, 3, 4, kInShelf, 2});
  EXPECT_EQ(oracle.cached_rows(), 5u);  // the site inside a shelf has no row
  EXPECT_EQ(oracle.rows_computed(), 5u);
  for (size_t a = 0; a < 5; ++a) {
    for (size_t b = 0; b < 10; ++b) {
      ASSERT_TRUE(oracle.distance(a, b));
    }
  }
  EXPECT_EQ(oracle.rows_computed(), 5u);
}

TEST(DistanceOracle, WarmBeyondTheBudgetKeepsTheLastSites) {
  const OccupancyGrid g = test_floor();
  const std::vector<Point2> sites = test_sites();
  DistanceOracle oracle(g, sites, 3 * DistanceOracle(g, sites).row_bytes());
  oracle.warm({0, 1, 2, 3, 4, 5, 6});
  EXPECT_EQ(oracle.cached_rows(), 3u);
  EXPECT_EQ(oracle.rows_computed(), 3u);  // rows 0..3 would be evicted at once
  ASSERT_TRUE(oracle.distance(4, 0));
  ASSERT_TRUE(oracle.distance(5, 0));
  ASSERT_TRUE(oracle.distance(6, 0));
  EXPECT_EQ(oracle.rows_computed(), 3u);
  ASSERT_TRUE(oracle.distance(0, 1));
  EXPECT_EQ(oracle.rows_computed(), 4u);
}

TEST(DistanceOracle, WarmParallelMatchesSerialWarm) {
  const OccupancyGrid g = test_floor();
  const std::vector<Point2> sites = test_sites();
  const size_t budget = 4 * DistanceOracle(g, sites).row_bytes();
  const std::vector<size_t> order = {9, 2, 4, 0, 3, 8, 1, 7};
  for (int threads : {1, 2, 3, 0}) {
    DistanceOracle serial(g, sites, budget), parallel(g, sites, budget);
    // Some rows already cached beforehand, in both.
    ASSERT_TRUE(serial.distance(7, 0) && serial.distance(5, 0));
    ASSERT_TRUE(parallel.distance(7, 0) && parallel.distance(5, 0));
    serial.warm(order);
    parallel.warm_parallel(order, threads);
    EXPECT_EQ(parallel.cached_rows(), serial.cached_rows());
    EXPECT_EQ(parallel.rows_computed(), serial.rows_computed());
    // Same cache contents: querying the same sequence computes the same rows.
    for (size_t a = 0; a < 10; ++a) {
      for (size_t b = 0; b < 10; ++b) {
        EXPECT_EQ(parallel.distance(a, b), serial.distance(a, b)) << threads;
        EXPECT_EQ(parallel.rows_computed(), serial.rows_computed()) << a << "," << b;
      }
    }
  }
}

TEST(DistanceOracle, BudgetBelowOneRowStillAnswers) {
  const OccupancyGrid g = test_floor();
  DistanceOracle oracle(g, test_sites(), 0);
  EXPECT_EQ(oracle.max_rows(), 1u);
  EXPECT_TRUE(oracle.distance(0, 9).has_value());
  EXPECT_TRUE(oracle.distance(1, 9).has_value());
  EXPECT_EQ(oracle.cached_rows(), 1u);
}

TEST(DistanceOracle, SitesSharingACellAreZeroApart) {
  const OccupancyGrid g = test_floor();
  DistanceOracle oracle(g, {Point2{1.1, 1.1}, Point2{1.4, 1.3}, Point2{1.6, 1.1}});
  EXPECT_EQ(oracle.distance(0, 1), 0.0);
  EXPECT_NEAR(*oracle.distance(0, 2), 0.5, 1e-6);
}

}  // namespace
}  // namespace fleetpick
