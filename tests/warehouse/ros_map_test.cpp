#include "fleetpick/warehouse/ros_map.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "fleetpick/warehouse/validate.h"
#include "warehouse/temp_dir.h"

namespace fleetpick {
namespace {

using ::fleetpick::testing::TempDir;
using ::testing::HasSubstr;
using ::testing::StartsWith;

// 3 x 2 pixels; the file's first row is the top of the map.
//   top:    0 (black)  255 (white)  205 (map_saver's unknown grey)
//   bottom: 254        100          160
std::string tiny_pgm(const std::string& header = "P5\n# CREATOR: test 0.100 m/pix\n3 2\n255\n") {
  std::string s = header;
  for (int v : {0, 255, 205, 254, 100, 160}) s += static_cast<char>(v);
  return s;
}

std::string map_yaml(const std::string& extra, const std::string& image = "tiny.pgm") {
  return "image: " + image + "\nresolution: 0.1\norigin: [-1.5, 2.25, 0.0]\n" + extra;
}

Result<RasterMap> load(const TempDir& tmp, const std::string& yaml, const std::string& pgm) {
  tmp.write("tiny.pgm", pgm);
  return load_ros_map(tmp.write("map.yaml", yaml));
}

TEST(RosMap, TrinaryDefaultsFlipRowsAndKeepTheOrigin) {
  TempDir tmp;
  auto m =
      load(tmp, map_yaml("negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"), tiny_pgm());
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->width, 3);
  EXPECT_EQ(m->height, 2);
  EXPECT_DOUBLE_EQ(m->resolution, 0.1);
  EXPECT_EQ(m->origin, (Point2{-1.5, 2.25}));
  // Row 0 is the bottom row of the image: 254 free, 100 and 160 unknown.
  EXPECT_EQ(m->cells, (std::vector<int8_t>{0, -1, -1, 100, 0, -1}));
  EXPECT_EQ(m->at(0, 1), 100);  // black pixel at the top left
  const Rect b = raster_bounds(*m);
  EXPECT_DOUBLE_EQ(b.min_x, -1.5);
  EXPECT_DOUBLE_EQ(b.min_y, 2.25);
  EXPECT_NEAR(b.max_x, -1.2, 1e-12);
  EXPECT_NEAR(b.max_y, 2.45, 1e-12);
}

TEST(RosMap, ThresholdsAreStrict) {
  TempDir tmp;
  // p(100) = 155/255 = 0.6078 > 0.6 -> occupied; p(160) = 0.3725 < 0.4 -> free;
  // p(205) = 0.19608: unknown with free_thresh 0.196, free with 0.2.
  auto m = load(tmp, map_yaml("occupied_thresh: 0.6\nfree_thresh: 0.4\n"), tiny_pgm());
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->cells, (std::vector<int8_t>{0, 100, 0, 100, 0, 0}));
  auto n = load(tmp, map_yaml("occupied_thresh: 0.65\nfree_thresh: 0.2\n"), tiny_pgm());
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n->at(2, 1), 0);
  // Exactly at the threshold is neither occupied nor free: p(0) = 1.0.
  auto e = load(tmp, map_yaml("occupied_thresh: 1.0\nfree_thresh: 0.196\n"), tiny_pgm());
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->at(0, 1), -1);
}

TEST(RosMap, NegateInvertsTheValues) {
  TempDir tmp;
  // p = v / 255: 0 free, 255 occupied, 205 (0.80) occupied, 254 occupied,
  // 100 (0.39) unknown, 160 (0.63) unknown.
  auto m = load(tmp, map_yaml("negate: 1\n"), tiny_pgm());
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->cells, (std::vector<int8_t>{100, -1, -1, 0, 100, 100}));
}

TEST(RosMap, ScaleAndRawModes) {
  TempDir tmp;
  auto s = load(tmp, map_yaml("mode: scale\n"), tiny_pgm());
  ASSERT_TRUE(s.ok()) << s.error().message;
  // 100: p = 0.6078, 1 + 98 (0.6078 - 0.196) / (0.65 - 0.196) = 89.9 -> 89.
  EXPECT_EQ(s->at(1, 0), 89);
  EXPECT_EQ(s->at(0, 1), 100);
  EXPECT_EQ(s->at(1, 1), 0);
  auto r = load(tmp, map_yaml("mode: raw\n"), tiny_pgm());
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->cells, (std::vector<int8_t>{-1, 100, -1, 0, -1, -1}));
}

