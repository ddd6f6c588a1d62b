#include "fleetpick/sim/compare.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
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
// however sure: it is the large ones that decide a site.
constexpr double kSmallestChange = 0.01;

// Decimals for a figure and its interval alike, never an exponent:
// -142 ± 35, 22.2 ± 4.2, 0.77 ± 0.52.
int decimals_for(double magnitude) { return magnitude >= 100 ? 0 : magnitude >= 10 ? 1 : 2; }

// A rule's paired difference to the baseline on one KPI, with its
// simultaneous interval.
struct Difference {
  double mean = 0, half_width = 0, base = 0;
  bool sure() const { return std::abs(mean) > half_width; }
  // A baseline of 0 (no order packed, no visit) measured nothing to be
  // relative to: no change counts, and none ranks.
  bool counts() const {
    return base != 0 && sure() && std::abs(mean) >= kSmallestChange * std::abs(base);
  }
  double relative() const { return base != 0 ? mean / std::abs(base) : 0; }
};

Difference difference(const PolicyOutcome& p, const PolicyOutcome& baseline, size_t k,
                      double coverage) {
  std::vector<double> diffs;
  for (size_t r = 0; r < p.replications.size() && r < baseline.replications.size(); ++r)
    diffs.push_back(p.replications[r].values[k] - baseline.replications[r].values[k]);
  const SampleStats st = sample_stats(diffs);
  return {st.mean, t_two_sided(coverage, st.n - 1) * st.standard_error(), baseline.kpis[k].mean};
}

