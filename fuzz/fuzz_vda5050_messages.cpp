// Fuzz target: the VDA 5050 messages the master control reads off MQTT
// (src/fleetpick/vda5050/codec.h): whatever a vehicle, a rogue client or a
// broken network sends. The first byte picks the message kind, the rest is
// the payload. Properties: no input crashes or throws; an accepted message
// written back by to_json parses again to the same kind (the encoder writes
// what the parser requires); a state also goes through the master's state
// tracker, and its topic string through the topic parser.
#include <string>

#include "fleetpick/vda5050/codec.h"
#include "fleetpick/vda5050/state_tracker.h"
#include "fleetpick/vda5050/topics.h"
#include "fuzz_util.h"

namespace {

using namespace fleetpick::vda5050;

template <typename Parse>
void round_trip(const Parse& parse, std::string_view payload, const char* kind) {
  auto first = parse(payload);
  if (!first.ok()) return;
  const std::string again = to_json(*first).dump();
  auto second = parse(again);
  fleetpick::fuzz::check(second.ok(), std::string(kind) + " written by to_json does not parse: " +
                                          (second.ok() ? "" : second.error().message));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view payload = fleetpick::fuzz::as_text(data + 1, size - 1);
  switch (data[0] % 7) {
    case 0:
      round_trip([](std::string_view t) { return parse_order(t); }, payload, "order");
      break;
    case 1:
      round_trip([](std::string_view t) { return parse_instant_actions(t); }, payload,
                 "instantActions");
      break;
    case 2: {
      round_trip([](std::string_view t) { return parse_state(t); }, payload, "state");
      StateTracker tracker;
      tracker.expect_order("o", 0);
      (void)tracker.fold_payload(payload);
      (void)tracker.fold_payload(payload);  // the same again: stale
      break;
    }
    case 3:
      round_trip([](std::string_view t) { return parse_connection(t); }, payload, "connection");
      break;
    case 4:
      round_trip([](std::string_view t) { return parse_visualization(t); }, payload,
                 "visualization");
      break;
    case 5:
      (void)parse_factsheet(payload);  // the master reads a subset: no round trip
      break;
    case 6:
      (void)parse_topic(payload);
      (void)parse_version(payload);
      break;
  }
  return 0;
}
