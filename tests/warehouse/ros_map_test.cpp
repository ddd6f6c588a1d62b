#include "fleetpick/warehouse/ros_map.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <csetjmp>
#include <filesystem>

#include "fleetpick/core/csv.h"
#include "fleetpick/warehouse/validate.h"
#include "warehouse/temp_dir.h"

namespace fleetpick {
namespace {

using ::fleetpick::testing::TempDir;
using ::testing::AllOf;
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
  auto v = validate_geometry(*w, tmp.path() + "/site");
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.error().message, tmp.path() +
                                   "/site: fiducial 2 (fiducials.csv:3) at (-1.35, 2.27) is on "
                                   "unknown space in the map (pixel column 1, row 0 from the "
                                   "bottom), not in free space");
  src.bins = tmp.write("site/bins.csv", "bin,fiducial_id\nL01001A,3\n");
  auto bad = import_ros_map(src);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.error().message, HasSubstr("bins.csv:2: bin 'L01001A': unknown fiducial 3"));
}

// --- PNG ---------------------------------------------------------------------

// What write_png needs; kept out of the setjmp frame below (see ros_map.cpp).
struct PngSpec {
  int width = 0, height = 0;
  int colour_type = PNG_COLOR_TYPE_GRAY;
  int bit_depth = 8;
  bool interlaced = false;
  std::vector<int> samples;  // width * height * channels, row 0 at the top
  std::string out;
  std::vector<unsigned char> row;
};

void append_png_bytes(png_structp png, png_bytep data, size_t n) {
  static_cast<PngSpec*>(png_get_io_ptr(png))->out.append(reinterpret_cast<char*>(data), n);
}

int png_channels(int colour_type) {
  switch (colour_type) {
    case PNG_COLOR_TYPE_GRAY_ALPHA:
      return 2;
    case PNG_COLOR_TYPE_RGB:
      return 3;
    case PNG_COLOR_TYPE_RGB_ALPHA:
      return 4;
    default:
      return 1;
  }
}

bool write_png_guarded(png_structp png, png_infop info, PngSpec* spec) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, spec, append_png_bytes, nullptr);
  png_set_IHDR(png, info, spec->width, spec->height, spec->bit_depth, spec->colour_type,
               spec->interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_color palette[2] = {{0, 0, 0}, {255, 255, 255}};
  if (spec->colour_type == PNG_COLOR_TYPE_PALETTE) png_set_PLTE(png, info, palette, 2);
  png_write_info(png, info);
  if (spec->bit_depth < 8) png_set_packing(png);
  const int passes = spec->interlaced ? png_set_interlace_handling(png) : 1;
  const int per_row = spec->width * png_channels(spec->colour_type);
  const int bytes = spec->bit_depth == 16 ? 2 : 1;
  for (int pass = 0; pass < passes; ++pass) {
    for (int y = 0; y < spec->height; ++y) {
      for (int i = 0; i < per_row; ++i) {
        const int v = spec->samples[static_cast<size_t>(y) * per_row + i];
        if (bytes == 2) {
          spec->row[2 * i] = static_cast<unsigned char>(v >> 8);  // PNG is big-endian
          spec->row[2 * i + 1] = static_cast<unsigned char>(v & 0xff);
        } else {
          spec->row[i] = static_cast<unsigned char>(v);
        }
      }
      png_write_row(png, spec->row.data());
    }
  }
  png_write_end(png, nullptr);
  return true;
}

// A PNG made by libpng itself, so the decoder is tested against the reference
// encoder rather than bytes of our own making.
std::string write_png(int width, int height, int colour_type, int bit_depth,
                      std::vector<int> samples, bool interlaced = false) {
  PngSpec spec;
  spec.width = width;
  spec.height = height;
  spec.colour_type = colour_type;
  spec.bit_depth = bit_depth;
  spec.interlaced = interlaced;
  spec.samples = std::move(samples);
  EXPECT_EQ(spec.samples.size(), static_cast<size_t>(width) * height * png_channels(colour_type));
  spec.row.resize(static_cast<size_t>(width) * png_channels(colour_type) * 2);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  const bool ok = write_png_guarded(png, info, &spec);
  png_destroy_write_struct(&png, &info);
  EXPECT_TRUE(ok) << "libpng could not write the test image";
  return spec.out;
}

// The tiny_pgm() pixels, as each PNG colour type stores them.
const std::vector<int> kTiny = {0, 255, 205, 254, 100, 160};

std::vector<int> spread(const std::vector<int>& grey, int channels, int alpha = 255) {
  std::vector<int> out;
  for (int g : grey) {
    const int colours = channels >= 3 ? 3 : 1;
    for (int c = 0; c < colours; ++c) out.push_back(g);
    if (channels == 2 || channels == 4) out.push_back(alpha);
  }
  return out;
}

