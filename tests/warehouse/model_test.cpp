#include "fleetpick/warehouse/model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace fleetpick {
namespace {

using ::testing::HasSubstr;

TEST(BinCode, ParsesTheFig7Form) {
  auto c = parse_bin_code("L01001A");
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->aisle, 1);
  EXPECT_EQ(c->bay, 1);
  EXPECT_EQ(c->bin, 'A');
  auto d = parse_bin_code("L99999Z");
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->aisle, 99);
  EXPECT_EQ(d->bay, 999);
  EXPECT_EQ(d->bin, 'Z');
}

TEST(BinCode, FormatsWithZeroPadding) {
  EXPECT_EQ((BinCode{3, 42, 'F'}.str()), "L03042F");
  EXPECT_EQ((BinCode{3, 42, 'F'}.shelf_location()), "L03042");
  auto c = parse_bin_code(BinCode{12, 345, 'C'}.str());
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(*c, (BinCode{12, 345, 'C'}));
}

TEST(BinCode, RejectsMalformedCodesNamingTheCodeAndForm) {
  for (const char* bad : {"", "L0100A", "L010011A", "X01001A", "l01001A", "L01001a", "L0A001A",
                          "L00001A", "L01000A", "L01001-", " L01001A", "L01001A "}) {
    auto c = parse_bin_code(bad);
    ASSERT_FALSE(c.ok()) << bad;
    EXPECT_THAT(c.error().message, HasSubstr(std::string("'") + bad + "'"));
    EXPECT_THAT(c.error().message, HasSubstr("e.g. L01001A"));
  }
  EXPECT_THAT(parse_bin_code("L00001A").error().message, HasSubstr("aisle 00"));
  EXPECT_THAT(parse_bin_code("L01000A").error().message, HasSubstr("bay 000"));
}

TEST(FiducialTable, RejectsDuplicateIdsAndKeepsOrder) {
  FiducialTable t;
  ASSERT_TRUE(t.add({FiducialId{7}, Pose::from_xy_yaw(1, 2, 0)}).ok());
  ASSERT_TRUE(t.add({FiducialId{3}, Pose::from_xy_yaw(4, 5, 0)}).ok());
  auto dup = t.add({FiducialId{7}, Pose{}});
  ASSERT_FALSE(dup.ok());
  EXPECT_THAT(dup.error().message, HasSubstr("duplicate fiducial id 7"));
  EXPECT_EQ(t.size(), 2u);
  EXPECT_EQ(t.index_of(FiducialId{3}), 1u);
  EXPECT_FALSE(t.index_of(FiducialId{99}).has_value());
  EXPECT_DOUBLE_EQ(t.pose(FiducialId{3})->x, 4);
  EXPECT_EQ(t.pose(FiducialId{99}).error().message, "fiducial 99 not found in the fiducial table");
}

TEST(Slotting, SkuInSeveralBinsAndPopularity) {
  Slotting s;
  ASSERT_TRUE(s.add({"SKU1", "L01001A", 5}).ok());
  ASSERT_TRUE(s.add({"SKU2", "L01001B", 1}).ok());
  ASSERT_TRUE(s.add({"SKU1", "L01002A", 7}).ok());
  EXPECT_FALSE(s.add({"SKU1", "L01002A", 7}).ok());
  auto bins = s.bins_of("SKU1");
  ASSERT_TRUE(bins.ok());
  ASSERT_EQ(bins->size(), 2u);
  EXPECT_EQ((*bins)[1]->bin, "L01002A");
  EXPECT_EQ(s.skus(), (std::vector<std::string>{"SKU1", "SKU2"}));
  EXPECT_DOUBLE_EQ(s.popularity(1), 1.0);
  ASSERT_TRUE(s.set_popularity("SKU2", 0.25).ok());
  EXPECT_DOUBLE_EQ(s.popularity(1), 0.25);
  EXPECT_EQ(s.set_popularity("NOPE", 1).error().message,
            "SKU 'NOPE' not found in the slotting table");
  EXPECT_FALSE(s.set_popularity("SKU1", -1).ok());
}

TEST(StationKind, RoundTripsAndRejectsUnknown) {
  for (auto k : {StationKind::kInduction, StationKind::kPacking, StationKind::kCharging}) {
    auto parsed = parse_station_kind(to_string(k));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, k);
  }
  EXPECT_EQ(parse_station_kind("dock").error().message,
            "expected one of induction, packing, charging, got 'dock'");
}

class LookupChain : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(w.fiducials.add({FiducialId{11}, Pose::from_xy_yaw(2.5, 10, 0)}).ok());
    ASSERT_TRUE(w.bins.add({BinCode{1, 1, 'A'}, FiducialId{11}}).ok());
    ASSERT_TRUE(w.bins.add({BinCode{1, 1, 'B'}, FiducialId{12}}).ok());  // dangling fiducial
    ASSERT_TRUE(w.slotting.add({"GOOD", "L01001A", 3}).ok());
    ASSERT_TRUE(w.slotting.add({"NOFID", "L01001B", 3}).ok());
    ASSERT_TRUE(w.slotting.add({"NOBIN", "L02001A", 3}).ok());
    w.stations.push_back({"packing-1", StationKind::kPacking, FiducialId{11}});
  }
  Warehouse w;
};

TEST_F(LookupChain, ResolvesSkuToPose) {
  auto pose = w.pose_of_sku("GOOD");
  ASSERT_TRUE(pose.ok()) << pose.error().message;
  EXPECT_DOUBLE_EQ(pose->x, 2.5);
  EXPECT_DOUBLE_EQ(pose->y, 10);
  EXPECT_EQ(w.fiducial_of_sku("GOOD")->value, 11u);
  EXPECT_DOUBLE_EQ(w.pose_of_bin("L01001A")->y, 10);
}

TEST_F(LookupChain, EachStepNamesTheMissingKeyAndTable) {
  EXPECT_EQ(w.pose_of_sku("X").error().message, "SKU 'X' not found in the slotting table");
  EXPECT_THAT(w.pose_of_sku("NOBIN").error().message,
              HasSubstr("bin 'L02001A' not found in the bin table"));
  EXPECT_THAT(w.pose_of_sku("NOFID").error().message,
              HasSubstr("fiducial 12 not found in the fiducial table"));
  EXPECT_EQ(w.pose_of_bin("L09009A").error().message, "bin 'L09009A' not found in the bin table");
  EXPECT_THAT(w.pose_of_bin("L01001B").error().message,
              HasSubstr("fiducial 12 not found in the fiducial table"));
}

TEST_F(LookupChain, StationHelpers) {
  EXPECT_EQ(w.stations_of(StationKind::kPacking).size(), 1u);
  EXPECT_TRUE(w.stations_of(StationKind::kInduction).empty());
  ASSERT_NE(w.station("packing-1"), nullptr);
  EXPECT_EQ(w.station("packing-1")->fiducial.value, 11u);
  EXPECT_EQ(w.station("nope"), nullptr);
}

TEST_F(LookupChain, EqualityComparesEveryTable) {
  Warehouse copy = w;
  EXPECT_EQ(copy, w);
  ASSERT_TRUE(copy.slotting.set_popularity("GOOD", 0.5).ok());
  EXPECT_NE(copy, w);
}

}  // namespace
}  // namespace fleetpick
