// Fuzz target: layout.yaml text (docs/layout.md). Relative table and map
// paths resolve against fuzz/data/layout, which holds small valid tables and
// a ROS map, so inputs naming them reach the table import too (reads only).
// An accepted layout is also checked for geometry (validate.h), which walks
// every rectangle and fiducial the parser let through.
#include <string>

#include "fleetpick/warehouse/layout_io.h"
#include "fleetpick/warehouse/validate.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fleetpick;
  static const std::string base_dir = FLEETPICK_SOURCE_DIR "/fuzz/data/layout";
  auto w = parse_layout_yaml(fuzz::as_text(data, size), "fuzz/layout.yaml", base_dir);
  if (!w.ok()) return 0;
  (void)validate_geometry(*w, "fuzz");
  return 0;
}
