#include "fleetpick/warehouse/layout_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fleetpick/warehouse/generator.h"
#include "fleetpick/warehouse/tables.h"
#include "warehouse/temp_dir.h"

namespace fleetpick {
namespace {

using ::fleetpick::testing::TempDir;
using ::testing::HasSubstr;
using ::testing::StartsWith;

Warehouse small_generated(bool middle_cross_aisle = false) {
  LayoutParams p;
  p.name = "small";
  p.aisles = 3;
  p.bays_per_side = 7;
  p.bay_width_m = 1.3;  // not exactly representable: exercises number round trips
  p.middle_cross_aisles = middle_cross_aisle ? 1 : 0;
  p.chargers = 2;
  auto w = generate_layout(p);
  EXPECT_TRUE(w.ok()) << w.error().message;
  SlottingParams s;
  s.popularity = PopularityModel::kAbc;
  EXPECT_TRUE(generate_slotting(*w, s).ok());
  return std::move(*w);
}

Warehouse without_tables(Warehouse w) {
  w.fiducials = {};
  w.bins = {};
  w.stations = {};
  w.slotting = {};
  return w;
}

TEST(RoundTrip, ExportTablesThenReimportGivesTheSameModel) {
  TempDir tmp;
  auto original = default_warehouse();
  ASSERT_TRUE(original.ok()) << original.error().message;
  ASSERT_TRUE(export_tables(*original, tmp.path()).ok());
  Warehouse reloaded = without_tables(*original);
  ASSERT_NE(reloaded, *original);
  auto s = import_tables(reloaded, TableFiles{tmp.file("fiducials.csv"), tmp.file("bins.csv"),
                                              tmp.file("stations.csv"), tmp.file("slotting.csv")});
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(describe_difference(*original, reloaded), std::nullopt);
  EXPECT_EQ(reloaded, *original);
}

TEST(RoundTrip, SaveLayoutThenLoadGivesTheSameModel) {
  for (bool middle : {false, true}) {
    TempDir tmp;
    const Warehouse original = small_generated(middle);
    ASSERT_TRUE(save_layout(original, tmp.path()).ok());
    auto loaded = load_layout(tmp.path());
    ASSERT_TRUE(loaded.ok()) << loaded.error().message;
    EXPECT_EQ(describe_difference(original, *loaded), std::nullopt);
    EXPECT_EQ(*loaded, original);
    // Loading the YAML file directly is the same as loading its folder.
    auto by_file = load_layout(tmp.file("layout.yaml"));
    ASSERT_TRUE(by_file.ok()) << by_file.error().message;
    EXPECT_EQ(*by_file, original);
  }
}

TEST(RoundTrip, RasterLayoutsKeepTheirMap) {
  TempDir tmp;
  Warehouse original = small_generated();
  RasterMap m;
  m.resolution = 0.1;
  m.origin = {-1.25, -0.5};
  m.width = 3;
  m.height = 2;
  m.cells = {0, 100, -1, 0, 0, 100};
  original.raster = m;
  ASSERT_TRUE(save_layout(original, tmp.path()).ok());
  auto loaded = load_layout(tmp.path());
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(describe_difference(original, *loaded), std::nullopt);
}

TEST(RoundTrip, DescribeDifferenceNamesTheField) {
  const Warehouse a = small_generated();
  Warehouse b = a;
  b.shelves[2].max_x += 1e-12;
  EXPECT_THAT(describe_difference(a, b).value_or(""), StartsWith("shelves[2]"));
  Warehouse c = a;
  ASSERT_TRUE(c.slotting.set_popularity("SKU000003", 0.5).ok());
  EXPECT_THAT(describe_difference(a, c).value_or(""), HasSubstr("SKU000003"));
}

// A hand-written layout folder, broken in one place per test.
struct Folder {
  std::string yaml =
      "name: tiny\n"
      "bounds: [0, 0, 10, 12]\n"
      "shelves:\n"
      "  - [0, 3, 1, 9]\n"
      "  - {min_x: 4, min_y: 3, max_x: 6, max_y: 9}\n"
      "walls: []\n"
      "obstacles: [[8, 0, 9, 1]]\n"
      "aisles:\n"
      "  - {number: 1, corridor: [1, 3, 4, 9]}\n"
      "stations:\n"
      "  - {name: induction-1, kind: induction, fiducial: 1}\n"
      "  - {name: packing-1, kind: packing, fiducial: 2}\n"
      "tables:\n"
      "  fiducials: fiducials.csv\n"
      "  bins: bins.csv\n"
      "  slotting: slotting.csv\n";
  std::string fiducials =
      "fiducial_id,x,y,yaw\n"
      "1,2,1.5,0\n"
      "2,6,1.5,0\n"
      "1001,1.5,4,3.14159\n"
      "1002,3.5,4,0\n";
  std::string bins =
      "bin,fiducial_id\n"
      "L01001A,1001\n"
      "L01001B,1001\n"
      "L01002A,1002\n";
  std::string slotting =
      "sku,bin,quantity,popularity\n"
      "SKU1,L01001A,5,0.75\n"
      "SKU2,L01002A,3,0.25\n"
      "SKU1,L01001B,2,0.75\n";

