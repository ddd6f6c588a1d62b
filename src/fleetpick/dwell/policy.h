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
//   kRobotPopulation  robots in the region (claim 4 lists it on its own);
//   kOperatorPopulation pickers in the region (likewise);
//   kLiteralRatio     pickers / robots, the ratio as the patent writes it.
//                     Zero robots: pickers > 0 ranks above every finite
//                     ratio (more pickers higher), 0 / 0 ranks lowest;
//   kExpectedGain     not a region score: skips only when the expected
//                     remaining wait here exceeds the detour plus the
//                     expected wait at the candidate, choosing the largest
//                     gain; keeps waiting if its inputs are absent (see
//                     DwellSnapshot and docs/dwell-policy.md).
// Ties (exactly equal scores) break towards the item that comes first in the
// current sequence. See docs/dwell-policy.md for the FIG. 9 reading.
//
// The deciding robot itself is never counted: callers pass *other* robots.
// A position on the circle counts as inside (distance <= R, with a 1e-9 m
// allowance so that rounding in the coordinates cannot push it out).
//
// When to ask (the policy owns every gate): first_check() says at which dwell
// time to ask first (or never); decide() returns KeepWaiting with the time
// until the next question (or never). Callers ask at those times only.
//
// Everything here is a pure function of its arguments: no I/O, no clocks, no
// randomness. Thread safety: every function may be called concurrently.
// Cost: a keep-waiting decision allocates nothing; a skip allocates only the
// new sequence (up to 64 remaining items; more fall back to heap scratch).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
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
  kRobotPopulation,      // issue 10: append new rules here, never reorder
  kOperatorPopulation,
  kLiteralRatio,
  kExpectedGain,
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

