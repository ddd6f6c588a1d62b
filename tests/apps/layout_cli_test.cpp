// Runs the real fleetpick binary (FLEETPICK_BIN) on layouts written to a temp
// dir, and checks both the exit status and what it prints. Every bad input the
// issue lists under validation has a case here.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "cli_runner.h"
#include "fleetpick/warehouse/layout_io.h"

namespace fleetpick {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

using clitest::CliRun;
using clitest::slurp;

class LayoutCli : public clitest::CliTest {
 protected:
  // A small valid layout folder; tests break one thing each.
  std::string yaml_ =
      "name: cli\n"
      "bounds: [0, 0, 10, 12]\n"
      "shelves:\n"
      "  - [0, 3, 1, 9]\n"
      "  - [4, 3, 6, 9]\n"
      "walls: []\n"
      "obstacles: [[8, 0, 9, 1]]\n"
      "aisles:\n"
      "  - {number: 1, corridor: [1, 3, 4, 9]}\n"
      "stations:\n"
      "  - {name: induction-1, kind: induction, fiducial: 1}\n"
      "  - {name: packing-1, kind: packing, fiducial: 2}\n"
      "tables:\n"
      "  fiducials: fiducials.csv\n"
      "  bins: bins.csv\n";
  std::string fiducials_ =
      "fiducial_id,x,y,yaw\n"
      "1,2,1.5,0\n"
      "2,6,1.5,0\n"
      "1001,1.5,4.2,3.14159\n"
      "1002,3.5,4.2,0\n";
  std::string bins_ =
      "bin,fiducial_id\n"
      "L01001A,1001\n"
      "L01002A,1002\n";

  std::string write_layout() const {
    write("site/layout.yaml", yaml_);
    write("site/fiducials.csv", fiducials_);
    write("site/bins.csv", bins_);
    return path("site");
  }

  // A walled pocket around (8.5, 10.5): free inside, cut off from the rest.
  static constexpr const char* kPocketWalls =
      "walls:\n"
      "  - [7.5, 9.5, 9.5, 9.7]\n"
      "  - [7.5, 11.3, 9.5, 11.5]\n"
      "  - [7.5, 9.5, 7.7, 11.5]\n"
      "  - [9.3, 9.5, 9.5, 11.5]\n";
};

TEST_F(LayoutCli, ValidLayoutValidates) {
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("ok: "));
  EXPECT_THAT(r.out, HasSubstr("4 fiducials, 2 bins, 2 stations"));
  EXPECT_EQ(r.err, "");
}

TEST_F(LayoutCli, DuplicateFiducialId) {
  fiducials_ += "1002,3.5,5,0\n";
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err,
              HasSubstr("fiducials.csv:6: duplicate fiducial id 1002 (first defined on line 5)"));
}

TEST_F(LayoutCli, DuplicateBinAndDuplicateStationName) {
  bins_ += "L01001A,1002\n";
  CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("bins.csv:4: duplicate bin 'L01001A' (first defined on line 2)"));
  bins_ = "bin,fiducial_id\nL01001A,1001\n";
  yaml_.replace(yaml_.find("name: packing-1"), 15, "name: induction-1");
  r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("layout.yaml:12:12: stations[1].name: duplicate station name "
                               "'induction-1'"));
}

TEST_F(LayoutCli, BinWithUnknownFiducial) {
  bins_ += "L01003A,4711\n";
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("bins.csv:4: bin 'L01003A': unknown fiducial 4711 (not in "));
}

TEST_F(LayoutCli, BadBinCode) {
  bins_ += "L1003A,1001\n";
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("bins.csv:4: column 'bin': bad bin code 'L1003A'"));
  EXPECT_THAT(r.err, HasSubstr("e.g. L01001A"));
}

TEST_F(LayoutCli, FiducialInsideShelf) {
  fiducials_ += "1003,5,6,0\n";
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err,
              HasSubstr("fiducial 1003 (fiducials.csv:6) at (5.00, 6.00) is inside shelf 2 (4.00, "
                        "3.00)-(6.00, 9.00), not in free space"));
  EXPECT_EQ(r.out, "");
}

TEST_F(LayoutCli, FiducialInsideWall) {
  yaml_.replace(yaml_.find("walls: []\n"), 10, "walls: [[7, 5, 7.5, 6]]\n");
  fiducials_ += "1003,7.2,5.5,0\n";
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("fiducial 1003 (fiducials.csv:6) at (7.20, 5.50) is inside wall 1"));
}

