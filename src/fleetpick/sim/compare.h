// Policy comparison: several dwell policies on the same scenario and site,
// N replications each with common random numbers (replication i uses the same
// streams under every policy, so differences are paired), run on several
// threads. Results are independent of the thread count: each (policy,
// replication) job writes only its own slot.
#pragma once

#include <functional>
#include <string>
#include <string_view>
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

// Whether skipping pays on the compared site: the answer a solution engineer
// asks `compare` for, judged from the paired differences to the baseline
// (policies[0], which never skips) of the site's outcomes: units per hour
// (higher is better) and the order cycle time, mean and p95 (lower is
// better). A policy gains (loses) on an outcome when the difference is at
// least 1 % of the baseline's value and its simultaneous 95 % interval
// excludes 0 on the better (worse) side. Simultaneous: Bonferroni over every
// rule and outcome compared (11 rules x 3 outcomes: each interval at
// 99.85 %), from the replications' paired differences, so that the about 1.6
// of 33 per-comparison intervals that exclude 0 by chance do not decide.
// Robot dwell is reported but not judged: skipping cuts it by construction,
// and what a skip buys with it is what the outcomes measure.
//   kPays:     some policy gains and loses nowhere;
//   kTradeOff: none pays, but some policy gains somewhere and loses elsewhere;
//   kCosts:    none gains anywhere, and some policy loses;
//   kNoClearDifference: no policy differs on any outcome;
//   kCannotTell: one replication (no interval), or no skip rule compared.
enum class SkipAnswer { kPays, kTradeOff, kCosts, kNoClearDifference, kCannotTell };
std::string_view to_string(SkipAnswer answer);

struct PolicyJudgement {
  std::string policy;
  std::vector<std::string> gains, losses;  // outcome KPI keys
};

struct SkipVerdict {
  SkipAnswer answer = SkipAnswer::kCannotTell;
  // The answer in plain words, with the figures that carry it (± the
  // simultaneous intervals).
  std::string text;
  // What it rests on and what bounds it, a sentence each: the rule for a
  // gain or loss, a site that falls behind (its figures are an
  // under-resourced site's), a demand-bound site, the dwell cut, rare
  // skips, few replications, leaders that cannot be told apart.
  std::vector<std::string> notes;
  // A command to run next (a sweep of max dwell with skipping off and on,
  // on the same site), or "": printed whole, on a line of its own.
  std::string command;
  std::vector<std::string> outcomes;        // the judged KPI keys
  std::vector<PolicyJudgement> judgements;  // each compared skip rule, in order
};

struct SkipVerdictContext {
  // orders.saturation: an endless backlog, so units/h is the site's
  // capacity; otherwise a site that keeps up makes what is ordered.
  bool saturation = false;
  Millis max_dwell{0};  // the scenario's policy.max_dwell, for the hint
  // The scenario arguments of the compare run ("--scenario site.yaml --set
  // a=b"), so that a suggested command runs on the same site; "" for the
  // embedded default with no --set.
  std::string scenario_args = {};
  bool adaptive = false;  // policy.adaptive.enabled: the limit is not max_dwell
};

SkipVerdict skip_verdict(const CompareResult& result, const SkipVerdictContext& context);

}  // namespace fleetpick::sim
