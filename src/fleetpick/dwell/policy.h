// The dwell-time policy of WO2020/160219A1 (FIG. 10, ¶0055-0066), as one pure
// module shared by the simulator and the live order server.
//
// Input: a snapshot of one robot dwelling at its current item (how long it has
// waited, its remaining items in current sequence order, the first being the
// item it dwells at) and of the world around it (other robots, pickers, and
// the active locations: other robots' assigned, unpicked items).
// Output: keep waiting, or skip the current item and go to a chosen item with
// a new sequence.
//
// Rules (each scored over a circle of radius R about every candidate item):
//   kNextInSequence   the next item in the current sequence;
//   kPopulation       robots + pickers in the region;
//   kDensity          population / free area of the region (m^2);
//   kPickerRobotRatio pickers / (robots + 1): the ratio the robot will face
//                     once it has joined the region. Defined for zero robots
//                     and monotone in both counts;
//   kActiveLocations  other robots' active locations in the region;
//   kWeighted         sum of weight_i * score_i / max_j score_j over the
//                     candidates (each criterion normalised to [0, 1]);
//                     the criteria are population, density, ratio and active
//                     locations; a criterion whose max is 0 adds nothing;
//   kPopulationThenRatio  lexicographic: population first, the picker:robot
//                     ratio breaks population ties (the argument of ¶0059,
//                     "region 746, having a 2:3 ratio as compared to the 2:4
//                     ratio of region 740"). Scored as
//                     population + pickers / (population + 1), which is < 1
//                     above the population and, at equal population, grows
//                     with the ratio.
// Ties (exactly equal scores) break towards the item that comes first in the
// current sequence. See docs/dwell-policy.md for the FIG. 9 reading.
//
// The deciding robot itself is never counted: callers pass *other* robots.
// A position on the circle counts as inside (distance <= R, with a 1e-9 m
// allowance so that rounding in the coordinates cannot push it out).
//
// Everything here is a pure function of its arguments: no I/O, no clocks, no
// randomness. Thread safety: every function may be called concurrently.
// Cost: a keep-waiting decision allocates nothing; a skip allocates only the
// new sequence (up to 64 remaining items; more fall back to heap scratch).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <variant>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/geometry/geometry.h"

namespace fleetpick {

enum class NextItemRule {
  kNextInSequence,
  kPopulation,
  kDensity,
  kPickerRobotRatio,
  kActiveLocations,
  kWeighted,
  kPopulationThenRatio,  // added after the first six; keep the order stable
};

enum class Resequence {
  kSkippedLast,        // chosen, then the others in order, skipped item last (¶0057, ¶0061)
  kReturnAfterChosen,  // chosen, then the skipped item, then the others in order (¶0061)
  kRerankAll,          // chosen, then all others by descending score, skipped item last (¶0062)
};

std::string_view to_string(NextItemRule rule);
std::string_view to_string(Resequence resequence);
Result<NextItemRule> parse_next_item_rule(std::string_view text);
Result<Resequence> parse_resequence(std::string_view text);

struct RuleWeights {
  double population = 0;
  double density = 1;
  double ratio = 1;
  double active_locations = 1;
};

struct DwellPolicyDef {
  // false: the baseline, never skip (today's practice).
  bool skipping_enabled = true;
  // 90 s: inside the patent's 1-5 min range (¶0055); see docs/dwell-policy.md.
  Millis max_dwell = Millis{90'000};
  double region_radius_m = 10.0;
  NextItemRule rule = NextItemRule::kPickerRobotRatio;
  Resequence resequence = Resequence::kSkippedLast;
  RuleWeights weights;
  // 0 = no limit. An item already skipped this many times is not skipped again:
  // the robot waits for it.
  int max_skips_per_item = 0;
};

// Ok, or an Error naming the first bad field of DwellPolicyDef and what was
// expected (max_dwell >= 0; region_radius_m finite and > 0; weights finite and
// >= 0, not all 0 when rule is kWeighted; max_skips_per_item >= 0). Callers
// that read the def from a file prefix the message with the file and key.
Status validate(const DwellPolicyDef& def);

struct PolicyItem {
  uint32_t key = 0;                // the caller's handle (e.g. a line index)
  Point2 position;                 // the item's fiducial pose
  double region_free_area_m2 = 0;  // free area within R of the item (for density)
  int times_skipped = 0;
};

struct DwellSnapshot {
  Millis dwell{0};  // time since the robot arrived at remaining[0]
  // remaining[0]: the item the robot dwells at; then the rest in sequence order.
  std::span<const PolicyItem> remaining;
  std::span<const Point2> other_robots;
  std::span<const Point2> pickers;
  std::span<const Point2> active_locations;
};

struct RegionStats {
  int robots = 0;
  int pickers = 0;
  int active_locations = 0;
  double free_area_m2 = 0;
  int population() const { return robots + pickers; }
  // Population per m^2 of free area; 0 if the region has no free area.
  double density() const;
  double picker_robot_ratio() const;  // pickers / (robots + 1)
};

RegionStats region_stats(Point2 center, double radius_m, double free_area_m2,
                         std::span<const Point2> robots, std::span<const Point2> pickers,
                         std::span<const Point2> active_locations);

struct KeepWaiting {
  friend bool operator==(const KeepWaiting&, const KeepWaiting&) = default;
};
struct SkipTo {
  size_t chosen = 0;                 // index into snapshot.remaining (never 0)
  std::vector<size_t> new_sequence;  // a permutation of 0..remaining.size()-1, chosen first
  friend bool operator==(const SkipTo&, const SkipTo&) = default;
};
using DwellDecision = std::variant<KeepWaiting, SkipTo>;

// Scores of candidates remaining[1..] under a rule (higher is better);
// result[i] belongs to remaining[i + 1].
std::vector<double> score_candidates(const DwellPolicyDef& def, std::span<const RegionStats> stats);

// The FIG. 10 decision (steps 804-816). Keeps waiting if skipping is
// disabled, the dwell is below max_dwell, no other item remains (¶0065), or
// the current item reached max_skips_per_item.
DwellDecision decide(const DwellPolicyDef& def, const DwellSnapshot& snapshot);

// Same decision from precomputed region statistics (stats[i] for remaining[i+1]).
// REQUIRES: stats.size() + 1 == snapshot.remaining.size() whenever
// remaining.size() > 1 (the snapshot's point spans are not read).
DwellDecision decide_from_stats(const DwellPolicyDef& def, const DwellSnapshot& snapshot,
                                std::span<const RegionStats> stats);

}  // namespace fleetpick