Result<RasterMap> load_image(const TempDir& tmp, const std::string& yaml_extra,
                             const std::string& name, const std::string& bytes) {
  tmp.write(name, bytes);
  return load_ros_map(tmp.write("map.yaml", map_yaml(yaml_extra, name)));
}

const std::vector<std::string> kModes = {"",
                                         "mode: scale\n",
                                         "mode: raw\n",
                                         "negate: 1\n",
                                         "mode: scale\nnegate: 1\n",
                                         "occupied_thresh: 0.6\nfree_thresh: 0.4\n"};

// Every PNG colour type with opaque grey pixels gives the PGM's grid in the
// modes where map_server ignores alpha; greyscale and RGB in every mode.
TEST(RosMapPng, OpaqueGreyPixelsGiveThePgmGridInEveryColourType) {
  TempDir tmp;
  struct Case {
    const char* name;
    int colour_type;
    int channels;
  };
  for (const Case& c : {Case{"grey", PNG_COLOR_TYPE_GRAY, 1}, Case{"rgb", PNG_COLOR_TYPE_RGB, 3},
                        Case{"grey_alpha", PNG_COLOR_TYPE_GRAY_ALPHA, 2},
                        Case{"rgba", PNG_COLOR_TYPE_RGB_ALPHA, 4}}) {
    const std::string png = write_png(3, 2, c.colour_type, 8, spread(kTiny, c.channels));
    for (const std::string& mode : kModes) {
      SCOPED_TRACE(std::string(c.name) + " / " + mode);
      const bool has_alpha = c.channels == 2 || c.channels == 4;
      if (has_alpha && mode.find("mode:") == std::string::npos) continue;  // trinary: below
      auto want = load(tmp, map_yaml(mode), tiny_pgm());
      ASSERT_TRUE(want.ok()) << want.error().message;
      auto got = load_image(tmp, mode, "tiny.png", png);
      ASSERT_TRUE(got.ok()) << got.error().message;
      EXPECT_EQ(got->cells, want->cells);
      EXPECT_EQ(got->width, 3);
      EXPECT_EQ(got->origin, want->origin);
    }
  }
}

TEST(RosMapPng, SixteenBitSamplesKeepTheirHighByte) {
  TempDir tmp;
  std::vector<int> wide;
  for (int v : kTiny) wide.push_back(v * 256 + 255 - v);  // low byte must not matter
  for (const std::string& mode : kModes) {
    SCOPED_TRACE(mode);
    auto want = load(tmp, map_yaml(mode), tiny_pgm());
    ASSERT_TRUE(want.ok());
    auto grey = load_image(tmp, mode, "g16.png", write_png(3, 2, PNG_COLOR_TYPE_GRAY, 16, wide));
    ASSERT_TRUE(grey.ok()) << grey.error().message;
    EXPECT_EQ(grey->cells, want->cells);
    auto rgb = load_image(tmp, mode, "rgb16.png",
                          write_png(3, 2, PNG_COLOR_TYPE_RGB, 16, spread(wide, 3)));
    ASSERT_TRUE(rgb.ok()) << rgb.error().message;
    EXPECT_EQ(rgb->cells, want->cells);
  }
}

TEST(RosMapPng, ColoursAreAveraged) {
  TempDir tmp;
  // Means 85, 170, 255, 0, 205 and 100, written as a PGM for comparison.
  const std::vector<int> rgb = {255, 0, 0, 0,   255, 255, 255, 255, 255,
                                0,   0, 0, 205, 200, 210, 0,   100, 200};
  std::string pgm = "P5 3 2 255\n";
  for (int v : {85, 170, 255, 0, 205, 100}) pgm += static_cast<char>(v);
  for (const std::string& mode : kModes) {
    SCOPED_TRACE(mode);
    auto want = load(tmp, map_yaml(mode), pgm);
    ASSERT_TRUE(want.ok()) << want.error().message;
    auto got = load_image(tmp, mode, "c.png", write_png(3, 2, PNG_COLOR_TYPE_RGB, 8, rgb));
    ASSERT_TRUE(got.ok()) << got.error().message;
    EXPECT_EQ(got->cells, want->cells);
  }
  // The mean is not rounded: (0, 1, 1) has mean 2/3, p = 0.99739, between
  // these thresholds; rounded to 1 it would be free, truncated to 0 occupied.
  auto m = load_image(tmp, "occupied_thresh: 0.9975\nfree_thresh: 0.997\n", "d.png",
                      write_png(1, 1, PNG_COLOR_TYPE_RGB, 8, {0, 1, 1}));
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->cells, (std::vector<int8_t>{-1}));
}

