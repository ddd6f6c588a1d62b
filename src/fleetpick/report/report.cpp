#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>

#include "fleetpick/report/report_data.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"

namespace fleetpick::report {
namespace {

using json = nlohmann::ordered_json;

json rect_json(const Rect& r) { return json::array({r.min_x, r.min_y, r.max_x, r.max_y}); }

// YAML (our resolved scenario) to JSON, scalars typed where they look typed.
json yaml_to_json(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Map: {
      json j = json::object();
      for (const auto& kv : node) j[kv.first.Scalar()] = yaml_to_json(kv.second);
      return j;
    }
    case YAML::NodeType::Sequence: {
      json j = json::array();
      for (const auto& item : node) j.push_back(yaml_to_json(item));
      return j;
    }
    case YAML::NodeType::Scalar: {
      const std::string& s = node.Scalar();
      if (s == "true") return true;
      if (s == "false") return false;
      // Integers exactly (a seed is up to 2^63 - 1, past a double's 2^53).
      int64_t i = 0;
      if (const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), i);
          ec == std::errc{} && p == s.data() + s.size())
        return i;
      char* end = nullptr;
      const double d = std::strtod(s.c_str(), &end);
      if (!s.empty() && end == s.c_str() + s.size() && std::isfinite(d)) return d;
      return s;
    }
    default:
      return nullptr;
  }
}

// A grid value as a number: exactly, if its text is an integer.
json numeric_json(const std::string& text, double numeric) {
  if (const auto i = sim::exact_integer(text)) return *i;
  return numeric;
}

json kpi_meta() {
  json meta = json::array();
  for (const auto& d : sim::kpi_definitions()) {
    json m = {{"key", d.key},
              {"label", d.label},
              {"unit", d.unit},
              {"higher_is_better", d.higher_is_better}};
    if (!d.judged) m["judged"] = false;
    meta.push_back(std::move(m));
  }
  return meta;
}

json common(const sim::Scenario& scenario, const sim::SiteModel& site, const char* kind,
            const std::string& title) {
  json j;
  j["schema"] = "fleetpick.report/1";
  j["kind"] = kind;
  j["title"] = title;
  j["generated_by"] = "fleetpick 0.1.0";
  j["scenario"] = yaml_to_json(YAML::Load(sim::scenario_to_yaml(scenario)));
  j["seed"] = scenario.seed;
  j["layout"] = layout_json(site);
  j["kpi_meta"] = kpi_meta();
  return j;
}

}  // namespace

json cdf_points(std::vector<double> values, size_t max_points) {
  json points = json::array();
  if (values.empty()) return points;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  const size_t step = std::max<size_t>(1, n / max_points);
  for (size_t i = step - 1; i < n; i += step) {
    // Last index of a run of equal values, so each point is a true CDF value.
    size_t k = i;
    while (k + 1 < n && values[k + 1] == values[k]) ++k;
    points.push_back(json::array({values[k], static_cast<double>(k + 1) / static_cast<double>(n)}));
    i = k;
  }
  if (points.back()[1].get<double>() < 1.0) points.push_back(json::array({values.back(), 1.0}));
  return points;
}

