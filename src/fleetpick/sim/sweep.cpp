#include "fleetpick/sim/sweep.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>

#include "fleetpick/core/csv.h"
#include "fleetpick/core/text.h"
#include "fleetpick/sim/records.h"
#include "fleetpick/sim/scenario_schema.h"
#include "fleetpick/sim/stats.h"

namespace fleetpick::sim {
namespace {

// The point kept up with its demand in every replication (kpi keeps_up).
bool kept_up_in_every_run(const SweepPointResult& point) {
  static const size_t kKeepsUp = kpi_index("keeps_up");
  return point.kpis[kKeepsUp].mean >= 1.0;
}

// The point's replications whose chargers could not give back what the
// fleet drained (kpi charger_load > 1; none without charging).
size_t runs_draining(const SweepPointResult& point) {
  static const size_t kChargerLoad = kpi_index("charger_load");
  return static_cast<size_t>(
      std::count_if(point.replications.begin(), point.replications.end(),
                    [](const Kpis& k) { return k.values[kChargerLoad] > 1.0; }));
}

// The point's replications in which KPI `kpi` had nothing to measure (a
// dwell over no visit: KpiDef::sample); its 0 there is no measurement.
size_t runs_unmeasured(const SweepPointResult& point, size_t kpi) {
  return static_cast<size_t>(std::count_if(point.replications.begin(), point.replications.end(),
                                           [kpi](const Kpis& k) { return !measured(k, kpi); }));
}

// An answer: it kept up with its demand, and kept its fleet charged, in
// every replication.
bool sound(const SweepPointResult& point) {
  return kept_up_in_every_run(point) && runs_draining(point) == 0;
}

// Splits on commas outside brackets, braces and quotes.
std::vector<std::string> split_top_level(std::string_view text) {
  std::vector<std::string> out;
  int depth = 0;
  char quote = 0;
  std::string current;
  for (char c : text) {
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    } else if (c == ',' && depth == 0) {
      out.push_back(trim_blanks(current));
      current.clear();
      continue;
    }
    current += c;
  }
  out.push_back(trim_blanks(current));
  return out;
}

std::optional<double> full_number(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double d = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(d)) return std::nullopt;
  return d;
}

// The canonical value as a number where it has an obvious one: durations in
// seconds, distances in metres, speeds in m/s.
std::optional<double> numeric_value(const KeyDef& def, const std::string& text) {
  if (auto d = full_number(text)) return d;
  if (def.type == "duration") {
    if (auto ms = parse_duration(text)) return to_seconds(*ms);
    return std::nullopt;
  }
  for (std::string_view suffix : {"m/s", "m"}) {
    if (text.size() > suffix.size() && text.ends_with(suffix))
      return full_number(
          trim_blanks(std::string_view(text).substr(0, text.size() - suffix.size())));
  }
  return std::nullopt;
}

}  // namespace

std::optional<int64_t> exact_integer(const std::string& text) {
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc{} || end != text.data() + text.size() || text.empty()) return std::nullopt;
  return v;
}

