// Fuzz target: ROS map images from bytes, seeded with PGMs (decode_map_image
// tells PGM from PNG by the leading bytes, so this covers that choice too).
// A decoded image is turned into a raster in every mode, and a PGM that
// parses must survive pgm_to_bytes and parse to the same pixels.
#include "fleetpick/warehouse/ros_map.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fleetpick;
  const std::string_view bytes = fuzz::as_text(data, size);
  auto image = decode_map_image(bytes, "fuzz.pgm");
  if (!image.ok()) return 0;
  for (RosMapMode mode : {RosMapMode::kTrinary, RosMapMode::kScale, RosMapMode::kRaw}) {
    RosMapInfo info;
    info.mode = mode;
    const RasterMap raster = raster_from_image(*image, info);
    fuzz::check(raster.cells.size() == static_cast<size_t>(image->width) * image->height,
                "raster size differs from the image size");
  }
  if (auto pgm = parse_pgm(bytes, "fuzz.pgm"); pgm.ok()) {
    auto back = parse_pgm(pgm_to_bytes(*pgm), "back.pgm");
    fuzz::check(back.ok() && back->pixels == pgm->pixels && back->width == pgm->width,
                "pgm_to_bytes does not read back");
  }
  return 0;
}
