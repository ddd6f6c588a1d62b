// Fleet sizing (`fleetpick size`, docs/sweep.md): the cheapest mix of robots
// and pickers whose KPIs meet every target with 95 % confidence, one-sided:
// for "KPI>=x" the lower bound mean - t(0.95, n-1) * s / sqrt(n) must be at
// least x; for "KPI<=x" the upper bound at most x.
//
// A mix must also keep up with its demand in every replication (kpi
// keeps_up): a site whose queue grows reaches its rates by leaving orders
// unserved, and would otherwise pass a throughput target it cannot give.
// With charging.enabled it must also keep its fleet charged in every
// replication (kpi charger_load <= 1): a run from charged batteries hides a
// charger bank that cannot give back what the fleet drains.
//
// Search (far fewer runs than the full grid): pickers ascending; for each,
// a binary search for the fewest robots that meet the rest (below),
// assuming that adding robots never makes a target fail (monotonicity). The robot range searched
// is capped by the cheapest mix found so far (cost pruning) and by the
// answer for one picker fewer (more pickers never need more robots); the
// walk stops at the first picker count whose cheapest mix already costs
// more than the best. Every evaluated mix is reported as a step. The
// charger load is the exception to monotonicity: it grows with the robots.
// So the searches run on the rest (MixEvaluation::meets_rest: the targets
// on other KPIs, and keeping up), and a
// picker count's fewest robots that meet the rest is its only candidate:
// if its chargers cannot keep up, more robots would not help.
// All mixes use replication indices 0..n-1 (common random numbers); the
// confirming run uses fresh ones, n..2n-1.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/sim/compare.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim {

struct Target {
  size_t kpi = 0;  // index into kpi_definitions()
  bool at_least = true;
  double threshold = 0;  // in the KPI's unit (seconds for time KPIs)
  std::string text;      // as given
};
// "KPI>=value" or "KPI<=value". Time KPIs (unit "s") take durations
// ("10min", "90s", or bare seconds). An unknown KPI is an error listing
// the valid keys.
Result<Target> parse_target(const std::string& text);

struct Costs {
  double robot_hour = 0;
  double picker_hour = 0;
  double charger_hour = 0;  // size_fleet_and_chargers only
};
// Applies one "robot_hour=C", "picker_hour=C" or "charger_hour=C" (C >= 0)
// to costs.
Status parse_cost(const std::string& text, Costs& costs);

struct CountRange {
  int lo = 1, hi = 1;
};
// "lo..hi" with 0 <= lo <= hi (or a single number); `flag` names the option.
Result<CountRange> parse_count_range(const std::string& text, const std::string& flag,
                                     int min_value);

struct TargetCheck {
  MeanCi value;      // two-sided 95 % CI, for display
  double bound = 0;  // the one-sided 95 % bound that is compared
  // Replications in which the KPI had nothing to measure (KpiDef::sample:
  // a dwell over no visit, a cycle time over no packed order). Its 0 is no
  // measurement, so such a check fails whatever the bound.
  int runs_unmeasured = 0;
  bool pass = false;
};

struct MixEvaluation {
  int robots = 0, pickers = 0;
  double cost_per_hour = 0;
  std::vector<TargetCheck> checks;  // one per target
  // Replications in which the mix fell behind its demand (kpi keeps_up 0):
  // more orders waited for a robot at the end than its fleet carries. Such
  // a mix fails whatever its KPIs, unless allowed (SizingRequest).
  int runs_behind = 0, runs = 0;
  // Replications whose chargers could not keep the fleet charged (kpi
  // charger_load > 1; charging.enabled only), and the highest load seen.
  // Such a mix fails whatever its KPIs, unless allowed (SizingRequest).
  int runs_draining = 0;
  double charger_load_max = 0;
  // The targets on KPIs other than charger_load met, and kept up with the
  // demand (or allowed not to): what the search's monotonicity holds for.
  // pass adds the charging: no run draining (or allowed) and the targets
  // on charger_load.
  bool meets_rest = false;
  bool pass = false;
};

// The checks of `targets` on replications' KPIs.
std::vector<TargetCheck> check_targets(const std::vector<Target>& targets,
                                       const std::vector<Kpis>& replications);

struct SizingRequest {
  std::vector<Target> targets;
  Costs costs;
  CountRange robots, pickers;
  int replications = 5;
  int threads = 2;
  // Let a mix that falls behind its demand pass on its targets alone (a
  // backlog the shift is not meant to clear).
  bool allow_falling_behind = false;
  // Let a mix whose chargers cannot keep its fleet charged pass on the rest
  // (a shift that ends before the batteries run down, and charges after).
  bool allow_draining_batteries = false;
};

struct SizingResult {
  std::vector<MixEvaluation> steps;  // in evaluation order
  std::optional<MixEvaluation> best;
  std::optional<MixEvaluation> confirmation;  // of best, fresh replications
  size_t runs = 0;                            // simulations, confirmation included
};

// Called with each evaluated mix, as it is evaluated.
using SizingStepFn = std::function<void(const MixEvaluation&)>;

// When no mix passed: why more robots or pickers would not help a rate
// target. A mix that kept up with its demand in every run makes what was
// ordered, so a units/lines/orders_per_hour target above what it made is
// above the demand itself. "" when no evaluated mix shows that; else "; ..."
// naming the mix, the KPI's value and the target, and what to change.
std::string demand_cap_hint(const std::vector<MixEvaluation>& steps,
                            const std::vector<Target>& targets);

// REQUIRES: targets non-empty, replications >= 2.
Result<SizingResult> size_fleet(const Scenario& scenario, const SiteModel& site,
                                const SizingRequest& request,
                                const SizingStepFn& on_step = nullptr);

// The chargers sized too (`size --chargers lo..hi`): one size_fleet per
// charger count of the generated layout (layout.generate.chargers, each its
// own site), ascending; the cheapest mix of them all counting chargers x
// charger_hour. The walk stops at the first count whose chargers, with
// the cheapest mix the ranges allow, cost as much as the best so far.
struct ChargerCount {
  int chargers = 0;
  SizingResult result;
  // The best mix's cost plus the chargers'; none when no mix passed.
  std::optional<double> total_cost_per_hour;
};
struct ChargerSizingResult {
  std::vector<ChargerCount> counts;  // in evaluation order (ascending)
  std::optional<size_t> best;        // index into counts
  size_t runs = 0;
  // Why the walk ended before chargers.hi, if it did: the next count could
  // not beat the best ("chargers 5..8 not searched: ..."), or its layout
  // does not fit (the error of its site build).
  std::string stopped;
};
// Whether `size --chargers` applies: charging on, a generated layout.
Status check_charger_sizing(const Scenario& scenario);
using ChargerStepFn = std::function<void(int chargers, const MixEvaluation&)>;
// REQUIRES: as size_fleet. Errors name the key: charging.enabled off, or a
// layout that is not generated (its chargers are the file's).
Result<ChargerSizingResult> size_fleet_and_chargers(const Scenario& scenario,
                                                    const SizingRequest& request,
                                                    CountRange chargers, int build_threads,
                                                    const ChargerStepFn& on_step = nullptr);

// "robots 40, pickers 12: units_per_hour 3012 ± 25 (>= 3000: bound 2991, FAIL) ... cost 1234/h".
std::string format_mix(const MixEvaluation& mix, const std::vector<Target>& targets);

}  // namespace fleetpick::sim