namespace {

std::string canonical_text(const KeyDef& def, const Scenario& s) {
  YAML::Emitter e;
  e << YAML::Flow << def.write(s);
  return e.c_str();
}

std::string number_text(double v) {
  if (!std::isfinite(v)) return "";
  return fmt::format("{}", v);
}

// A plain decimal ("12", "0.25") as an integer count of 10^-decimals, with
// the unit that follows it ("s", "min", "m/s" or none).
struct Decimal {
  int64_t scaled = 0;
  int decimals = 0;
  std::string unit;
};
std::optional<Decimal> parse_decimal(std::string_view text) {
  Decimal d;
  size_t i = 0;
  bool digits = false, point = false;
  for (; i < text.size(); ++i) {
    const char c = text[i];
    if (c >= '0' && c <= '9') {
      d.scaled = d.scaled * 10 + (c - '0');
      // Far beyond any key's range; and scaled to 6 decimals it still fits
      // in int64 (10^12 x 10^6).
      if (d.scaled > 1'000'000'000'000) return std::nullopt;
      digits = true;
      if (point) ++d.decimals;
    } else if (c == '.' && !point && digits) {
      point = true;
    } else {
      break;
    }
  }
  if (!digits || (point && d.decimals == 0) || d.decimals > 6) return std::nullopt;
  d.unit = std::string(text.substr(i));
  for (const char c : d.unit)
    if (!(std::isalpha(static_cast<unsigned char>(c)) || c == '/')) return std::nullopt;
  return d;
}

int64_t power_of_ten(int n) {
  int64_t p = 1;
  while (n-- > 0) p *= 10;
  return p;
}

// The numbers of "from..to:step" (every step from `from` up to `to`), as
// text with the range's unit; nullopt when the value is not a range at all
// (it must start with a digit or a sign: a path such as ../a.csv is not
// one), an Error when it is a bad one.
constexpr size_t kMaxRangeValues = 1000;
std::optional<Result<std::vector<std::string>>> expand_range(const std::string& spec,
                                                             const std::string& value) {
  const size_t dots = value.find("..");
  const size_t colon = value.rfind(':');
  if (dots == std::string::npos || colon == std::string::npos || colon < dots || dots == 0)
    return std::nullopt;
  const char first = value.front();
  if (!(std::isdigit(static_cast<unsigned char>(first)) || first == '-' || first == '+' ||
        first == '.'))
    return std::nullopt;
  const auto bad = [&](std::string_view why) -> Result<std::vector<std::string>> {
    return Error{
        fmt::format("--grid {}: range '{}': {}; expected from..to:step, e.g. 10..40:5 "
                    "or 30s..120s:15s",
                    spec, value, why)};
  };
  const std::string_view parts[] = {std::string_view(value).substr(0, dots),
                                    std::string_view(value).substr(dots + 2, colon - dots - 2),
                                    std::string_view(value).substr(colon + 1)};
  std::optional<Decimal> from, to, step;
  std::optional<Decimal>* decimals_of[] = {&from, &to, &step};
  for (size_t i = 0; i < 3; ++i) {
    *decimals_of[i] = parse_decimal(parts[i]);
    if (!*decimals_of[i])
      return bad(fmt::format(
          "'{}' is not a plain number (no sign, digits on both sides of a point, at most 6 "
          "decimals, below 10^12) with an optional unit",
          parts[i]));
  }
  if (from->unit != to->unit || from->unit != step->unit)
    return bad(
        fmt::format("the units differ ('{}', '{}', '{}')", from->unit, to->unit, step->unit));
  const int decimals = std::max({from->decimals, to->decimals, step->decimals});
  const auto scale = [&](const Decimal& d) {
    return d.scaled * power_of_ten(decimals - d.decimals);
  };
  const int64_t a = scale(*from), b = scale(*to), s = scale(*step);
  if (s <= 0) return bad("the step is 0");
  if (b < a) return bad("it ends below its start");
  if (static_cast<uint64_t>((b - a) / s) + 1 > kMaxRangeValues)
    return bad(fmt::format("it has more than {} values", kMaxRangeValues));
  std::vector<std::string> values;
  const int64_t unit = power_of_ten(decimals);
  for (int64_t v = a; v <= b; v += s) {
    std::string text = fmt::format("{}", v / unit);
    if (decimals > 0 && v % unit != 0) {
      std::string fraction = fmt::format("{:0{}}", v % unit, decimals);
      while (fraction.back() == '0') fraction.pop_back();
      text += "." + fraction;
    }
    values.push_back(text + from->unit);
  }
  return values;
}

}  // namespace

