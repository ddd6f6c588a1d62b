#include "fleetpick/dwell/policy.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>

namespace fleetpick {
namespace {

// Up to this many candidates the scratch buffers live on the stack, so that
// the simulator's frequent decisions do not touch the heap (the new sequence
// aside). Orders have up to ~50 remaining items.
constexpr size_t kInlineCapacity = 64;

// Points this close outside the circle still count: a point constructed "on"
// the circle must not drop out because of rounding in its coordinates.
constexpr double kBoundaryAllowanceM = 1e-9;

// A fixed-size buffer on the stack, or on the heap when n is larger.
template <typename T>
class Scratch {
 public:
  explicit Scratch(size_t n) : size_(n) {
    if (n > kInlineCapacity) heap_.resize(n);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;

  std::span<T> span() { return {size_ > kInlineCapacity ? heap_.data() : inline_.data(), size_}; }

 private:
  size_t size_;
  std::array<T, kInlineCapacity> inline_{};
  std::vector<T> heap_;
};

struct NamedRule {
  std::string_view name;
  NextItemRule rule;
};
// The first spelling of each rule is its canonical name (to_string).
constexpr std::array kRuleNames{
    NamedRule{"next_in_sequence", NextItemRule::kNextInSequence},
    NamedRule{"population", NextItemRule::kPopulation},
    NamedRule{"density", NextItemRule::kDensity},
    NamedRule{"ratio", NextItemRule::kPickerRobotRatio},
    NamedRule{"picker_robot_ratio", NextItemRule::kPickerRobotRatio},
    NamedRule{"active_locations", NextItemRule::kActiveLocations},
    NamedRule{"weighted", NextItemRule::kWeighted},
    NamedRule{"population_then_ratio", NextItemRule::kPopulationThenRatio},
    NamedRule{"robot_population", NextItemRule::kRobotPopulation},
    NamedRule{"operator_population", NextItemRule::kOperatorPopulation},
    NamedRule{"literal_ratio", NextItemRule::kLiteralRatio},
    NamedRule{"expected_gain", NextItemRule::kExpectedGain},
};

// kLiteralRatio scores: a finite ratio is at most INT_MAX pickers / 1 robot,
// below 2^32, so 2^32 + pickers ranks every robot-free region with pickers
// above it (and more pickers higher); 0 / 0 ranks below every ratio (0 / n
// included): it promises no picker at all.
constexpr double kRobotFreeBase = 4294967296.0;
constexpr double kEmptyRegionScore = -1.0;

// The ratio rho of adaptive_max_dwell() is capped here: near saturation the
// 1 / (1 - rho) factor would otherwise explode; the upper bound clamps anyway.
constexpr double kMaxLoad = 0.9;

constexpr Millis kSecond{1000};
constexpr Millis kHourMs{3'600'000};

struct NamedResequence {
  std::string_view name;
  Resequence resequence;
};
constexpr std::array kResequenceNames{
    NamedResequence{"skipped_last", Resequence::kSkippedLast},
    NamedResequence{"return_after_chosen", Resequence::kReturnAfterChosen},
    NamedResequence{"rerank_all", Resequence::kRerankAll},
};

template <typename Table>
std::string accepted_names(const Table& table) {
  std::string out;
  for (const auto& entry : table) {
    if (!out.empty()) out += ", ";
    out += entry.name;
  }
  return out;
}

int count_within(Point2 center, double radius_sq, std::span<const Point2> points) {
  int n = 0;
  for (const Point2& p : points) n += distance_squared(center, p) <= radius_sq ? 1 : 0;
  return n;
}

// NaN would break the strict weak order of the re-rank sort; an undefined
// score is the worst score.
double sanitized(double score) {
  return std::isnan(score) ? -std::numeric_limits<double>::infinity() : score;
}

void score_into(const DwellPolicyDef& def, std::span<const RegionStats> stats,
                std::span<double> out) {
  assert(out.size() == stats.size());
  const auto for_each = [&](auto score_of) {
    for (size_t i = 0; i < stats.size(); ++i) out[i] = sanitized(score_of(stats[i]));
  };
  switch (def.rule) {
    case NextItemRule::kNextInSequence:
      // All equal: the sequence-order tie-break picks remaining[1] and keeps
      // the others in order under kRerankAll.
      for_each([](const RegionStats&) { return 0.0; });
      return;
    case NextItemRule::kPopulation:
      for_each([](const RegionStats& s) { return double(s.population()); });
      return;
    case NextItemRule::kDensity:
      for_each([](const RegionStats& s) { return s.density(); });
      return;
    case NextItemRule::kPickerRobotRatio:
      for_each([](const RegionStats& s) { return s.picker_robot_ratio(); });
      return;
    case NextItemRule::kActiveLocations:
      for_each([](const RegionStats& s) { return double(s.active_locations); });
      return;
    case NextItemRule::kPopulationThenRatio:
      // pickers / (population + 1) is in [0, 1), so it never outweighs one
      // person; at equal population it rises with pickers, as does the ratio.
      for_each([](const RegionStats& s) {
        const int pop = s.population();
        return pop + double(s.pickers) / (pop + 1);
      });
      return;
    case NextItemRule::kRobotPopulation:
      for_each([](const RegionStats& s) { return double(s.robots); });
      return;
    case NextItemRule::kOperatorPopulation:
      for_each([](const RegionStats& s) { return double(s.pickers); });
      return;
    case NextItemRule::kLiteralRatio:
      for_each([](const RegionStats& s) {
        if (s.robots > 0) return double(s.pickers) / s.robots;
        return s.pickers > 0 ? kRobotFreeBase + s.pickers : kEmptyRegionScore;
      });
      return;
    case NextItemRule::kExpectedGain:
      // Not a region score: it needs the snapshot (expected_gains()).
      for_each([](const RegionStats&) { return 0.0; });
      return;
    case NextItemRule::kWeighted: {
      double max_pop = 0, max_density = 0, max_ratio = 0, max_active = 0;
      for (const RegionStats& s : stats) {
        max_pop = std::max(max_pop, double(s.population()));
        max_density = std::max(max_density, s.density());
        max_ratio = std::max(max_ratio, s.picker_robot_ratio());
        max_active = std::max(max_active, double(s.active_locations));
      }
      const RuleWeights& w = def.weights;
      // A criterion that is 0 everywhere cannot tell candidates apart.
      const auto term = [](double weight, double value, double max) {
        return max > 0 ? weight * value / max : 0.0;
      };
      for_each([&](const RegionStats& s) {
        return term(w.population, s.population(), max_pop) +
               term(w.density, s.density(), max_density) +
               term(w.ratio, s.picker_robot_ratio(), max_ratio) +
               term(w.active_locations, s.active_locations, max_active);
      });
      return;
    }
  }
  // Unreachable for valid enum values; score nothing rather than read garbage.
  for_each([](const RegionStats&) { return 0.0; });
}

// Gates that no later dwell can open: skipping off, nothing else to go to
// (step 810, ¶0065), the skip limit reached.
bool ever_skippable(const DwellPolicyDef& def, size_t remaining_items, int times_skipped) {
  if (!def.skipping_enabled) return false;
  if (remaining_items <= 1) return false;
  if (def.max_skips_per_item > 0 && times_skipped >= def.max_skips_per_item) return false;
  return true;
}

// The FIG. 10 checks before any assessment (steps 808-810, ¶0065, the skip
// limit, a picker en route). Cheap, so the common keep-waiting case costs no
// region scan. nullopt: go on to assess the candidates.
std::optional<KeepWaiting> gate(const DwellPolicyDef& def, const DwellSnapshot& snapshot) {
  const size_t n = snapshot.remaining.size();
  if (!ever_skippable(def, n, n > 0 ? snapshot.remaining[0].times_skipped : 0)) {
    return KeepWaiting{std::nullopt};
  }
  const Millis limit = effective_max_dwell(def, snapshot.load);
  if (snapshot.dwell < limit) return KeepWaiting{limit - snapshot.dwell};
  if (snapshot.picker_eta &&
      !(def.skip_if_picker_en_route && *snapshot.picker_eta > def.en_route_eta_threshold)) {
    return KeepWaiting{def.recheck_interval};
  }
  return std::nullopt;
}

double manhattan(Point2 a, Point2 b) { return std::abs(a.x - b.x) + std::abs(a.y - b.y); }

bool serves(int picker_zone, int item_zone) {
  return item_zone == kAnyZone || picker_zone == kAnyZone || picker_zone == item_zone;
}

bool within(Point2 a, Point2 b, double radius_m) {
  const double r = radius_m + kBoundaryAllowanceM;
  const double dx = a.x - b.x, dy = a.y - b.y;
  return dx * dx + dy * dy <= r * r;
}

// The queue (ms) at an item: the waiting robots within the radius that
// compete for its pickers (in place, with `waited_longer_than`, only those
// ahead of this robot), each taking `service_ms`, shared among the region's
// pickers that serve the item (at least one).
double queue_at_ms(const PolicyItem& item, double radius_m, std::span<const WaitingRobot> waiting,
                   std::span<const PickerState> pickers, double service_ms,
                   std::optional<Millis> waited_longer_than) {
  int ahead = 0;
  for (const WaitingRobot& w : waiting) {
    if (!within(w.position, item.position, radius_m)) continue;
    if (!serves(w.zone, item.zone)) continue;
    if (waited_longer_than && w.waited <= *waited_longer_than) continue;
    ++ahead;
  }
  if (ahead == 0) return 0;
  int servers = 0;
  for (const PickerState& p : pickers)
    if (serves(p.zone, item.zone) && within(p.position, item.position, radius_m)) ++servers;
  return ahead * service_ms / std::max(1, servers);
}

// Expected wait (ms) for a picker at an item the robot reaches `drive_ms`
// from now: a picker is sent when the robot arrives, so what remains of its
// current work after the drive, then its walk.
double expected_picker_wait_after_ms(Point2 at, std::span<const PickerState> pickers, int zone,
                                     double drive_ms) {
  double best = std::numeric_limits<double>::infinity();
  for (const PickerState& p : pickers) {
    if (!serves(p.zone, zone)) continue;
    const double walk_m = manhattan(p.position, at);
    double walk_ms;
    if (walk_m == 0) {
      walk_ms = 0;
    } else if (p.speed_mps > 0 && std::isfinite(p.speed_mps)) {
      walk_ms = walk_m / p.speed_mps * 1000.0;
    } else {
      continue;  // cannot walk there
    }
    const double busy_ms = double(std::max(Millis{0}, p.time_until_free).count());
    best = std::min(best, std::max(0.0, busy_ms - drive_ms) + walk_ms);
  }
  return best;
}

// A leg of DwellSnapshot::tour_legs_m (n = remaining items). The tours
// below run from remaining[0] to the tour's end (column n).
double leg_of(std::span<const double> legs, size_t n, size_t from, size_t to) {
  return legs[from * (n + 1) + to];
}

// The current sequence's tour.
double current_tour_m(std::span<const double> legs, size_t n) {
  double tour = 0;
  for (size_t k = 0; k + 1 < n; ++k) tour += leg_of(legs, n, k, k + 1);
  return tour + leg_of(legs, n, n - 1, n);
}

// The tour after a skip to remaining[chosen] under `resequence`.
double skipping_tour_m(Resequence resequence, std::span<const double> legs, size_t n,
                       size_t chosen) {
  const auto leg = [&](size_t from, size_t to) { return leg_of(legs, n, from, to); };
  double skipping = leg(0, chosen);
  size_t at = chosen;
  if (resequence == Resequence::kReturnAfterChosen) {
    skipping += leg(at, 0);
    at = 0;
  }
  for (size_t k = 1; k < n; ++k) {
    if (k == chosen) continue;
    skipping += leg(at, k);
    at = k;
  }
  if (resequence != Resequence::kReturnAfterChosen) {
    skipping += leg(at, 0);
    at = 0;
  }
  return skipping + leg(at, n);
}

// Gains (ms) of expected_gain for candidates remaining[1..] into out; false
// if its inputs are missing (then it must not skip).
bool expected_gains_into(const DwellPolicyDef& def, const DwellSnapshot& snapshot,
                         std::span<const RegionStats> stats, std::span<double> out) {
  const std::span<const PolicyItem> remaining = snapshot.remaining;
  if (snapshot.picker_states.empty()) return false;
  if (snapshot.travel_m.size() != remaining.size()) return false;
  if (!(snapshot.robot_speed_mps > 0) || !std::isfinite(snapshot.robot_speed_mps)) return false;
  if (snapshot.mean_service_time < Millis{0}) return false;
  const std::span<const double> legs = snapshot.tour_legs_m;
  if (!legs.empty()) {
    if (legs.size() != remaining.size() * (remaining.size() + 1)) return false;
    for (const double leg : legs)
      if (!std::isfinite(leg) || leg < 0) return false;
  }
  const double current_tour = legs.empty() ? 0 : current_tour_m(legs, remaining.size());
  const double service_ms = double(snapshot.mean_service_time.count());
  double here = 0;
  if (snapshot.picker_eta) {
    here = double(snapshot.picker_eta->count());
  } else {
    here =
        expected_picker_wait_ms(remaining[0].position, snapshot.picker_states, remaining[0].zone);
    if (snapshot.waiting_robots)
      here += queue_at_ms(remaining[0], def.region_radius_m, *snapshot.waiting_robots,
                          snapshot.picker_states, service_ms, snapshot.dwell);
  }
  for (size_t i = 0; i < stats.size(); ++i) {
    const double travel = snapshot.travel_m[i + 1];
    if (!std::isfinite(travel) || travel < 0) return false;
    const double drive_ms = travel / snapshot.robot_speed_mps * 1000.0;
    const PolicyItem& candidate = remaining[i + 1];
    // This robot arrives last: everyone waiting there now is ahead of it.
    const double queue_ms =
        snapshot.waiting_robots
            ? queue_at_ms(candidate, def.region_radius_m, *snapshot.waiting_robots,
                          snapshot.picker_states, service_ms, std::nullopt)
            : stats[i].robots * service_ms / std::max(1, stats[i].pickers);
    const double there = expected_picker_wait_after_ms(candidate.position, snapshot.picker_states,
                                                       candidate.zone, drive_ms) +
                         queue_ms;
    const double detour_ms =
        legs.empty()
            ? 2.0 * drive_ms
            : (skipping_tour_m(def.resequence, legs, remaining.size(), i + 1) - current_tour) /
                  snapshot.robot_speed_mps * 1000.0;
    out[i] = sanitized(here - (detour_ms + there));
  }
  return true;
}

// Builds the SkipTo for the best of the scores (scores[i] for remaining[i+1]).
SkipTo choose_by_scores(const DwellPolicyDef& def, size_t n_remaining,
                        std::span<const double> scores) {
  assert(scores.size() + 1 == n_remaining);
  // Strictly greater: on equal scores the earlier item stays chosen.
  size_t best = 0;
  for (size_t i = 1; i < scores.size(); ++i) {
    if (scores[i] > scores[best]) best = i;
  }
  SkipTo skip;
  skip.chosen = best + 1;

  std::vector<size_t>& seq = skip.new_sequence;
  seq.reserve(n_remaining);
  seq.push_back(skip.chosen);
  if (def.resequence == Resequence::kReturnAfterChosen) seq.push_back(0);
  for (size_t i = 1; i < n_remaining; ++i) {
    if (i != skip.chosen) seq.push_back(i);
  }
  if (def.resequence == Resequence::kRerankAll) {
    // Total order (score descending, then sequence) so the result never
    // depends on the sort algorithm.
    std::sort(seq.begin() + 1, seq.end(), [&](size_t a, size_t b) {
      const double sa = scores[a - 1], sb = scores[b - 1];
      return sa != sb ? sa > sb : a < b;
    });
  }
  if (def.resequence != Resequence::kReturnAfterChosen) seq.push_back(0);
  return skip;
}

// REQUIRES: gate(def, snapshot) is nullopt, stats.size() + 1 == remaining.size().
DwellDecision choose(const DwellPolicyDef& def, const DwellSnapshot& snapshot,
                     std::span<const RegionStats> stats) {
  const size_t n_remaining = snapshot.remaining.size();
  assert(stats.size() + 1 == n_remaining);
  Scratch<double> scratch(stats.size());
  const std::span<double> scores = scratch.span();
  if (def.rule == NextItemRule::kExpectedGain) {
    if (!expected_gains_into(def, snapshot, stats, scores))
      return KeepWaiting{def.recheck_interval};
    // Skip only for a strictly positive gain.
    if (*std::max_element(scores.begin(), scores.end()) <= 0)
      return KeepWaiting{def.recheck_interval};
  } else {
    score_into(def, stats, scores);
  }
  return choose_by_scores(def, n_remaining, scores);
}

// In seconds, as the scenario writes durations: 500 ms is "0.5s".
std::string seconds_text(Millis value) {
  return fmt::format("{}s", static_cast<double>(value.count()) / 1000.0);
}

Status check_duration(std::string_view key, Millis value, Millis lo, Millis hi) {
  if (value < lo || value > hi) {
    return Error{fmt::format("{}: expected a duration in {}..{}, got {}", key, seconds_text(lo),
                             seconds_text(hi), seconds_text(value))};
  }
  return Status::Ok();
}

Status check_positive(std::string_view key, double value) {
  if (!std::isfinite(value) || value <= 0) {
    return Error{fmt::format("{}: expected a finite number > 0, got {}", key, value)};
  }
  return Status::Ok();
}

Status check_weight(std::string_view name, double weight) {
  if (!std::isfinite(weight) || weight < 0) {
    return Error{fmt::format("weights.{}: expected a finite number >= 0, got {}", name, weight)};
  }
  return Status::Ok();
}

}  // namespace

std::string_view to_string(NextItemRule rule) {
  for (const NamedRule& entry : kRuleNames) {
    if (entry.rule == rule) return entry.name;
  }
  return "unknown";
}

std::string_view to_string(Resequence resequence) {
  for (const NamedResequence& entry : kResequenceNames) {
    if (entry.resequence == resequence) return entry.name;
  }
  return "unknown";
}

Result<NextItemRule> parse_next_item_rule(std::string_view text) {
  for (const NamedRule& entry : kRuleNames) {
    if (entry.name == text) return entry.rule;
  }
  return Error{fmt::format("unknown next-item rule '{}': expected one of {}", text,
                           accepted_names(kRuleNames))};
}

Result<Resequence> parse_resequence(std::string_view text) {
  for (const NamedResequence& entry : kResequenceNames) {
    if (entry.name == text) return entry.resequence;
  }
  return Error{fmt::format("unknown resequence '{}': expected one of {}", text,
                           accepted_names(kResequenceNames))};
}

Status validate(const DwellPolicyDef& def) {
  // Ranges as in the scenario schema, so that both checks agree.
  if (Status s = check_duration("max_dwell", def.max_dwell, kSecond, kHourMs); !s.ok()) return s;
  if (!std::isfinite(def.region_radius_m) || def.region_radius_m <= 0) {
    return Error{
        fmt::format("radius: expected a finite number of metres > 0, got {}", def.region_radius_m)};
  }
  const RuleWeights& w = def.weights;
  for (const auto& [name, weight] :
       {std::pair<std::string_view, double>{"population", w.population},
        {"density", w.density},
        {"ratio", w.ratio},
        {"active_locations", w.active_locations}}) {
    if (Status s = check_weight(name, weight); !s.ok()) return s;
  }
  if (def.rule == NextItemRule::kWeighted &&
      w.population + w.density + w.ratio + w.active_locations == 0) {
    return Error{"weights: expected at least one weight > 0 for rule 'weighted', got all 0"};
  }
  if (def.max_skips_per_item < 0) {
    return Error{fmt::format("max_skips_per_item: expected an integer >= 0 (0 = no limit), got {}",
                             def.max_skips_per_item)};
  }
  if (Status s = check_duration("recheck_interval", def.recheck_interval, kSecond, kHourMs);
      !s.ok()) {
    return s;
  }
  if (Status s =
          check_duration("en_route_eta_threshold", def.en_route_eta_threshold, Millis{0}, kHourMs);
      !s.ok()) {
    return s;
  }
  const AdaptiveDwellDef& a = def.adaptive;
  if (Status s = check_duration("adaptive.min_dwell", a.min_dwell, kSecond, kHourMs); !s.ok()) {
    return s;
  }
  if (Status s = check_duration("adaptive.max_dwell", a.max_dwell, kSecond, kHourMs); !s.ok()) {
    return s;
  }
  if (a.min_dwell > a.max_dwell) {
    return Error{
        fmt::format("adaptive.max_dwell: expected a duration >= adaptive.min_dwell ({}), got {}",
                    seconds_text(a.min_dwell), seconds_text(a.max_dwell))};
  }
  if (Status s = check_duration("adaptive.picker_cycle", a.picker_cycle, kSecond, kHourMs);
      !s.ok()) {
    return s;
  }
  if (Status s = check_positive("adaptive.wait_multiple", a.wait_multiple); !s.ok()) return s;
  if (Status s = check_positive("adaptive.picker_capacity", a.picker_capacity_per_hour); !s.ok()) {
    return s;
  }
  return Status::Ok();
}

double RegionStats::density() const {
  // !(a > 0) also catches NaN.
  return free_area_m2 > 0 ? population() / free_area_m2 : 0.0;
}

double RegionStats::picker_robot_ratio() const { return pickers / (robots + 1.0); }

double RegionStats::literal_ratio() const {
  if (robots > 0) return double(pickers) / robots;
  return pickers > 0 ? std::numeric_limits<double>::infinity()
                     : std::numeric_limits<double>::quiet_NaN();
}

Millis adaptive_max_dwell(const AdaptiveDwellDef& def, int pickers, int robots_waiting,
                          double orders_per_hour) {
  if (pickers <= 0) return def.max_dwell;
  const double waiting = std::max(0, robots_waiting);
  const double rate = std::isfinite(orders_per_hour) ? std::max(0.0, orders_per_hour) : 0.0;
  const double capacity = pickers * def.picker_capacity_per_hour;
  // !(capacity > 0) also catches NaN: no load figure, no inflation.
  const double rho = capacity > 0 ? std::min(rate / capacity, kMaxLoad) : 0.0;
  const double wait_ms = double(def.picker_cycle.count()) * (waiting + 1) / pickers / (1 - rho);
  const double limit_ms = def.wait_multiple * wait_ms;
  const double lo = double(def.min_dwell.count()), hi = double(def.max_dwell.count());
  // Clamp in double before rounding, so that a huge value cannot overflow.
  if (!(limit_ms >= lo)) return def.min_dwell;
  if (limit_ms >= hi) return def.max_dwell;
  return Millis{std::llround(limit_ms)};
}

Millis effective_max_dwell(const DwellPolicyDef& def, const std::optional<SiteLoad>& load) {
  if (!def.adaptive.enabled || !load) return def.max_dwell;
  return adaptive_max_dwell(def.adaptive, load->pickers, load->robots_waiting,
                            load->orders_per_hour);
}

std::optional<Millis> first_check(const DwellPolicyDef& def, const ArrivalContext& arrival) {
  if (!ever_skippable(def, arrival.remaining_items, arrival.times_skipped)) return std::nullopt;
  return effective_max_dwell(def, arrival.load);
}

double expected_picker_wait_ms(Point2 at, std::span<const PickerState> pickers, int zone) {
  return expected_picker_wait_after_ms(at, pickers, zone, 0.0);
}

RegionStats region_stats(Point2 center, double radius_m, double free_area_m2,
                         std::span<const Point2> robots, std::span<const Point2> pickers,
                         std::span<const Point2> active_locations) {
  RegionStats stats;
  stats.free_area_m2 = free_area_m2;
  if (!(radius_m >= 0)) return stats;  // no region: nothing is inside
  const double r = radius_m + kBoundaryAllowanceM;
  const double r_sq = r * r;
  stats.robots = count_within(center, r_sq, robots);
  stats.pickers = count_within(center, r_sq, pickers);
  stats.active_locations = count_within(center, r_sq, active_locations);
  return stats;
}

std::vector<double> score_candidates(const DwellPolicyDef& def,
                                     std::span<const RegionStats> stats) {
  std::vector<double> scores(stats.size());
  score_into(def, stats, scores);
  return scores;
}

std::optional<std::vector<double>> expected_gains(const DwellPolicyDef& def,
                                                  const DwellSnapshot& snapshot,
                                                  std::span<const RegionStats> stats) {
  if (snapshot.remaining.empty() || stats.size() + 1 != snapshot.remaining.size())
    return std::nullopt;
  std::vector<double> gains(stats.size());
  if (!expected_gains_into(def, snapshot, stats, gains)) return std::nullopt;
  return gains;
}

std::vector<double> decision_scores(const DwellPolicyDef& def, const DwellSnapshot& snapshot,
                                    std::span<const RegionStats> stats) {
  if (def.rule == NextItemRule::kExpectedGain) {
    std::vector<double> seconds =
        expected_gains(def, snapshot, stats).value_or(std::vector<double>(stats.size(), 0.0));
    for (double& gain : seconds) gain /= 1000.0;
    return seconds;
  }
  return score_candidates(def, stats);
}

DwellDecision decide(const DwellPolicyDef& def, const DwellSnapshot& snapshot) {
  if (std::optional<KeepWaiting> wait = gate(def, snapshot)) return *wait;
  const std::span<const PolicyItem> remaining = snapshot.remaining;
  Scratch<RegionStats> scratch(remaining.size() - 1);
  const std::span<RegionStats> stats = scratch.span();
  for (size_t i = 1; i < remaining.size(); ++i) {
    stats[i - 1] =
        region_stats(remaining[i].position, def.region_radius_m, remaining[i].region_free_area_m2,
                     snapshot.other_robots, snapshot.pickers, snapshot.active_locations);
  }
  return choose(def, snapshot, stats);
}

DwellDecision decide_from_stats(const DwellPolicyDef& def, const DwellSnapshot& snapshot,
                                std::span<const RegionStats> stats) {
  if (std::optional<KeepWaiting> wait = gate(def, snapshot)) return *wait;
  return choose(def, snapshot, stats);
}

}  // namespace fleetpick