json layout_json(const sim::SiteModel& site) {
  const Warehouse& w = site.warehouse();
  json layout;
  layout["name"] = w.name;
  layout["bounds"] = {{"min_x", w.bounds.min_x},
                      {"min_y", w.bounds.min_y},
                      {"max_x", w.bounds.max_x},
                      {"max_y", w.bounds.max_y}};
  for (const char* key : {"shelves", "walls", "obstacles"}) layout[key] = json::array();
  for (const auto& r : w.shelves) layout["shelves"].push_back(rect_json(r));
  for (const auto& r : w.walls) layout["walls"].push_back(rect_json(r));
  for (const auto& r : w.obstacles) layout["obstacles"].push_back(rect_json(r));
  layout["aisles"] = json::array();
  for (const auto& a : w.aisles)
    layout["aisles"].push_back({{"number", a.number}, {"corridor", rect_json(a.corridor)}});
  layout["stations"] = json::array();
  for (const auto& st : w.stations) {
    auto pose = w.fiducials.pose(st.fiducial);
    layout["stations"].push_back({{"name", st.name},
                                  {"kind", std::string(to_string(st.kind))},
                                  {"x", pose ? pose->x : 0.0},
                                  {"y", pose ? pose->y : 0.0}});
  }
  layout["fiducials"] = json::array();
  for (const auto& f : w.fiducials.all())
    layout["fiducials"].push_back({{"id", f.id.value}, {"x", f.pose.x}, {"y", f.pose.y}});
  if (w.raster) {
    // Imported SLAM maps have no shelf rectangles: send the routing grid.
    const OccupancyGrid& g = site.grid();
    json runs = json::array();
    bool blocked = false;
    int64_t run = 0;
    for (int row = 0; row < g.height(); ++row)
      for (int col = 0; col < g.width(); ++col) {
        const bool b = !g.is_free(Cell{col, row});
        if (b != blocked) {
          runs.push_back(run);
          run = 0;
          blocked = b;
        }
        ++run;
      }
    runs.push_back(run);
    layout["grid"] = {{"resolution", g.resolution()},
                      {"origin", json::array({g.origin().x, g.origin().y})},
                      {"width", g.width()},
                      {"height", g.height()},
                      {"blocked_runs", runs}};
  }
  return layout;
}