Result<GridAxis> parse_grid(const std::string& spec) {
  const size_t eq = spec.find('=');
  if (eq == std::string::npos)
    return Error{fmt::format(
        "--grid {}: expected key=v1,v2,... (e.g. --grid pickers.count=10,20,30)", spec)};
  GridAxis axis;
  axis.key = trim_blanks(std::string_view(spec).substr(0, eq));
  if (axis.key.empty())
    return Error{fmt::format("--grid {}: expected a scenario key before '='", spec)};
  if (find_scenario_key(axis.key) == nullptr)
    return Error{fmt::format("--grid {}: unknown scenario key '{}' (`fleetpick keys` lists them)",
                             spec, axis.key)};
  for (std::string& value : split_top_level(std::string_view(spec).substr(eq + 1))) {
    auto range = expand_range(spec, value);
    if (!range) {
      axis.values.push_back(std::move(value));
      continue;
    }
    if (!*range) return range->error();
    for (std::string& v : range->value()) axis.values.push_back(std::move(v));
  }
  std::set<std::string> seen;
  for (size_t i = 0; i < axis.values.size(); ++i) {
    if (axis.values[i].empty())
      return Error{fmt::format("--grid {}: value {} is empty, expected a value for {}", spec, i + 1,
                               axis.key)};
    if (!seen.insert(axis.values[i]).second)
      return Error{fmt::format("--grid {}: value '{}' is given twice", spec, axis.values[i])};
  }
  return axis;
}

bool is_layout_key(const std::string& key) { return key.starts_with("layout."); }