  std::string write(const TempDir& tmp) const {
    tmp.write("layout.yaml", yaml);
    tmp.write("fiducials.csv", fiducials);
    tmp.write("bins.csv", bins);
    tmp.write("slotting.csv", slotting);
    return tmp.path();
  }
};

std::string load_error(const Folder& f) {
  TempDir tmp;
  auto w = load_layout(f.write(tmp));
  if (w.ok()) return "loaded fine";
  // Paths differ per run; keep the file name onwards.
  const std::string& m = w.error().message;
  const auto slash = m.rfind('/', m.find(':'));
  return slash == std::string::npos ? m : m.substr(slash + 1);
}

TEST(LoadLayout, ReadsAHandWrittenFolder) {
  TempDir tmp;
  auto w = load_layout(Folder{}.write(tmp));
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_EQ(w->name, "tiny");
  EXPECT_EQ(w->bounds, (Rect{0, 0, 10, 12}));
  ASSERT_EQ(w->shelves.size(), 2u);
  EXPECT_EQ(w->shelves[1], (Rect{4, 3, 6, 9}));
  EXPECT_EQ(w->obstacles.size(), 1u);
  EXPECT_EQ(w->aisles[0].corridor, (Rect{1, 3, 4, 9}));
  EXPECT_EQ(w->stations.size(), 2u);
  EXPECT_EQ(w->fiducials.size(), 4u);
  EXPECT_NEAR(w->fiducials.pose(FiducialId{1001})->yaw(), 3.14159, 1e-12);
  EXPECT_EQ(w->bins.size(), 3u);
  ASSERT_EQ(w->slotting.skus().size(), 2u);
  EXPECT_EQ(w->slotting.bins_of("SKU1")->size(), 2u);
  EXPECT_DOUBLE_EQ(w->slotting.popularity(0), 0.75);
  EXPECT_DOUBLE_EQ(w->pose_of_sku("SKU2")->x, 3.5);
  // Each fiducial's line, for the messages that name it.
  EXPECT_THAT(w->origins.fiducials.at(1001), ::testing::EndsWith("fiducials.csv:4"));
}

TEST(LoadLayout, InlineFiducialsAndBins) {
  Folder f;
  f.yaml =
      "bounds: [0, 0, 5, 5]\n"
      "fiducials:\n"
      "  - {id: 1, x: 1, y: 1}\n"
      "  - {id: 2, x: 2, y: 1, z: 0.5, qx: 0, qy: 0, qz: 1, qw: 0}\n"
      "  - {id: 3, x: 3, y: 1, yaw: 1.5}\n"
      "bins:\n"
      "  - {bin: L01001A, fiducial: 3}\n"
      "stations:\n"
      "  - {name: p, kind: packing, fiducial: 2}\n";
  TempDir tmp;
  auto w = load_layout(f.write(tmp));
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_EQ(w->fiducials.size(), 3u);
  EXPECT_DOUBLE_EQ(w->fiducials.pose(FiducialId{2})->z, 0.5);
  EXPECT_NEAR(w->fiducials.pose(FiducialId{3})->yaw(), 1.5, 1e-12);
  EXPECT_THAT(w->origins.fiducials.at(3), ::testing::EndsWith(":5:5"));
  EXPECT_EQ(w->bins.fiducial_of("L01001A")->value, 3u);
  EXPECT_EQ(w->name, std::filesystem::path(tmp.path()).filename().string());
  // A yaw in degrees is named as such, as in fiducials.csv.
  std::string degrees = f.yaml;
  degrees.replace(degrees.find("yaw: 1.5"), 8, "yaw: 180");
  f.yaml = degrees;
  TempDir tmp2;
  auto bad = load_layout(f.write(tmp2));
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.error().message,
              HasSubstr("fiducials[2].yaw: expected radians in -6.2832..6.2832, got 180 (it looks "
                        "like degrees: write 3.14159)"));
}

TEST(LoadLayout, DuplicateFiducialIdNamesFileAndLine) {
  Folder f;
  f.fiducials += "1001,9,9,0\n";
  EXPECT_EQ(load_error(f), "fiducials.csv:6: duplicate fiducial id 1001 (first defined on line 4)");
}

TEST(LoadLayout, BinWithUnknownFiducialNamesFileAndLine) {
  Folder f;
  f.bins += "L01003A,77\n";
  EXPECT_THAT(load_error(f), StartsWith("bins.csv:5: bin 'L01003A': unknown fiducial 77 (not in "));
}

TEST(LoadLayout, DuplicateBinAndBadBinCode) {
  Folder f;
  f.bins += "L01001B,1002\n";
  EXPECT_EQ(load_error(f), "bins.csv:5: duplicate bin 'L01001B' (first defined on line 3)");
  Folder g;
  g.bins += "L1001C,1002\n";
  EXPECT_THAT(load_error(g), StartsWith("bins.csv:5: column 'bin': bad bin code 'L1001C'"));
}

TEST(LoadLayout, MalformedCsvNamesFileAndLine) {
  Folder f;
  f.fiducials += "1003,1,2\n";
  EXPECT_EQ(load_error(f), "fiducials.csv:6: expected 4 fields (as in the header), got 3");
  Folder g;
  g.fiducials += "1003,one,2,0\n";
  EXPECT_EQ(load_error(g), "fiducials.csv:6: column 'x': expected a number, got 'one'");
  Folder h;
  h.fiducials = "id,x,y\n1,2,3\n";
  EXPECT_EQ(load_error(h), "fiducials.csv:1: missing column 'fiducial_id' in header");
  Folder k;
  k.fiducials += "0,1,1,0\n";
  EXPECT_THAT(load_error(k), StartsWith("fiducials.csv:6: column 'fiducial_id': expected a "
                                        "positive fiducial id"));
}

TEST(LoadLayout, MalformedYamlNamesLineAndColumn) {
  Folder f;
  f.yaml = "name: tiny\nbounds: [0, 0, 10, 12\nshelves: []\n";
  EXPECT_THAT(load_error(f),
              ::testing::MatchesRegex("layout\\.yaml:[0-9]+:[0-9]+: malformed YAML: .*"));
  Folder g;
  g.yaml = "name: tiny\n  bounds: [0, 0, 1, 1]\n";
  EXPECT_THAT(load_error(g), StartsWith("layout.yaml:2:"));
}

TEST(LoadLayout, WrongTypesNameTheKeyPath) {
  Folder f;
  f.yaml.replace(f.yaml.find("kind: packing"), 13, "kind: dock");
  EXPECT_EQ(load_error(f),
            "layout.yaml:12:29: stations[1].kind: expected one of induction, packing, charging, "
            "got 'dock'");
  Folder g;
  g.yaml.replace(g.yaml.find("[0, 0, 10, 12]"), 14, "big");
  EXPECT_THAT(load_error(g), StartsWith("layout.yaml:2:9: bounds: expected a rectangle"));
  Folder h;
  h.yaml.replace(h.yaml.find("[0, 3, 1, 9]"), 12, "[0, 3, x, 9]");
  EXPECT_EQ(load_error(h), "layout.yaml:4:12: shelves[0][2]: expected a number, got 'x'");
  Folder k;
  k.yaml.replace(k.yaml.find("[0, 3, 1, 9]"), 12, "[2, 3, 1, 9]");
  EXPECT_THAT(load_error(k), HasSubstr("shelves[0]: expected min_x < max_x"));
  Folder m;
  m.yaml += "shelfs: []\n";
  EXPECT_THAT(load_error(m), StartsWith("layout.yaml:17:1: shelfs: unknown key (expected one of"));
  Folder n;
  n.yaml.replace(n.yaml.find("fiducial: 2"), 11, "fiducial: two");
  EXPECT_EQ(load_error(n),
            "layout.yaml:12:48: stations[1].fiducial: expected an integer, got 'two'");
  Folder o;
  o.yaml = "name: x\n";
  EXPECT_THAT(load_error(o), HasSubstr("bounds: missing key"));
}

TEST(LoadLayout, DuplicateStationNameAndUnknownStationFiducial) {
  Folder f;
  f.yaml.replace(f.yaml.find("name: packing-1"), 15, "name: induction-1");
  EXPECT_EQ(load_error(f),
            "layout.yaml:12:12: stations[1].name: duplicate station name 'induction-1' (first at "
            "stations[0])");
  Folder g;
  g.yaml.replace(g.yaml.find("fiducial: 2"), 11, "fiducial: 5");
  EXPECT_THAT(load_error(g), StartsWith("layout.yaml:12:48: stations[1].fiducial: station "
                                        "'packing-1': unknown fiducial 5 (not in "));
}

TEST(LoadLayout, SlottingErrors) {
  Folder f;
  f.slotting += "SKU3,L09001A,1,0.1\n";
  EXPECT_THAT(load_error(f),
              StartsWith("slotting.csv:5: SKU 'SKU3': bin 'L09001A' not found in the bin table"));
  Folder g;
  g.slotting += "SKU2,L01001B,1,0.5\n";
  EXPECT_EQ(load_error(g),
            "slotting.csv:5: SKU 'SKU2': popularity 0.5 differs from 0.25 on line 3");
  Folder h;
  h.slotting += "SKU1,L01001A,1,0.75\n";
  EXPECT_EQ(load_error(h),
            "slotting.csv:5: SKU 'SKU1' is slotted in bin 'L01001A' twice in the slotting table");
}

// Item descriptions (slotting.csv's optional `description` column): per
// SKU, given on one row of a SKU in several bins or repeated alike, kept
// through an export and a reload; quoted text with commas reads as one field.
TEST(LoadLayout, SlottingDescriptionsArePerSkuAndRoundTrip) {
  TempDir tmp;
  Folder f;
  f.slotting =
      "sku,bin,quantity,popularity,description\n"
      "SKU1,L01001A,5,0.75,\"Widget, blue (10 pack)\"\n"
      "SKU2,L01002A,3,0.25,Caf\xc3\xa9 filter \xe2\x80\x93 size 4\n"
      "SKU1,L01001B,2,0.75,\n";
  auto w = load_layout(f.write(tmp));
  ASSERT_TRUE(w.ok()) << w.error().message;
  const Slotting& slotting = w->slotting;
  EXPECT_EQ(slotting.description_of("SKU1"), "Widget, blue (10 pack)");
  EXPECT_EQ(slotting.description_of("SKU2"), "Caf\xc3\xa9 filter \xe2\x80\x93 size 4");
  EXPECT_EQ(slotting.description_of("SKU9"), "");
  const std::string csv = slotting_to_csv(slotting);
  EXPECT_THAT(csv, StartsWith("sku,bin,quantity,popularity,description\n"));
  TempDir out;
  ASSERT_TRUE(save_layout(*w, out.path()).ok());
  auto again = load_layout(out.path());
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(again->slotting, slotting);
  // Without descriptions the table exports as it always did.
  auto plain = load_layout(Folder{}.write(tmp));
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  EXPECT_FALSE(plain->slotting.has_descriptions());
  EXPECT_THAT(slotting_to_csv(plain->slotting), StartsWith("sku,bin,quantity,popularity\n"));
  EXPECT_NE(plain->slotting, slotting);
}

// A SKU is compared byte for byte, by the WMS API too, which refuses one
// with spaces around it: a padded SKU in the slotting could never be
// ordered, so it is refused there.
TEST(LoadLayout, ASkuWithSpacesAroundItIsRefused) {
  Folder f;
  f.slotting = "sku,bin,quantity,popularity\nSKU1 ,L01001A,5,0.75\n";
  EXPECT_EQ(load_error(f),
            "slotting.csv:2: column 'sku': expected a SKU code without leading or trailing "
            "spaces, got 'SKU1 '");
}

TEST(LoadLayout, SlottingDescriptionErrorsNameTheLineAndWhatWasExpected) {
  const auto with = [](const std::string& rows) {
    Folder f;
    f.slotting = "sku,bin,quantity,popularity,description\n" + rows;
    return load_error(f);
  };
  EXPECT_EQ(with("SKU1,L01001A,5,0.75,Widget\nSKU1,L01001B,2,0.75,Gadget\n"),
            "slotting.csv:3: column 'description': SKU 'SKU1': expected the description of line 2 "
            "('Widget'), got 'Gadget'");
  EXPECT_EQ(with("SKU1,L01001A,5,0.75,\"two\nlines\"\n"),
            "slotting.csv:2: column 'description': SKU 'SKU1': description: expected printable "
            "UTF-8 text, got a control character (0x0a) at byte 3");
  EXPECT_EQ(with("SKU1,L01001A,5,0.75,bad \xff byte\n"),
            "slotting.csv:2: column 'description': expected UTF-8 text, got the byte 0xFF at "
            "byte 5 of the field");
  EXPECT_EQ(with("SKU1,L01001A,5,0.75,cut \xe2\x80\n"),
            "slotting.csv:2: column 'description': expected UTF-8 text, got the byte 0xE2 at "
            "byte 5 of the field");
  EXPECT_EQ(with("SKU1,L01001A,5,0.75,over \xc0\xaf long\n"),
            "slotting.csv:2: column 'description': expected UTF-8 text, got the byte 0xC0 at "
            "byte 6 of the field");
  EXPECT_EQ(with("SKU1,L01001A,5,0.75,surrogate \xed\xa0\x80\n"),
            "slotting.csv:2: column 'description': expected UTF-8 text, got the byte 0xED at "
            "byte 11 of the field");
  EXPECT_EQ(with("SKU1,L01001A,5,0.75," + std::string(257, 'x') + "\n"),
            "slotting.csv:2: column 'description': SKU 'SKU1': description: expected printable "
            "UTF-8 text, got 257 bytes, at most 256");
  EXPECT_EQ(with("SKU1,L01001A,5,0.75," + std::string(256, 'x') + "\n"), "loaded fine");
}

TEST(LoadLayout, MissingFilesAreNamed) {
  TempDir tmp;
  auto w = load_layout(tmp.path());
  ASSERT_FALSE(w.ok());
  EXPECT_THAT(w.error().message, HasSubstr("layout.yaml: cannot open file"));
  Folder f;
  f.write(tmp);
  std::filesystem::remove(tmp.file("bins.csv"));
  auto v = load_layout(tmp.path());
  ASSERT_FALSE(v.ok());
  EXPECT_THAT(v.error().message, HasSubstr("bins.csv: cannot open file"));
}

TEST(LoadLayout, NonUnitQuaternion) {
  Folder f;
  f.fiducials = "fiducial_id,x,y,z,qx,qy,qz,qw\n1,2,1.5,0,0,0,0,1\n2,6,1.5,0,0,0,0.5,0.5\n";
  EXPECT_THAT(load_error(f), StartsWith("fiducials.csv:3: fiducial 2: expected a unit quaternion"));
}

TEST(LoadLayout, CsvNumbersOutsideTheirRangeNameFileLineAndColumn) {
  Folder f;
  f.fiducials = "fiducial_id,x,y,yaw\n1,2,1.5,0\n2,1e300,1.5,0\n";
  EXPECT_THAT(
      load_error(f),
      StartsWith(
          "fiducials.csv:3: column 'x': expected a coordinate (m) in -100000..100000, got 1e+300"));
  f = Folder{};
  f.fiducials = "fiducial_id,x,y,yaw\n1,2,1.5,0\n2,6,1.5,1e9\n";
  EXPECT_THAT(load_error(f),
              StartsWith("fiducials.csv:3: column 'yaw': expected a yaw (rad) in -6.2832..6.2832"));
  // Degrees, the common slip: named, with the radians meant.
  f = Folder{};
  f.fiducials = "fiducial_id,x,y,yaw\n1,2,1.5,0\n2,6,1.5,-90\n";
  EXPECT_EQ(load_error(f),
            "fiducials.csv:3: column 'yaw': expected a yaw (rad) in -6.2832..6.2832, got -90 (-90 "
            "looks like degrees: write -1.5708 rad)");
}

TEST(LoadLayout, DuplicateYamlKeysAreRefused) {
  auto w = parse_layout_yaml("name: a\nname: b\nbounds: [0, 0, 10, 10]\n", "site.yaml", "");
  ASSERT_FALSE(w.ok());
  EXPECT_THAT(w.error().message, HasSubstr("site.yaml:2:1: name: duplicate key"));
}

TEST(LoadLayout, TheExampleFolderInScenariosLoads) {
  auto w = load_layout(FLEETPICK_SOURCE_DIR "/scenarios/layouts/small");
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_EQ(w->name, "small");
  EXPECT_GT(w->bins.size(), 0u);
  EXPECT_GT(w->slotting.skus().size(), 0u);
}

}  // namespace
}  // namespace fleetpick
