#include "fleetpick/warehouse/ros_map.h"

#include <fmt/format.h>
#include <png.h>

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "fleetpick/config/yaml.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/warehouse/tables.h"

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

// Refuses an empty image or one over kMaxImagePixels, from the header alone.
Status check_image_size(int64_t width, int64_t height, std::string_view source,
                        std::string_view header) {
  if (width < 1 || height < 1)
    return Error{fmt::format("{}: {}: image size {} x {}: expected at least 1 x 1 pixel", source,
                             header, width, height)};
  if (width * height > kMaxImagePixels)
    return Error{fmt::format(
        "{}: {}: image size {} x {} = {} pixels is over the limit of {} ({} megapixels)", source,
        header, width, height, width * height, kMaxImagePixels, kMaxImagePixels / 1'000'000)};
  return {};
}

constexpr unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

bool has_png_signature(std::string_view bytes) {
  return bytes.size() >= sizeof kPngSignature &&
         std::memcmp(bytes.data(), kPngSignature, sizeof kPngSignature) == 0;
}

// Deflate cannot expand data by more than 1032:1, so a PNG of n bytes holds
// at most about 1032 n bytes of filtered rows; a header declaring more is a
// truncated or forged file, refused before its buffer is allocated.
constexpr uint64_t kMaxDeflateRatio = 1032;

// What the libpng callbacks share with parse_png. A libpng error longjmps
// out of them, so everything a longjmp can skip over holds plain data only;
// the pixel and row buffers live in the caller, outside the setjmp frame.
struct PngState {
  std::string_view bytes;
  size_t pos = 0;
  char libpng_message[200] = {};
  char libpng_warning[200] = {};  // the first one: it often says why an error followed
  // Our own refusals, formatted after libpng has let go.
  enum class Refusal {
    kNone,
    kPalette,
    kGreyDepth,
    kSize,
    kTooBigForFile
  } refusal = Refusal::kNone;
  uint32_t width = 0, height = 0;
  int bit_depth = 0;
  MapImage* image = nullptr;
  std::vector<png_bytep>* rows = nullptr;
};

[[noreturn]] void on_png_error(png_structp png, png_const_charp message) {
  auto* st = static_cast<PngState*>(png_get_error_ptr(png));
  std::snprintf(st->libpng_message, sizeof st->libpng_message, "%s", message);
  png_longjmp(png, 1);
}

// Warnings (a bad CRC on an ancillary chunk, an unknown chunk, ...) mean libpng
// skipped something map_server ignores as well: not fatal and not printed, but
// kept, since libpng also warns with the detail of an error it raises next
// ("Image width is zero in IHDR", then "Invalid IHDR data").
void on_png_warning(png_structp png, png_const_charp message) {
  auto* st = static_cast<PngState*>(png_get_error_ptr(png));
  if (st->libpng_warning[0] == '\0')
    std::snprintf(st->libpng_warning, sizeof st->libpng_warning, "%s", message);
}

void on_png_read(png_structp png, png_bytep out, size_t n) {
  auto* st = static_cast<PngState*>(png_get_io_ptr(png));
  if (n > st->bytes.size() - st->pos) png_error(png, "truncated file: unexpected end of data");
  std::memcpy(out, st->bytes.data() + st->pos, n);
  st->pos += n;
}

