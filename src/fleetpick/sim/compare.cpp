#include "fleetpick/sim/compare.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <span>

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

std::string_view to_string(SkipAnswer answer) {
  switch (answer) {
    case SkipAnswer::kPays:
      return "pays";
    case SkipAnswer::kTradeOff:
      return "trade_off";
    case SkipAnswer::kCosts:
      return "costs";
    case SkipAnswer::kNoClearDifference:
      return "no_clear_difference";
    case SkipAnswer::kCannotTell:
      return "cannot_tell";
  }
  return "cannot_tell";
}

namespace {

struct Outcome {
  const char* key;
  const char* name;
  const char* unit;
};
constexpr Outcome kOutcomes[] = {
    {"units_per_hour", "units/h", ""},
    {"order_cycle_mean_s", "mean order cycle", " s"},
    {"order_cycle_p95_s", "p95 order cycle", " s"},
};
// A difference smaller than this share of the baseline is no gain or loss,
// however narrow its interval: 11 rules x 3 outcomes are 33 intervals, of
// which about 1.6 exclude 0 by chance at 95 % each, and it is the large
// ones that decide a site.
constexpr double kSmallestChange = 0.01;

// Decimals for a figure and its interval alike, never an exponent:
// -142 ± 35, 22.2 ± 4.2, 0.77 ± 0.52.
int decimals_for(double magnitude) { return magnitude >= 100 ? 0 : magnitude >= 10 ? 1 : 2; }

// "units/h -142 ± 35 (-3.9 %)"
std::string change_text(const PolicyOutcome& p, const PolicyOutcome& baseline, size_t k,
                        const char* name, const char* unit) {
  const MeanCi& d = p.diff_vs_baseline[k];
  const int decimals = decimals_for(std::abs(d.mean));
  std::string text =
      fmt::format("{} {:+.{}f} ± {:.{}f}{}", name, d.mean, decimals, d.ci95, decimals, unit);
  if (const double base = baseline.kpis[k].mean; base != 0)
    text += fmt::format(" ({:+.1f} %)", 100 * d.mean / std::abs(base));
  return text;
}

// Whether the paired difference counts: its 95 % CI excludes 0 and it is
// at least kSmallestChange of the baseline.
bool differs(const MeanCi& d, double base) {
  return std::abs(d.mean) > d.ci95 && std::abs(d.mean) >= kSmallestChange * std::abs(base);
}

std::string join_words(const std::vector<std::string>& words, size_t at_most) {
  const size_t shown = std::min(words.size(), at_most);
  std::string out;
  for (size_t i = 0; i < shown; ++i) {
    if (i > 0) out += i + 1 == shown && shown == words.size() ? " and " : ", ";
    out += words[i];
  }
  if (words.size() > shown) out += fmt::format(" and {} more", words.size() - shown);
  return out;
}

long long round_to_5(double seconds) {
  return std::max(5LL, 5 * static_cast<long long>(std::llround(seconds / 5)));
}

}  // namespace

