// Pick sequencing over an order set's stops, on real travel distances.
//
// Stops are site indices (DistanceOracle sites). A sequence starts at `start`
// (e.g. the induction station) and ends at `end` (the packing station); both
// ends count in the tour length. Every function is deterministic: ties break
// towards the lower stop index.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

#include "fleetpick/warehouse/model.h"

namespace fleetpick {

// Travel distance in metres between two sites; must be symmetric.
using SiteDistance = std::function<double(size_t from_site, size_t to_site)>;

enum class SequencingMethod { kNearestNeighbor2Opt, kSShape, kAsGiven };

// Tour length start -> stops... -> end.
double tour_length(size_t start, const std::vector<size_t>& stops, size_t end,
                   const SiteDistance& distance);

// Nearest neighbour from start, improved by 2-opt (first improvement, until no
// improving move or max_passes).
std::vector<size_t> sequence_nearest_neighbor_2opt(size_t start, std::vector<size_t> stops,
                                                   size_t end, const SiteDistance& distance,
                                                   int max_passes = 50);

// Where a stop is, for aisle-based routing heuristics.
struct StopPlace {
  int aisle = 0;       // aisle number, 0 = not in a pick aisle
  double along = 0;    // coordinate along the aisle (metres)
};

// S-shape (traversal): visit the aisles that hold stops in increasing aisle
// number, starting from the end nearer the first aisle, traversing each aisle
// entirely and alternating direction (up, down, up...). places[i] belongs to
// stops[i]. Stops outside aisles (aisle 0) go last in given order.
std::vector<size_t> sequence_s_shape(const std::vector<size_t>& stops,
                                     const std::vector<StopPlace>& places);

}  // namespace fleetpick
