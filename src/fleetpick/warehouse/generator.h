// The parametric layout generator and the slotting generator.
//
// generate_layout() builds a rectangular pick area: parallel aisles running
// along +y, separated by back-to-back double shelves (2 x shelf depth; the two
// outermost shelves are single), a front and a back cross aisle (and optional
// middle ones that cut every shelf run), and a station zone in front (low y)
// holding the induction and packing stations and a charging area.
//
// Frame: metres, origin (0,0) at the lower-left corner, x across the aisles,
// y along them; the front (stations) is at low y. Numbering (docs/layout.md):
//   - aisles 1..N from left (low x) to right;
//   - in aisle a, the bay faces on its left (the shelf at lower x) are bays
//     1..B from front to back, those on its right are bays B+1..2B, front to back;
//   - each bay face has bins A, B, ... (bins_per_face letters), codes
//     L{aisle:02}{bay:03}{letter};
//   - each face has one fiducial, id = aisle * 1000 + bay, in the aisle
//     fiducial_offset_m from the face, yaw facing the shelf;
//   - station fiducials are 1, 2, ... (induction, then packing, then chargers).
// Bin codes hold 2 aisle digits and 3 bay digits, so a generated layout has at
// most 99 aisles and 499 bays per side; larger requests are rejected.
//
// generate_slotting() places SKUs (SKU000001, SKU000002, ... in decreasing
// popularity) one per bin, with Zipf or ABC popularity.
//
// Pure functions; deterministic for given parameters (and seed).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/geometry/geometry.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

struct LayoutParams {
  std::string name = "default";
  int aisles = 20;         // 1..99
  int bays_per_side = 40;  // 1..499 (both sides share one 3-digit bay number)
  double bay_width_m = 1.4;
  double shelf_depth_m = 1.0;  // one shelf; between aisles two stand back to back
  double aisle_width_m = 3.0;
  double front_cross_aisle_m = 3.0;
  double back_cross_aisle_m = 3.0;
  int middle_cross_aisles = 0;  // each cuts all shelf runs; < bays_per_side
  double middle_cross_aisle_m = 3.0;
  int bins_per_face = 6;           // 1..26 (letters A..)
  double fiducial_offset_m = 0.5;  // from the face toward the aisle centre
  double station_zone_depth_m = 8.0;

  int induction_stations = 1;
  int packing_stations = 1;
  int chargers = 4;
  // Where the first station of each kind stands; further ones follow along
  // +x, station_spacing_m (charger_spacing_m for chargers) apart. Unset: on the
  // station zone's centre line, induction at 1/3 and packing at 2/3 of the
  // width, the chargers ending 1 m from the right edge.
  std::optional<Point2> induction_at;
  std::optional<Point2> packing_at;
  std::optional<Point2> charging_at;
  double station_spacing_m = 4.0;
  double charger_spacing_m = 1.5;
  // A 3 m x 1.5 m desk (an obstacle) between each induction/packing station and
  // the front wall.
  bool station_desks = true;
};

// REQUIRES nothing; every out-of-range parameter is an error naming it.
Result<Warehouse> generate_layout(const LayoutParams& params);

enum class PopularityModel { kZipf, kAbc };
std::string_view to_string(PopularityModel model);
Result<PopularityModel> parse_popularity_model(std::string_view text);

struct AbcClass {
  double sku_share = 0;     // fraction of the SKUs in this class
  double demand_share = 0;  // fraction of the demand they take
};

struct SlottingParams {
  // Unset: 80% of the bins (at least 1).
  std::optional<size_t> sku_count;
  PopularityModel popularity = PopularityModel::kZipf;
  double zipf_exponent = 1.0;  // weight of rank r is r^-s
  std::vector<AbcClass> abc_classes = {{0.2, 0.8}, {0.3, 0.15}, {0.5, 0.05}};
  // Most popular SKUs in the bins whose fiducials are nearest (straight line)
  // to a packing station; else a seeded random placement.
  bool fast_movers_near_front = true;
  int64_t min_quantity = 5;
  int64_t max_quantity = 50;
  uint64_t seed = 1;
};

// Replaces warehouse.slotting. Popularity weights sum to 1.
// Errors: sku_count > bins, bad exponent or classes, no packing station when
// fast_movers_near_front is set.
Status generate_slotting(Warehouse& warehouse, const SlottingParams& params);

// The embedded default site: generate_layout(LayoutParams{}) with
// generate_slotting(SlottingParams{}).
Result<Warehouse> default_warehouse();

}  // namespace fleetpick