TEST(RosMapPng, AlphaAsMapServerReadsIt) {
  TempDir tmp;
  // RGBA pixels: opaque black, transparent black, transparent white, opaque
  // white, transparent mid grey (128), opaque mid grey.
  const std::vector<int> rgba = {0,   0,   0,   255, 0,   0,   0,   0, 255, 255, 255, 0,
                                 255, 255, 255, 255, 128, 128, 128, 0, 128, 128, 128, 255};
  // Trinary averages alpha in: v = 63.75 (p 0.75), 0 (1.0), 191.25 (0.25),
  // 255 (0), 96 (0.62), 159.75 (0.37). Bottom row first.
  auto t = load_image(tmp, "", "a.png", write_png(3, 2, PNG_COLOR_TYPE_RGB_ALPHA, 8, rgba));
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_EQ(t->cells, (std::vector<int8_t>{0, -1, -1, 100, 100, -1}));
  // Scale averages the colours only; a transparent in-between pixel is unknown.
  // Mid grey: p = 127/255 = 0.498, 1 + 98 (0.498 - 0.196) / 0.454 = 66.2 -> 66.
  auto s =
      load_image(tmp, "mode: scale\n", "a.png", write_png(3, 2, PNG_COLOR_TYPE_RGB_ALPHA, 8, rgba));
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->cells, (std::vector<int8_t>{0, -1, 66, 100, 100, 0}));
  // Grey+alpha is read as RGBA with equal colours.
  std::vector<int> ga;
  for (size_t i = 0; i < rgba.size(); i += 4) ga.insert(ga.end(), {rgba[i], rgba[i + 3]});
  for (const std::string& mode : {std::string(""), std::string("mode: scale\n")}) {
    auto g = load_image(tmp, mode, "ga.png", write_png(3, 2, PNG_COLOR_TYPE_GRAY_ALPHA, 8, ga));
    ASSERT_TRUE(g.ok()) << g.error().message;
    EXPECT_EQ(g->cells, mode.empty() ? t->cells : s->cells) << mode;
  }
}

TEST(RosMapPng, InterlacedGivesTheSameGrid) {
  TempDir tmp;
  std::vector<int> grey;
  for (int i = 0; i < 13 * 11; ++i) grey.push_back((i * 37) % 256);
  auto plain = decode_map_image(write_png(13, 11, PNG_COLOR_TYPE_GRAY, 8, grey), "p.png");
  auto adam7 = decode_map_image(write_png(13, 11, PNG_COLOR_TYPE_GRAY, 8, grey, true), "i.png");
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  ASSERT_TRUE(adam7.ok()) << adam7.error().message;
  EXPECT_EQ(adam7->pixels, plain->pixels);
  EXPECT_EQ(std::vector<int>(plain->pixels.begin(), plain->pixels.end()), grey);
}

TEST(RosMapPng, TheFormatIsToldByTheBytesNotTheName) {
  TempDir tmp;
  auto want = load(tmp, map_yaml(""), tiny_pgm());
  ASSERT_TRUE(want.ok());
  auto png_named_pgm =
      load_image(tmp, "", "really_png.pgm", write_png(3, 2, PNG_COLOR_TYPE_GRAY, 8, kTiny));
  ASSERT_TRUE(png_named_pgm.ok()) << png_named_pgm.error().message;
  EXPECT_EQ(png_named_pgm->cells, want->cells);
  auto pgm_named_png = load_image(tmp, "", "really_pgm.png", tiny_pgm());
  ASSERT_TRUE(pgm_named_png.ok()) << pgm_named_png.error().message;
  EXPECT_EQ(pgm_named_png->cells, want->cells);
}

TEST(RosMapPng, TheRealMapAsPngGivesTheSameGrid) {
  auto text =
      read_text_file(FLEETPICK_SOURCE_DIR "/data/maps/aws-robomaker-small-warehouse-002/map.pgm");
  ASSERT_TRUE(text.ok()) << text.error().message;
  auto pgm = parse_pgm(*text, "map.pgm");
  ASSERT_TRUE(pgm.ok()) << pgm.error().message;
  auto png = parse_png(write_png(pgm->width, pgm->height, PNG_COLOR_TYPE_GRAY, 8,
                                 std::vector<int>(pgm->pixels.begin(), pgm->pixels.end())),
                       "map.png");
  ASSERT_TRUE(png.ok()) << png.error().message;
  EXPECT_EQ(png->pixels, pgm->pixels);
  const RosMapInfo info;
  EXPECT_EQ(raster_from_image(*png, info), raster_from_pgm(*pgm, info));
}

