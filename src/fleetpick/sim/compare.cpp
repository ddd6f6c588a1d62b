#include "fleetpick/sim/compare.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>

#include "fleetpick/sim/records.h"
#include "fleetpick/sim/stats.h"

namespace fleetpick::sim {

std::vector<PolicyVariant> standard_policy_variants(const DwellPolicyDef& base) {
  std::vector<PolicyVariant> variants;
  DwellPolicyDef baseline = base;
  baseline.skipping_enabled = false;
  variants.push_back({"baseline", "never skip: wait until served", baseline});
  const std::vector<std::pair<NextItemRule, std::string>> rules = {
      {NextItemRule::kNextInSequence, "skip to the next item in sequence"},
      {NextItemRule::kPopulation, "skip to the most robots + pickers within R"},
      {NextItemRule::kDensity, "skip to the highest population per free m2"},
      {NextItemRule::kPickerRobotRatio, "skip to the highest pickers / (robots + 1)"},
      {NextItemRule::kActiveLocations, "skip to the most active locations within R"},
      {NextItemRule::kWeighted, "skip by the weighted, normalised combination"},
      {NextItemRule::kPopulationThenRatio, "skip to the most population, ratio breaks ties"},
      {NextItemRule::kRobotPopulation, "skip to the most robots within R (claim 4)"},
      {NextItemRule::kOperatorPopulation, "skip to the most pickers within R (claim 4)"},
      {NextItemRule::kLiteralRatio, "skip to the highest pickers / robots (claim 5, literal)"},
      {NextItemRule::kExpectedGain,
       "skip only when the expected wait here exceeds detour + wait there"},
  };
  for (const auto& [rule, description] : rules) {
    DwellPolicyDef def = base;
    def.skipping_enabled = true;
    def.rule = rule;
    variants.push_back({std::string(to_string(rule)), description, def});
  }
  return variants;
}

MeanCi mean_ci(const std::vector<double>& values) {
  MeanCi m;
  if (values.empty()) return m;
  const SampleStats st = sample_stats(values);
  m.mean = st.mean;
  if (st.n < 2) return m;
  m.ci95 = t975(st.n - 1) * st.sd / std::sqrt(static_cast<double>(st.n));
  return m;
}

Result<CompareResult> compare_policies(const Scenario& scenario, const SiteModel& site,
                                       const std::vector<PolicyVariant>& variants, int replications,
                                       int threads, const CompareProgressFn& progress) {
  const auto start = std::chrono::steady_clock::now();
  const size_t jobs = variants.size() * static_cast<size_t>(replications);
  std::vector<std::optional<Result<SimResult>>> results(jobs);
  run_jobs(
      jobs, threads,
      [&](size_t j) {
        Scenario s = scenario;
        s.policy = variants[j / static_cast<size_t>(replications)].policy;
        s.output.event_log = false;
        // Only the KPIs and dwells are kept, and RunStats has them: the
        // records need not be (a replication's memory stays flat).
        DiscardRecords records;
        results[j] = simulate(s, site, static_cast<uint32_t>(j % static_cast<size_t>(replications)),
                              {}, &records);
      },
      progress);

  CompareResult out;
  out.replications = replications;
  const size_t nk = kpi_definitions().size();
  for (size_t v = 0; v < variants.size(); ++v) {
    PolicyOutcome outcome;
    outcome.variant = variants[v];
    for (int r = 0; r < replications; ++r) {
      auto& res = *results[v * static_cast<size_t>(replications) + static_cast<size_t>(r)];
      if (!res)
        return Error{
            fmt::format("policy {}, replication {}: {}", variants[v].name, r, res.error().message)};
      outcome.replications.push_back(compute_kpis(*res));
      auto dwells = visit_dwells_s(*res);
      outcome.dwell_samples_s.insert(outcome.dwell_samples_s.end(), dwells.begin(), dwells.end());
    }
    for (size_t k = 0; k < nk; ++k) {
      std::vector<double> values, diffs;
      for (int r = 0; r < replications; ++r) {
        values.push_back(outcome.replications[static_cast<size_t>(r)].values[k]);
        if (v > 0)
          diffs.push_back(values.back() -
                          out.policies[0].replications[static_cast<size_t>(r)].values[k]);
      }
      outcome.kpis.push_back(mean_ci(values));
      outcome.diff_vs_baseline.push_back(v > 0 ? mean_ci(diffs) : MeanCi{});
    }
    out.policies.push_back(std::move(outcome));
  }
  out.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::string compare_table(const CompareResult& result) {
  const std::vector<std::string> keys = {
      "units_per_hour", "orders_per_hour",    "dwell_mean_s",      "dwell_p95_s",
      "skips",          "picker_utilisation", "order_cycle_mean_s"};
  // One replication has no interval: "± 0" would claim a certainty it has not.
  const bool with_ci = result.replications >= 2;
  const auto value = [&](const char* spec, const MeanCi& m) {
    return with_ci ? fmt::format(fmt::runtime(std::string(spec) + " ± {:.2g}"), m.mean, m.ci95)
                   : fmt::format(fmt::runtime(spec), m.mean);
  };
  std::string out = with_ci
                        ? fmt::format(
                              "{} replications per policy, mean ± 95% CI; Δ = paired difference to "
                              "baseline\n\n",
                              result.replications)
                        : std::string(
                              "1 replication per policy (no confidence interval: use -n 2 or "
                              "more); Δ = difference to baseline\n\n");
  out += fmt::format("{:<24}", "policy");
  for (const auto& key : keys) out += fmt::format(" {:>22}", key);
  out += "\n";
  for (const auto& p : result.policies) {
    out += fmt::format("{:<24}", p.variant.name);
    for (const auto& key : keys) {
      const MeanCi& m = p.kpis[kpi_index(key)];
      out += fmt::format(" {:>22}", value("{:.4g}", m));
    }
    out += "\n";
    if (&p != &result.policies.front()) {
      out += fmt::format("{:<24}", "  Δ vs baseline");
      for (const auto& key : keys) {
        const MeanCi& d = p.diff_vs_baseline[kpi_index(key)];
        out += fmt::format(" {:>22}", value("{:+.3g}", d));
      }
      out += "\n";
    }
  }
  // As simulate warns of one run: a policy's rates while the queue grows
  // are what the site manages, not an answer about the policy.
  std::string behind;
  for (const auto& p : result.policies) {
    const double kept = p.kpis[kpi_index("keeps_up")].mean;
    if (kept < 1)
      behind += fmt::format("{}{} ({:.0f} % of runs)", behind.empty() ? "" : ", ", p.variant.name,
                            100 * (1 - kept));
  }
  if (!behind.empty())
    out += fmt::format(
        "\nwarning: the site falls behind its demand under {}: more orders wait for a robot at "
        "the end than its fleet carries, so the queue grew; those rates are what the site "
        "manages, not what was asked of it (more robots or pickers: fleetpick size)\n",
        behind);
  return out;
}

}  // namespace fleetpick::sim
