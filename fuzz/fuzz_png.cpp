// Fuzz target: PNG map images through libpng (ros_map.h parse_png). Every
// libpng error must come back as an Error (no longjmp escaping, no leak);
// a decoded image must be as large as its header says and give a raster in
// every mode. Each input is decoded twice: as is, and with every chunk CRC
// recomputed, since nearly every mutation otherwise stops at a CRC error
// and Debian's libpng is not instrumented to guide the fuzzer past it.
#include <zlib.h>

#include <string>

#include "fleetpick/warehouse/ros_map.h"
#include "fuzz_util.h"

namespace {

// The input with the CRC of every complete chunk after the signature fixed.
std::string with_fixed_crcs(std::string png) {
  size_t at = 8;
  while (at + 12 <= png.size()) {
    const auto byte = [&](size_t i) { return static_cast<uint32_t>(static_cast<uint8_t>(png[i])); };
    const uint32_t length = byte(at) << 24 | byte(at + 1) << 16 | byte(at + 2) << 8 | byte(at + 3);
    if (length > png.size() - at - 12) break;
    const uLong crc = crc32(0, reinterpret_cast<const Bytef*>(png.data() + at + 4),
                            static_cast<uInt>(length + 4));
    for (int i = 0; i < 4; ++i)
      png[at + 8 + length + i] = static_cast<char>((crc >> (24 - 8 * i)) & 0xff);
    at += 12 + length;
  }
  return png;
}

void decode(std::string_view bytes) {
  using namespace fleetpick;
  auto image = parse_png(bytes, "fuzz.png");
  if (!image.ok()) return;
  fuzz::check(image->channels >= 1 && image->channels <= 4, "bad channel count");
  fuzz::check(
      image->pixels.size() == static_cast<size_t>(image->width) * image->height * image->channels,
      "pixel buffer size differs from width * height * channels");
  for (RosMapMode mode : {RosMapMode::kTrinary, RosMapMode::kScale, RosMapMode::kRaw}) {
    RosMapInfo info;
    info.mode = mode;
    (void)raster_from_image(*image, info);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes = fleetpick::fuzz::as_text(data, size);
  decode(bytes);
  decode(with_fixed_crcs(std::string(bytes)));
  return 0;
}