json simulate_report_data(const sim::Scenario& scenario, const sim::SiteModel& site,
                          const sim::SimResult& r) {
  json j = common(scenario, site, "simulate", fmt::format("fleetpick simulate: {}", scenario.name));
  const sim::Kpis kpis = sim::compute_kpis(r);
  const auto& defs = sim::kpi_definitions();
  for (size_t i = 0; i < defs.size(); ++i) j["kpis"][defs[i].key] = kpis.values[i];

  const std::vector<double> dwells = sim::visit_dwells_s(r);
  // Histogram: 10 s bins up to the p99.5 (at least 60 s), the tail in the last bin.
  double top = 60;
  if (!dwells.empty()) {
    std::vector<double> sorted = dwells;
    std::sort(sorted.begin(), sorted.end());
    top = std::max(top, sorted[std::min(sorted.size() - 1, sorted.size() * 995 / 1000)]);
  }
  const double width = std::max(5.0, std::ceil(top / 40.0 / 5.0) * 5.0);
  const size_t nbins = static_cast<size_t>(std::ceil(top / width)) + 1;
  json edges = json::array(), counts = json::array();
  std::vector<int64_t> c(nbins, 0);
  for (double d : dwells) ++c[std::min(nbins - 1, static_cast<size_t>(d / width))];
  for (size_t b = 0; b <= nbins; ++b) edges.push_back(static_cast<double>(b) * width);
  for (auto v : c) counts.push_back(v);
  j["dwell"] = {{"histogram", {{"bin_edges_s", edges}, {"counts", counts}}},
                {"cdf", cdf_points(dwells)}};

  const sim::TimeSeries& ts = r.series;
  json series;
  series["interval_s"] = to_seconds(ts.interval);
  json t = json::array(), units = json::array(), lines = json::array(), orders = json::array(),
       putil = json::array();
  // As summary.json's: "charging" and "out_of_service" only when the run has
  // them, so reports without them stay as they were.
  const std::vector<sim::RobotState> robot_states = sim::listed_robot_states(r);
  std::vector<std::string> names(sim::kRobotStates);
  for (const sim::RobotState s : robot_states)
    names[static_cast<size_t>(s)] = std::string(sim::robot_state_name(s));
  const auto name = [&](sim::RobotState s) -> const std::string& {
    return names[static_cast<size_t>(s)];
  };
  json states = json::object();
  for (const sim::RobotState s : robot_states) states[name(s)] = json::array();
  for (size_t b = 0; b < ts.bins(); ++b) {
    const int64_t start = static_cast<int64_t>(b) * ts.interval.count();
    const double span =
        static_cast<double>(std::min(ts.interval.count(), r.horizon.count() - start));
    t.push_back(static_cast<double>(start) / 1000.0);
    units.push_back(ts.units[b]);
    lines.push_back(ts.lines[b]);
    orders.push_back(ts.orders[b]);
    for (const sim::RobotState s : robot_states)
      states[name(s)].push_back(
          r.robots ? static_cast<double>(ts.robot_state_ms[static_cast<size_t>(s)][b]) /
                         (r.robots * span)
                   : 0.0);
    const double idle =
        static_cast<double>(ts.picker_state_ms[static_cast<size_t>(sim::PickerState::kIdle)][b]);
    putil.push_back(r.pickers ? 1.0 - idle / (r.pickers * span) : 0.0);
  }
  series["t_s"] = t;
  series["units"] = units;
  series["lines"] = lines;
  series["orders"] = orders;
  series["robot_states"] = states;
  series["picker_utilisation"] = putil;
  j["time_series"] = series;

  // The KPIs' window (the whole run without a warm-up), as summary.json.
  const sim::WindowTimes times = sim::window_times(r);
  for (const sim::RobotState s : robot_states)
    j["robot_time"][name(s)] = times.robot_share(static_cast<size_t>(s), r.robots);
  const char* pnames[sim::kPickerStates] = {"walking", "picking", "idle", "station"};
  // "station" only with staffed stations: reports without them stay as they were.
  const int picker_states = r.staff.empty() ? sim::kPickerStates - 1 : sim::kPickerStates;
  for (int s = 0; s < picker_states; ++s)
    j["picker_time"][pnames[s]] = times.picker_share(static_cast<size_t>(s), r.pickers);
  j["picker_time"]["distance_m"] = times.picker_distance_m;

  // From the records' figures (sim/records.h): the same sums, in record
  // order, whether the records were kept or streamed.
  const sim::RunStats stats = sim::run_stats(r);
  json fd = json::array(), skips = json::array();
  for (size_t s = 0; s < stats.by_site().size(); ++s) {
    const sim::RunStats::SiteStats& f = stats.by_site()[s];
    if (f.visits == 0) continue;
    fd.push_back({{"fiducial", site.fiducial(s).value},
                  {"visits", f.visits},
                  {"mean_dwell_s", f.dwell_sum_s / static_cast<double>(f.visits)},
                  {"max_dwell_s", f.dwell_max_s},
                  {"skips", f.skips}});
    if (f.skips > 0)
      skips.push_back({{"fiducial", site.fiducial(s).value},
                       {"x", site.point(s).x},
                       {"y", site.point(s).y},
                       {"count", f.skips}});
  }
  j["fiducial_dwell"] = fd;
  j["skips"] = skips;
  // traffic.model: zones only (a report without it stays as it was): the
  // congestion layer of the map, blocked time per aisle.
  // Over the window, as summary.json's.
  if (const sim::TrafficBooks tb = sim::window_traffic(r); tb.on()) {
    const int64_t blocked = sim::blocked_ms(tb);
    json aisles = json::array();
    const Warehouse& w = site.warehouse();
    for (size_t a = 0; a < tb.aisle_number.size() && a < w.aisles.size(); ++a)
      aisles.push_back({{"number", tb.aisle_number[a]},
                        {"corridor", rect_json(w.aisles[a].corridor)},
                        {"lanes", tb.aisle_lanes[a]},
                        {"capacity", tb.aisle_capacity[a]},
                        {"blocked_s", static_cast<double>(tb.aisle_blocked_ms[a]) / 1000.0},
                        {"blocks", tb.aisle_blocks[a]},
                        {"entries", tb.aisle_entries[a]}});
    j["traffic"] = {{"blocked_total_h", static_cast<double>(blocked) / 3.6e6},
                    {"blocked_mean_per_robot_s",
                     r.robots > 0 ? static_cast<double>(blocked) / 1000.0 / r.robots : 0.0},
                    {"aisles", aisles}};
  }
  return j;
}

