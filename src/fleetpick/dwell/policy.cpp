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
};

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

// The FIG. 10 checks before any assessment (steps 808-810, ¶0065, and the
// skip limit). Cheap, so the common keep-waiting case costs no region scan.
bool may_skip(const DwellPolicyDef& def, const DwellSnapshot& snapshot) {
  if (!def.skipping_enabled) return false;
  if (snapshot.dwell < def.max_dwell) return false;
  if (snapshot.remaining.size() <= 1) return false;
  if (def.max_skips_per_item > 0 && snapshot.remaining[0].times_skipped >= def.max_skips_per_item) {
    return false;
  }
  return true;
}

// REQUIRES: may_skip(def, snapshot), stats.size() + 1 == remaining.size().
SkipTo choose(const DwellPolicyDef& def, size_t n_remaining, std::span<const RegionStats> stats) {
  assert(stats.size() + 1 == n_remaining);
  Scratch<double> scratch(stats.size());
  const std::span<double> scores = scratch.span();
  score_into(def, stats, scores);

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
  if (def.max_dwell < Millis{0}) {
    return Error{
        fmt::format("max_dwell: expected a duration >= 0, got {} ms", def.max_dwell.count())};
  }
  if (!std::isfinite(def.region_radius_m) || def.region_radius_m <= 0) {
    return Error{fmt::format("region_radius_m: expected a finite number of metres > 0, got {}",
                             def.region_radius_m)};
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
  return Status::Ok();
}

double RegionStats::density() const {
  // !(a > 0) also catches NaN.
  return free_area_m2 > 0 ? population() / free_area_m2 : 0.0;
}

double RegionStats::picker_robot_ratio() const { return pickers / (robots + 1.0); }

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

DwellDecision decide(const DwellPolicyDef& def, const DwellSnapshot& snapshot) {
  if (!may_skip(def, snapshot)) return KeepWaiting{};
  const std::span<const PolicyItem> remaining = snapshot.remaining;
  Scratch<RegionStats> scratch(remaining.size() - 1);
  const std::span<RegionStats> stats = scratch.span();
  for (size_t i = 1; i < remaining.size(); ++i) {
    stats[i - 1] =
        region_stats(remaining[i].position, def.region_radius_m, remaining[i].region_free_area_m2,
                     snapshot.other_robots, snapshot.pickers, snapshot.active_locations);
  }
  return choose(def, remaining.size(), stats);
}

DwellDecision decide_from_stats(const DwellPolicyDef& def, const DwellSnapshot& snapshot,
                                std::span<const RegionStats> stats) {
  if (!may_skip(def, snapshot)) return KeepWaiting{};
  return choose(def, snapshot.remaining.size(), stats);
}

}  // namespace fleetpick