TEST_F(LayoutCli, UnreachableFiducial) {
  yaml_.replace(yaml_.find("walls: []\n"), 10, kPocketWalls);
  fiducials_ += "1003,8.5,10.5,0\n";
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(
      r.err,
      HasSubstr("fiducial 1003 (fiducials.csv:6) at (8.50, 10.50) cannot be reached from stations "
                "'induction-1', 'packing-1'"));
}

TEST_F(LayoutCli, UnreachableStation) {
  yaml_.replace(yaml_.find("walls: []\n"), 10, kPocketWalls);
  yaml_.replace(yaml_.find("tables:"), 0, "  - {name: charging-1, kind: charging, fiducial: 3}\n");
  fiducials_ += "3,8.5,10.5,0\n";
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(
      r.err,
      HasSubstr("fiducial 3 (fiducials.csv:6) of station 'charging-1' at (8.50, 10.50) cannot be "
                "reached"));
}

TEST_F(LayoutCli, MalformedCsv) {
  fiducials_ += "1003,1,\"2\n";
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("fiducials.csv:6: unterminated quoted field"));
}

TEST_F(LayoutCli, MalformedYaml) {
  yaml_ = "name: cli\nbounds: [0, 0, 10, 12\n";
  const CliRun r = run("layout validate " + write_layout());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("layout.yaml:3:1: malformed YAML"));
  yaml_ = "name: cli\nbounds: [0, 0, 10, 12]\nstations:\n  - {name: a, kind: dock, fiducial: 1}\n";
  const CliRun k = run("layout validate " + write_layout());
  EXPECT_EQ(k.exit_code, 1);
  EXPECT_THAT(k.err, HasSubstr("layout.yaml:4:21: stations[0].kind: expected one of induction, "
                               "packing, charging, got 'dock'"));
}

TEST_F(LayoutCli, MalformedPgm) {
  write("map/map.yaml", "image: map.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n");
  write("map/fiducials.csv", fiducials_);
  write("map/bins.csv", bins_);
  write("map/stations.csv", "name,kind,fiducial_id\ni,induction,1\np,packing,2\n");
  const std::string args = "layout validate --ros-map " + path("map/map.yaml") + " --fiducials " +
                           path("map/fiducials.csv") + " --bins " + path("map/bins.csv") +
                           " --stations " + path("map/stations.csv");
  write("map/map.pgm", "P5\n20 24\n255\nshort");
  CliRun r = run(args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err,
              HasSubstr("map.pgm: truncated PGM: expected 20 x 24 = 480 bytes of pixels, got 5"));
  write("map/map.pgm", "P2\n20 24\n255\n0 0 0\n");
  r = run(args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("map.pgm: unsupported PGM format P2 (ASCII); expected binary P5"));
  // A good image: all free (254) except an occupied block under fiducial 1002.
  std::string pgm = "P5\n# CREATOR: test\n20 24\n255\n";
  for (int row = 0; row < 24; ++row)
    for (int col = 0; col < 20; ++col) {
      const bool block = col == 7 && row == 23 - 8;  // x 3.5..4, y 4..4.5
      pgm += static_cast<char>(block ? 0 : 254);
    }
  write("map/map.pgm", pgm);
  r = run(args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err,
              HasSubstr("fiducial 1002 (fiducials.csv:5) at (3.50, 4.20) is on an occupied pixel"));
  bins_ = "bin,fiducial_id\nL01001A,1001\n";
  fiducials_ = "fiducial_id,x,y\n1,2,1.5\n2,6,1.5\n1001,1.5,4.2\n";
  write("map/fiducials.csv", fiducials_);
  write("map/bins.csv", bins_);
  r = run(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("ok: "));
}

TEST_F(LayoutCli, UsageErrors) {
  CliRun r = run("layout validate " + write_layout() + " --ros-map x.yaml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("give either a layout PATH or --ros-map, not both"));
  r = run("layout validate --ros-map x.yaml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--ros-map needs --fiducials too"));
  r = run("layout generate --out " + path("g") + " --induction-at 3");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--induction-at: expected X,Y in metres"));
  r = run("layout show --no-such-flag");
  EXPECT_NE(r.exit_code, 0);
  r = run("layout validate /nonexistent/layout");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("/nonexistent/layout: cannot open file"));
}

