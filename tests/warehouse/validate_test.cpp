#include "fleetpick/warehouse/validate.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fleetpick/warehouse/generator.h"
#include "fleetpick/warehouse/summary.h"

namespace fleetpick {
namespace {

using ::testing::HasSubstr;

Warehouse small() {
  LayoutParams p;
  p.aisles = 2;
  p.bays_per_side = 3;
  p.chargers = 1;
  auto w = generate_layout(p);
  EXPECT_TRUE(w.ok()) << w.error().message;
  return std::move(*w);
}

// Replaces fiducial `id`'s position (tables are append-only, so rebuild).
void move_fiducial(Warehouse& w, uint32_t id, double x, double y) {
  FiducialTable t;
  for (Fiducial f : w.fiducials.all()) {
    if (f.id.value == id) f.pose = Pose::from_xy_yaw(x, y, 0);
    ASSERT_TRUE(t.add(f).ok());
  }
  w.fiducials = t;
}

TEST(ValidateGeometry, GeneratedLayoutsPass) {
  for (int middle : {0, 2}) {
    LayoutParams p;
    p.middle_cross_aisles = middle;
    auto w = generate_layout(p);
    ASSERT_TRUE(w.ok());
    auto s = validate_geometry(*w, "default");
    EXPECT_TRUE(s.ok()) << s.error().message;
  }
}

// A corridor is the free space between its shelf faces: the traffic model
// takes its width for lanes. One over a shelf or another aisle, off the
// map, or an aisle number twice, was accepted (and changed throughput 3x).
TEST(ValidateGeometry, AisleCorridorsAreFreeSpaceOfTheirOwn) {
  Warehouse w = small();
  ASSERT_EQ(w.aisles.size(), 2u);
  const Rect second = w.aisles[1].corridor;
  w.aisles[0].corridor = w.aisles[0].corridor.united(second);  // over the shelves between
  auto s = validate_geometry(w, "site");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.error().message, HasSubstr("site: aisle 1's corridor"));
  EXPECT_THAT(s.error().message, HasSubstr("overlaps shelf"));
  EXPECT_THAT(s.error().message, HasSubstr("site: aisles 1 and 2 overlap"));
  w = small();
  w.aisles[1].corridor.max_y = w.bounds.max_y + 10;
  EXPECT_THAT(validate_geometry(w, "site").error().message, HasSubstr("aisle 2's corridor ("));
  EXPECT_THAT(validate_geometry(w, "site").error().message, HasSubstr("leaves the map bounds"));
  w = small();
  w.aisles[1].number = 1;
  EXPECT_THAT(validate_geometry(w, "site").error().message,
              HasSubstr("site: aisle 1 is given twice"));
  // Sharing an edge (a corridor ending at a cross aisle, or at a shelf face)
  // is no overlap: the generated layouts pass (GeneratedLayoutsPass).
}

// A fiducial read from a table is named with its file and line: the
// message's source is the layout (or the ROS map's YAML), not the table
// that holds the mistake.
TEST(ValidateGeometry, AFiducialIsNamedWithTheLineThatGaveIt) {
  Warehouse w = small();
  w.origins.fiducials[1001] = "site/fiducials.csv:4";
  move_fiducial(w, 1001, -3, 12);
  EXPECT_THAT(validate_geometry(w, "map.yaml").error().message,
              HasSubstr("map.yaml: fiducial 1001 (site/fiducials.csv:4) at (-3.00, 12.00) is "
                        "outside the map bounds"));
}

TEST(ValidateGeometry, FiducialInsideAShelf) {
  Warehouse w = small();
  move_fiducial(w, 1002, 0.5, 12);  // inside the leftmost single shelf
  auto s = validate_geometry(w, "tiny.yaml");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message,
            "tiny.yaml: fiducial 1002 at (0.50, 12.00) is inside shelf 1 (0.00, 11.00)-(1.00, "
            "15.20), not in free space");
}

TEST(ValidateGeometry, FiducialInsideAWallOrObstacleOrOutside) {
  Warehouse w = small();
  w.walls.push_back(Rect{2, 11.5, 2.2, 12.5});
  move_fiducial(w, 1001, 2.1, 12);
  auto s = validate_geometry(w, "x");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.error().message, HasSubstr("fiducial 1001 at (2.10, 12.00) is inside wall 1"));
  move_fiducial(w, 1001, -3, 12);
  EXPECT_THAT(validate_geometry(w, "x").error().message,
              HasSubstr("fiducial 1001 at (-3.00, 12.00) is outside the map bounds"));
  // The station desk in front of induction-1 is an obstacle.
  const Rect desk = w.obstacles.at(0);
  move_fiducial(w, 1001, desk.center().x, desk.center().y);
  EXPECT_THAT(validate_geometry(w, "x").error().message, HasSubstr("is inside obstacle 1"));
}

