// Orders as the WMS sends them, and the order server's work units.
//
// An Order has lines; each line names a SKU, a quantity and a function (pick,
// place = put-away/replenishment, maintenance = e.g. a cycle count; claim 2).
// The order server resolves each line through the lookup chain to a fiducial
// (a "stop" the robot drives to), groups orders into an OrderSet for one
// robot (one tote per order, at most K totes) and sequences the stops.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/ids.h"
#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"

namespace fleetpick {

enum class LineFunction { kPick, kPlace, kMaintenance };
std::string_view to_string(LineFunction f);
Result<LineFunction> parse_line_function(std::string_view text);

inline constexpr uint32_t kNoSkuIndex = UINT32_MAX;

struct OrderLine {
  std::string sku;
  int64_t quantity = 1;
  LineFunction function = LineFunction::kPick;
  // The SKU's index in the slotting table (Slotting::skus()), when whoever
  // made the line knew it (the generator does); kNoSkuIndex: look the string
  // up. A consumer uses it only after checking that skus()[sku_index] == sku.
  uint32_t sku_index = kNoSkuIndex;
};

struct Order {
  OrderId id;               // dense index in release order
  std::string external_id;  // the WMS's order number
  Millis release{0};        // when the WMS releases it to the order server
  Millis due{0};            // 0 = no due time
  int priority = 0;         // higher first
  std::vector<OrderLine> lines;
};

}  // namespace fleetpick