json compare_report_data(const sim::Scenario& scenario, const sim::SiteModel& site,
                         const sim::CompareResult& result, const std::string& scenario_args) {
  json j = common(scenario, site, "compare", fmt::format("fleetpick compare: {}", scenario.name));
  j["replications"] = result.replications;
  j["baseline"] = result.policies.empty() ? "" : result.policies[0].variant.name;
  json policies = json::array();
  const auto& defs = sim::kpi_definitions();
  for (const auto& p : result.policies) {
    json pj;
    pj["name"] = p.variant.name;
    pj["description"] = p.variant.description;
    for (size_t k = 0; k < defs.size(); ++k) {
      pj["kpis"][defs[k].key] = {{"mean", p.kpis[k].mean}, {"ci95", p.kpis[k].ci95}};
      pj["diff_vs_baseline"][defs[k].key] = {{"mean", p.diff_vs_baseline[k].mean},
                                             {"ci95", p.diff_vs_baseline[k].ci95}};
    }
    pj["dwell_cdf"] = cdf_points(p.dwell_samples_s, 300);
    policies.push_back(pj);
  }
  j["policies"] = policies;
  const sim::SkipVerdict verdict =
      sim::skip_verdict(result, {scenario.orders.saturation, scenario.policy.max_dwell,
                                 scenario_args, scenario.policy.adaptive.enabled});
  json judgements = json::array();
  for (const auto& v : verdict.judgements)
    judgements.push_back({{"policy", v.policy}, {"gains", v.gains}, {"losses", v.losses}});
  j["skip_verdict"] = {{"answer", sim::to_string(verdict.answer)},
                       {"text", verdict.text},
                       {"notes", verdict.notes},
                       {"command", verdict.command},
                       {"outcomes", verdict.outcomes},
                       {"judgements", judgements}};
  return j;
}

json sweep_report_data(const sim::Scenario& scenario, const sim::SweepResult& result) {
  json j;
  j["schema"] = "fleetpick.report/1";
  j["kind"] = "sweep";
  j["title"] = fmt::format("fleetpick sweep: {}", scenario.name);
  j["generated_by"] = "fleetpick 0.1.0";
  j["scenario"] = yaml_to_json(YAML::Load(sim::scenario_to_yaml(scenario)));
  j["seed"] = scenario.seed;
  j["kpi_meta"] = kpi_meta();
  const auto& defs = sim::kpi_definitions();
  auto number_or_null = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  j["replications"] = result.replications;
  j["objective"] = {{"kpi", defs[result.objective.kpi].key},
                    {"direction", result.objective.maximize ? "max" : "min"}};
  json axes = json::array();
  for (size_t a = 0; a < result.axes.size(); ++a) {
    json values = json::array(), numeric = json::array();
    for (const auto& v : result.axes[a].values) {
      values.push_back(v);
      json num = nullptr;
      for (const auto& p : result.points)
        if (p.values[a] == v && p.numeric[a]) num = numeric_json(v, *p.numeric[a]);
      numeric.push_back(num);
    }
    axes.push_back({{"key", result.axes[a].key}, {"values", values}, {"numeric", numeric}});
  }
  j["axes"] = axes;
  json points = json::array();
  for (size_t i = 0; i < result.points.size(); ++i) {
    json pj;
    pj["index"] = i;
    for (size_t a = 0; a < result.axes.size(); ++a)
      pj["values"][result.axes[a].key] = result.points[i].values[a];
    for (size_t a = 0; a < result.axes.size(); ++a)
      pj["numeric"][result.axes[a].key] =
          result.points[i].numeric[a]
              ? numeric_json(result.points[i].values[a], *result.points[i].numeric[a])
              : json(nullptr);
    const auto& r = result.results[i];
    for (size_t k = 0; k < defs.size(); ++k)
      pj["kpis"][defs[k].key] = {{"mean", number_or_null(r.kpis[k].mean)},
                                 {"ci95", number_or_null(r.kpis[k].ci95)},
                                 {"n", r.replications.size()}};
    points.push_back(pj);
  }
  j["points"] = points;
  json best;
  best["point"] = result.best.point;
  best["runner_up"] = result.best.runner_up ? json(*result.best.runner_up) : json(nullptr);
  best["diff"] = {{"mean", number_or_null(result.best.diff.mean)},
                  {"ci95", number_or_null(result.best.diff.ci95)}};
  best["significant"] = result.best.significant;
  j["best"] = best;
  return j;
}

}  // namespace fleetpick::report
