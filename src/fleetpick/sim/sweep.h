// Parameter sweeps (`fleetpick sweep`, docs/sweep.md): the cartesian product
// of value lists over any scenario keys, N replications at every point with
// common random numbers (replication r uses the same random streams at every
// point, so differences between points are paired), run on several threads.
//
// Contract:
// - Every point's scenario is resolved (and every value parsed by the schema)
//   before anything runs, so a bad key or value fails fast, naming it.
// - A site is built once per distinct combination of swept "layout." values
//   and shared by the points that have it.
// - Results do not depend on the thread count: each (point, replication) job
//   writes only its own slot; the CSV is byte-identical at any --threads.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/sim/compare.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim {

// One --grid option: a scenario key and the values it takes, as written.
struct GridAxis {
  std::string key;
  std::vector<std::string> values;
};

// "key=v1,v2,...". Commas inside [], {} or quotes do not split (flow YAML
// values such as distributions). A value "from..to:step" stands for every
// step from `from` up to `to` (plain decimals with one unit for all three:
// 10..40:5, 0.5..2:0.25, 30s..120s:15s; at most 1000 values). Errors name
// the option text and what was expected; the key must be a scenario key
// (scenario_schema.h).
Result<GridAxis> parse_grid(const std::string& spec);

// The value's text as an exact integer, if it is one: what the files write
// for it (a seed is up to 2^63 - 1, past a double's 2^53, so `numeric`
// alone would make two seeds one).
std::optional<int64_t> exact_integer(const std::string& text);

struct SweepPoint {
  std::vector<std::string> values;  // canonical text per axis (as --print-scenario writes it)
  std::vector<std::optional<double>>
      numeric;  // the value as a number (durations in s), if it is one
  Scenario scenario;
};

// The points in row-major order (the last axis varies fastest): the scenario
// of each is `scenario_file` + `sets` + the point's assignments, resolved and
// validated as one (sim::resolve_scenario). Errors name the --grid key and
// value. REQUIRES nothing; an axis given twice is an error.
Result<std::vector<SweepPoint>> expand_grid(const std::string& scenario_file,
                                            const std::vector<std::string>& sets,
                                            const std::vector<GridAxis>& axes);

// True for keys whose change needs another SiteModel.
bool is_layout_key(const std::string& key);

struct Objective {
  size_t kpi = 0;  // index into kpi_definitions()
  bool maximize = true;
};
// "KPI" (direction from KpiDef::higher_is_better), "KPI:max" or "KPI:min".
// An unknown KPI is an error listing the valid keys.
Result<Objective> parse_objective(const std::string& text);

// Lists the KPI keys of kpi_definitions(), for messages.
std::string kpi_key_list();

struct SweepPointResult {
  std::vector<Kpis> replications;  // replication r at index r
  std::vector<MeanCi> kpis;        // kpi_definitions() order
};

struct BestPoint {
  size_t point = 0;
  std::optional<size_t> runner_up;  // none with a single point
  MeanCi diff;                      // paired best - runner-up, objective KPI
  bool significant = false;         // the 95 % CI of diff excludes 0
};

struct SweepResult {
  std::vector<GridAxis> axes;  // values in canonical form
  std::vector<SweepPoint> points;
  std::vector<SweepPointResult> results;  // per point
  int replications = 0;
  Objective objective;
  BestPoint best;
  size_t site_builds = 0;
};

// (jobs done, jobs in all); never called twice at once.
using SweepProgressFn = std::function<void(size_t done, size_t total)>;

// Runs every (scenario, replication) pair: results[i][r] is the KPIs of
// scenarios[i] at replication index replications[r]. All scenarios must share
// `site`'s layout. Thread-count independent.
Result<std::vector<std::vector<Kpis>>> run_replications(const std::vector<Scenario>& scenarios,
                                                        const SiteModel& site,
                                                        const std::vector<uint32_t>& replications,
                                                        int threads,
                                                        const SweepProgressFn& progress = nullptr);

// REQUIRES: points non-empty, all from expand_grid over `axes`; replications >= 1.
Result<SweepResult> run_sweep(std::vector<GridAxis> axes, std::vector<SweepPoint> points,
                              int replications, int threads, Objective objective,
                              const SweepProgressFn& progress = nullptr);

// The best point by the objective (ties: the lower index) and its paired
// comparison with the runner-up. REQUIRES: results non-empty.
BestPoint best_point(const std::vector<SweepPointResult>& results, const Objective& objective);

// Tidy CSV: one row per (point, replication): the swept keys, "replication",
// then every KPI key. Numbers print shortest-round-trip; a swept value that
// is a number (durations in seconds) prints as one.
std::string sweep_csv(const SweepResult& result);

// Console summary: one line per point (objective mean ± CI) and the best.
std::string sweep_table(const SweepResult& result);

}  // namespace fleetpick::sim
