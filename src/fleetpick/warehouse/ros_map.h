// Import of ROS map_server maps (as saved by map_saver, GMapping,
// slam_toolbox, Nav2): a YAML file next to an image, a binary PGM (P5) or a
// PNG. The image format is told by the file's first bytes, not its name.
//
// YAML keys: image (path, relative to the YAML's folder), resolution (m/px),
// origin [x, y, yaw] (world pose of the lower-left pixel corner; a nonzero yaw
// is rejected as unsupported), negate (0/1, default 0), occupied_thresh
// (default 0.65), free_thresh (default 0.196), mode (trinary | scale | raw,
// default trinary). Other keys are ignored.
//
// Pixel semantics are map_server's: v is the mean of the pixel's channels on
// 0..255 (see MapImage for which channels count), p = (255 - v) / 255
// (negate = 0) or v / 255 (negate = 1); then
//   trinary: p > occupied_thresh -> 100, p < free_thresh -> 0, else -1;
//   scale:   as trinary, but in between -> 1 + 98 (p - free) / (occ - free),
//            or -1 where the pixel is fully transparent (alpha 0);
//   raw:     the cell is v itself (truncated) if v <= 100, else -1 (unknown).
// Image row 0 is the top of the map; RasterMap row 0 is the bottom, so rows
// are flipped. The raster keeps the ROS map frame: RasterMap.origin is the
// YAML origin, and the warehouse bounds run from origin to
// origin + size * resolution.
// PGM: P5 only, maxval 1..255 (values are scaled to 0..255 when maxval < 255),
// '#' comments allowed in the header.
// PNG (through libpng): 8- or 16-bit greyscale, grey+alpha, RGB or RGBA,
// interlaced or not; 16-bit samples keep their high byte (as SDL_image, which
// map_server reads through, does). Palette images and greyscale below 8 bits
// are refused, as are corrupt files (bad CRC, truncated data): every libpng
// error comes back as an Error naming the file.
// Both formats: an image of more than kMaxImagePixels pixels is refused from
// its header, before anything is allocated for it, and so is a file too short
// for the size it declares (for PNG: more pixels than deflate can expand its
// bytes to).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

// An 8-bit greyscale image, row 0 at the top (as stored in the file).
struct PgmImage {
  int width = 0, height = 0;
  int maxval = 255;
  std::vector<uint8_t> pixels;  // width * height, row-major
};
Result<PgmImage> parse_pgm(std::string_view bytes, std::string_view source);
std::string pgm_to_bytes(const PgmImage& image);

// The largest image accepted (width * height): 400 megapixels, that is a
// 1 km x 1 km site at 5 cm/px, far beyond any real warehouse map.
inline constexpr int64_t kMaxImagePixels = 400'000'000;

// A decoded map image as map_server sees it, 8 bits per sample, row 0 at the
// top. channels: 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA (interleaved). As in
// map_server, trinary mode averages every channel, alpha included (an opaque
// grey+alpha pixel g reads as (3 g + 255) / 4, SDL_image having expanded it to
// RGBA); scale and raw modes average the colour channels only.
struct MapImage {
  int width = 0, height = 0;
  int channels = 1;
  std::vector<uint8_t> pixels;  // width * height * channels
};
// A PGM's pixels scaled to 0..255 (for maxval < 255), one channel.
MapImage map_image_from_pgm(const PgmImage& image);
// Decodes a PNG held in memory; errors name source.
Result<MapImage> parse_png(std::string_view bytes, std::string_view source);
// A PNG or a binary PGM, told apart by the leading bytes (not the file name).
Result<MapImage> decode_map_image(std::string_view bytes, std::string_view source);

enum class RosMapMode { kTrinary, kScale, kRaw };

struct RosMapInfo {
  std::string image;  // as written in the YAML
  double resolution = 0.05;
  Point2 origin;
  bool negate = false;
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  RosMapMode mode = RosMapMode::kTrinary;
};
// Errors name the source and the key ("map.yaml:3:9: resolution: expected ...").
Result<RosMapInfo> parse_ros_map_yaml(std::string_view text, std::string_view source);

// Pure: apply the pixel semantics and the row flip.
RasterMap raster_from_image(const MapImage& image, const RosMapInfo& info);
RasterMap raster_from_pgm(const PgmImage& image, const RosMapInfo& info);
Rect raster_bounds(const RasterMap& raster);

// Reads map.yaml and its image.
Result<RasterMap> load_ros_map(const std::string& yaml_path);
// Writes a trinary map (free 254, occupied 0, unknown 205, as map_saver does)
// to yaml_path and image_name next to it; load_ros_map reads back the same
// cells. Intermediate (scale) values are written as unknown.
Status save_ros_map(const RasterMap& raster, const std::string& yaml_path,
                    const std::string& image_name);

struct RosMapSources {
  std::string map_yaml;
  std::string fiducials;  // fiducials.csv
  std::string bins;       // bins.csv
  std::string stations;   // stations.csv
  std::optional<std::string> slotting;
};
// A warehouse made of the raster (bounds = raster bounds, no shelf rects) and
// the tables. Named after the map YAML's folder.
Result<Warehouse> import_ros_map(const RosMapSources& sources);

}  // namespace fleetpick