// The decoding proper. libpng may longjmp out of any png_* call here: no local
// with a destructor may be alive across one.
bool decode_png_body(png_structp png, png_infop info, PngState* st) {
  png_read_info(png, info);
  st->width = png_get_image_width(png, info);
  st->height = png_get_image_height(png, info);
  st->bit_depth = png_get_bit_depth(png, info);
  const int colour_type = png_get_color_type(png, info);
  if (colour_type == PNG_COLOR_TYPE_PALETTE) {
    st->refusal = PngState::Refusal::kPalette;
    return false;
  }
  if (colour_type == PNG_COLOR_TYPE_GRAY && st->bit_depth < 8) {
    st->refusal = PngState::Refusal::kGreyDepth;
    return false;
  }
  if (!check_image_size(st->width, st->height, "", "").ok()) {
    st->refusal = PngState::Refusal::kSize;
    return false;
  }
  // Before png_read_update_info, which allocates row buffers for the
  // declared width (a forged 268M x 1 RGBA16 header asked for 2 GB there).
  const uint64_t filtered =
      uint64_t{st->height} *
      (uint64_t{st->width} * png_get_channels(png, info) * (st->bit_depth / 8) + 1);
  if (filtered > kMaxDeflateRatio * st->bytes.size()) {
    st->refusal = PngState::Refusal::kTooBigForFile;
    return false;
  }
  if (st->bit_depth == 16) png_set_strip_16(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const int channels = png_get_channels(png, info);
  const size_t row_bytes = png_get_rowbytes(png, info);
  if (channels < 1 || channels > 4 || row_bytes != size_t{st->width} * channels)
    png_error(png, "unexpected row layout after decoding");
  st->image->width = static_cast<int>(st->width);
  st->image->height = static_cast<int>(st->height);
  st->image->channels = channels;
  st->image->pixels.resize(row_bytes * st->height);
  st->rows->resize(st->height);
  for (uint32_t y = 0; y < st->height; ++y)
    (*st->rows)[y] = st->image->pixels.data() + row_bytes * y;
  png_read_image(png, st->rows->data());
  png_read_end(png, nullptr);
  return true;
}

// The setjmp frame: no locals at all, so a longjmp back here skips nothing.
bool decode_png_guarded(png_structp png, png_infop info, PngState* st) {
  if (setjmp(png_jmpbuf(png))) return false;
  return decode_png_body(png, info, st);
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
  if (auto s = check_image_size(v[0], v[1], source, "PGM header"); !s) return s.error();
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

MapImage map_image_from_pgm(const PgmImage& image) {
  MapImage m;
  m.width = image.width;
  m.height = image.height;
  m.channels = 1;
  m.pixels = image.pixels;
  // SDL_image (which map_server reads through) scales low-maxval images up.
  if (image.maxval != 255) {
    for (uint8_t& p : m.pixels) p = static_cast<uint8_t>(std::lround(p * 255.0 / image.maxval));
  }
  return m;
}

Result<MapImage> parse_png(std::string_view bytes, std::string_view source) {
  if (!has_png_signature(bytes))
    return Error{fmt::format("{}: not a PNG: the 8-byte PNG signature is missing", source)};
  PngState st;
  st.bytes = bytes;
  MapImage image;
  std::vector<png_bytep> rows;
  st.image = &image;
  st.rows = &rows;
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &st, on_png_error, on_png_warning);
  if (png == nullptr) return Error{fmt::format("{}: PNG: cannot start libpng", source)};
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return Error{fmt::format("{}: PNG: cannot start libpng", source)};
  }
  // Frees libpng's state on every way out, a bad_alloc from resize included.
  struct Release {
    png_structp* png;
    png_infop* info;
    ~Release() { png_destroy_read_struct(png, info, nullptr); }
  } release{&png, &info};
  png_set_read_fn(png, &st, on_png_read);
  // Our own ceiling (kMaxImagePixels) applies, with our message; libpng's
  // default per-side limit would otherwise answer first for long thin images.
  png_set_user_limits(png, PNG_UINT_31_MAX, PNG_UINT_31_MAX);
  if (decode_png_guarded(png, info, &st)) return image;
  switch (st.refusal) {
    case PngState::Refusal::kPalette:
      return Error{fmt::format(
          "{}: palette (indexed-colour) PNG not supported; expected greyscale, grey+alpha, RGB "
          "or RGBA",
          source)};
    case PngState::Refusal::kGreyDepth:
      return Error{
          fmt::format("{}: {}-bit greyscale PNG not supported; expected 8 or 16 bits per sample",
                      source, st.bit_depth)};
    case PngState::Refusal::kSize:
      return check_image_size(st.width, st.height, source, "PNG header").error();
    case PngState::Refusal::kTooBigForFile:
      return Error{fmt::format("{}: truncated PNG: {} bytes cannot hold a {} x {} image", source,
                               bytes.size(), st.width, st.height)};
    case PngState::Refusal::kNone:
      break;
  }
  if (st.libpng_warning[0] != '\0')
    return Error{
        fmt::format("{}: invalid PNG: {} ({})", source, st.libpng_message, st.libpng_warning)};
  return Error{fmt::format("{}: invalid PNG: {}", source, st.libpng_message)};
}

Result<MapImage> decode_map_image(std::string_view bytes, std::string_view source) {
  if (has_png_signature(bytes)) return parse_png(bytes, source);
  if (bytes.size() >= 2 && bytes[0] == 'P' && bytes[1] >= '1' && bytes[1] <= '7') {
    auto pgm = parse_pgm(bytes, source);
    if (!pgm) return pgm.error();
    return map_image_from_pgm(*pgm);
  }
  std::string start;
  for (char c : bytes.substr(0, 8))
    start += (c >= 0x20 && c < 0x7f) ? std::string(1, c)
                                     : fmt::format("\\x{:02x}", static_cast<unsigned char>(c));
  return Error{fmt::format(
      "{}: unknown image format: expected a PNG or a binary PGM (P5), file starts with '{}'",
      source, start)};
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

RasterMap raster_from_image(const MapImage& image, const RosMapInfo& info) {
  RasterMap m;
  m.resolution = info.resolution;
  m.origin = info.origin;
  m.width = image.width;
  m.height = image.height;
  m.cells.resize(static_cast<size_t>(image.width) * image.height);
  const int ch = image.channels;
  const bool has_alpha = ch == 2 || ch == 4;
  for (int row = 0; row < image.height; ++row) {
    const size_t src = static_cast<size_t>(image.height - 1 - row) * image.width;
    const size_t dst = static_cast<size_t>(row) * image.width;
    for (int col = 0; col < image.width; ++col) {
      const uint8_t* px = &image.pixels[(src + col) * ch];
      // Grey+alpha counts as RGBA with R = G = B, as SDL_image hands it over.
      const int colour_sum = ch <= 2 ? 3 * px[0] : px[0] + px[1] + px[2];
      const int alpha = has_alpha ? px[ch - 1] : 255;
      const double v = info.mode == RosMapMode::kTrinary && has_alpha ? (colour_sum + alpha) / 4.0
                                                                      : colour_sum / 3.0;
      int8_t cell;
      if (info.mode == RosMapMode::kRaw) {
        const int vi = static_cast<int>(v);
        cell = vi <= 100 ? static_cast<int8_t>(vi) : int8_t{-1};
      } else {
        const double p = info.negate ? v / 255.0 : (255 - v) / 255.0;
        if (p > info.occupied_thresh) {
          cell = 100;
        } else if (p < info.free_thresh) {
          cell = 0;
        } else if (info.mode == RosMapMode::kTrinary || alpha == 0) {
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

RasterMap raster_from_pgm(const PgmImage& image, const RosMapInfo& info) {
  return raster_from_image(map_image_from_pgm(image), info);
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
  auto decoded = decode_map_image(*bytes, image.string());
  if (!decoded) return decoded.error();
  return raster_from_image(*decoded, *info);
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