TEST(RosMap, LowMaxvalIsScaledTo255) {
  TempDir tmp;
  std::string pgm = "P5 2 1 15\n";
  pgm += static_cast<char>(0);
  pgm += static_cast<char>(15);
  auto m = load(tmp, map_yaml(""), pgm);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->cells, (std::vector<int8_t>{100, 0}));
}

TEST(RosMap, RelativeImagePathResolvesAgainstTheYamlFolder) {
  TempDir tmp;
  tmp.write("maps/site/images/tiny.pgm", tiny_pgm());
  const std::string yaml = tmp.write("maps/site/map.yaml", map_yaml("", "images/tiny.pgm"));
  auto m = load_ros_map(yaml);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->width, 3);
  // An absolute path is used as is.
  auto a = load_ros_map(
      tmp.write("other/map.yaml", map_yaml("", tmp.file("maps/site/images/tiny.pgm"))));
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->cells, m->cells);
}

TEST(RosMap, SaveThenLoadKeepsTheCells) {
  TempDir tmp;
  auto m = load(tmp, map_yaml(""), tiny_pgm());
  ASSERT_TRUE(m.ok());
  ASSERT_TRUE(save_ros_map(*m, tmp.file("copy.yaml"), "copy.pgm").ok());
  auto back = load_ros_map(tmp.file("copy.yaml"));
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(*back, *m);
}

TEST(RosMap, BrokenPgmFilesHaveClearErrors) {
  EXPECT_EQ(parse_pgm("P2\n3 2\n255\n0 0 0 0 0 0\n", "a.pgm").error().message,
            "a.pgm: unsupported PGM format P2 (ASCII); expected binary P5");
  EXPECT_EQ(parse_pgm("GIF89a", "a.pgm").error().message,
            "a.pgm: not a binary PGM: expected magic 'P5', got 'GIF89a'");
  EXPECT_EQ(parse_pgm(tiny_pgm().substr(0, tiny_pgm().size() - 5), "a.pgm").error().message,
            "a.pgm: truncated PGM: expected 3 x 2 = 6 bytes of pixels, got 1");
  EXPECT_EQ(parse_pgm("P5\n3 2\n65535\n", "a.pgm").error().message,
            "a.pgm: PGM header: maxval 65535 not supported; expected 1..255 (8-bit)");
  EXPECT_EQ(parse_pgm("P5\n3 2\n0\n", "a.pgm").error().message,
            "a.pgm: PGM header: maxval 0 not supported; expected 1..255 (8-bit)");
  EXPECT_EQ(parse_pgm("P5\n3\n", "a.pgm").error().message,
            "a.pgm: PGM header: expected the height (a positive integer), got 'end of file'");
  EXPECT_EQ(parse_pgm("P5\n3 x\n255\n", "a.pgm").error().message,
            "a.pgm: PGM header: expected the height (a positive integer), got 'x'");
  std::string high = "P5 1 1 15\n";
  high += static_cast<char>(16);
  EXPECT_THAT(parse_pgm(high, "a.pgm").error().message, HasSubstr("is 16, above maxval 15"));
}

TEST(RosMap, BrokenYamlFilesNameTheKey) {
  const auto err = [](const std::string& yaml) {
    auto info = parse_ros_map_yaml(yaml, "map.yaml");
    return info.ok() ? std::string("ok") : info.error().message;
  };
  EXPECT_EQ(err("resolution: 0.1\norigin: [0, 0, 0]\n"), "map.yaml:1:1: image: missing key");
  EXPECT_EQ(err("image: a.pgm\nresolution: -0.1\norigin: [0, 0, 0]\n"),
            "map.yaml:2:13: resolution: expected metres per pixel > 0, got -0.1");
  EXPECT_EQ(err("image: a.pgm\nresolution: 0.1\norigin: [0, 0]\n"),
            "map.yaml:3:9: origin: expected [x, y, yaw], got a list");
  EXPECT_EQ(err("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\n"),
            "map.yaml:3:9: origin: a rotated map (yaw 0.5) is unsupported; expected yaw 0");
  EXPECT_EQ(err("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nmode: fancy\n"),
            "map.yaml:4:7: mode: expected one of trinary, scale, raw, got 'fancy'");
  EXPECT_THAT(err("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nfree_thresh: 0.7\n"),
              HasSubstr("free_thresh: expected free_thresh < occupied_thresh"));
  EXPECT_EQ(err("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: maybe\n"),
            "map.yaml:4:9: negate: expected true/false (or 1/0), got 'maybe'");
  EXPECT_THAT(err("image: [a.pgm\n"), StartsWith("map.yaml:2:1: malformed YAML"));
}

