// Policy comparison: several dwell policies on the same scenario and site,
// N replications each with common random numbers (replication i uses the same
// streams under every policy, so differences are paired), run on several
// threads. Results are independent of the thread count: each (policy,
// replication) job writes only its own slot.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim {

struct PolicyVariant {
  std::string name;
  std::string description;
  DwellPolicyDef policy;
};

// Baseline (never skip) and every skip rule, with the scenario's max dwell,
// radius, resequencing and weights.
std::vector<PolicyVariant> standard_policy_variants(const DwellPolicyDef& base);

struct MeanCi {
  double mean = 0;
  double ci95 = 0;  // half-width; Student t over replications
};
// REQUIRES nothing; fewer than two values give ci95 = 0.
MeanCi mean_ci(const std::vector<double>& values);

struct PolicyOutcome {
  PolicyVariant variant;
  std::vector<Kpis> replications;
  std::vector<double> dwell_samples_s;   // pooled over replications
  std::vector<MeanCi> kpis;              // kpi_definitions() order
  std::vector<MeanCi> diff_vs_baseline;  // paired differences to policy 0
};

struct CompareResult {
  int replications = 0;
  std::vector<PolicyOutcome> policies;  // policies[0] is the baseline
  double wall_seconds = 0;
};

// Called after each finished run with (runs done, runs in all); calls come
// from the worker threads but never two at once.
using CompareProgressFn = std::function<void(size_t done, size_t total)>;

// REQUIRES: variants non-empty; variants[0] is the reference for differences.
Result<CompareResult> compare_policies(const Scenario& scenario, const SiteModel& site,
                                       const std::vector<PolicyVariant>& variants, int replications,
                                       int threads, const CompareProgressFn& progress = nullptr);

std::string compare_table(const CompareResult& result);

}  // namespace fleetpick::sim
