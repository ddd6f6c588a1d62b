// distance_field and shortest_distance: exact values on hand-computed layouts,
// symmetry, corner cutting, unreachable targets.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "fleetpick/core/rng.h"
#include "fleetpick/routing/routing.h"
#include "routing/layouts.h"

namespace fleetpick {
namespace {

using routing_test::keep_only;
using routing_test::open_grid;

constexpr double kSqrt2 = std::numbers::sqrt2;
// Fields are floats (about 7 significant digits).
constexpr double kTol = 1e-5;

double field_at(const OccupancyGrid& g, Cell from, Cell to) {
  return distance_field(g, from)[g.index(to)];
}

double shortest(const OccupancyGrid& g, Cell from, Cell to) {
  const Result<double> d = shortest_distance(g, g.center_of(from), g.center_of(to));
  EXPECT_TRUE(d.ok()) << d.error().message;
  return d.ok() ? *d : -1;
}

TEST(Distance, StraightCorridor) {
  // 20 cells of 0.5 m in a row: 19 straight steps = 9.5 m.
  const OccupancyGrid g = open_grid(20, 1);
  EXPECT_NEAR(field_at(g, {0, 0}, {19, 0}), 9.5, kTol);
  EXPECT_NEAR(shortest(g, {0, 0}, {19, 0}), 9.5, kTol);
  EXPECT_NEAR(shortest(g, {3, 0}, {4, 0}), 0.5, kTol);
  EXPECT_EQ(field_at(g, {5, 0}, {5, 0}), 0.0f);
}

TEST(Distance, OpenFloorIsOctile) {
  // From (0,0) to (7,3): 3 diagonals and 4 straights = (4 + 3*sqrt2) * 0.5 m.
  const OccupancyGrid g = open_grid(10, 10);
  const double expected = (4 + 3 * kSqrt2) * 0.5;
  EXPECT_NEAR(field_at(g, {0, 0}, {7, 3}), expected, kTol);
  EXPECT_NEAR(shortest(g, {0, 0}, {7, 3}), expected, kTol);
  EXPECT_NEAR(shortest(g, {7, 3}, {0, 0}), expected, kTol);
}

TEST(Distance, LargeOpenFloorFieldIsOctileEverywhere) {
  // Big enough that the search wavefront outgrows the queues' first ring
  // (1024 entries) while it wraps around.
  const int n = 400;
  const OccupancyGrid g = open_grid(n, n);
  const Cell source{137, 211};
  const std::vector<float> f = distance_field(g, source);
  int wrong = 0;
  for (int row = 0; row < n; ++row) {
    for (int col = 0; col < n; ++col) {
      const double dx = std::abs(col - source.col), dy = std::abs(row - source.row);
      const double octile = (std::max(dx, dy) - std::min(dx, dy) + kSqrt2 * std::min(dx, dy)) * 0.5;
      if (std::abs(f[g.index(Cell{col, row})] - octile) > 1e-4 * (1 + octile)) {
        ++wrong;
      }
    }
  }
  EXPECT_EQ(wrong, 0);
}

TEST(Distance, LShapedOneCellCorridorHasNoDiagonalShortcut) {
  // Free: row 0 (cols 0..9) and col 9 (rows 0..9) of a 10 x 10 grid.
  // (0,0) -> (9,9): 9 steps right, 9 up = 18 * 0.5 = 9.0 m. Cutting the inner
  // corner (8,0)->(9,1) would give 16 + sqrt2 cells = 8.707 m; it is not allowed.
  OccupancyGrid g = open_grid(10, 10);
  std::vector<Cell> corridor;
  corridor.reserve(19);
  for (int i = 0; i < 10; ++i) {
    corridor.push_back({i, 0});
  }
  for (int i = 1; i < 10; ++i) {
    corridor.push_back({9, i});
  }
  keep_only(g, corridor);
  EXPECT_NEAR(field_at(g, {0, 0}, {9, 9}), 9.0, kTol);
  EXPECT_NEAR(shortest(g, {0, 0}, {9, 9}), 9.0, kTol);
  EXPECT_NEAR(shortest(g, {8, 0}, {9, 1}), 1.0, kTol);
}

TEST(Distance, AroundAShelfBlock) {
  // 10 m x 6 m at 0.5 m = 20 x 12 cells; shelf [2,8] x [0,4] blocks cols 4..15,
  // rows 0..7. A = cell (1,1), B = cell (18,1).
  //   A -> (3,8): dx 2, dy 7: 2 diagonals + 5 straights      = 5 + 2*sqrt2
  //   (3,8) -> (4,8): straight; the diagonal (3,7)->(4,8) would cut the
  //   shelf corner (4,7)                                       = 1
  //   (4,8) -> (15,8) along the shelf's far side              = 11
  //   (15,8) -> (16,8) -> B, mirror image of the first part   = 1 + 5 + 2*sqrt2
  // Total 23 + 4*sqrt2 cells = 11.5 + 2*sqrt2 m = 14.3284 m. (Entering column 4
  // by a diagonal needs row >= 9 and costs at least 5 + 3*sqrt2 > 6 + 2*sqrt2,
  // so no other route is shorter.)
  Warehouse w;
  w.bounds = Rect{0, 0, 10, 6};
  w.shelves.push_back(Rect{2, 0, 8, 4});
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  const double expected = 11.5 + 2 * kSqrt2;
  EXPECT_NEAR(field_at(g, {1, 1}, {18, 1}), expected, kTol);
  EXPECT_NEAR(shortest(g, {1, 1}, {18, 1}), expected, kTol);
  const Result<double> by_points = shortest_distance(g, Point2{0.6, 0.9}, Point2{9.4, 0.6});
  ASSERT_TRUE(by_points.ok()) << by_points.error().message;
  EXPECT_NEAR(*by_points, expected, kTol);  // same cells, same distance
}

TEST(Distance, DiagonalMayNotCutABlockedCorner) {
  // 2 x 2 grid. With (1,0) blocked, (0,0)->(1,1) must go round: 2 straights.
  OccupancyGrid g = open_grid(2, 2, 1.0);
  g.set_blocked(Cell{1, 0}, true);
  EXPECT_NEAR(field_at(g, {0, 0}, {1, 1}), 2.0, kTol);
  EXPECT_NEAR(shortest(g, {0, 0}, {1, 1}), 2.0, kTol);
  // With (0,1) blocked as well the two free cells touch only at a corner.
  g.set_blocked(Cell{0, 1}, true);
  EXPECT_TRUE(std::isinf(field_at(g, {0, 0}, {1, 1})));
  const Result<double> d = shortest_distance(g, Point2{0.5, 0.5}, Point2{1.5, 1.5});
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.error().message, "no path from (0.50, 0.50) to (1.50, 1.50)");
}

TEST(Distance, UnreachableAndInvalidPointsGiveClearErrors) {
  // A wall splits a 6 x 3 grid in two.
  OccupancyGrid g = open_grid(6, 3, 1.0);
  for (int row = 0; row < 3; ++row) {
    g.set_blocked(Cell{3, row}, true);
  }
  const std::vector<float> field = distance_field(g, Cell{0, 0});
  EXPECT_TRUE(std::isinf(field[g.index(Cell{5, 2})]));
  EXPECT_TRUE(std::isinf(field[g.index(Cell{3, 1})]));  // the wall itself
  EXPECT_NEAR(field[g.index(Cell{2, 2})], 2 * kSqrt2, kTol);

  const auto message = [&](Point2 a, Point2 b) {
    const Result<double> d = shortest_distance(g, a, b);
    return d.ok() ? std::string("ok") : d.error().message;
  };
  EXPECT_EQ(message({0.5, 0.5}, {5.5, 2.5}), "no path from (0.50, 0.50) to (5.50, 2.50)");
  EXPECT_EQ(message({0.5, 0.5}, {7.0, 1.0}), "point (7.00, 1.00) is outside the map");
  EXPECT_EQ(message({-0.25, 1.0}, {1.5, 1.5}), "point (-0.25, 1.00) is outside the map");
  EXPECT_EQ(message({0.5, 0.5}, {3.5, 1.5}),
            "point (3.50, 1.50) is in a blocked cell (3, 1) at 1 m resolution");
  // A blocked source gives an all-infinite field.
  for (float d : distance_field(g, Cell{3, 0})) {
    EXPECT_TRUE(std::isinf(d));
  }
}

// A maze-like test floor: a grid with scattered shelves and a few walls.
OccupancyGrid cluttered_grid() {
  Warehouse w;
  w.bounds = Rect{0, 0, 30, 20};
  for (int i = 0; i < 6; ++i) {
    w.shelves.push_back(Rect{2.0 + 4.5 * i, 2, 3.3 + 4.5 * i, 16});
  }
  w.walls.push_back(Rect{0, 10, 6.2, 10.3});
  w.obstacles.push_back(Rect{14.1, 17.2, 17.9, 18.4});
  return OccupancyGrid::from_warehouse(w);
}

Cell random_free_cell(const OccupancyGrid& g, Rng& rng) {
  while (true) {
    const Cell c{static_cast<int>(rng.uniform_int(0, g.width() - 1)),
                 static_cast<int>(rng.uniform_int(0, g.height() - 1))};
    if (g.is_free(c)) {
      return c;
    }
  }
}

TEST(Distance, SymmetricAndPointQueryEqualsFieldOnRandomPairs) {
  const OccupancyGrid g = cluttered_grid();
  Rng rng(2024, StreamKind::kLayout, 1);
  for (int k = 0; k < 40; ++k) {
    const Cell a = random_free_cell(g, rng), b = random_free_cell(g, rng);
    const float ab = field_at(g, a, b), ba = field_at(g, b, a);
    EXPECT_EQ(ab, ba) << "a=(" << a.col << "," << a.row << ") b=(" << b.col << "," << b.row << ")";
    const double sab = shortest(g, a, b), sba = shortest(g, b, a);
    EXPECT_EQ(sab, sba);
    EXPECT_EQ(static_cast<float>(sab), ab);
    // Never shorter than the straight line between the cell centres.
    EXPECT_GE(sab + kTol, distance(g.center_of(a), g.center_of(b)));
  }
}

TEST(Distance, FieldSatisfiesTheBellmanEquations) {
  // Every reached free cell's distance is the minimum over its allowed
  // neighbours of (their distance + step cost): an independent check of the
  // search on a cluttered map.
  const OccupancyGrid g = cluttered_grid();
  const Cell source{0, 0};
  const std::vector<float> f = distance_field(g, source);
  const double res = g.resolution();
  int checked = 0;
  for (int row = 0; row < g.height(); ++row) {
    for (int col = 0; col < g.width(); ++col) {
      const Cell c{col, row};
      if (!g.is_free(c) || c == source || std::isinf(f[g.index(c)])) {
        continue;
      }
      double best = std::numeric_limits<double>::infinity();
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const Cell n{col + dx, row + dy};
          if ((dx == 0 && dy == 0) || !g.is_free(n)) {
            continue;
          }
          if (dx != 0 && dy != 0 &&
              (!g.is_free(Cell{col + dx, row}) || !g.is_free(Cell{col, row + dy}))) {
            continue;
          }
          best = std::min(best, f[g.index(n)] + res * (dx != 0 && dy != 0 ? kSqrt2 : 1.0));
        }
      }
      EXPECT_NEAR(f[g.index(c)], best, 1e-4) << col << "," << row;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
}

}  // namespace
}  // namespace fleetpick
