#include "fleetpick/warehouse/ros_map.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

#include "fleetpick/core/csv.h"
#include "fleetpick/warehouse/tables.h"
#include "fleetpick/config/yaml.h"

namespace fleetpick {

namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

// Reads the header tokens of a PNM file, skipping whitespace and '#' comments.
class HeaderReader {
 public:
  explicit HeaderReader(std::string_view bytes) : b_(bytes) {}
  // The next token, or empty at end of input.
  std::string_view token() {
    for (;;) {
      while (pos_ < b_.size() && is_space(b_[pos_])) ++pos_;
      if (pos_ < b_.size() && b_[pos_] == '#') {
        while (pos_ < b_.size() && b_[pos_] != '\n') ++pos_;
        continue;
      }
      break;
    }
    const size_t start = pos_;
    while (pos_ < b_.size() && !is_space(b_[pos_]) && b_[pos_] != '#') ++pos_;
    return b_.substr(start, pos_ - start);
  }
  size_t pos() const { return pos_; }
  void skip(size_t n) { pos_ += n; }
  char peek() const { return pos_ < b_.size() ? b_[pos_] : '\0'; }

 private:
  std::string_view b_;
  size_t pos_ = 0;
};

std::optional<long> parse_long(std::string_view s) {
  if (s.empty() || s.size() > 9) return std::nullopt;
  long v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + (c - '0');
  }
  return v;
}

}  // namespace

Result<PgmImage> parse_pgm(std::string_view bytes, std::string_view source) {
  HeaderReader r(bytes);
  const std::string_view magic = r.token();
  if (magic != "P5") {
    if (magic == "P2")
      return Error{
          fmt::format("{}: unsupported PGM format P2 (ASCII); expected binary P5", source)};
    return Error{fmt::format("{}: not a binary PGM: expected magic 'P5', got '{}'", source,
                             std::string(magic.substr(0, 8)))};
  }
  const char* names[3] = {"width", "height", "maxval"};
  long v[3];
  for (int i = 0; i < 3; ++i) {
    const std::string_view t = r.token();
    auto n = parse_long(t);
    if (!n)
      return Error{fmt::format("{}: PGM header: expected the {} (a positive integer), got '{}'",
                               source, names[i], t.empty() ? "end of file" : std::string(t))};
    v[i] = *n;
  }
  if (v[0] < 1 || v[1] < 1 || v[0] > 100000 || v[1] > 100000)
    return Error{fmt::format("{}: PGM header: image size {} x {} out of range (1..100000)", source,
                             v[0], v[1])};
  if (v[2] < 1 || v[2] > 255)
    return Error{fmt::format("{}: PGM header: maxval {} not supported; expected 1..255 (8-bit)",
                             source, v[2])};
  // Exactly one whitespace byte separates the header from the pixels.
  if (!is_space(r.peek()))
    return Error{fmt::format("{}: PGM header: expected whitespace after maxval", source)};
  r.skip(1);
  PgmImage img;
  img.width = static_cast<int>(v[0]);
  img.height = static_cast<int>(v[1]);
  img.maxval = static_cast<int>(v[2]);
  const size_t need = static_cast<size_t>(img.width) * img.height;
  const size_t have = bytes.size() - r.pos();
  if (have < need)
    return Error{fmt::format("{}: truncated PGM: expected {} x {} = {} bytes of pixels, got {}",
                             source, img.width, img.height, need, have)};
  img.pixels.assign(bytes.begin() + static_cast<std::ptrdiff_t>(r.pos()),
                    bytes.begin() + static_cast<std::ptrdiff_t>(r.pos() + need));
  for (size_t i = 0; i < need; ++i) {
    if (img.pixels[i] > img.maxval)
      return Error{fmt::format("{}: PGM pixel {} (row {}, column {}) is {}, above maxval {}",
                               source, i, i / img.width, i % img.width, img.pixels[i], img.maxval)};
  }
  return img;
}

