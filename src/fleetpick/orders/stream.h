// The WMS order stream: orders released over a shift, either generated
// (Poisson arrivals with a piecewise-constant rate profile, lines per order,
// units per line and SKU choice by popularity) or read from a CSV export.
//
// Generation is deterministic: arrivals draw from the (seed, kOrderArrivals, 0)
// stream; the content of order i from (seed, kOrderContent, i), so changing
// the arrival rate does not change what the k-th order contains.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/core/distribution.h"
#include "fleetpick/orders/order.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

struct RatePiece {
  Millis from{0};       // start of the piece, relative to shift start
  double factor = 1.0;  // multiplies the base rate
};

struct FunctionMix {
  double pick = 1.0, place = 0.0, maintenance = 0.0;
};

struct OrderStreamDef {
  double orders_per_hour = 400;
  // Piecewise-constant multipliers of orders_per_hour; empty = flat. Pieces
  // must start in increasing order; the first piece starts at 0.
  std::vector<RatePiece> profile;
  DiscreteDist lines_per_order = GeometricCount{1.6, 1};
  DiscreteDist units_per_line = GeometricCount{1.4, 1};
  FunctionMix functions;
  Millis due_after{Millis{4 * 3600 * 1000}};  // 0 = no due time
  double priority_share = 0.0;                // share of orders with priority 1 (rush)
};

// Walker's alias table for O(1) draws from a discrete distribution given by
// non-negative weights (our own code; deterministic).
class AliasTable {
 public:
  explicit AliasTable(const std::vector<double>& weights);
  size_t sample(Rng& rng) const;
  size_t size() const { return prob_.size(); }

 private:
  std::vector<double> prob_;
  std::vector<uint32_t> alias_;
};

// The external id of generated order `id` (0-based): "O" and id + 1 with at
// least 7 digits ("O0000001").
std::string generated_order_id(uint32_t id);

// The same orders one at a time, each drawn when asked for: a run keeps only
// the next one instead of the shift's (generate_orders is this, collected).
// Copyable; the warehouse must outlive it.
class OrderGenerator {
 public:
  // REQUIRES: the warehouse slotting has at least one SKU (else an Error).
  static Result<OrderGenerator> create(const OrderStreamDef& def, const Warehouse& warehouse,
                                       Millis horizon, uint64_t seed);
  // The next order by release time (ids dense from 0), or nullopt once the
  // next arrival would be at or after the horizon.
  std::optional<Order> next();

 private:
  OrderGenerator(const OrderStreamDef& def, const Warehouse& warehouse, Millis horizon,
                 uint64_t seed);
  std::optional<Millis> next_arrival();
  Order draw_content(uint32_t id, Millis release) const;

  OrderStreamDef def_;
  const Warehouse* warehouse_;
  Millis horizon_;
  uint64_t seed_;
  AliasTable popularity_;
  std::vector<RatePiece> pieces_;
  Rng arrivals_;
  size_t piece_ = 0;
  double t_ = 0;  // the last arrival in the current piece, ms
  bool piece_started_ = false;
  uint32_t next_id_ = 0;
};

// Orders released in [0, horizon), ids dense in release order. A draw of more
// than kMaxLineQuantity units for one line is an error naming
// orders.units_per_line (the same ceiling as for the CSV).
// REQUIRES: the warehouse slotting has at least one SKU.
Result<std::vector<Order>> generate_orders(const OrderStreamDef& def, const Warehouse& warehouse,
                                           Millis horizon, uint64_t seed);

// Ceilings of the orders CSV columns (docs/orders-csv.md). They keep every
// value far from integer overflow once converted to Millis and sums of
// units, and bound the per-unit work of the simulator.
inline constexpr double kMaxOrderTimeS = 365.0 * 24 * 3600;  // release_s, due_s: one year
inline constexpr int64_t kMaxLineQuantity = 100'000;         // units on one line
inline constexpr int kMaxOrderPriority = 1000;               // priority in [-1000, 1000]
inline constexpr size_t kMaxOrderIdLength = 256;             // bytes of order_id

// A WMS export: columns order_id, release_s, sku, quantity, and optionally
// function (pick|place|maintenance), priority, due_s. One row per line; rows of
// one order are consecutive or not, they are grouped by order_id; orders are
// sorted by release (then first appearance). Every field is range-checked:
//   order_id   non-empty, at most kMaxOrderIdLength bytes
//   release_s  number of seconds in [0, kMaxOrderTimeS]
//   sku        a SKU of the slotting table
//   quantity   integer in [1, kMaxLineQuantity]
//   function   pick | place | maintenance
//   priority   integer in [-kMaxOrderPriority, kMaxOrderPriority]; empty = 0
//   due_s      empty or 0 = no due time, else seconds in [release_s, kMaxOrderTimeS]
// An order's rows must share release_s; its priority and due_s are those of
// its first row (every row's are checked).
// Errors read "file:line: column 'x': expected ..., got '...'".
Result<std::vector<Order>> read_orders_csv(const std::string& path, const Warehouse& warehouse);

}  // namespace fleetpick