Result<std::vector<SweepPoint>> expand_grid(const std::string& scenario_file,
                                            const std::vector<std::string>& sets,
                                            const std::vector<GridAxis>& axes) {
  if (axes.empty()) return Error{"--grid: expected at least one --grid key=v1,v2,..."};
  std::set<std::string> keys;
  std::vector<const KeyDef*> defs;
  size_t total = 1;
  for (const auto& axis : axes) {
    if (!keys.insert(axis.key).second)
      return Error{fmt::format(
          "--grid {}: the key is swept twice; give all its values in one --grid", axis.key)};
    const KeyDef* def = find_scenario_key(axis.key);
    if (def == nullptr) return Error{fmt::format("--grid {}: unknown scenario key", axis.key)};
    for (const auto& set : sets)
      if (set.substr(0, set.find('=')) == axis.key)
        return Error{fmt::format(
            "--grid {}: also given as --set {}; the grid sets the key at every point, so drop "
            "the --set",
            axis.key, set)};
    if (axis.values.empty())
      return Error{fmt::format("--grid {}: expected at least one value", axis.key)};
    defs.push_back(def);
    total *= axis.values.size();
    if (total > 100'000) return Error{"--grid: more than 100000 points; sweep fewer values"};
  }
  // Each value alone first, so that a bad value is reported as such rather
  // than as whichever combination happens to come first.
  for (size_t a = 0; a < axes.size(); ++a) {
    for (const auto& v : axes[a].values) {
      std::vector<std::string> all = sets;
      all.push_back(axes[a].key + "=" + v);
      auto s = resolve_scenario(scenario_file, all);
      if (!s)
        return Error{fmt::format("--grid {}: value '{}': {}", axes[a].key, v, s.error().message)};
    }
  }
  std::vector<SweepPoint> points;
  points.reserve(total);
  std::vector<size_t> index(axes.size(), 0);
  for (size_t p = 0; p < total; ++p) {
    std::vector<std::string> all = sets;
    std::string where;
    for (size_t a = 0; a < axes.size(); ++a) {
      const std::string assignment = axes[a].key + "=" + axes[a].values[index[a]];
      all.push_back(assignment);
      where += (a ? ", " : "") + assignment;
    }
    auto s = resolve_scenario(scenario_file, all);
    if (!s) return Error{fmt::format("--grid point {}: {}", where, s.error().message)};
    SweepPoint point;
    point.scenario = std::move(s).value();
    for (size_t a = 0; a < axes.size(); ++a) {
      point.values.push_back(canonical_text(*defs[a], point.scenario));
      point.numeric.push_back(numeric_value(*defs[a], point.values.back()));
    }
    points.push_back(std::move(point));
    for (size_t a = axes.size(); a-- > 0;) {
      if (++index[a] < axes[a].values.size()) break;
      index[a] = 0;
    }
  }
  return points;
}

std::string kpi_key_list() {
  std::string out;
  for (const auto& d : kpi_definitions()) out += (out.empty() ? "" : ", ") + d.key;
  return out;
}

Result<Objective> parse_objective(const std::string& text) {
  std::string key = text;
  std::optional<bool> maximize;
  if (const size_t colon = text.rfind(':'); colon != std::string::npos) {
    key = text.substr(0, colon);
    const std::string dir = text.substr(colon + 1);
    if (dir == "max") {
      maximize = true;
    } else if (dir == "min") {
      maximize = false;
    } else {
      return Error{fmt::format(
          "--objective {}: expected KPI, KPI:max or KPI:min, got direction '{}'", text, dir)};
    }
  }
  const auto& defs = kpi_definitions();
  for (size_t i = 0; i < defs.size(); ++i) {
    if (defs[i].key == key) return Objective{i, maximize.value_or(defs[i].higher_is_better)};
  }
  return Error{fmt::format("--objective {}: unknown KPI '{}' (expected one of {})", text, key,
                           kpi_key_list())};
}

Result<std::vector<std::vector<Kpis>>> run_replications(const std::vector<Scenario>& scenarios,
                                                        const SiteModel& site,
                                                        const std::vector<uint32_t>& replications,
                                                        int threads,
                                                        const SweepProgressFn& progress) {
  const size_t nr = replications.size();
  const size_t jobs = scenarios.size() * nr;
  std::vector<std::optional<Result<Kpis>>> results(jobs);
  run_jobs(
      jobs, threads,
      [&](size_t j) {
        Scenario s = scenarios[j / nr];
        s.output.event_log = false;
        DiscardRecords records;  // the KPIs come from RunStats
        auto r = simulate(s, site, replications[j % nr], {}, &records);
        results[j] = r ? Result<Kpis>(compute_kpis(*r)) : Result<Kpis>(r.error());
      },
      progress);
  std::vector<std::vector<Kpis>> out(scenarios.size());
  for (size_t j = 0; j < jobs; ++j) {
    auto& r = *results[j];
    if (!r)
      return Error{fmt::format("replication {}: {}", replications[j % nr], r.error().message)};
    out[j / nr].push_back(std::move(r).value());
  }
  return out;
}

BestPoint best_point(const std::vector<SweepPointResult>& results, const Objective& objective) {
  std::vector<size_t> order(results.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto value = [&](size_t i) {
    const double m = results[i].kpis[objective.kpi].mean;
    return std::isfinite(m) ? (objective.maximize ? m : -m) : -HUGE_VAL;
  };
  // A point that falls behind its demand in some replication is no answer:
  // its rates are what it manages, and a backlog's cycle times are cut by
  // the shift's end. Nor is one whose chargers cannot keep its fleet
  // charged: its rates last only while the batteries do. Nor is one whose
  // objective had nothing to measure in some replication (no visit, no
  // order packed: a 0 that would beat every real dwell or cycle time).
  // Sound points come first.
  auto kept_up = [&](size_t i) {
    return sound(results[i]) && runs_unmeasured(results[i], objective.kpi) == 0;
  };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (kept_up(a) != kept_up(b)) return kept_up(a);
    return value(a) > value(b);
  });
  BestPoint best;
  best.point = order.front();
  if (order.size() < 2) return best;
  best.runner_up = order[1];
  const auto& a = results[best.point].replications;
  const auto& b = results[order[1]].replications;
  std::vector<double> diffs;
  for (size_t r = 0; r < std::min(a.size(), b.size()); ++r)
    diffs.push_back(a[r].values[objective.kpi] - b[r].values[objective.kpi]);
  best.diff = mean_ci(diffs);
  best.significant = diffs.size() >= 2 && std::abs(best.diff.mean) > best.diff.ci95;
  return best;
}