std::string pgm_to_bytes(const PgmImage& image) {
  std::string out =
      fmt::format("P5\n# CREATOR: fleetpick\n{} {}\n{}\n", image.width, image.height, image.maxval);
  out.append(image.pixels.begin(), image.pixels.end());
  return out;
}

Result<RosMapInfo> parse_ros_map_yaml(std::string_view text, std::string_view source) {
  namespace yu = yaml;
  auto doc = yu::parse(text, source);
  if (!doc) return doc.error();
  const YAML::Node& root = *doc;
  if (!root.IsMap())
    return yu::error_at(source, root, "",
                        fmt::format("expected a map_server YAML map, got {}", yu::describe(root)));
  RosMapInfo info;
  auto image = yu::required(source, root, "", "image");
  if (!image) return image.error();
  auto image_s = yu::string(source, *image, "image");
  if (!image_s) return image_s.error();
  info.image = *image_s;

  auto res = yu::required(source, root, "", "resolution");
  if (!res) return res.error();
  auto res_v = yu::number(source, *res, "resolution");
  if (!res_v) return res_v.error();
  if (!(*res_v > 0))
    return yu::error_at(source, *res, "resolution",
                        fmt::format("expected metres per pixel > 0, got {}", *res_v));
  info.resolution = *res_v;

  auto origin = yu::required(source, root, "", "origin");
  if (!origin) return origin.error();
  if (!origin->IsSequence() || origin->size() != 3)
    return yu::error_at(source, *origin, "origin",
                        fmt::format("expected [x, y, yaw], got {}", yu::describe(*origin)));
  double o[3];
  for (size_t i = 0; i < 3; ++i) {
    auto n = yu::number(source, (*origin)[i], yu::index("origin", i));
    if (!n) return n.error();
    o[i] = *n;
  }
  if (std::abs(o[2]) > 1e-9)
    return yu::error_at(source, *origin, "origin",
                        fmt::format("a rotated map (yaw {}) is unsupported; expected yaw 0", o[2]));
  info.origin = Point2{o[0], o[1]};

  if (YAML::Node n = root["negate"]; n.IsDefined() && !n.IsNull()) {
    auto b = yu::boolean(source, n, "negate");
    if (!b) return b.error();
    info.negate = *b;
  }
  for (auto [key, field] : {std::pair{"occupied_thresh", &info.occupied_thresh},
                            std::pair{"free_thresh", &info.free_thresh}}) {
    if (YAML::Node n = root[key]; n.IsDefined() && !n.IsNull()) {
      auto v = yu::number(source, n, key);
      if (!v) return v.error();
      if (*v < 0 || *v > 1)
        return yu::error_at(source, n, key, fmt::format("expected 0..1, got {}", *v));
      *field = *v;
    }
  }
  if (!(info.free_thresh < info.occupied_thresh))
    return yu::error_at(source, root, "free_thresh",
                        fmt::format("expected free_thresh < occupied_thresh, got {} and {}",
                                    info.free_thresh, info.occupied_thresh));
  if (YAML::Node n = root["mode"]; n.IsDefined() && !n.IsNull()) {
    auto m = yu::string(source, n, "mode");
    if (!m) return m.error();
    if (*m == "trinary") {
      info.mode = RosMapMode::kTrinary;
    } else if (*m == "scale") {
      info.mode = RosMapMode::kScale;
    } else if (*m == "raw") {
      info.mode = RosMapMode::kRaw;
    } else {
      return yu::error_at(source, n, "mode",
                          fmt::format("expected one of trinary, scale, raw, got '{}'", *m));
    }
  }
  return info;
}