SkipVerdict skip_verdict(const CompareResult& result, const SkipVerdictContext& context) {
  SkipVerdict verdict;
  for (const Outcome& o : kOutcomes) verdict.outcomes.emplace_back(o.key);
  if (result.policies.size() < 2) {
    verdict.text =
        "No skip rule was compared: name one with --policies, or leave --policies out for all.";
    return verdict;
  }
  if (result.replications < 2) {
    verdict.text =
        "Cannot tell from one replication per policy: a difference has no confidence interval "
        "then. Run with -n 5 or more.";
    return verdict;
  }
  const auto& defs = kpi_definitions();
  const PolicyOutcome& baseline = result.policies.front();
  const std::span<const PolicyOutcome> rules(result.policies.begin() + 1, result.policies.end());
  std::array<size_t, std::size(kOutcomes)> kpi_of{};
  for (size_t i = 0; i < std::size(kOutcomes); ++i) kpi_of[i] = kpi_index(kOutcomes[i].key);
  // +1 a gain on outcome i, -1 a loss, 0 no difference that counts.
  const auto judge = [&](const PolicyOutcome& p, size_t i) {
    const size_t k = kpi_of[i];
    if (!differs(p.diff_vs_baseline[k], baseline.kpis[k].mean)) return 0;
    return (p.diff_vs_baseline[k].mean > 0) == defs[k].higher_is_better ? 1 : -1;
  };
  // Its gains (sign 1) or losses (sign -1), in words.
  const auto changes = [&](const PolicyOutcome& p, int sign) {
    std::vector<std::string> parts;
    for (size_t i = 0; i < std::size(kOutcomes); ++i)
      if (judge(p, i) == sign)
        parts.push_back(change_text(p, baseline, kpi_of[i], kOutcomes[i].name, kOutcomes[i].unit));
    return join_words(parts, parts.size());
  };
  std::vector<const PolicyOutcome*> pays, trades, costs;
  for (const PolicyOutcome& p : rules) {
    PolicyJudgement j{p.variant.name, {}, {}};
    for (size_t i = 0; i < std::size(kOutcomes); ++i) {
      if (const int v = judge(p, i); v != 0)
        (v > 0 ? j.gains : j.losses).emplace_back(kOutcomes[i].key);
    }
    if (!j.gains.empty()) (j.losses.empty() ? pays : trades).push_back(&p);
    if (j.gains.empty() && !j.losses.empty()) costs.push_back(&p);
    verdict.judgements.push_back(std::move(j));
  }
  // Best (worst) first: by the relative change of units/h, then of the mean
  // order cycle, then of its p95, the first outcome on which two differ
  // deciding.
  const auto relative = [&](const PolicyOutcome& p, size_t i) {
    const size_t k = kpi_of[i];
    const double base = baseline.kpis[k].mean, d = p.diff_vs_baseline[k].mean;
    return (defs[k].higher_is_better ? 1 : -1) * (base != 0 ? d / std::abs(base) : d);
  };
  const auto rank = [&](std::vector<const PolicyOutcome*>& list, bool best_first) {
    std::stable_sort(list.begin(), list.end(), [&](const PolicyOutcome* a, const PolicyOutcome* b) {
      for (size_t i = 0; i < std::size(kOutcomes); ++i) {
        const double ra = relative(*a, i), rb = relative(*b, i);
        if (ra != rb) return best_first ? ra > rb : ra < rb;
      }
      return false;
    });
  };
  const auto names = [](const std::vector<const PolicyOutcome*>& list, size_t from) {
    std::vector<std::string> out;
    for (size_t i = from; i < list.size(); ++i) out.push_back(list[i]->variant.name);
    return out;
  };
  const auto rules_text = [](size_t n) { return n == 1 ? "skip rule" : "skip rules"; };
  const size_t compared = rules.size();
  std::string text;
  if (!pays.empty()) {
    verdict.answer = SkipAnswer::kPays;
    rank(pays, true);
    text = fmt::format(
        "Yes, skipping pays here: {} of {} {} gain and lose on no outcome. The most: {}, with {}.",
        pays.size(), compared, rules_text(compared), pays.front()->variant.name,
        changes(*pays.front(), 1));
    if (pays.size() > 1) text += fmt::format(" Also {}.", join_words(names(pays, 1), 4));
    std::vector<std::string> losing = names(trades, 0);
    for (const std::string& name : names(costs, 0)) losing.push_back(name);
    if (!losing.empty())
      text += fmt::format(" Not every rule does: {} {} on some outcome.", join_words(losing, 4),
                          losing.size() == 1 ? "loses" : "lose");
  } else if (!trades.empty()) {
    verdict.answer = SkipAnswer::kTradeOff;
    rank(trades, true);
    const PolicyOutcome& p = *trades.front();
    text = fmt::format(
        "It depends on what matters more: no skip rule gains without losing. {} gains {} but "
        "loses {}.",
        p.variant.name, changes(p, 1), changes(p, -1));
    if (trades.size() > 1)
      text += fmt::format(" {} {} likewise.", join_words(names(trades, 1), 4),
                          trades.size() == 2 ? "trades" : "trade");
  } else if (!costs.empty()) {
    verdict.answer = SkipAnswer::kCosts;
    rank(costs, false);
    text = fmt::format(
        "No, skipping costs here: {} of {} {} lose and none gains on any outcome. The most: {}, "
        "with {}.",
        costs.size(), compared, rules_text(compared), costs.front()->variant.name,
        changes(*costs.front(), -1));
    if (const size_t rest = compared - costs.size(); rest > 0)
      text += rest == 1 ? std::string(" The other one makes no clear difference.")
                        : fmt::format(" The other {} make no clear difference.", rest);
  } else {
    verdict.answer = SkipAnswer::kNoClearDifference;
    text = fmt::format(
        "No clear difference: no skip rule changes units/h or the order cycle "
        "(mean, p95) over {} paired replications.",
        result.replications);
  }
  std::vector<std::string>& notes = verdict.notes;
  notes.push_back(fmt::format(
      "A gain or loss is a paired difference to the baseline whose 95 % CI excludes 0 and that "
      "is at least {:.0f} % of the baseline's value.",
      100 * kSmallestChange));
  // What bounds the answer.
  const size_t keeps_up = kpi_index("keeps_up");
  const bool all_keep_up = std::all_of(result.policies.begin(), result.policies.end(),
                                       [&](const auto& p) { return p.kpis[keeps_up].mean >= 1; });
  if (!context.saturation && all_keep_up)
    notes.emplace_back(
        "Every policy keeps up with the demand, so units/h is what is ordered: here skipping can "
        "pay only in the order cycle (orders.saturation: true measures the most the site can "
        "make).");
  const size_t dwell = kpi_index("dwell_mean_s");
  const PolicyOutcome* cut = nullptr;
  for (const PolicyOutcome& p : rules) {
    const MeanCi& d = p.diff_vs_baseline[dwell];
    if (differs(d, baseline.kpis[dwell].mean) && d.mean < 0 &&
        (cut == nullptr || d.mean < cut->diff_vs_baseline[dwell].mean))
      cut = &p;
  }
  if (cut != nullptr) {
    const MeanCi& d = cut->diff_vs_baseline[dwell];
    const int decimals = decimals_for(std::abs(d.mean));
    notes.push_back(fmt::format(
        "Skipping does cut the mean robot dwell, by up to {:.{}f} ± {:.{}f} s ({:.1f} %, {}): "
        "the wait a skip trades for a drive away and back.",
        -d.mean, decimals, d.ci95, decimals, 100 * -d.mean / baseline.kpis[dwell].mean,
        cut->variant.name));
  }
  const size_t skips = kpi_index("skips"), visits = kpi_index("visits");
  double most_skips = 0;
  for (const PolicyOutcome& p : rules) most_skips = std::max(most_skips, p.kpis[skips].mean);
  if (const double base_visits = baseline.kpis[visits].mean;
      base_visits > 0 && most_skips < 0.01 * base_visits) {
    const double max_dwell_s = to_seconds(context.max_dwell);
    const std::string shorter = fmt::format(
        "A shorter maximum gives skipping more to decide: fleetpick sweep --grid "
        "policy.max_dwell={}s,{}s,{:.0f}s.",
        round_to_5(max_dwell_s / 4), round_to_5(max_dwell_s / 2), max_dwell_s);
    notes.push_back(
        most_skips == 0
            ? fmt::format("No rule skipped at all: robots never waited past policy.max_dwell "
                          "({:.0f} s). {}",
                          max_dwell_s, shorter)
            : fmt::format("Skips are rare (at most {:.1f} a run, {:.2f} % of visits): robots "
                          "seldom wait past policy.max_dwell ({:.0f} s). {}",
                          most_skips, 100 * most_skips / base_visits, max_dwell_s, shorter));
  }
  if (result.replications < 5 && verdict.answer != SkipAnswer::kPays &&
      verdict.answer != SkipAnswer::kCosts)
    notes.push_back(fmt::format(
        "{} replications are few: more (-n 10) narrow the intervals, and smaller differences "
        "would show.",
        result.replications));
  verdict.text = std::move(text);
  return verdict;
}

}  // namespace fleetpick::sim