TEST(ValidateGeometry, StationProblemsNameTheStation) {
  Warehouse w = small();
  w.stations.push_back(Station{"packing-1", StationKind::kPacking, FiducialId{1001}});
  w.stations.push_back(Station{"ghost", StationKind::kCharging, FiducialId{4242}});
  auto s = validate_geometry(w, "site");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.error().message, HasSubstr("site: duplicate station name 'packing-1'"));
  EXPECT_THAT(s.error().message, HasSubstr("site: station 'ghost' refers to fiducial 4242, which "
                                           "is not in the fiducial table"));
  // A station fiducial in a shelf names the station.
  Warehouse v = small();
  move_fiducial(v, v.station("induction-1")->fiducial.value, 0.5, 12);
  EXPECT_THAT(validate_geometry(v, "site").error().message,
              HasSubstr("fiducial 1 of station 'induction-1' at (0.50, 12.00) is inside shelf 1"));
}

TEST(ValidateGeometry, EmptyTablesAndMissingStationKinds) {
  Warehouse w;
  w.bounds = Rect{0, 0, 10, 10};
  auto s = validate_geometry(w, "empty");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.error().message, HasSubstr("empty: the fiducial table is empty"));
  EXPECT_THAT(s.error().message, HasSubstr("empty: the bin table is empty"));
  EXPECT_THAT(s.error().message, HasSubstr("empty: no induction station"));
  EXPECT_THAT(s.error().message, HasSubstr("empty: no packing station"));
}

TEST(ValidateGeometry, DanglingBinAndSlottingReferences) {
  Warehouse w = small();
  ASSERT_TRUE(w.bins.add(BinLocation{BinCode{9, 1, 'A'}, FiducialId{9001}}).ok());
  ASSERT_TRUE(w.slotting.add(SlotEntry{"S1", "L08001A", 1}).ok());
  auto s = validate_geometry(w, "w");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.error().message, HasSubstr("bin 'L09001A' refers to fiducial 9001"));
  EXPECT_THAT(s.error().message, HasSubstr("SKU 'S1' is slotted in bin 'L08001A', which is not in "
                                           "the bin table"));
}

TEST(ValidateGeometry, RasterPixels) {
  Warehouse w = small();
  RasterMap m;
  m.resolution = 1;
  m.width = static_cast<int>(w.bounds.width());
  m.height = static_cast<int>(w.bounds.height()) + 1;
  m.cells.assign(static_cast<size_t>(m.width) * m.height, 0);
  const Point2 p = w.fiducials.pose(FiducialId{2001})->position2d();
  m.cells[static_cast<size_t>(p.y) * m.width + static_cast<size_t>(p.x)] = 100;
  w.raster = m;
  auto s = validate_geometry(w, "r");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.error().message,
              HasSubstr("fiducial 2001 at (6.50, 11.70) is on an occupied pixel"));
}

TEST(ValidateGeometry, ManyProblemsAreCapped) {
  auto g = generate_layout(LayoutParams{});
  ASSERT_TRUE(g.ok());
  Warehouse& w = *g;
  w.shelves.push_back(w.bounds);  // everything is inside a shelf now
  auto s = validate_geometry(w, "w");
  ASSERT_FALSE(s.ok());
  const std::string& m = s.error().message;
  EXPECT_EQ(std::count(m.begin(), m.end(), '\n'), 20);
  EXPECT_THAT(m, HasSubstr("w: ... and"));
}

TEST(Summary, CountsAndAreas) {
  auto w = default_warehouse();
  ASSERT_TRUE(w.ok());
  const LayoutSummary s = summarize(*w);
  EXPECT_EQ(s.aisles, 20u);
  EXPECT_EQ(s.bay_faces, 1600u);
  EXPECT_EQ(s.bins, 9600u);
  EXPECT_EQ(s.skus, 7680u);
  EXPECT_EQ(s.fiducials, 1606u);
  EXPECT_EQ(s.induction_stations, 1u);
  EXPECT_EQ(s.packing_stations, 1u);
  EXPECT_EQ(s.charging_stations, 4u);
  EXPECT_DOUBLE_EQ(s.total_area_m2, 7000);
  // Shelves: 40 m of depth x 56 m; two 3 x 1.5 m desks.
  EXPECT_NEAR(s.free_area_m2, 7000 - 40 * 56 - 2 * 4.5, 1e-6);
  const std::string text = format_summary(s);
  EXPECT_THAT(text, HasSubstr("bay faces            1600"));
  EXPECT_THAT(text, HasSubstr("free area            4751.0 m2"));
}

TEST(Summary, UnionAreaCountsOverlapsOnce) {
  EXPECT_DOUBLE_EQ(union_area({Rect{0, 0, 2, 2}, Rect{1, 1, 3, 3}}, Rect{0, 0, 10, 10}), 7);
  EXPECT_DOUBLE_EQ(union_area({Rect{0, 0, 2, 2}, Rect{0, 0, 2, 2}}, Rect{0, 0, 10, 10}), 4);
  EXPECT_DOUBLE_EQ(union_area({Rect{-1, -1, 1, 1}}, Rect{0, 0, 10, 10}), 1);
  EXPECT_DOUBLE_EQ(union_area({Rect{0, 0, 1, 4}, Rect{0, 1, 4, 2}}, Rect{0, 0, 10, 10}), 7);
}

}  // namespace
}  // namespace fleetpick
