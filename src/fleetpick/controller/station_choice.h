// Which station of a kind (induction or packing) a robot goes to, by the
// scenario's `stations.rule` (docs/model.md "Stations"). A pure function of
// what the caller measured, so that the simulator and the live server (both
// through the controller) choose alike, and so that it can be tested alone.
//
//   kNearest:     the smallest `metres` (for packing, the caller passes the
//                 length of the whole tour ending there; for induction, the
//                 drive from where the robot is).
//   kLeastQueued: the fewest `queued` robots (headed to, queued at or
//                 served at it), then the smallest `metres`.
// Ties go to the lower index (layout order), so a choice never depends on
// anything but the inputs.
#pragma once

#include <cstddef>
#include <span>

namespace fleetpick::controller {

enum class StationRule { kNearest, kLeastQueued };

struct StationCandidate {
  double metres = 0;
  int queued = 0;
};

// The index into `candidates` chosen. REQUIRES: candidates not empty.
inline size_t choose_station(StationRule rule, std::span<const StationCandidate> candidates) {
  size_t best = 0;
  for (size_t i = 1; i < candidates.size(); ++i) {
    const StationCandidate& c = candidates[i];
    const StationCandidate& b = candidates[best];
    const bool better = rule == StationRule::kLeastQueued
                            ? (c.queued < b.queued || (c.queued == b.queued && c.metres < b.metres))
                            : c.metres < b.metres;
    if (better) best = i;
  }
  return best;
}

}  // namespace fleetpick::controller
