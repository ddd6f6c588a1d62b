#include "fleetpick/orders/sequencing.h"

#include <algorithm>
#include <limits>
#include <map>

namespace fleetpick {

double tour_length(size_t start, const std::vector<size_t>& stops, size_t end,
                   const SiteDistance& distance) {
  double total = 0;
  size_t at = start;
  for (size_t s : stops) {
    total += distance(at, s);
    at = s;
  }
  return total + distance(at, end);
}

std::vector<size_t> sequence_nearest_neighbor_2opt(size_t start, std::vector<size_t> stops,
                                                   size_t end, const SiteDistance& distance,
                                                   int max_passes) {
  const size_t n = stops.size();
  if (n <= 1) return stops;
  // Nearest neighbour; ties towards the lower site index for determinism.
  std::vector<size_t> tour;
  tour.reserve(n);
  std::vector<bool> used(n, false);
  size_t at = start;
  for (size_t k = 0; k < n; ++k) {
    size_t best = n;
    double best_d = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < n; ++i) {
      if (used[i]) continue;
      const double d = distance(at, stops[i]);
      if (d < best_d || (d == best_d && best < n && stops[i] < stops[best])) {
        best = i;
        best_d = d;
      }
    }
    if (best == n) best = static_cast<size_t>(std::find(used.begin(), used.end(), false) - used.begin());
    used[best] = true;
    tour.push_back(stops[best]);
    at = stops[best];
  }
  // 2-opt on the open path start -> tour -> end: reverse tour[i..j].
  auto node = [&](size_t idx) { return idx == 0 ? start : (idx == n + 1 ? end : tour[idx - 1]); };
  constexpr double kEpsilon = 1e-9;
  for (int pass = 0; pass < max_passes; ++pass) {
    bool improved = false;
    for (size_t i = 1; i <= n; ++i) {
      for (size_t j = i + 1; j <= n; ++j) {
        const double before = distance(node(i - 1), node(i)) + distance(node(j), node(j + 1));
        const double after = distance(node(i - 1), node(j)) + distance(node(i), node(j + 1));
        if (after + kEpsilon < before) {
          std::reverse(tour.begin() + static_cast<std::ptrdiff_t>(i - 1),
                       tour.begin() + static_cast<std::ptrdiff_t>(j));
          improved = true;
        }
      }
    }
    if (!improved) break;
  }
  return tour;
}

std::vector<size_t> sequence_s_shape(const std::vector<size_t>& stops,
                                     const std::vector<StopPlace>& places) {
  std::map<int, std::vector<size_t>> by_aisle;  // aisle -> positions into stops
  std::vector<size_t> outside;
  for (size_t i = 0; i < stops.size(); ++i) {
    if (places[i].aisle <= 0) {
      outside.push_back(stops[i]);
    } else {
      by_aisle[places[i].aisle].push_back(i);
    }
  }
  std::vector<size_t> sequence;
  bool upward = true;  // enter the first aisle from the front (low coordinate)
  for (auto& [aisle, members] : by_aisle) {
    std::stable_sort(members.begin(), members.end(), [&](size_t a, size_t b) {
      if (places[a].along != places[b].along)
        return upward ? places[a].along < places[b].along : places[a].along > places[b].along;
      return stops[a] < stops[b];
    });
    for (size_t m : members) sequence.push_back(stops[m]);
    upward = !upward;
  }
  sequence.insert(sequence.end(), outside.begin(), outside.end());
  return sequence;
}

}  // namespace fleetpick