// Adaptive maximum dwell (¶0055: the limit may be set from the numbers of
// robots and operators and the order volume). See adaptive_max_dwell().
struct AdaptiveDwellDef {
  bool enabled = false;               // false: the fixed DwellPolicyDef::max_dwell
  Millis min_dwell = Millis{60'000};  // bounds: the patent's 1-5 min (¶0055)
  Millis max_dwell = Millis{300'000};
  // Mean time a picker spends on one robot (walk to it + pick), the service
  // time of the queue of waiting robots.
  Millis picker_cycle = Millis{40'000};
  // Skip after this many expected waits: a robot that waited longer than
  // that is likely overlooked, not merely queued.
  double wait_multiple = 2.0;
  // Orders one picker completes per hour when always busy (the load basis).
  double picker_capacity_per_hour = 60.0;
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
  // the robot waits for it. 1: a second skip of the same item only moves the
  // robot's wait around (docs/dwell-policy.md).
  int max_skips_per_item = 1;
  // After a KeepWaiting past the maximum (a picker en route, no gain), ask
  // again after this long.
  Millis recheck_interval = Millis{15'000};
  // false: a robot whose picker is already on the way waits for it (claim 1
  // skips items "without being assisted"). true: it skips anyway if the
  // picker's ETA exceeds en_route_eta_threshold.
  bool skip_if_picker_en_route = false;
  Millis en_route_eta_threshold = Millis{30'000};
  AdaptiveDwellDef adaptive;
};

// Ok, or an Error naming the first bad field by its scenario key below
// `policy.` (e.g. "radius: expected ...", "adaptive.min_dwell: ...") and what
// was expected: max_dwell in 1s..1h; radius finite and > 0; weights finite and
// >= 0, not all 0 when rule is kWeighted; max_skips_per_item >= 0;
// recheck_interval in 1s..1h; en_route_eta_threshold in 0s..1h; adaptive
// bounds in 1s..1h with min <= max, picker_cycle in 1s..1h, wait_multiple
// and picker_capacity finite and > 0. Callers that read the def from a file
// prefix the message with the file and `policy.`.
Status validate(const DwellPolicyDef& def);

// Pickers in zones (awareness zone): a picker of zone z serves only items in
// zone z; kAnyZone on either side serves or is served by any.
inline constexpr int kAnyZone = -1;

struct PolicyItem {
  uint32_t key = 0;                // the caller's handle (e.g. a line index)
  Point2 position;                 // the item's fiducial pose
  double region_free_area_m2 = 0;  // free area within R of the item (for density)
  int times_skipped = 0;
  int zone = kAnyZone;  // for expected_gain: which pickers can serve it
};

// The live load the adaptive limit is derived from.
struct SiteLoad {
  int pickers = 0;             // pickers on shift
  int robots_waiting = 0;      // other robots dwelling without service
  double orders_per_hour = 0;  // current order arrival rate
};

// A picker as expected_gain sees it.
struct PickerState {
  Point2 position;
  // Until it can walk to a new robot: the rest of its current service plus
  // the service of the robots already assigned to it.
  Millis time_until_free{0};
  double speed_mps = 0;  // walking speed; <= 0: cannot walk
  int zone = kAnyZone;   // the only zone it serves, or any
};

// Another robot dwelling with no picker on its way or at it: a competitor
// for the pickers near it (expected_gain's queue).
struct WaitingRobot {
  Point2 position;
  Millis waited{0};     // its dwell so far
  int zone = kAnyZone;  // the zone of the item it waits at
};

struct DwellSnapshot {
  Millis dwell{0};  // time since the robot arrived at remaining[0]
  // remaining[0]: the item the robot dwells at; then the rest in sequence order.
  std::span<const PolicyItem> remaining;
  std::span<const Point2> other_robots;
  std::span<const Point2> pickers;
  std::span<const Point2> active_locations;
  // --- Issue 10. Left empty, every decision is the one without them. ---
  // A picker already dispatched to this robot, and its estimated time to
  // arrive (nullopt: none on the way).
  std::optional<Millis> picker_eta = std::nullopt;
  // For the adaptive maximum dwell; nullopt: use max_dwell.
  std::optional<SiteLoad> load = std::nullopt;
  // For kExpectedGain (it keeps waiting if any is missing):
  std::span<const PickerState> picker_states = {};
  // travel_m[i]: driving distance (m) from remaining[0] to remaining[i];
  // size remaining.size() (travel_m[0] is not read). The detour of a skip
  // to i is the out-and-back 2 * travel_m[i], unless tour_legs_m is given.
  std::span<const double> travel_m = {};
  // Optional, for kExpectedGain: the legs of the robot's tour (m), row-major
  // n x (n + 1) with n = remaining.size(): [i * (n + 1) + j] from remaining[i]
  // to remaining[j], column n from remaining[i] to where the tour ends (its
  // packing station). Given, a skip's detour is what the new sequence drives
  // less what the current one does (for rerank_all, whose order depends on
  // the gains, the skipped_last order is measured); an empty span keeps the
  // out-and-back; any other size, or a leg that is negative or not finite,
  // keeps the robot waiting.
  std::span<const double> tour_legs_m = {};
  double robot_speed_mps = 0;
  // Mean service time of one robot: what each robot ahead in a queue takes.
  Millis mean_service_time{0};
  // For kExpectedGain's queues. Given, a queue is the robots in it that wait
  // with no picker: at a candidate all of them (this robot arrives last), in
  // place those that have waited longer than this one; each takes
  // mean_service_time, shared among the pickers of the region that serve the
  // item. nullopt (a caller without it): every other robot in a candidate's
  // region counts as ahead (being served or passing by included) and none
  // in place, which overstates the wait at every candidate.
  std::optional<std::span<const WaitingRobot>> waiting_robots = std::nullopt;
};

// What first_check needs about a robot arriving at its next item.
struct ArrivalContext {
  size_t remaining_items = 0;  // including the item it arrives at
  int times_skipped = 0;       // of the item it arrives at
  std::optional<SiteLoad> load = std::nullopt;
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
  // pickers / robots; +infinity if robots == 0 < pickers; NaN for 0 / 0.
  double literal_ratio() const;
};

RegionStats region_stats(Point2 center, double radius_m, double free_area_m2,
                         std::span<const Point2> robots, std::span<const Point2> pickers,
                         std::span<const Point2> active_locations);

struct KeepWaiting {
  // Ask again after this much more dwell; nullopt: do not ask again (wait
  // until served).
  std::optional<Millis> recheck_after = std::nullopt;
  friend bool operator==(const KeepWaiting&, const KeepWaiting&) = default;
};
struct SkipTo {
  size_t chosen = 0;                 // index into snapshot.remaining (never 0)
  std::vector<size_t> new_sequence;  // a permutation of 0..remaining.size()-1, chosen first
  friend bool operator==(const SkipTo&, const SkipTo&) = default;
};
using DwellDecision = std::variant<KeepWaiting, SkipTo>;

// Scores of candidates remaining[1..] under a rule (higher is better);
// result[i] belongs to remaining[i + 1]. kExpectedGain is not a region score
// and gives 0 for all (its gains need the snapshot; see decide()).
std::vector<double> score_candidates(const DwellPolicyDef& def, std::span<const RegionStats> stats);

// kExpectedGain's gains (ms) of a skip to each candidate remaining[1..]
// (result[i] for remaining[i + 1]; decide() skips to the largest if it is
// > 0): the wait expected here less the detour and the wait expected there.
// stats as for decide_from_stats (only the legacy queue reads them).
// nullopt if an input is missing or malformed, when it never skips.
std::optional<std::vector<double>> expected_gains(const DwellPolicyDef& def,
                                                  const DwellSnapshot& snapshot,
                                                  std::span<const RegionStats> stats);

// The scores a decision weighs each candidate remaining[1..] by, for the
// record (higher is better): score_candidates() for a region rule; for
// kExpectedGain its gains in seconds (0 for all if its inputs are missing).
std::vector<double> decision_scores(const DwellPolicyDef& def, const DwellSnapshot& snapshot,
                                    std::span<const RegionStats> stats);

// The dwell limit in force: adaptive_max_dwell() if def.adaptive.enabled and
// a load is given, else def.max_dwell.
Millis effective_max_dwell(const DwellPolicyDef& def, const std::optional<SiteLoad>& load);

// The adaptive limit: clamp(wait_multiple * W, min_dwell, max_dwell) with the
// expected wait W = picker_cycle * (robots_waiting + 1) / pickers / (1 - rho)
// and the load rho = min(orders_per_hour / (pickers * capacity), 0.9).
// pickers <= 0 gives max_dwell (nobody can serve; skipping cannot help).
// Non-increasing in pickers, non-decreasing in robots_waiting and
// orders_per_hour; negative or NaN counts and rates count as 0.
Millis adaptive_max_dwell(const AdaptiveDwellDef& def, int pickers, int robots_waiting,
                          double orders_per_hour);

// At which dwell time to ask decide() first for a robot arriving at an item;
// nullopt: never (skipping disabled, last item, or its skip limit reached).
std::optional<Millis> first_check(const DwellPolicyDef& def, const ArrivalContext& arrival);

// Expected wait (ms) for a picker at a point of `zone`: min over the pickers
// that serve that zone and can walk, of time_until_free + Manhattan distance
// / speed; +infinity if none can.
double expected_picker_wait_ms(Point2 at, std::span<const PickerState> pickers,
                               int zone = kAnyZone);

// The FIG. 10 decision (steps 804-816), in this order:
//   skipping disabled, no other item (¶0065), skip limit reached
//                                     -> KeepWaiting{nullopt};
//   dwell below the limit in force    -> KeepWaiting{limit - dwell};
//   a picker en route (unless skip_if_picker_en_route and its ETA exceeds
//   en_route_eta_threshold)           -> KeepWaiting{recheck_interval};
//   kExpectedGain without a positive gain or its inputs
//                                     -> KeepWaiting{recheck_interval};
//   otherwise                         -> SkipTo.
DwellDecision decide(const DwellPolicyDef& def, const DwellSnapshot& snapshot);

// Same decision from precomputed region statistics (stats[i] for remaining[i+1]).
// REQUIRES: stats.size() + 1 == snapshot.remaining.size() whenever
// remaining.size() > 1 (the snapshot's point spans are not read; the
// expected_gain spans are).
DwellDecision decide_from_stats(const DwellPolicyDef& def, const DwellSnapshot& snapshot,
                                std::span<const RegionStats> stats);

}  // namespace fleetpick