TEST(RosMap, MissingImageNamesBothFiles) {
  TempDir tmp;
  auto m = load_ros_map(tmp.write("map.yaml", map_yaml("", "nope.pgm")));
  ASSERT_FALSE(m.ok());
  EXPECT_THAT(m.error().message, StartsWith(tmp.file("map.yaml") + ": image 'nope.pgm': "));
  EXPECT_THAT(m.error().message, HasSubstr("nope.pgm: cannot open file"));
}

TEST(RosMap, ImportWithTablesBuildsAWarehouse) {
  TempDir tmp;
  tmp.write("site/tiny.pgm", tiny_pgm());
  RosMapSources src;
  src.map_yaml = tmp.write("site/map.yaml", map_yaml(""));
  src.fiducials = tmp.write("site/fiducials.csv", "fiducial_id,x,y\n1,-1.45,2.27\n2,-1.35,2.27\n");
  src.bins = tmp.write("site/bins.csv", "bin,fiducial_id\nL01001A,2\n");
  src.stations =
      tmp.write("site/stations.csv", "name,kind,fiducial_id\nin,induction,1\nout,packing,1\n");
  auto w = import_ros_map(src);
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_EQ(w->name, "site");
  ASSERT_TRUE(w->raster.has_value());
  EXPECT_DOUBLE_EQ(w->bounds.min_x, -1.5);
  EXPECT_EQ(w->stations.size(), 2u);
  // Fiducial 2 stands on the unknown pixel at column 1, row 0.
  auto v = validate_geometry(*w, "site");
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.error().message,
            "site: fiducial 2 at (-1.35, 2.27) is on unknown space in the map (pixel column 1, "
            "row 0 from the bottom), not in free space");
  src.bins = tmp.write("site/bins.csv", "bin,fiducial_id\nL01001A,3\n");
  auto bad = import_ros_map(src);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.error().message, HasSubstr("bins.csv:2: bin 'L01001A': unknown fiducial 3"));
}

const std::string kRealMap =
    FLEETPICK_SHARED_DIR "/reference/maps/aws-robomaker-small-warehouse-002/map.yaml";

TEST(RosMap, LoadsTheRealAwsSmallWarehouseMap) {
  if (!std::filesystem::exists(kRealMap)) GTEST_SKIP() << kRealMap << " not present";
  auto m = load_ros_map(kRealMap);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->width, 1536);
  EXPECT_EQ(m->height, 1504);
  EXPECT_DOUBLE_EQ(m->resolution, 0.02);
  EXPECT_EQ(m->origin, (Point2{-10, -20.24}));
  const auto free = std::count(m->cells.begin(), m->cells.end(), int8_t{0});
  const auto occupied = std::count(m->cells.begin(), m->cells.end(), int8_t{100});
  EXPECT_GT(free, 100000);
  EXPECT_GT(occupied, 1000);
  EXPECT_LT(free + occupied, static_cast<long>(m->cells.size()));  // and some unknown
}

TEST(RosMap, TheAwsScenarioTablesValidate) {
  if (!std::filesystem::exists(kRealMap)) GTEST_SKIP() << kRealMap << " not present";
  const std::string dir = FLEETPICK_SOURCE_DIR "/scenarios/maps/aws-small-warehouse/";
  RosMapSources src{kRealMap, dir + "fiducials.csv", dir + "bins.csv", dir + "stations.csv", {}};
  auto w = import_ros_map(src);
  ASSERT_TRUE(w.ok()) << w.error().message;
  auto v = validate_geometry(*w, "aws-small-warehouse");
  EXPECT_TRUE(v.ok()) << v.error().message;
  EXPECT_GE(w->stations_of(StationKind::kInduction).size(), 1u);
  EXPECT_GE(w->stations_of(StationKind::kPacking).size(), 1u);
}

}  // namespace
}  // namespace fleetpick
