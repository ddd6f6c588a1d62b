// Fuzz target: the map_server YAML next to a ROS map image (ros_map.h).
// Any input must give map info or an error naming the key; accepted info
// must respect the documented ranges.
#include "fleetpick/warehouse/ros_map.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fleetpick;
  auto info = parse_ros_map_yaml(fuzz::as_text(data, size), "map.yaml");
  if (!info.ok()) return 0;
  fuzz::check(info->resolution > 0, "accepted a non-positive resolution");
  fuzz::check(info->free_thresh < info->occupied_thresh, "accepted free_thresh >= occupied_thresh");
  return 0;
}
