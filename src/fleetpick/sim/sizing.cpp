#include "fleetpick/sim/sizing.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <limits>
#include <map>

#include "fleetpick/core/text.h"
#include "fleetpick/sim/stats.h"
#include "fleetpick/sim/sweep.h"

namespace fleetpick::sim {
namespace {

std::optional<double> parse_number(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double d = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(d)) return std::nullopt;
  return d;
}

std::optional<int> parse_int(std::string_view s) {
  int v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

// A value known to exceed `limit`, with enough decimals (2 at least) that
// it reads as exceeding it: a charger load of 1.004 is "1.004", not "1.00".
std::string above(double value, double limit) {
  for (int decimals = 2; decimals < 12; ++decimals) {
    std::string text = fmt::format("{:.{}f}", value, decimals);
    if (std::strtod(text.c_str(), nullptr) > limit) return text;
  }
  return fmt::format("{}", value);
}

double mix_cost(const Costs& c, int robots, int pickers) {
  return robots * c.robot_hour + pickers * c.picker_hour;
}

}  // namespace

Result<Target> parse_target(const std::string& text) {
  Target t;
  t.text = text;
  size_t op = text.find(">=");
  if (op != std::string::npos) {
    t.at_least = true;
  } else if ((op = text.find("<=")) != std::string::npos) {
    t.at_least = false;
  } else {
    return Error{fmt::format(
        "--target {}: expected KPI>=value or KPI<=value (e.g. units_per_hour>=3000)", text)};
  }
  // "units_per_hour >= 3000" (spaces around the operator) reads as written.
  const std::string key = trim_blanks(std::string_view(text).substr(0, op));
  const std::string value = trim_blanks(std::string_view(text).substr(op + 2));
  const auto& defs = kpi_definitions();
  bool found = false;
  for (size_t i = 0; i < defs.size(); ++i) {
    if (defs[i].key == key) {
      t.kpi = i;
      found = true;
    }
  }
  if (!found)
    return Error{fmt::format("--target {}: unknown KPI '{}' (expected one of {})", text, key,
                             kpi_key_list())};
  const KpiDef& def = defs[t.kpi];
  if (def.unit == "s") {
    auto d = parse_duration(value);
    if (!d)
      return Error{fmt::format(
          "--target {}: {} is a time: expected a duration such as 10min, 90s or 600, got '{}'",
          text, key, value)};
    t.threshold = to_seconds(*d);
  } else if (def.unit == "share") {
    // A share reads as 0.8 or as 80%; 80 alone is a share of 80, which no
    // utilisation reaches, so it is refused rather than never met.
    const bool percent = value.ends_with('%');
    auto n = parse_number(percent ? trim_blanks(std::string_view(value).substr(0, value.size() - 1))
                                  : value);
    const double limit = key == "charger_load" ? std::numeric_limits<double>::max() : 1.0;
    if (n && percent) *n /= 100;
    if (!n || *n < 0 || *n > limit)
      return Error{fmt::format(
          "--target {}: {} is a share: expected {} (or a percentage such as 80%), got '{}'", text,
          key, limit == 1.0 ? "a number in 0..1" : "a number >= 0", value)};
    t.threshold = *n;
  } else {
    auto n = parse_number(value);
    if (!n || *n < 0)
      return Error{
          fmt::format("--target {}: expected a number >= 0 in {} after the operator, got '{}'",
                      text, def.unit.empty() ? "the KPI's unit" : def.unit, value)};
    t.threshold = *n;
  }
  return t;
}

Status parse_cost(const std::string& text, Costs& costs) {
  const size_t eq = text.find('=');
  const std::string key = eq == std::string::npos ? text : text.substr(0, eq);
  double* field = key == "robot_hour"     ? &costs.robot_hour
                  : key == "picker_hour"  ? &costs.picker_hour
                  : key == "charger_hour" ? &costs.charger_hour
                                          : nullptr;
  if (eq == std::string::npos || field == nullptr)
    return Error{fmt::format(
        "--cost {}: expected robot_hour=COST, picker_hour=COST or charger_hour=COST", text)};
  auto v = parse_number(text.substr(eq + 1));
  if (!v || *v < 0)
    return Error{fmt::format("--cost {}: expected a cost per hour >= 0, got '{}'", text,
                             text.substr(eq + 1))};
  *field = *v;
  return {};
}

Result<CountRange> parse_count_range(const std::string& text, const std::string& flag,
                                     int min_value) {
  const size_t dots = text.find("..");
  std::optional<int> lo, hi;
  if (dots == std::string::npos) {
    lo = hi = parse_int(text);
  } else {
    lo = parse_int(std::string_view(text).substr(0, dots));
    hi = parse_int(std::string_view(text).substr(dots + 2));
  }
  if (!lo || !hi || *lo < min_value || *hi < *lo || *hi > 100'000)
    return Error{fmt::format("{} {}: expected lo..hi with {} <= lo <= hi <= 100000 (e.g. 10..80)",
                             flag, text, min_value)};
  return CountRange{*lo, *hi};
}

std::vector<TargetCheck> check_targets(const std::vector<Target>& targets,
                                       const std::vector<Kpis>& replications) {
  std::vector<TargetCheck> checks;
  for (const auto& t : targets) {
    std::vector<double> values;
    TargetCheck c;
    for (const auto& r : replications) {
      values.push_back(r.values[t.kpi]);
      c.runs_unmeasured += measured(r, t.kpi) ? 0 : 1;
    }
    const SampleStats s = sample_stats(values);
    c.value = mean_ci(values);
    const double margin = t95(s.n > 0 ? s.n - 1 : 0) * s.standard_error();
    c.bound = t.at_least ? s.mean - margin : s.mean + margin;
    c.pass = c.runs_unmeasured == 0 && std::isfinite(c.bound) &&
             (t.at_least ? c.bound >= t.threshold : c.bound <= t.threshold);
    checks.push_back(c);
  }
  return checks;
}

Result<SizingResult> size_fleet(const Scenario& scenario, const SiteModel& site,
                                const SizingRequest& request, const SizingStepFn& on_step) {
  SizingResult out;
  std::vector<uint32_t> reps, fresh;
  for (int r = 0; r < request.replications; ++r) {
    reps.push_back(static_cast<uint32_t>(r));
    fresh.push_back(static_cast<uint32_t>(request.replications + r));
  }
  std::map<std::pair<int, int>, MixEvaluation> cache;
  auto run_mix = [&](int robots, int pickers,
                     const std::vector<uint32_t>& indices) -> Result<MixEvaluation> {
    Scenario s = scenario;
    s.robots.count = robots;
    s.pickers.count = pickers;
    if (auto st = validate_scenario(s); !st)
      return Error{fmt::format("robots {}, pickers {}: {}", robots, pickers, st.error().message)};
    auto kpis = run_replications({s}, site, indices, request.threads);
    if (!kpis)
      return Error{fmt::format("robots {}, pickers {}: {}", robots, pickers, kpis.error().message)};
    out.runs += indices.size();
    MixEvaluation m;
    m.robots = robots;
    m.pickers = pickers;
    m.cost_per_hour = mix_cost(request.costs, robots, pickers);
    m.checks = check_targets(request.targets, (*kpis)[0]);
    static const size_t kKeepsUp = kpi_index("keeps_up");
    static const size_t kChargerLoad = kpi_index("charger_load");
    for (const Kpis& k : (*kpis)[0]) {
      m.runs_behind += k.values[kKeepsUp] < 1.0 ? 1 : 0;
      m.runs_draining += k.values[kChargerLoad] > 1.0 ? 1 : 0;
      m.charger_load_max = std::max(m.charger_load_max, k.values[kChargerLoad]);
    }
    m.runs = static_cast<int>((*kpis)[0].size());
    m.meets_rest = m.runs_behind == 0 || request.allow_falling_behind;
    m.pass = m.runs_draining == 0 || request.allow_draining_batteries;
    // A target on the charger load grows worse with the robots, as the
    // draining does: it decides the pass, not the searches' steps.
    for (size_t i = 0; i < m.checks.size(); ++i) {
      bool& part = request.targets[i].kpi == kChargerLoad ? m.pass : m.meets_rest;
      part = part && m.checks[i].pass;
    }
    m.pass = m.pass && m.meets_rest;
    return m;
  };
  // Whether the mix meets the rest: what the searches below step on.
  auto evaluate = [&](int robots, int pickers) -> Result<bool> {
    if (auto it = cache.find({robots, pickers}); it != cache.end()) return it->second.meets_rest;
    auto m = run_mix(robots, pickers, reps);
    if (!m) return m.error();
    cache.emplace(std::make_pair(robots, pickers), *m);
    out.steps.push_back(*m);
    if (on_step) on_step(*m);
    return m->meets_rest;
  };

  const CountRange R = request.robots, P = request.pickers;
  // The fewest pickers that can pass at all (with the most robots): below
  // it no robot count helps, so the walk starts there.
  auto top = evaluate(R.hi, P.hi);
  if (!top) return top.error();
  if (!*top) return out;
  int p_lo = P.lo, p_hi = P.hi;
  while (p_lo < p_hi) {
    const int mid = p_lo + (p_hi - p_lo) / 2;
    auto ok = evaluate(R.hi, mid);
    if (!ok) return ok.error();
    if (*ok) {
      p_hi = mid;
    } else {
      p_lo = mid + 1;
    }
  }
  double best_cost = std::numeric_limits<double>::infinity();
  int robot_cap = R.hi;  // more pickers never need more robots
  for (int p = p_hi; p <= P.hi; ++p) {
    if (mix_cost(request.costs, R.lo, p) >= best_cost) break;
    int hi = robot_cap;
    // Cost pruning: only robot counts that would beat the best so far.
    while (hi >= R.lo && mix_cost(request.costs, hi, p) >= best_cost) --hi;
    if (hi < R.lo) break;
    auto ok = evaluate(hi, p);
    if (!ok) return ok.error();
    if (!*ok) continue;
    int lo = R.lo;
    while (lo < hi) {
      const int mid = lo + (hi - lo) / 2;
      auto pass = evaluate(mid, p);
      if (!pass) return pass.error();
      if (*pass) {
        hi = mid;
      } else {
        lo = mid + 1;
      }
    }
    robot_cap = hi;
    const MixEvaluation& m = cache.at({hi, p});
    if (m.pass && m.cost_per_hour < best_cost) {
      best_cost = m.cost_per_hour;
      out.best = m;
    }
  }
  if (out.best) {
    auto confirm = run_mix(out.best->robots, out.best->pickers, fresh);
    if (!confirm) return confirm.error();
    out.confirmation = *confirm;
  }
  return out;
}

Status check_charger_sizing(const Scenario& scenario) {
  if (!scenario.charging.enabled)
    return Error{
        "--chargers: expected charging.enabled: true (without charging the chargers do "
        "nothing to size)"};
  if (scenario.layout.source != LayoutSource::kGenerate)
    return Error{
        "--chargers: expected a generated layout (layout.generate): the chargers of a "
        "layout file or map are the file's"};
  return {};
}

Result<ChargerSizingResult> size_fleet_and_chargers(const Scenario& scenario,
                                                    const SizingRequest& request,
                                                    CountRange chargers, int build_threads,
                                                    const ChargerStepFn& on_step) {
  if (Status st = check_charger_sizing(scenario); !st) return st.error();
  ChargerSizingResult out;
  const double cheapest_mix = mix_cost(request.costs, request.robots.lo, request.pickers.lo);
  double best_total = std::numeric_limits<double>::infinity();
  for (int c = chargers.lo; c <= chargers.hi; ++c) {
    const double chargers_cost = c * request.costs.charger_hour;
    if (chargers_cost + cheapest_mix >= best_total) {
      out.stopped = fmt::format(
          "chargers {}..{} not searched: {} x {:.6g}/h + the cheapest mix in range ({:.6g}/h) "
          "cost at least the best, {:.6g}/h",
          c, chargers.hi, c, request.costs.charger_hour, cheapest_mix, best_total);
      break;
    }
    Scenario s = scenario;
    s.layout.generate.chargers = c;
    auto site = SiteModel::build(s, build_threads);
    if (!site) {
      // More chargers than the layout holds: what was found stands.
      if (c == chargers.lo) return Error{fmt::format("chargers {}: {}", c, site.error().message)};
      out.stopped = fmt::format("chargers {}..{} not searched: the layout does not take {}: {}", c,
                                chargers.hi, c, site.error().message);
      break;
    }
    auto sized = size_fleet(s, **site, request, [&](const MixEvaluation& m) {
      if (on_step) on_step(c, m);
    });
    if (!sized) return Error{fmt::format("chargers {}: {}", c, sized.error().message)};
    ChargerCount count;
    count.chargers = c;
    out.runs += sized->runs;
    if (sized->best) {
      count.total_cost_per_hour = sized->best->cost_per_hour + chargers_cost;
      if (*count.total_cost_per_hour < best_total) {
        best_total = *count.total_cost_per_hour;
        out.best = out.counts.size();
      }
    }
    count.result = std::move(sized).value();
    out.counts.push_back(std::move(count));
  }
  return out;
}

std::string demand_cap_hint(const std::vector<MixEvaluation>& steps,
                            const std::vector<Target>& targets) {
  const auto& defs = kpi_definitions();
  for (const MixEvaluation& m : steps) {
    if (m.runs_behind > 0 || m.runs == 0) continue;
    for (size_t i = 0; i < targets.size() && i < m.checks.size(); ++i) {
      const std::string& key = defs[targets[i].kpi].key;
      const bool rate =
          key == "units_per_hour" || key == "lines_per_hour" || key == "orders_per_hour";
      if (!rate || !targets[i].at_least || m.checks[i].pass) continue;
      return fmt::format(
          "; robots {}, pickers {} keep up with the demand in every run and make {} {:.5g}, "
          "below the target {:.5g}: a site that keeps up makes what is ordered, so no fleet "
          "reaches more. Raise orders.rate_per_hour (or size under orders.saturation: true) to "
          "size for a higher rate",
          m.robots, m.pickers, key, m.checks[i].value.mean, targets[i].threshold);
    }
  }
  return "";
}

std::string format_mix(const MixEvaluation& mix, const std::vector<Target>& targets) {
  const auto& defs = kpi_definitions();
  std::string out = fmt::format("robots {:>4}, pickers {:>4}:", mix.robots, mix.pickers);
  for (size_t i = 0; i < targets.size() && i < mix.checks.size(); ++i) {
    const auto& c = mix.checks[i];
    const KpiDef& def = defs[targets[i].kpi];
    if (c.runs_unmeasured > 0) {
      out += fmt::format("  {}: nothing to measure ({} 0) in {} runs (target {} {:.5g}: FAIL)",
                         def.key, def.sample, c.runs_unmeasured,
                         targets[i].at_least ? ">=" : "<=", targets[i].threshold);
      continue;
    }
    out += fmt::format("  {} {:.5g} ± {:.3g} (target {} {:.5g}, one-sided 95% bound {:.5g}: {})",
                       def.key, c.value.mean, c.value.ci95,
                       targets[i].at_least ? ">=" : "<=", targets[i].threshold, c.bound,
                       c.pass ? "pass" : "FAIL");
  }
  if (mix.runs_behind > 0)
    out += fmt::format("  falls behind its demand in {} of {} runs", mix.runs_behind, mix.runs);
  if (mix.runs_draining > 0)
    out += fmt::format(
        "  its chargers cannot keep the fleet charged in {} of {} runs (charger load up to {})",
        mix.runs_draining, mix.runs, above(mix.charger_load_max, 1.0));
  out += fmt::format("  cost {:.6g}/h  {}", mix.cost_per_hour, mix.pass ? "PASS" : "FAIL");
  return out;
}

}  // namespace fleetpick::sim