// "units/h -142 ± 35 (-3.9 %)"
std::string change_text(const Difference& d, const char* name, const char* unit) {
  const int decimals = decimals_for(std::abs(d.mean));
  std::string text =
      fmt::format("{} {:+.{}f} ± {:.{}f}{}", name, d.mean, decimals, d.half_width, decimals, unit);
  if (d.base != 0) text += fmt::format(" ({:+.1f} %)", 100 * d.relative());
  return text;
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
  constexpr size_t kCount = std::size(kOutcomes);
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
  const size_t compared = rules.size();
  const size_t comparisons = compared * kCount;
  const double coverage = 1 - 0.05 / static_cast<double>(comparisons);
  std::array<size_t, kCount> kpi_of{};
  for (size_t i = 0; i < kCount; ++i) kpi_of[i] = kpi_index(kOutcomes[i].key);
  // diffs[rule][outcome]; +1 a gain, -1 a loss, 0 nothing that counts.
  std::vector<std::array<Difference, kCount>> diffs;
  for (const PolicyOutcome& p : rules) {
    auto& row = diffs.emplace_back();
    for (size_t i = 0; i < kCount; ++i) row[i] = difference(p, baseline, kpi_of[i], coverage);
  }
  const auto judge = [&](size_t rule, size_t i) {
    const Difference& d = diffs[rule][i];
    if (!d.counts()) return 0;
    return (d.mean > 0) == defs[kpi_of[i]].higher_is_better ? 1 : -1;
  };
  const auto changes = [&](size_t rule, int sign) {
    std::vector<std::string> parts;
    for (size_t i = 0; i < kCount; ++i)
      if (judge(rule, i) == sign)
        parts.push_back(change_text(diffs[rule][i], kOutcomes[i].name, kOutcomes[i].unit));
    return join_words(parts, parts.size());
  };
  std::vector<size_t> pays, trades, costs;
  for (size_t rule = 0; rule < compared; ++rule) {
    PolicyJudgement j{rules[rule].variant.name, {}, {}};
    for (size_t i = 0; i < kCount; ++i) {
      if (const int v = judge(rule, i); v != 0)
        (v > 0 ? j.gains : j.losses).emplace_back(kOutcomes[i].key);
    }
    if (!j.gains.empty()) (j.losses.empty() ? pays : trades).push_back(rule);
    if (j.gains.empty() && !j.losses.empty()) costs.push_back(rule);
    verdict.judgements.push_back(std::move(j));
  }
  // How much better a rule does on outcome i, relative to the baseline;
  // 0 where the difference does not count, so that noise on an outcome no
  // rule gains on does not rank them.
  const auto better_by = [&](size_t rule, size_t i) {
    if (judge(rule, i) == 0) return 0.0;
    return (defs[kpi_of[i]].higher_is_better ? 1 : -1) * diffs[rule][i].relative();
  };
  // Best (worst) first: by units/h, then the mean order cycle, then its
  // p95, the first outcome on which two differ deciding.
  const auto rank = [&](std::vector<size_t>& list, bool best_first) {
    std::stable_sort(list.begin(), list.end(), [&](size_t a, size_t b) {
      for (size_t i = 0; i < kCount; ++i) {
        const double ra = better_by(a, i), rb = better_by(b, i);
        if (ra != rb) return best_first ? ra > rb : ra < rb;
      }
      return false;
    });
  };
  const auto names = [&](const std::vector<size_t>& list, size_t from) {
    std::vector<std::string> out;
    for (size_t i = from; i < list.size(); ++i) out.push_back(rules[list[i]].variant.name);
    return out;
  };
  const auto rules_text = [](size_t n) { return n == 1 ? "skip rule" : "skip rules"; };
  const auto verb = [](size_t n, const char* one, const char* many) { return n == 1 ? one : many; };
  // Falling behind: the figures are what an under-resourced site manages.
  const size_t keeps_up = kpi_index("keeps_up");
  std::vector<std::string> behind;  // "ratio (30 % of runs)"
  bool mostly_behind = false;
  for (const PolicyOutcome& p : result.policies) {
    const double kept = p.kpis[keeps_up].mean;
    if (kept >= 1) continue;
    behind.push_back(fmt::format("{} ({:.0f} % of runs)", p.variant.name, 100 * (1 - kept)));
    mostly_behind |= kept < 0.5;
  }
  const std::string as_sized = mostly_behind ? " as the site is sized now" : "";
  std::string text;
  if (!pays.empty()) {
    verdict.answer = SkipAnswer::kPays;
    rank(pays, true);
    text = fmt::format(
        "Yes, skipping pays here{}: {} of {} {} {} and {} on no outcome. The most: {}, with {}.",
        as_sized, pays.size(), compared, rules_text(compared), verb(pays.size(), "gains", "gain"),
        verb(pays.size(), "loses", "lose"), rules[pays.front()].variant.name,
        changes(pays.front(), 1));
    if (pays.size() > 1) text += fmt::format(" Also {}.", join_words(names(pays, 1), 4));
    std::vector<std::string> losing = names(trades, 0);
    for (const std::string& name : names(costs, 0)) losing.push_back(name);
    if (!losing.empty())
      text += fmt::format(" Not every rule does: {} {} on some outcome.", join_words(losing, 4),
                          verb(losing.size(), "loses", "lose"));
  } else if (!trades.empty()) {
    verdict.answer = SkipAnswer::kTradeOff;
    rank(trades, true);
    const size_t rule = trades.front();
    text = fmt::format(
        "It depends on what matters more{}: no skip rule gains without losing. {} gains {} but "
        "loses {}.",
        as_sized, rules[rule].variant.name, changes(rule, 1), changes(rule, -1));
    if (trades.size() > 1)
      text += fmt::format(" {} {} likewise.", join_words(names(trades, 1), 4),
                          verb(trades.size() - 1, "trades", "trade"));
  } else if (!costs.empty()) {
    verdict.answer = SkipAnswer::kCosts;
    rank(costs, false);
    text = fmt::format(
        "No, skipping costs here{}: {} of {} {} {} and none gains on any outcome. The most: {}, "
        "with {}.",
        as_sized, costs.size(), compared, rules_text(compared), verb(costs.size(), "loses", "lose"),
        rules[costs.front()].variant.name, changes(costs.front(), -1));
    if (const size_t rest = compared - costs.size(); rest > 0)
      text += rest == 1 ? std::string(" The other one makes no clear difference.")
                        : fmt::format(" The other {} make no clear difference.", rest);
  } else {
    verdict.answer = SkipAnswer::kNoClearDifference;
    // The largest effect seen, so that "no clear difference" is not read as
    // "no effect": it may be one the replications cannot yet tell apart.
    bool identical = true;
    for (const auto& row : diffs)
      for (const Difference& d : row) identical &= d.mean == 0 && d.half_width == 0;
    size_t rule = 0, outcome = 0;
    for (size_t r = 0; r < compared; ++r)
      for (size_t i = 0; i < kCount; ++i)
        if (std::abs(diffs[r][i].relative()) > std::abs(diffs[rule][outcome].relative())) {
          rule = r;
          outcome = i;
        }
    text = identical
               ? fmt::format(
                     "No difference: over {} paired replications every skip rule gave the "
                     "baseline's units/h and order cycle exactly.",
                     result.replications)
               : fmt::format(
                     "No clear difference: over {} paired replications no skip rule's effect on "
                     "units/h or the order cycle (mean, p95) is both sure and at least {:.0f} %. "
                     "The largest seen: {}, {}.",
                     result.replications, 100 * kSmallestChange, rules[rule].variant.name,
                     change_text(diffs[rule][outcome], kOutcomes[outcome].name,
                                 kOutcomes[outcome].unit));
  }
  std::vector<std::string>& notes = verdict.notes;
  notes.push_back(fmt::format(
      "A gain or loss is a paired difference to the baseline of at least {:.0f} % of the "
      "baseline's value whose simultaneous 95 % interval over all {} comparisons (Bonferroni: "
      "each at {:.2f} %) excludes 0. The ± above are those intervals: wider than the table's, "
      "which holds each comparison alone, so a difference the table marks may not count here.",
      100 * kSmallestChange, comparisons, 100 * coverage));
  if (!behind.empty())
    notes.push_back(fmt::format(
        "The site falls behind its demand under {}: those figures are what an under-resourced "
        "site manages, and a difference there can vanish once it is sized. Size it first "
        "(fleetpick size), then compare at the size you would buy.",
        join_words(behind, 4)));
  // Units/h is what is ordered only if no rule moves it (a site at its
  // limit can keep up by the end-of-shift test and still make less).
  bool units_move = false;
  for (const PolicyOutcome& p : rules) {
    const MeanCi& d = p.diff_vs_baseline[kpi_of[0]];
    units_move |= std::abs(d.mean) > d.ci95;
  }
  if (!context.saturation && behind.empty() && !units_move)
    notes.emplace_back(
        "Every policy keeps up with the demand and none moves units/h: the site makes what is "
        "ordered, so here skipping can pay only in the order cycle (orders.saturation: true "
        "measures the most the site can make).");
  const size_t dwell = kpi_index("dwell_mean_s");
  std::optional<std::pair<size_t, Difference>> cut;
  for (size_t r = 0; r < compared; ++r) {
    const Difference d = difference(rules[r], baseline, dwell, coverage);
    if (d.counts() && d.mean < 0 && (!cut || d.mean < cut->second.mean)) cut.emplace(r, d);
  }
  if (cut) {
    const Difference& d = cut->second;
    const int decimals = decimals_for(std::abs(d.mean));
    notes.push_back(fmt::format(
        "Skipping does cut the mean robot dwell, by up to {:.{}f} ± {:.{}f} s ({:.1f} %, {}): "
        "the wait a skip trades for a drive away and back.",
        -d.mean, decimals, d.half_width, decimals, -100 * d.relative(),
        rules[cut->first].variant.name));
  }
  const size_t skips = kpi_index("skips"), visits = kpi_index("visits");
  double most_skips = 0;
  for (const PolicyOutcome& p : rules) most_skips = std::max(most_skips, p.kpis[skips].mean);
  // Shorter maximum dwell: only where skipping has made no difference (it
  // has had nothing to decide); where it costs, shorter costs more.
  if (const double base_visits = baseline.kpis[visits].mean;
      verdict.answer == SkipAnswer::kNoClearDifference && base_visits > 0 &&
      most_skips < 0.01 * base_visits && context.adaptive) {
    notes.push_back(fmt::format(
        "Skips are rare (at most {:.{}f} a run): robots seldom wait past the adaptive limit "
        "(policy.adaptive_max_dwell: true, so policy.max_dwell is not the limit). Whether a "
        "lower one pays: a fleetpick sweep of policy.adaptive.max_dwell with policy.skipping "
        "false and true.",
        most_skips, most_skips >= 10 ? 0 : 1));
  } else if (const double base_visits = baseline.kpis[visits].mean;
             verdict.answer == SkipAnswer::kNoClearDifference && base_visits > 0 &&
             most_skips < 0.01 * base_visits) {
    const double max_dwell_s = to_seconds(context.max_dwell);
    const bool demand_bound = !context.saturation && behind.empty();
    const std::string sweep = fmt::format(
        "fleetpick sweep{}{} --grid policy.skipping=false,true --grid "
        "policy.max_dwell={}s,{}s,{:.0f}s -n 10 --objective {}",
        context.scenario_args.empty() ? "" : " ", context.scenario_args,
        round_to_5(max_dwell_s / 4), round_to_5(max_dwell_s / 2), max_dwell_s,
        demand_bound ? "order_cycle_mean_s:min" : "units_per_hour");
    notes.push_back(
        most_skips == 0
            ? fmt::format("No rule skipped at all: robots never waited past policy.max_dwell "
                          "({:.0f} s). Whether a shorter maximum pays, with skipping off and on: "
                          "the sweep below.",
                          max_dwell_s)
            : fmt::format("Skips are rare (at most {:.{}f} a run, {:.2g} % of visits): robots "
                          "seldom wait past policy.max_dwell ({:.0f} s). Whether a shorter "
                          "maximum pays, with skipping off and on: the sweep below.",
                          most_skips, most_skips >= 10 ? 0 : 1, 100 * most_skips / base_visits,
                          max_dwell_s));
    verdict.command = sweep;
  }
  if (verdict.answer == SkipAnswer::kPays && pays.size() > 1) {
    // The leader and the runner-up on the outcome that ranked them.
    const size_t a = pays[0], b = pays[1];
    size_t i = 0;
    while (i + 1 < kCount && better_by(a, i) == better_by(b, i)) ++i;
    const Difference &da = diffs[a][i], &db = diffs[b][i];
    if (std::abs(da.mean - db.mean) <= da.half_width + db.half_width)
      notes.push_back(fmt::format(
          "Which rule is best is less sure than that skipping pays: {}'s and {}'s intervals on "
          "{} overlap.",
          rules[a].variant.name, rules[b].variant.name, kOutcomes[i].name));
  }
  if (result.replications < 10)
    notes.push_back(fmt::format(
        "With {} replications an answer near the line can turn with the seed: confirm it with "
        "-n 10 or more, or with another seed (--set seed=2).",
        result.replications));
  verdict.text = std::move(text);
  return verdict;
}

}  // namespace fleetpick::sim
