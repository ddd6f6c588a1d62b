// OccupancyGrid: rasterisation rules, point lookup, free area.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "fleetpick/routing/routing.h"
#include "fleetpick/routing/search.h"
#include "routing/layouts.h"

namespace fleetpick {
namespace {

using routing_test::open_grid;

std::vector<Cell> blocked_cells(const OccupancyGrid& g) {
  std::vector<Cell> out;
  for (int row = 0; row < g.height(); ++row) {
    for (int col = 0; col < g.width(); ++col) {
      if (!g.is_free(Cell{col, row})) {
        out.push_back(Cell{col, row});
      }
    }
  }
  return out;
}

TEST(FixedPointCosts, DiagonalIsSqrtTwoStraights) {
  const double ratio = static_cast<double>(routing_internal::kDiagonal) /
                       static_cast<double>(routing_internal::kStraight);
  EXPECT_NEAR(ratio, std::numbers::sqrt2, 1e-9);
}

TEST(OccupancyGrid, CoversTheBoundsAtTheResolution) {
  Warehouse w;
  w.bounds = Rect{0, 0, 10, 5};
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  EXPECT_EQ(g.width(), 20);
  EXPECT_EQ(g.height(), 10);
  EXPECT_EQ(g.cell_count(), 200u);
  EXPECT_EQ(g.free_cell_count(), 200u);
  EXPECT_DOUBLE_EQ(g.resolution(), 0.5);

  // A partial last column/row still gets a cell.
  w.bounds = Rect{1, 2, 11.2, 7.1};
  const OccupancyGrid h = OccupancyGrid::from_warehouse(w, 1.0);
  EXPECT_EQ(h.width(), 11);
  EXPECT_EQ(h.height(), 6);
  EXPECT_EQ(h.origin(), (Point2{1, 2}));
}

TEST(OccupancyGrid, ShelfBlocksTheCellsItOverlapsButNotThoseItTouches) {
  Warehouse w;
  w.bounds = Rect{0, 0, 4, 4};
  w.shelves.push_back(Rect{1, 1, 2, 2});  // exactly cells (2..3, 2..3) at 0.5 m
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  const std::vector<Cell> expected = {{2, 2}, {3, 2}, {2, 3}, {3, 3}};
  EXPECT_EQ(blocked_cells(g), expected);
}

TEST(OccupancyGrid, UnalignedRectangleBlocksEveryCellItReaches) {
  Warehouse w;
  w.bounds = Rect{0, 0, 4, 4};
  w.obstacles.push_back(Rect{1.1, 1.0, 1.6, 1.5});  // x in cells 2 and 3, y in cell 2
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  const std::vector<Cell> expected = {{2, 2}, {3, 2}};
  EXPECT_EQ(blocked_cells(g), expected);
}

TEST(OccupancyGrid, ZeroThicknessWallOnACellEdgeBlocksBothSides) {
  Warehouse w;
  w.bounds = Rect{0, 0, 3, 1};
  w.walls.push_back(Rect{1.0, 0, 1.0, 1});  // the line x = 1: between cells 1 and 2
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  const std::vector<Cell> expected = {{1, 0}, {2, 0}, {1, 1}, {2, 1}};
  EXPECT_EQ(blocked_cells(g), expected);
}

TEST(OccupancyGrid, GeometryOutsideTheBoundsIsIgnored) {
  Warehouse w;
  w.bounds = Rect{0, 0, 2, 2};
  w.shelves.push_back(Rect{-5, -5, -1, -1});
  w.shelves.push_back(Rect{2, 0, 3, 2});  // touches the right edge only
  w.walls.push_back(Rect{5, 5, 1, 1});    // inverted: no area
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  EXPECT_EQ(g.free_cell_count(), g.cell_count());
}

TEST(OccupancyGrid, CellOfMapsPointsToTheContainingCell) {
  const OccupancyGrid g(Point2{1, 1}, 0.5, 4, 2);  // x in [1, 3], y in [1, 2]
  EXPECT_EQ(g.cell_of(Point2{1.0, 1.0}), (Cell{0, 0}));
  EXPECT_EQ(g.cell_of(Point2{1.49, 1.51}), (Cell{0, 1}));
  EXPECT_EQ(g.cell_of(Point2{1.5, 1.0}), (Cell{1, 0}));  // shared edge: the right cell
  EXPECT_EQ(g.cell_of(Point2{3.0, 2.0}), (Cell{3, 1}));  // the map's far corner
  EXPECT_EQ(g.cell_of(Point2{0.99, 1.5}), std::nullopt);
  EXPECT_EQ(g.cell_of(Point2{2.0, 2.01}), std::nullopt);
  EXPECT_EQ(g.cell_of(Point2{std::nan(""), 1.5}), std::nullopt);
  const Point2 c = g.center_of(Cell{2, 1});
  EXPECT_DOUBLE_EQ(c.x, 2.25);
  EXPECT_DOUBLE_EQ(c.y, 1.75);
}

// A 1 m x 1 m raster of 0.1 m pixels over a 2 x 2 grid of 0.5 m cells: each
// cell holds 25 pixels.
RasterMap small_raster(Point2 origin) {
  RasterMap m;
  m.resolution = 0.1;
  m.origin = origin;
  m.width = 10;
  m.height = 10;
  m.cells.assign(100, 0);
  return m;
}

TEST(OccupancyGrid, RasterBlocksOnAnyOccupiedPixelOrMostlyUnknownCell) {
  Warehouse w;
  w.bounds = Rect{0, 0, 1, 1};
  RasterMap m = small_raster(Point2{0, 0});
  m.cells[static_cast<size_t>(2) * 10 + 7] = 100;  // one occupied pixel in cell (1, 0)
  int unknown = 0;  // 13 of the 25 pixels of cell (0, 1) unknown: a majority
  for (int row = 5; row < 10 && unknown < 13; ++row) {
    for (int col = 0; col < 5 && unknown < 13; ++col, ++unknown) {
      m.cells[static_cast<size_t>(row) * 10 + col] = -1;
    }
  }
  unknown = 0;  // 12 of the 25 of cell (1, 1): a minority, so the cell is free
  for (int row = 5; row < 10 && unknown < 12; ++row) {
    for (int col = 5; col < 10 && unknown < 12; ++col, ++unknown) {
      m.cells[static_cast<size_t>(row) * 10 + col] = -1;
    }
  }
  w.raster = m;
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  ASSERT_EQ(g.width(), 2);
  ASSERT_EQ(g.height(), 2);
  EXPECT_TRUE(g.is_free(Cell{0, 0}));
  EXPECT_FALSE(g.is_free(Cell{1, 0}));
  EXPECT_FALSE(g.is_free(Cell{0, 1}));
  EXPECT_TRUE(g.is_free(Cell{1, 1}));
}

TEST(OccupancyGrid, SpaceOutsideTheRasterIsNotFree) {
  Warehouse w;
  w.bounds = Rect{0, 0, 1.5, 1};  // 3 x 2 cells
  // The raster covers x in [0.3, 1.3]: 0.2 m of column 0 (less than half),
  // all of column 1, 0.3 m of column 2 (more than half).
  w.raster = small_raster(Point2{0.3, 0});
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  ASSERT_EQ(g.width(), 3);
  for (int row = 0; row < 2; ++row) {
    EXPECT_FALSE(g.is_free(Cell{0, row}));
    EXPECT_TRUE(g.is_free(Cell{1, row}));
    EXPECT_TRUE(g.is_free(Cell{2, row}));
  }
}

TEST(OccupancyGrid, ShelvesAreAddedOnTopOfTheRaster) {
  Warehouse w;
  w.bounds = Rect{0, 0, 1, 1};
  w.raster = small_raster(Point2{0, 0});
  w.shelves.push_back(Rect{0.5, 0.5, 1, 1});
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  EXPECT_EQ(blocked_cells(g), (std::vector<Cell>{{1, 1}}));
}

TEST(OccupancyGrid, FreeAreaWithinARadiusApproachesTheDisc) {
  const double res = 0.5;
  OccupancyGrid g = open_grid(80, 80, res);  // 40 m x 40 m
  const Point2 p{20.1, 19.7};
  for (double r : {2.0, 5.0, 10.0}) {
    const double disc = std::numbers::pi * r * r;
    // Counting cell centres errs by at most the cells the circle crosses.
    EXPECT_NEAR(g.free_area_within(p, r), disc, 2 * std::numbers::pi * r * res) << "r=" << r;
  }
  // Block the left half plane: about half the disc remains.
  for (int row = 0; row < g.height(); ++row) {
    for (int col = 0; col < 40; ++col) {
      g.set_blocked(Cell{col, row}, true);
    }
  }
  const double r = 10.0;
  EXPECT_NEAR(g.free_area_within(Point2{20.0, 20.0}, r), std::numbers::pi * r * r / 2,
              2 * std::numbers::pi * r * res);
}

TEST(OccupancyGrid, FreeAreaCountsOnlyFreeCellsWhoseCentreIsWithinTheRadius) {
  OccupancyGrid g = open_grid(3, 3, 1.0);
  // Radius 0 at a cell centre: that cell alone.
  EXPECT_DOUBLE_EQ(g.free_area_within(Point2{1.5, 1.5}, 0.0), 1.0);
  // Radius 1 reaches the 4 orthogonal neighbours' centres, not the diagonal ones.
  EXPECT_DOUBLE_EQ(g.free_area_within(Point2{1.5, 1.5}, 1.0), 5.0);
  g.set_blocked(Cell{1, 2}, true);
  EXPECT_DOUBLE_EQ(g.free_area_within(Point2{1.5, 1.5}, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(g.free_area_within(Point2{1.5, 1.5}, 1.5), 8.0);
  EXPECT_DOUBLE_EQ(g.free_area_within(Point2{-10, -10}, 1.0), 0.0);
}

}  // namespace
}  // namespace fleetpick
