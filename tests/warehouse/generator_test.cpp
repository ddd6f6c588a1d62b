#include "fleetpick/warehouse/generator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <numbers>
#include <set>

namespace fleetpick {
namespace {

using ::testing::HasSubstr;

bool free_of(const Warehouse& w, Point2 p) {
  for (const auto* list : {&w.shelves, &w.walls, &w.obstacles})
    for (const Rect& r : *list)
      if (r.contains(p)) return false;
  return w.bounds.contains_strictly(p);
}

TEST(GenerateLayout, DefaultIsTheMidSizeSite) {
  auto w = generate_layout(LayoutParams{});
  ASSERT_TRUE(w.ok()) << w.error().message;
  // 20 aisles x 3 m + 2 x 20 x 1 m of shelf depth; 8 + 3 + 40 x 1.4 + 3 deep.
  EXPECT_DOUBLE_EQ(w->bounds.width(), 100);
  EXPECT_DOUBLE_EQ(w->bounds.height(), 70);
  EXPECT_EQ(w->aisles.size(), 20u);
  EXPECT_EQ(w->shelves.size(), 21u);
  EXPECT_EQ(w->fiducials.size(), 20u * 80 + 6);  // faces + 1 induction + 1 packing + 4 chargers
  EXPECT_EQ(w->bins.size(), 20u * 80 * 6);
  EXPECT_EQ(w->stations_of(StationKind::kInduction).size(), 1u);
  EXPECT_EQ(w->stations_of(StationKind::kPacking).size(), 1u);
  EXPECT_EQ(w->stations_of(StationKind::kCharging).size(), 4u);
  for (const Station& s : w->stations) {
    auto pose = w->fiducials.pose(s.fiducial);
    ASSERT_TRUE(pose.ok());
    EXPECT_LT(pose->y, 8.0) << s.name << " is in the station zone at the front";
  }
}

TEST(GenerateLayout, ShelvesSeparateAislesDoubleInsideSingleOutside) {
  LayoutParams p;
  p.aisles = 3;
  p.bays_per_side = 2;
  auto w = generate_layout(p);
  ASSERT_TRUE(w.ok()) << w.error().message;
  ASSERT_EQ(w->shelves.size(), 4u);
  EXPECT_EQ(w->shelves[0], (Rect{0, 11, 1, 11 + 2 * 1.4}));
  EXPECT_EQ(w->shelves[1], (Rect{4, 11, 6, 11 + 2 * 1.4}));
  EXPECT_EQ(w->shelves[3], (Rect{14, 11, 15, 11 + 2 * 1.4}));
  EXPECT_EQ(w->aisles[1].number, 2);
  EXPECT_EQ(w->aisles[1].corridor, (Rect{6, 11, 9, 11 + 2 * 1.4}));
  for (const Aisle& a : w->aisles)
    for (const Rect& s : w->shelves) EXPECT_FALSE(a.corridor.intersects(s));
}

TEST(GenerateLayout, BayNumberingAndFiducialPlacement) {
  LayoutParams p;
  p.aisles = 2;
  p.bays_per_side = 3;
  auto w = generate_layout(p);
  ASSERT_TRUE(w.ok()) << w.error().message;
  // Aisle 2 spans x 6..9. Left side: bays 1..3, right side: 4..6, front to back.
  auto left_front = w->pose_of_bin("L02001A");
  ASSERT_TRUE(left_front.ok()) << left_front.error().message;
  EXPECT_DOUBLE_EQ(left_front->x, 6.5);
  EXPECT_DOUBLE_EQ(left_front->y, 11 + 0.7);
  EXPECT_NEAR(std::abs(left_front->yaw()), std::numbers::pi, 1e-12);
  auto right_back = w->pose_of_bin("L02006F");
  ASSERT_TRUE(right_back.ok());
  EXPECT_DOUBLE_EQ(right_back->x, 8.5);
  EXPECT_NEAR(right_back->y, 11 + 2 * 1.4 + 0.7, 1e-12);
  EXPECT_NEAR(right_back->yaw(), 0, 1e-12);
  EXPECT_EQ(w->bins.fiducial_of("L02006C")->value, 2006u);
  EXPECT_FALSE(w->bins.find("L02007A"));
  EXPECT_FALSE(w->bins.find("L01001G"));
  std::set<uint32_t> ids;
  for (const Fiducial& f : w->fiducials.all()) {
    EXPECT_GT(f.id.value, 0u);
    ids.insert(f.id.value);
    EXPECT_TRUE(free_of(*w, f.pose.position2d())) << "fiducial " << f.id.value;
  }
  EXPECT_EQ(ids.size(), w->fiducials.size());
}

TEST(GenerateLayout, MiddleCrossAislesCutEveryRun) {
  LayoutParams p;
  p.aisles = 2;
  p.bays_per_side = 5;
  p.middle_cross_aisles = 1;
  auto w = generate_layout(p);
  ASSERT_TRUE(w.ok()) << w.error().message;
  ASSERT_EQ(w->shelves.size(), 6u);  // 3 columns x 2 blocks
  EXPECT_EQ(w->shelves[0], (Rect{0, 11, 1, 11 + 3 * 1.4}));
  EXPECT_DOUBLE_EQ(w->shelves[1].min_y, 11 + 3 * 1.4 + 3);
  EXPECT_DOUBLE_EQ(w->bounds.height(), 8 + 3 + 5 * 1.4 + 3 + 3);
  // Bay 4 is the first bay behind the middle cross aisle.
  EXPECT_NEAR(w->pose_of_bin("L01004A")->y, 11 + 3 * 1.4 + 3 + 0.7, 1e-12);
  for (const Fiducial& f : w->fiducials.all())
    EXPECT_TRUE(free_of(*w, f.pose.position2d())) << "fiducial " << f.id.value;
}

TEST(GenerateLayout, StationPositionsAreParameters) {
  LayoutParams p;
  p.aisles = 4;
  p.bays_per_side = 4;
  p.induction_at = Point2{3, 5};
  p.packing_stations = 2;
  p.packing_at = Point2{10, 5};
  p.chargers = 2;
  p.charging_at = Point2{1, 7};
  auto w = generate_layout(p);
  ASSERT_TRUE(w.ok()) << w.error().message;
  const auto at = [&](const char* name) {
    return w->fiducials.pose(w->station(name)->fiducial)->position2d();
  };
  EXPECT_EQ(at("induction-1"), (Point2{3, 5}));
  EXPECT_EQ(at("packing-1"), (Point2{10, 5}));
  EXPECT_EQ(at("packing-2"), (Point2{14, 5}));
  EXPECT_EQ(at("charging-2"), (Point2{2.5, 7}));
  EXPECT_EQ(w->station("induction-1")->fiducial.value, 1u);
}

TEST(GenerateLayout, RejectsOutOfRangeParametersByName) {
  const auto error_of = [](auto tweak) {
    LayoutParams p;
    tweak(p);
    auto w = generate_layout(p);
    return w.ok() ? std::string("ok") : w.error().message;
  };
  EXPECT_THAT(error_of([](LayoutParams& p) { p.aisles = 100; }),
              HasSubstr("layout.generate.aisles: expected 1..99"));
  EXPECT_THAT(error_of([](LayoutParams& p) { p.bays_per_side = 500; }),
              HasSubstr("layout.generate.bays_per_side"));
  EXPECT_THAT(error_of([](LayoutParams& p) { p.bins_per_face = 27; }), HasSubstr("bins_per_face"));
  EXPECT_THAT(error_of([](LayoutParams& p) { p.aisle_width_m = 0; }),
              HasSubstr("layout.generate.aisle_width: expected a number > 0"));
  EXPECT_THAT(error_of([](LayoutParams& p) { p.fiducial_offset_m = 1.6; }),
              HasSubstr("layout.generate.fiducial_offset"));
  EXPECT_THAT(error_of([](LayoutParams& p) {
                p.packing_at = Point2{500, 4};
              }),
              HasSubstr("station packing-1 at (500, 4) is outside the site"));
  EXPECT_THAT(error_of([](LayoutParams& p) {
                p.induction_at = Point2{0.5, 20};
              }),
              HasSubstr("station induction-1 at (0.5, 20) is inside a shelf"));
}

TEST(GenerateSlotting, DefaultIsEightyPercentZipfFastMoversNearPacking) {
  auto w = default_warehouse();
  ASSERT_TRUE(w.ok()) << w.error().message;
  const size_t bins = w->bins.size();
  EXPECT_EQ(w->slotting.skus().size(), bins * 8 / 10);
  EXPECT_EQ(w->slotting.skus()[0], "SKU000001");
  double sum = 0;
  for (size_t i = 0; i < w->slotting.skus().size(); ++i) sum += w->slotting.popularity(i);
  EXPECT_NEAR(sum, 1.0, 1e-9);
  // Zipf s = 1: rank 1 is twice as popular as rank 2.
  EXPECT_NEAR(w->slotting.popularity(0) / w->slotting.popularity(1), 2.0, 1e-12);
  // Popularity never increases with distance from the packing station.
  const Point2 pack =
      w->fiducials.pose(w->stations_of(StationKind::kPacking)[0]->fiducial)->position2d();
  double last = 0;
  for (const std::string& sku : w->slotting.skus()) {
    const double d = distance(w->pose_of_sku(sku)->position2d(), pack);
    EXPECT_GE(d, last - 1e-9) << sku;
    last = d;
  }
  std::set<std::string> used;
  for (const SlotEntry& e : w->slotting.all()) {
    EXPECT_TRUE(used.insert(e.bin).second) << "one SKU per bin: " << e.bin;
    EXPECT_GE(e.quantity, 5);
    EXPECT_LE(e.quantity, 50);
  }
}

TEST(GenerateSlotting, AbcClassesShareDemand) {
  LayoutParams lp;
  lp.aisles = 2;
  lp.bays_per_side = 5;
  auto w = generate_layout(lp);
  ASSERT_TRUE(w.ok());
  SlottingParams sp;
  sp.sku_count = 100;
  sp.popularity = PopularityModel::kAbc;
  ASSERT_TRUE(generate_slotting(*w, sp).ok());
  double a = 0, b = 0, c = 0;
  for (size_t i = 0; i < 100; ++i) (i < 20 ? a : i < 50 ? b : c) += w->slotting.popularity(i);
  EXPECT_NEAR(a, 0.80, 1e-12);
  EXPECT_NEAR(b, 0.15, 1e-12);
  EXPECT_NEAR(c, 0.05, 1e-12);
  EXPECT_DOUBLE_EQ(w->slotting.popularity(0), w->slotting.popularity(19));
}

TEST(GenerateSlotting, SeededShuffleIsDeterministicAndSeedSensitive) {
  LayoutParams lp;
  lp.aisles = 3;
  lp.bays_per_side = 10;
  auto base = generate_layout(lp);
  ASSERT_TRUE(base.ok());
  SlottingParams sp;
  sp.fast_movers_near_front = false;
  Warehouse w1 = *base, w2 = *base, w3 = *base;
  ASSERT_TRUE(generate_slotting(w1, sp).ok());
  ASSERT_TRUE(generate_slotting(w2, sp).ok());
  sp.seed = 2;
  ASSERT_TRUE(generate_slotting(w3, sp).ok());
  EXPECT_EQ(w1.slotting, w2.slotting);
  EXPECT_NE(w1.slotting.all()[0].bin, w3.slotting.all()[0].bin);
  std::set<std::string> used;
  for (const SlotEntry& e : w1.slotting.all()) EXPECT_TRUE(used.insert(e.bin).second);
}

TEST(GenerateSlotting, RejectsBadParameters) {
  LayoutParams lp;
  lp.aisles = 1;
  lp.bays_per_side = 1;
  lp.chargers = 1;
  auto w = generate_layout(lp);
  ASSERT_TRUE(w.ok()) << w.error().message;
  SlottingParams sp;
  sp.sku_count = 13;
  EXPECT_THAT(generate_slotting(*w, sp).error().message, HasSubstr("13 SKUs do not fit 12 bins"));
  sp.sku_count = 12;
  sp.popularity = PopularityModel::kAbc;
  sp.abc_classes = {{0.5, 0.9}, {0.4, 0.1}};
  EXPECT_THAT(generate_slotting(*w, sp).error().message, HasSubstr("must each sum to 1"));
  sp.popularity = PopularityModel::kZipf;
  sp.zipf_exponent = -1;
  EXPECT_THAT(generate_slotting(*w, sp).error().message, HasSubstr("zipf_exponent"));
  lp.packing_stations = 0;
  auto nopack = generate_layout(lp);
  ASSERT_TRUE(nopack.ok());
  EXPECT_THAT(generate_slotting(*nopack, SlottingParams{}).error().message,
              HasSubstr("needs a packing station"));
  EXPECT_EQ(parse_popularity_model("pareto").error().message,
            "expected one of zipf, abc, got 'pareto'");
}

}  // namespace
}  // namespace fleetpick
