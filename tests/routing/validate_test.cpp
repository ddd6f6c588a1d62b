// validate_reachability: fiducials in free space and reachable from the
// induction and packing stations.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fleetpick/routing/routing.h"
#include "routing/layouts.h"

namespace fleetpick {
namespace {

using routing_test::add_fiducial;
using routing_test::add_station;
using ::testing::HasSubstr;
using ::testing::Not;

// 12 m x 8 m: one shelf [4,8] x [2,6], an induction station at the front left,
// a packing station at the front right, a charger, and face fiducials.
Warehouse small_site() {
  Warehouse w;
  w.name = "small";
  w.bounds = Rect{0, 0, 12, 8};
  w.shelves.push_back(Rect{4, 2, 8, 6});
  add_fiducial(w, 1, 1.25, 0.75);
  add_fiducial(w, 2, 10.75, 0.75);
  add_fiducial(w, 3, 11.25, 7.25);
  add_station(w, "induction-1", StationKind::kInduction, 1);
  add_station(w, "packing-1", StationKind::kPacking, 2);
  add_station(w, "charging-1", StationKind::kCharging, 3);
  for (uint32_t i = 0; i < 4; ++i) {
    add_fiducial(w, 10 + i, 3.75, 2.5 + i);  // left face
    add_fiducial(w, 20 + i, 8.25, 2.5 + i);  // right face
  }
  return w;
}

Status validate(const Warehouse& w) {
  return validate_reachability(w, OccupancyGrid::from_warehouse(w), "layout.yaml");
}

TEST(ValidateReachability, AcceptsAConnectedSite) {
  const Status st = validate(small_site());
  EXPECT_TRUE(st.ok()) << st.error().message;
}

TEST(ValidateReachability, NamesAWalledOffFiducialAndTheStations) {
  Warehouse w = small_site();
  // A closed box of walls around (10, 4).
  w.walls.push_back(Rect{9, 3, 11, 3.5});
  w.walls.push_back(Rect{9, 4.5, 11, 5});
  w.walls.push_back(Rect{9, 3, 9.5, 5});
  w.walls.push_back(Rect{10.5, 3, 11, 5});
  add_fiducial(w, 17, 10.0, 4.0);
  const Status st = validate(w);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().message,
            "layout.yaml: fiducial 17 at (10.00, 4.00) cannot be reached from stations "
            "'induction-1', 'packing-1'");
}

TEST(ValidateReachability, NamesAFiducialInsideAShelf) {
  Warehouse w = small_site();
  add_fiducial(w, 5, 6.0, 4.0);
  const Status st = validate(w);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().message,
            "layout.yaml: fiducial 5 at (6.00, 4.00) is inside shelf 1 (4.00, 2.00)-(8.00, "
            "6.00), not in free space");
}

TEST(ValidateReachability, NamesAFiducialInABlockedCellOutsideAnyRectangle) {
  Warehouse w = small_site();
  // The point is outside the wall, but its 0.5 m cell [1.0, 1.5] x [7.5, 8.0]
  // overlaps it.
  w.walls.push_back(Rect{0.0, 7.6, 2.0, 8.0});
  add_fiducial(w, 6, 1.0, 7.55);  // cell row 15 = [7.5, 8.0] overlaps the wall
  const Status st = validate(w);
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message,
              HasSubstr("layout.yaml: fiducial 6 at (1.00, 7.55) is not in free space: its grid "
                        "cell (2, 15) at 0.5 m resolution is blocked"));
}

TEST(ValidateReachability, NamesAStationWhoseFiducialIsBlockedOrUnreachable) {
  Warehouse w = small_site();
  // The charger's fiducial 3 at (11.25, 7.25) gets boxed into the corner.
  w.walls.push_back(Rect{10.5, 6.5, 12, 6.6});
  w.walls.push_back(Rect{10.4, 6.5, 10.5, 8});
  const Status st = validate(w);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().message,
            "layout.yaml: fiducial 3 of station 'charging-1' at (11.25, 7.25) cannot be reached "
            "from stations 'induction-1', 'packing-1'");
}

TEST(ValidateReachability, ReportsEachProblemOnItsOwnLine) {
  Warehouse w = small_site();
  // Cut the floor in two with a wall at x = 9..9.5: the induction station and
  // the faces on one side, the packing station and the charger on the other.
  w.walls.push_back(Rect{9.0, 0, 9.5, 8});
  add_station(w, "induction-2", StationKind::kInduction, 99);  // no such fiducial
  add_fiducial(w, 40, 13.0, 1.0);                              // outside the map
  const Status st = validate(w);
  ASSERT_FALSE(st.ok());
  const std::string& m = st.error().message;
  EXPECT_THAT(m, HasSubstr("layout.yaml: station 'induction-2' refers to fiducial 99, which is "
                           "not in the fiducial table\n"));
  EXPECT_THAT(m, HasSubstr("layout.yaml: fiducial 40 at (13.00, 1.00) is outside the map "
                           "(0.00, 0.00)-(12.00, 8.00)\n"));
  EXPECT_THAT(m, HasSubstr("layout.yaml: fiducial 1 of station 'induction-1' at (1.25, 0.75) "
                           "cannot be reached from station 'packing-1'\n"));
  EXPECT_THAT(m, HasSubstr("layout.yaml: fiducial 2 of station 'packing-1' at (10.75, 0.75) "
                           "cannot be reached from station 'induction-1'\n"));
  EXPECT_THAT(m, HasSubstr("layout.yaml: fiducial 3 of station 'charging-1' at (11.25, 7.25) "
                           "cannot be reached from station 'induction-1'\n"));
  EXPECT_THAT(m, HasSubstr("layout.yaml: fiducial 21 at (8.25, 3.50) cannot be reached from "
                           "station 'packing-1'"));
  EXPECT_THAT(m, HasSubstr("fiducial 10 at (3.75, 2.50) cannot be reached from station "
                           "'packing-1'"));
  EXPECT_THAT(m, Not(HasSubstr("more problems")));
}

TEST(ValidateReachability, LongReportsAreCut) {
  Warehouse w = small_site();
  for (uint32_t i = 0; i < 30; ++i) {
    add_fiducial(w, 100 + i, 5.0 + 0.1 * i, 4.0);  // in the shelf
  }
  const Status st = validate(w);
  ASSERT_FALSE(st.ok());
  const std::string& m = st.error().message;
  EXPECT_EQ(std::count(m.begin(), m.end(), '\n'), 20);
  EXPECT_THAT(m, HasSubstr("fiducial 100 at (5.00, 4.00) is inside shelf 1"));
  EXPECT_THAT(m, HasSubstr("layout.yaml: ... and 10 more problems"));
}

}  // namespace
}  // namespace fleetpick