RasterMap raster_from_pgm(const PgmImage& image, const RosMapInfo& info) {
  RasterMap m;
  m.resolution = info.resolution;
  m.origin = info.origin;
  m.width = image.width;
  m.height = image.height;
  m.cells.resize(image.pixels.size());
  for (int row = 0; row < image.height; ++row) {
    const size_t src = static_cast<size_t>(image.height - 1 - row) * image.width;
    const size_t dst = static_cast<size_t>(row) * image.width;
    for (int col = 0; col < image.width; ++col) {
      int raw = image.pixels[src + col];
      // SDL_image (which map_server reads through) scales low-maxval images up.
      const int v =
          image.maxval == 255 ? raw : static_cast<int>(std::lround(raw * 255.0 / image.maxval));
      int8_t cell;
      if (info.mode == RosMapMode::kRaw) {
        cell = v <= 100 ? static_cast<int8_t>(v) : int8_t{-1};
      } else {
        const double p = info.negate ? v / 255.0 : (255 - v) / 255.0;
        if (p > info.occupied_thresh) {
          cell = 100;
        } else if (p < info.free_thresh) {
          cell = 0;
        } else if (info.mode == RosMapMode::kTrinary) {
          cell = -1;
        } else {
          const double ratio = (p - info.free_thresh) / (info.occupied_thresh - info.free_thresh);
          cell = static_cast<int8_t>(1 + 98 * ratio);
        }
      }
      m.cells[dst + col] = cell;
    }
  }
  return m;
}

Rect raster_bounds(const RasterMap& raster) {
  return Rect{raster.origin.x, raster.origin.y, raster.origin.x + raster.width * raster.resolution,
              raster.origin.y + raster.height * raster.resolution};
}

Result<RasterMap> load_ros_map(const std::string& yaml_path) {
  auto text = read_text_file(yaml_path);
  if (!text) return text.error();
  auto info = parse_ros_map_yaml(*text, yaml_path);
  if (!info) return info.error();
  std::filesystem::path image(info->image);
  if (image.is_relative()) image = std::filesystem::path(yaml_path).parent_path() / image;
  auto bytes = read_text_file(image.string());
  if (!bytes)
    return Error{fmt::format("{}: image '{}': {}", yaml_path, info->image, bytes.error().message)};
  auto pgm = parse_pgm(*bytes, image.string());
  if (!pgm) return pgm.error();
  return raster_from_pgm(*pgm, *info);
}

Status save_ros_map(const RasterMap& raster, const std::string& yaml_path,
                    const std::string& image_name) {
  PgmImage img;
  img.width = raster.width;
  img.height = raster.height;
  img.pixels.resize(raster.cells.size());
  for (int row = 0; row < raster.height; ++row) {
    for (int col = 0; col < raster.width; ++col) {
      const int8_t c = raster.at(col, row);
      img.pixels[static_cast<size_t>(raster.height - 1 - row) * raster.width + col] = c == 0 ? 254
                                                                                      : c == 100
                                                                                          ? 0
                                                                                          : 205;
    }
  }
  const auto image_path = std::filesystem::path(yaml_path).parent_path() / image_name;
  if (auto s = write_text_file(image_path.string(), pgm_to_bytes(img)); !s) return s;
  const std::string yaml = fmt::format(
      "image: {}\nresolution: {}\norigin: [{}, {}, 0]\nnegate: 0\noccupied_thresh: 0.65\n"
      "free_thresh: 0.196\nmode: trinary\n",
      image_name, raster.resolution, raster.origin.x, raster.origin.y);
  return write_text_file(yaml_path, yaml);
}

Result<Warehouse> import_ros_map(const RosMapSources& sources) {
  auto raster = load_ros_map(sources.map_yaml);
  if (!raster) return raster.error();
  Warehouse w;
  const std::filesystem::path yaml(sources.map_yaml);
  w.name = yaml.parent_path().filename().string();
  if (w.name.empty() || w.name == ".") w.name = yaml.stem().string();
  w.bounds = raster_bounds(*raster);
  w.raster = std::move(*raster);
  TableFiles files{sources.fiducials, sources.bins, sources.stations, sources.slotting};
  if (auto s = import_tables(w, files); !s) return s.error();
  return w;
}

}  // namespace fleetpick