Result<SweepResult> run_sweep(std::vector<GridAxis> axes, std::vector<SweepPoint> points,
                              int replications, int threads, Objective objective,
                              const SweepProgressFn& progress) {
  SweepResult out;
  out.replications = replications;
  out.objective = objective;
  // Canonical values, in the order they were given.
  for (size_t a = 0; a < axes.size(); ++a) {
    std::vector<std::string> values;
    for (const auto& p : points)
      if (std::find(values.begin(), values.end(), p.values[a]) == values.end())
        values.push_back(p.values[a]);
    axes[a].values = values;
  }
  // Points grouped by their layout values: one site per group.
  std::map<std::string, std::vector<size_t>> groups;
  std::vector<std::string> group_order;
  for (size_t i = 0; i < points.size(); ++i) {
    std::string signature;
    for (size_t a = 0; a < axes.size(); ++a)
      if (is_layout_key(axes[a].key)) signature += axes[a].key + "=" + points[i].values[a] + "\n";
    if (!groups.contains(signature)) group_order.push_back(signature);
    groups[signature].push_back(i);
  }
  std::vector<uint32_t> reps;
  for (int r = 0; r < replications; ++r) reps.push_back(static_cast<uint32_t>(r));
  out.results.resize(points.size());
  const size_t total = points.size() * reps.size();
  size_t done_before = 0;
  for (const auto& signature : group_order) {
    const auto& members = groups[signature];
    auto site = SiteModel::build(points[members.front()].scenario, threads);
    if (!site)
      return Error{fmt::format("{}{}", signature.empty() ? "" : "layout " + signature,
                               site.error().message)};
    ++out.site_builds;
    std::vector<Scenario> scenarios;
    for (size_t i : members) scenarios.push_back(points[i].scenario);
    auto kpis = run_replications(scenarios, **site, reps, threads, [&](size_t done, size_t) {
      if (progress) progress(done_before + done, total);
    });
    if (!kpis)
      return Error{fmt::format("sweep point {}: {}", members.front() + 1, kpis.error().message)};
    for (size_t m = 0; m < members.size(); ++m)
      out.results[members[m]].replications = std::move((*kpis)[m]);
    done_before += members.size() * reps.size();
  }
  const size_t nk = kpi_definitions().size();
  for (auto& res : out.results) {
    for (size_t k = 0; k < nk; ++k) {
      std::vector<double> values;
      for (const auto& r : res.replications) values.push_back(r.values[k]);
      res.kpis.push_back(mean_ci(values));
    }
  }
  out.best = best_point(out.results, objective);
  out.axes = std::move(axes);
  out.points = std::move(points);
  return out;
}

std::string sweep_csv(const SweepResult& result) {
  const auto& defs = kpi_definitions();
  std::string out;
  for (const auto& axis : result.axes) out += csv_escape(axis.key) + ",";
  out += "replication";
  for (const auto& d : defs) {
    out += ',';
    out += csv_escape(d.key);
  }
  out += "\n";
  for (size_t p = 0; p < result.points.size(); ++p) {
    const auto& point = result.points[p];
    for (size_t r = 0; r < result.results[p].replications.size(); ++r) {
      for (size_t a = 0; a < point.values.size(); ++a) {
        if (exact_integer(point.values[a]))
          out += point.values[a];
        else if (point.numeric[a])
          out += number_text(*point.numeric[a]);
        else
          out += csv_escape(point.values[a]);
        out += ',';
      }
      out += std::to_string(r);
      for (double v : result.results[p].replications[r].values) {
        out += ',';
        out += number_text(v);
      }
      out += "\n";
    }
  }
  return out;
}