// --scale out of 0.1..1000 px/m is refused before anything is drawn (it was
// ignored at <= 0, and 1e9 wrote an SVG 10^11 px wide); the bounds work.
TEST_F(LayoutCli, RenderScaleOutOfRangeIsAUsageError) {
  for (const char* scale : {"-3", "0", "0.09", "1e9", "1001", "nan"}) {
    SCOPED_TRACE(scale);
    const CliRun r =
        run("layout render --out " + path("map.svg") + " --scale " + std::string(scale));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_THAT(r.err, HasSubstr(std::string("error: --scale ") + scale +
                                 ": expected pixels per metre in 0.1..1000"));
    EXPECT_FALSE(std::filesystem::exists(path("map.svg")));
  }
  for (const char* scale : {"0.1", "1000"}) {
    SCOPED_TRACE(scale);
    const CliRun r = run("layout render --out " + path("ok.svg") + " --scale " + scale);
    EXPECT_EQ(r.exit_code, 0) << r.err;
  }
}

TEST_F(LayoutCli, ShowPrintsTheDefaultLayoutSummary) {
  for (const char* args : {"layout show", "layout"}) {
    const CliRun r = run(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("aisles               20"));
    EXPECT_THAT(r.out, HasSubstr("bay faces            1600"));
    EXPECT_THAT(r.out, HasSubstr("bins                 9600"));
    EXPECT_THAT(r.out, HasSubstr("stations             1 induction, 1 packing, 4 charging"));
    EXPECT_THAT(r.out, HasSubstr("total area           7000.0 m2"));
    EXPECT_THAT(r.out, HasSubstr("free area            4751.0 m2"));
  }
}

TEST_F(LayoutCli, GenerateThenValidateShowExportRender) {
  CliRun r =
      run("layout generate --aisles 3 --bays-per-side 5 --middle-cross-aisles 1 --chargers 2 "
          "--popularity abc --out " +
          path("gen"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("3 aisles, 30 bay faces, 180 bins, 144 SKUs, 4 stations"));
  r = run("layout validate " + path("gen"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = run("layout show " + path("gen/layout.yaml"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("bay faces            30"));
  r = run("layout export " + path("gen") + " --out " + path("tables"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"fiducials.csv", "bins.csv", "stations.csv", "slotting.csv"})
    EXPECT_TRUE(std::filesystem::exists(path(std::string("tables/") + f))) << f;
  EXPECT_EQ(slurp(path("tables/bins.csv")), slurp(path("gen/bins.csv")));
  r = run("layout render " + path("gen") + " --out " + path("map.svg"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const std::string svg = slurp(path("map.svg"));
  EXPECT_THAT(svg, HasSubstr("<svg"));
  EXPECT_THAT(svg, HasSubstr("class=\"scale-bar\""));
  // The generated folder reloads into the model the generator made.
  auto loaded = load_layout(path("gen"));
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(loaded->aisles.size(), 3u);
}

// The flags are the scenario's layout.generate keys, with their ranges and
// cross-checks, and the messages name the flag. (A 1e9 m aisle was once
// written, and then refused by every command that read it back.)
TEST_F(LayoutCli, GenerateRejectsBadParameters) {
  struct Case {
    std::string flags, message;
  };
  const Case cases[] = {
      {"--aisles 100", "--aisles: expected an integer in 1..99, got '100'"},
      {"--aisle-width 1e9", "--aisle-width: expected a distance in 0.5..50 m"},
      {"--bay-width 1e6", "--bay-width: expected a distance in 0.2..10 m"},
      {"--aisle-width 1.0", "--fiducial-offset: expected less than half the aisle width (0.5 m)"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.flags);
    const CliRun r = run("layout generate " + c.flags + " --out " + path("g"));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_THAT(r.err, HasSubstr(c.message));
    EXPECT_THAT(r.err, Not(HasSubstr("layout.generate.")));
    EXPECT_FALSE(std::filesystem::exists(path("g/layout.yaml")));
  }
  // A narrow aisle, with its fiducials nearer the face: generated, and valid.
  const CliRun narrow =
      run("layout generate --aisle-width 1.0 --fiducial-offset 0.3 --out " + path("narrow"));
  ASSERT_EQ(narrow.exit_code, 0) << narrow.err;
  EXPECT_EQ(run("layout validate " + path("narrow")).exit_code, 0);
}

}  // namespace
}  // namespace fleetpick