// Rewrites the IHDR width and height of a PNG, with a valid CRC, so that only
// the declared size is wrong.
std::string with_ihdr_size(std::string png, uint32_t width, uint32_t height) {
  // Signature (8), length (4), "IHDR" (4), width (4), height (4), ... CRC at 29.
  for (int i = 0; i < 4; ++i) {
    png[16 + i] = static_cast<char>(width >> (24 - 8 * i));
    png[20 + i] = static_cast<char>(height >> (24 - 8 * i));
  }
  const uLong crc = crc32(0, reinterpret_cast<const Bytef*>(png.data() + 12), 17);
  for (int i = 0; i < 4; ++i) png[29 + i] = static_cast<char>(crc >> (24 - 8 * i));
  return png;
}

TEST(RosMapPng, BrokenPngFilesHaveClearErrors) {
  const std::string good = write_png(3, 2, PNG_COLOR_TYPE_GRAY, 8, kTiny);
  ASSERT_TRUE(parse_png(good, "m.png").ok());
  const auto err = [](const std::string& bytes) {
    auto r = decode_map_image(bytes, "m.png");
    return r.ok() ? std::string("ok") : r.error().message;
  };
  // Truncated in the middle of the pixel data, and just before IEND.
  EXPECT_THAT(err(good.substr(0, good.size() - 20)), StartsWith("m.png: invalid PNG: "));
  EXPECT_THAT(err(good.substr(0, good.size() - 12)), StartsWith("m.png: invalid PNG: "));
  EXPECT_THAT(err(good.substr(0, 8)), StartsWith("m.png: invalid PNG: truncated file"));
  // A flipped byte inside IHDR fails its CRC.
  std::string bad_crc = good;
  bad_crc[24] ^= 0x01;
  EXPECT_THAT(err(bad_crc), AllOf(StartsWith("m.png: invalid PNG: "), HasSubstr("CRC")));
  EXPECT_EQ(err("just some text\n"),
            "m.png: unknown image format: expected a PNG or a binary PGM (P5), file starts with "
            "'just som'");
  EXPECT_EQ(err(std::string("\x89PNG\r\n\x1a", 7)),
            "m.png: unknown image format: expected a PNG or a binary PGM (P5), file starts with "
            "'\\x89PNG\\x0d\\x0a\\x1a'");
  EXPECT_EQ(err(write_png(2, 1, PNG_COLOR_TYPE_PALETTE, 8, {0, 1})),
            "m.png: palette (indexed-colour) PNG not supported; expected greyscale, grey+alpha, "
            "RGB or RGBA");
  EXPECT_EQ(err(write_png(2, 1, PNG_COLOR_TYPE_GRAY, 4, {0, 15})),
            "m.png: 4-bit greyscale PNG not supported; expected 8 or 16 bits per sample");
  EXPECT_THAT(err(with_ihdr_size(good, 0, 0)),
              AllOf(StartsWith("m.png: invalid PNG: "), HasSubstr("zero")));
  EXPECT_EQ(err(with_ihdr_size(good, 100000, 100000)),
            "m.png: PNG header: image size 100000 x 100000 = 10000000000 pixels is over the "
            "limit of 400000000 (400 megapixels)");
  // At the limit, but the file is far too small to hold it: refused before
  // its 400 MB are allocated.
  EXPECT_EQ(err(with_ihdr_size(good, 20000, 20000)),
            "m.png: truncated PNG: " + std::to_string(good.size()) +
                " bytes cannot hold a 20000 x 20000 image");
  // A long thin RGBA16 image under the pixel ceiling whose one row alone
  // would take 2 GB: refused before libpng allocates its row buffers (a
  // fuzzing find, fuzz/corpus/png/oom-wide-rgba16.png).
  const std::string rgba16 = write_png(1, 1, PNG_COLOR_TYPE_RGB_ALPHA, 16, {0, 0, 0, 65535});
  EXPECT_EQ(err(with_ihdr_size(rgba16, 268435456, 1)),
            "m.png: truncated PNG: " + std::to_string(rgba16.size()) +
                " bytes cannot hold a 268435456 x 1 image");
  // The ceiling applies to PGM too, and so does the empty image.
  EXPECT_EQ(err("P5 30000 20000 255\n"),
            "m.png: PGM header: image size 30000 x 20000 = 600000000 pixels is over the limit "
            "of 400000000 (400 megapixels)");
  EXPECT_EQ(err("P5 0 3 255\n"),
            "m.png: PGM header: image size 0 x 3: expected at least 1 x 1 "
            "pixel");
}

TEST(RosMapPng, ABrokenImageFileIsNamedByLoadRosMap) {
  TempDir tmp;
  auto m = load_image(tmp, "", "map.png", "not a png");
  ASSERT_FALSE(m.ok());
  EXPECT_THAT(m.error().message, StartsWith(tmp.file("map.png") + ": unknown image format"));
}

const std::string kRealMap =
    FLEETPICK_SOURCE_DIR "/data/maps/aws-robomaker-small-warehouse-002/map.yaml";

TEST(RosMap, LoadsTheRealAwsSmallWarehouseMap) {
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