std::string sweep_table(const SweepResult& result) {
  const auto& def = kpi_definitions()[result.objective.kpi];
  std::string out =
      fmt::format("{} points x {} replications (common random numbers); objective: {} ({})\n\n",
                  result.points.size(), result.replications, def.key,
                  result.objective.maximize ? "max" : "min");
  size_t width = 5;
  std::vector<std::string> labels;
  for (const auto& p : result.points) {
    std::string label;
    for (size_t a = 0; a < result.axes.size(); ++a)
      label += (a ? " " : "") + result.axes[a].key + "=" + p.values[a];
    width = std::max(width, label.size());
    labels.push_back(label);
  }
  out += fmt::format("  {:<{}}  {:>24}\n", "point", width,
                     def.key + (result.replications >= 2 ? " (mean ± 95% CI)" : " (one run)"));
  const size_t keeps_up = kpi_index("keeps_up");  // its mean: the share of runs kept up
  size_t behind = 0, draining = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    const MeanCi& m = result.results[i].kpis[result.objective.kpi];
    std::string note;
    if (!kept_up_in_every_run(result.results[i])) {
      const double kept = result.results[i].kpis[keeps_up].mean;
      ++behind;
      note = fmt::format("  falls behind its demand in {:.0f} % of runs", 100 * (1 - kept));
    }
    if (const size_t n = runs_draining(result.results[i]); n > 0) {
      ++draining;
      note += fmt::format("  its chargers cannot keep the fleet charged in {:.0f} % of runs",
                          100.0 * static_cast<double>(n) /
                              static_cast<double>(result.results[i].replications.size()));
    }
    if (const size_t n = runs_unmeasured(result.results[i], result.objective.kpi); n > 0)
      note += fmt::format("  nothing to measure ({} 0) in {:.0f} % of runs", def.sample,
                          100.0 * static_cast<double>(n) /
                              static_cast<double>(result.results[i].replications.size()));
    out +=
        fmt::format("{} {:<{}}  {:>24}{}\n", i == result.best.point ? "*" : " ", labels[i], width,
                    result.replications >= 2 ? fmt::format("{:.6g} ± {:.3g}", m.mean, m.ci95)
                                             : fmt::format("{:.6g}", m.mean),
                    note);
  }
  const bool none_sound = std::none_of(result.results.begin(), result.results.end(),
                                       [](const SweepPointResult& p) { return sound(p); });
  if (behind > 0)
    out += fmt::format(
        "\n{} of {} points fall behind their demand (more orders wait for a robot at the end than "
        "the fleet carries at once); the best is chosen among those that keep up{}.\n",
        behind, labels.size(), behind == labels.size() ? ", and none does" : "");
  if (draining > 0)
    out += fmt::format(
        "\n{} of {} points drain their batteries faster than their chargers give back (kpi "
        "charger_load > 1); the best is chosen among those that keep their fleet charged{}.\n",
        draining, labels.size(), draining == labels.size() ? ", and none does" : "");
  if (none_sound && behind < labels.size() && draining < labels.size())
    out +=
        "No point both keeps up and keeps its fleet charged: the best is the best of them all.\n";
  out += fmt::format("\nbest: {}", labels[result.best.point]);
  if (result.best.runner_up && result.replications < 2) {
    out +=
        fmt::format("\n  vs runner-up {}: difference {:+.4g} (one run: no test of significance)\n",
                    labels[*result.best.runner_up], result.best.diff.mean);
  } else if (result.best.runner_up) {
    const SweepPointResult& runner_up = result.results[*result.best.runner_up];
    const char* runner_up_note =
        !kept_up_in_every_run(runner_up) ? "; the runner-up falls behind its demand"
        : runs_draining(runner_up) > 0 ? "; the runner-up's chargers cannot keep its fleet charged"
                                       : "";
    out += fmt::format("\n  vs runner-up {}: paired difference {:+.4g} ± {:.3g} ({}){}\n",
                       labels[*result.best.runner_up], result.best.diff.mean, result.best.diff.ci95,
                       result.best.significant ? "significant at 95 %" : "not significant at 95 %",
                       runner_up_note);
  } else {
    out += " (the only point)\n";
  }
  return out;
}

}  // namespace fleetpick::sim
