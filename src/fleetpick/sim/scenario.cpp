#include "fleetpick/sim/scenario.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <functional>
#include <set>

#include "fleetpick/core/csv.h"

namespace fleetpick::sim {
namespace {

// ---------------------------------------------------------------- units ----

Result<double> parse_number(std::string_view text) {
  double value = 0;
  while (!text.empty() && text.front() == ' ') text.remove_prefix(1);
  while (!text.empty() && text.back() == ' ') text.remove_suffix(1);
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc{} || ptr != text.data() + text.size() || !std::isfinite(value))
    return Error{fmt::format("expected a number, got '{}'", text)};
  return value;
}

// Splits "12.5min" into (12.5, "min").
std::pair<std::string, std::string> split_unit(const std::string& text) {
  size_t i = 0;
  while (i < text.size() && (std::isdigit(static_cast<unsigned char>(text[i])) || text[i] == '.' ||
                             text[i] == '-' || text[i] == '+' || text[i] == 'e' || text[i] == 'E')) {
    // 'e' only as an exponent: followed by a digit or sign.
    if ((text[i] == 'e' || text[i] == 'E') &&
        !(i + 1 < text.size() && (std::isdigit(static_cast<unsigned char>(text[i + 1])) ||
                                  text[i + 1] == '-' || text[i + 1] == '+')))
      break;
    ++i;
  }
  std::string unit = text.substr(i);
  while (!unit.empty() && unit.front() == ' ') unit.erase(unit.begin());
  return {text.substr(0, i), unit};
}

}  // namespace

Result<Millis> parse_duration(const std::string& text) {
  auto [number, unit] = split_unit(text);
  auto value = parse_number(number);
  if (!value) return Error{fmt::format("expected a duration like 90s, 1.5min, 8h or 250ms, got '{}'", text)};
  double seconds = *value;
  if (unit.empty() || unit == "s") {
  } else if (unit == "ms") {
    seconds /= 1000;
  } else if (unit == "min" || unit == "m") {
    seconds *= 60;
  } else if (unit == "h") {
    seconds *= 3600;
  } else {
    return Error{fmt::format("expected a duration unit ms, s, min or h, got '{}'", text)};
  }
  if (seconds < 0) return Error{fmt::format("expected a non-negative duration, got '{}'", text)};
  if (seconds > 1e9) return Error{fmt::format("duration '{}' is too long", text)};
  return from_seconds(seconds);
}

std::string format_duration(Millis d) {
  const int64_t ms = d.count();
  if (ms % 3'600'000 == 0 && ms != 0) return fmt::format("{}h", ms / 3'600'000);
  if (ms % 60'000 == 0 && ms != 0) return fmt::format("{}min", ms / 60'000);
  if (ms % 1000 == 0) return fmt::format("{}s", ms / 1000);
  return fmt::format("{}ms", ms);
}

namespace {

Result<double> parse_with_unit(const std::string& text, const std::set<std::string>& units,
                               const char* what) {
  auto [number, unit] = split_unit(text);
  auto value = parse_number(number);
  if (!value || (!unit.empty() && !units.count(unit)))
    return Error{fmt::format("expected {}, got '{}'", what, text)};
  return *value;
}

// ---------------------------------------------------------- YAML reading ----

// A reader carries the key path for error messages.
struct Reader {
  const std::string& source;

  std::string where(const YAML::Node& node, const std::string& path) const {
    const YAML::Mark mark = node.Mark();
    if (mark.line >= 0 && !mark.is_null())
      return fmt::format("{}:{}:{}: {}", source, mark.line + 1, mark.column + 1, path);
    return fmt::format("{}: {}", source, path);
  }
  Error error(const YAML::Node& node, const std::string& path, const std::string& what) const {
    return Error{fmt::format("{}: {}", where(node, path), what)};
  }

  Result<std::string> scalar(const YAML::Node& node, const std::string& path) const {
    if (!node.IsScalar()) return error(node, path, "expected a scalar value");
    return node.Scalar();
  }
  Result<double> number(const YAML::Node& node, const std::string& path) const {
    auto s = scalar(node, path);
    if (!s) return s.error();
    auto v = parse_number(*s);
    if (!v) return error(node, path, v.error().message);
    return *v;
  }
  Result<double> number_with_unit(const YAML::Node& node, const std::string& path,
                                  const std::set<std::string>& units, const char* what) const {
    auto s = scalar(node, path);
    if (!s) return s.error();
    auto v = parse_with_unit(*s, units, what);
    if (!v) return error(node, path, v.error().message);
    return *v;
  }
  Result<double> distance(const YAML::Node& node, const std::string& path) const {
    auto v = number_with_unit(node, path, {"m"}, "a distance in metres like 10m");
    if (v && *v < 0) return error(node, path, "expected a distance >= 0");
    return v;
  }
  Result<double> speed(const YAML::Node& node, const std::string& path) const {
    auto v = number_with_unit(node, path, {"m/s"}, "a speed like 1.2m/s");
    if (v && !(*v > 0)) return error(node, path, "expected a speed > 0");
    return v;
  }
  Result<int64_t> integer(const YAML::Node& node, const std::string& path) const {
    auto s = scalar(node, path);
    if (!s) return s.error();
    int64_t v = 0;
    auto [ptr, ec] = std::from_chars(s->data(), s->data() + s->size(), v);
    if (s->empty() || ec != std::errc{} || ptr != s->data() + s->size())
      return error(node, path, fmt::format("expected an integer, got '{}'", *s));
    return v;
  }
  Result<bool> boolean(const YAML::Node& node, const std::string& path) const {
    auto s = scalar(node, path);
    if (!s) return s.error();
    if (*s == "true" || *s == "yes" || *s == "on") return true;
    if (*s == "false" || *s == "no" || *s == "off") return false;
    return error(node, path, fmt::format("expected true or false, got '{}'", *s));
  }
  Result<Millis> duration(const YAML::Node& node, const std::string& path) const {
    auto s = scalar(node, path);
    if (!s) return s.error();
    auto d = parse_duration(*s);
    if (!d) return error(node, path, d.error().message);
    return *d;
  }
  template <typename E>
  Result<E> choice(const YAML::Node& node, const std::string& path,
                   const std::vector<std::pair<std::string, E>>& options) const {
    auto s = scalar(node, path);
    if (!s) return s.error();
    std::string names;
    for (const auto& [name, value] : options) {
      if (*s == name) return value;
      if (!names.empty()) names += ", ";
      names += name;
    }
    return error(node, path, fmt::format("expected one of {}, got '{}'", names, *s));
  }
};

// Declares `var` from a Result, or returns its error. (var names a variable,
// so it cannot be parenthesised.)
// NOLINTBEGIN(bugprone-macro-parentheses)
#define FP_TRY(var, expr)                         \
  auto var##_result = (expr);                     \
  if (!var##_result) return var##_result.error(); \
  auto var = *var##_result
// NOLINTEND(bugprone-macro-parentheses)

// Reads a node that must be a map with exactly the allowed keys.
Status check_keys(const Reader& r, const YAML::Node& node, const std::string& path,
                  const std::set<std::string>& allowed) {
  if (!node.IsMap()) return r.error(node, path, "expected a mapping");
  for (const auto& kv : node) {
    const std::string key = kv.first.Scalar();
    if (!allowed.count(key)) {
      std::string names;
      for (const auto& a : allowed) {
        if (!names.empty()) names += ", ";
        names += a;
      }
      return r.error(kv.first, path.empty() ? key : fmt::format("{}.{}", path, key),
                     fmt::format("unknown key (expected one of {})", names));
    }
  }
  return {};
}

Result<std::vector<double>> read_empirical_values(const Reader& r, const YAML::Node& node,
                                                  const std::string& path) {
  std::vector<double> values;
  if (node["values"]) {
    const YAML::Node list = node["values"];
    if (!list.IsSequence()) return r.error(list, path + ".values", "expected a list of numbers");
    for (size_t i = 0; i < list.size(); ++i) {
      auto s = r.scalar(list[i], fmt::format("{}.values[{}]", path, i));
      if (!s) return s.error();
      auto d = parse_duration(*s);  // plain numbers are seconds too
      if (!d) return r.error(list[i], fmt::format("{}.values[{}]", path, i), d.error().message);
      values.push_back(to_seconds(*d));
    }
  } else if (node["csv"]) {
    FP_TRY(file, r.scalar(node["csv"], path + ".csv"));
    if (!node["column"]) return r.error(node, path, "empirical csv needs 'column'");
    FP_TRY(column, r.scalar(node["column"], path + ".column"));
    std::filesystem::path p(file);
    if (p.is_relative() && !r.source.empty() && r.source.find('<') == std::string::npos)
      p = std::filesystem::path(r.source).parent_path() / p;
    auto table = read_csv_file(p.string());
    if (!table) return table.error();
    auto c = table->column(column);
    if (!c) return c.error();
    for (const auto& row : table->rows) {
      auto v = table->number(row, *c);
      if (!v) return v.error();
      values.push_back(*v);
    }
  } else {
    return r.error(node, path, "empirical distribution needs 'values' or 'csv' + 'column'");
  }
  return values;
}

// Continuous distribution whose values are durations (seconds).
Result<ContinuousDist> read_duration_dist(const Reader& r, const YAML::Node& node,
                                          const std::string& path) {
  if (node.IsScalar()) {  // shorthand: a fixed duration
    FP_TRY(d, r.duration(node, path));
    return ContinuousDist{Fixed{to_seconds(d)}};
  }
  if (!node.IsMap() || !node["dist"]) return r.error(node, path, "expected {dist: NAME, ...} or a duration");
  FP_TRY(kind, r.scalar(node["dist"], path + ".dist"));
  auto secs = [&](const char* key) -> Result<double> {
    if (!node[key]) return r.error(node, path, fmt::format("distribution '{}' needs '{}'", kind, key));
    auto d = r.duration(node[key], path + "." + key);
    if (!d) return d.error();
    return to_seconds(*d);
  };
  ContinuousDist dist;
  if (kind == "fixed") {
    if (auto s = check_keys(r, node, path, {"dist", "value"}); !s) return s.error();
    FP_TRY(v, secs("value"));
    dist = Fixed{v};
  } else if (kind == "uniform") {
    if (auto s = check_keys(r, node, path, {"dist", "lo", "hi"}); !s) return s.error();
    FP_TRY(lo, secs("lo"));
    FP_TRY(hi, secs("hi"));
    dist = Uniform{lo, hi};
  } else if (kind == "triangular") {
    if (auto s = check_keys(r, node, path, {"dist", "lo", "mode", "hi"}); !s) return s.error();
    FP_TRY(lo, secs("lo"));
    FP_TRY(mode, secs("mode"));
    FP_TRY(hi, secs("hi"));
    dist = Triangular{lo, mode, hi};
  } else if (kind == "exponential") {
    if (auto s = check_keys(r, node, path, {"dist", "mean"}); !s) return s.error();
    FP_TRY(mean, secs("mean"));
    dist = Exponential{mean};
  } else if (kind == "lognormal") {
    if (auto s = check_keys(r, node, path, {"dist", "mean", "sd"}); !s) return s.error();
    FP_TRY(mean, secs("mean"));
    FP_TRY(sd, secs("sd"));
    dist = Lognormal{mean, sd};
  } else if (kind == "empirical") {
    if (auto s = check_keys(r, node, path, {"dist", "values", "csv", "column"}); !s) return s.error();
    FP_TRY(values, read_empirical_values(r, node, path));
    dist = Empirical{values};
  } else {
    return r.error(node["dist"], path + ".dist",
                   fmt::format("expected one of fixed, uniform, triangular, exponential, lognormal, "
                               "empirical, got '{}'",
                               kind));
  }
  if (auto s = validate(dist, r.where(node, path)); !s) return s.error();
  return dist;
}

Result<DiscreteDist> read_count_dist(const Reader& r, const YAML::Node& node, const std::string& path) {
  if (node.IsScalar()) {
    FP_TRY(v, r.integer(node, path));
    DiscreteDist d = FixedCount{v};
    if (auto s = validate(d, r.where(node, path)); !s) return s.error();
    return d;
  }
  if (!node.IsMap() || !node["dist"]) return r.error(node, path, "expected {dist: NAME, ...} or an integer");
  FP_TRY(kind, r.scalar(node["dist"], path + ".dist"));
  auto need = [&](const char* key) -> Result<YAML::Node> {
    if (!node[key]) return r.error(node, path, fmt::format("distribution '{}' needs '{}'", kind, key));
    return node[key];
  };
  DiscreteDist dist;
  if (kind == "fixed") {
    if (auto s = check_keys(r, node, path, {"dist", "value"}); !s) return s.error();
    FP_TRY(n, need("value"));
    FP_TRY(v, r.integer(n, path + ".value"));
    dist = FixedCount{v};
  } else if (kind == "uniform") {
    if (auto s = check_keys(r, node, path, {"dist", "lo", "hi"}); !s) return s.error();
    FP_TRY(nlo, need("lo"));
    FP_TRY(nhi, need("hi"));
    FP_TRY(lo, r.integer(nlo, path + ".lo"));
    FP_TRY(hi, r.integer(nhi, path + ".hi"));
    dist = UniformCount{lo, hi};
  } else if (kind == "geometric" || kind == "poisson") {
    if (auto s = check_keys(r, node, path, {"dist", "mean", "min"}); !s) return s.error();
    FP_TRY(nmean, need("mean"));
    FP_TRY(mean, r.number(nmean, path + ".mean"));
    int64_t min = kind == "geometric" ? 1 : 0;
    if (node["min"]) {
      FP_TRY(m, r.integer(node["min"], path + ".min"));
      min = m;
    }
    if (kind == "geometric") {
      dist = GeometricCount{mean, min};
    } else {
      dist = PoissonCount{mean, min};
    }
  } else if (kind == "empirical") {
    if (auto s = check_keys(r, node, path, {"dist", "values", "csv", "column"}); !s) return s.error();
    FP_TRY(values, read_empirical_values(r, node, path));
    std::vector<int64_t> counts;
    counts.reserve(values.size());
    for (double v : values) counts.push_back(static_cast<int64_t>(std::llround(v)));
    dist = EmpiricalCount{counts};
  } else {
    return r.error(node["dist"], path + ".dist",
                   fmt::format("expected one of fixed, uniform, geometric, poisson, empirical, got '{}'", kind));
  }
  if (auto s = validate(dist, r.where(node, path)); !s) return s.error();
  return dist;
}

// ----------------------------------------------------------- YAML writing ---

YAML::Node duration_node(Millis d) { return YAML::Node(format_duration(d)); }

std::string seconds_text(double s) {
  const Millis ms = from_seconds(s);
  if (std::abs(to_seconds(ms) - s) < 1e-9) return format_duration(ms);
  return fmt::format("{}s", s);
}

YAML::Node dist_node(const ContinuousDist& dist) {
  YAML::Node n;
  std::visit(
      [&](const auto& d) {
        using T = std::decay_t<decltype(d)>;
        if constexpr (std::is_same_v<T, Fixed>) {
          n["dist"] = "fixed";
          n["value"] = seconds_text(d.value);
        } else if constexpr (std::is_same_v<T, Uniform>) {
          n["dist"] = "uniform";
          n["lo"] = seconds_text(d.lo);
          n["hi"] = seconds_text(d.hi);
        } else if constexpr (std::is_same_v<T, Triangular>) {
          n["dist"] = "triangular";
          n["lo"] = seconds_text(d.lo);
          n["mode"] = seconds_text(d.mode);
          n["hi"] = seconds_text(d.hi);
        } else if constexpr (std::is_same_v<T, Exponential>) {
          n["dist"] = "exponential";
          n["mean"] = seconds_text(d.mean);
        } else if constexpr (std::is_same_v<T, Lognormal>) {
          n["dist"] = "lognormal";
          n["mean"] = seconds_text(d.mean);
          n["sd"] = seconds_text(d.sd);
        } else {
          n["dist"] = "empirical";
          for (double v : d.values) n["values"].push_back(v);
        }
      },
      dist);
  return n;
}

YAML::Node count_node(const DiscreteDist& dist) {
  YAML::Node n;
  std::visit(
      [&](const auto& d) {
        using T = std::decay_t<decltype(d)>;
        if constexpr (std::is_same_v<T, FixedCount>) {
          n["dist"] = "fixed";
          n["value"] = d.value;
        } else if constexpr (std::is_same_v<T, UniformCount>) {
          n["dist"] = "uniform";
          n["lo"] = d.lo;
          n["hi"] = d.hi;
        } else if constexpr (std::is_same_v<T, GeometricCount>) {
          n["dist"] = "geometric";
          n["mean"] = d.mean;
          n["min"] = d.min;
        } else if constexpr (std::is_same_v<T, PoissonCount>) {
          n["dist"] = "poisson";
          n["mean"] = d.mean;
          n["min"] = d.min;
        } else {
          n["dist"] = "empirical";
          for (auto v : d.values) n["values"].push_back(v);
        }
      },
      dist);
  return n;
}

YAML::Node point_node(const std::optional<Point2>& p) {
  if (!p) return YAML::Node(YAML::NodeType::Null);
  YAML::Node n(YAML::NodeType::Sequence);
  n.push_back(p->x);
  n.push_back(p->y);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

const std::vector<std::pair<std::string, LayoutSource>> kLayoutSources = {
    {"generate", LayoutSource::kGenerate}, {"folder", LayoutSource::kFolder}, {"ros_map", LayoutSource::kRosMap}};
const std::vector<std::pair<std::string, OrderSource>> kOrderSources = {
    {"poisson", OrderSource::kPoisson}, {"csv", OrderSource::kCsv}};
const std::vector<std::pair<std::string, SequencingMethod>> kSequencing = {
    {"nn_2opt", SequencingMethod::kNearestNeighbor2Opt},
    {"s_shape", SequencingMethod::kSShape},
    {"as_given", SequencingMethod::kAsGiven}};
const std::vector<std::pair<std::string, PickerDispatch>> kDispatch = {
    {"nearest", PickerDispatch::kNearest}, {"longest_waiting", PickerDispatch::kLongestWaiting}};
const std::vector<std::pair<std::string, PickerAwareness>> kAwareness = {
    {"all", PickerAwareness::kAll}, {"zone", PickerAwareness::kZone}, {"visibility", PickerAwareness::kVisibility}};
const std::vector<std::pair<std::string, PopularityModel>> kPopularity = {
    {"zipf", PopularityModel::kZipf}, {"abc", PopularityModel::kAbc}};

template <typename E>
std::string name_of(const std::vector<std::pair<std::string, E>>& options, E value) {
  for (const auto& [name, v] : options)
    if (v == value) return name;
  return "?";
}

YAML::Node to_node(const Scenario& s) {
  YAML::Node root;
  root["name"] = s.name;
  root["seed"] = s.seed;
  root["shift"] = duration_node(s.shift);

  YAML::Node layout;
  layout["source"] = name_of(kLayoutSources, s.layout.source);
  layout["path"] = s.layout.path;
  layout["fiducials"] = s.layout.fiducials;
  layout["bins"] = s.layout.bins;
  layout["stations"] = s.layout.stations;
  layout["slotting_csv"] = s.layout.slotting_csv;
  layout["routing_resolution"] = s.layout.routing_resolution_m;
  const LayoutParams& g = s.layout.generate;
  YAML::Node gen;
  gen["name"] = g.name;
  gen["aisles"] = g.aisles;
  gen["bays_per_side"] = g.bays_per_side;
  gen["bay_width"] = g.bay_width_m;
  gen["shelf_depth"] = g.shelf_depth_m;
  gen["aisle_width"] = g.aisle_width_m;
  gen["front_cross_aisle"] = g.front_cross_aisle_m;
  gen["back_cross_aisle"] = g.back_cross_aisle_m;
  gen["middle_cross_aisles"] = g.middle_cross_aisles;
  gen["middle_cross_aisle_width"] = g.middle_cross_aisle_m;
  gen["bins_per_face"] = g.bins_per_face;
  gen["fiducial_offset"] = g.fiducial_offset_m;
  gen["station_zone_depth"] = g.station_zone_depth_m;
  gen["induction_stations"] = g.induction_stations;
  gen["packing_stations"] = g.packing_stations;
  gen["chargers"] = g.chargers;
  gen["induction_at"] = point_node(g.induction_at);
  gen["packing_at"] = point_node(g.packing_at);
  gen["charging_at"] = point_node(g.charging_at);
  gen["station_spacing"] = g.station_spacing_m;
  gen["charger_spacing"] = g.charger_spacing_m;
  gen["station_desks"] = g.station_desks;
  layout["generate"] = gen;
  const SlottingParams& sl = s.layout.slotting;
  YAML::Node slot;
  slot["sku_count"] = sl.sku_count ? YAML::Node(*sl.sku_count) : YAML::Node(YAML::NodeType::Null);
  slot["popularity"] = name_of(kPopularity, sl.popularity);
  slot["zipf_exponent"] = sl.zipf_exponent;
  YAML::Node classes(YAML::NodeType::Sequence);
  for (const auto& c : sl.abc_classes) {
    YAML::Node cn;
    cn["sku_share"] = c.sku_share;
    cn["demand_share"] = c.demand_share;
    cn.SetStyle(YAML::EmitterStyle::Flow);
    classes.push_back(cn);
  }
  slot["abc_classes"] = classes;
  slot["fast_movers_near_front"] = sl.fast_movers_near_front;
  slot["min_quantity"] = sl.min_quantity;
  slot["max_quantity"] = sl.max_quantity;
  slot["seed"] = sl.seed;
  layout["slotting"] = slot;
  root["layout"] = layout;

  YAML::Node orders;
  orders["source"] = name_of(kOrderSources, s.orders.source);
  orders["csv"] = s.orders.csv;
  orders["rate_per_hour"] = s.orders.stream.orders_per_hour;
  YAML::Node profile(YAML::NodeType::Sequence);
  for (const auto& p : s.orders.stream.profile) {
    YAML::Node pn;
    pn["from"] = format_duration(p.from);
    pn["factor"] = p.factor;
    pn.SetStyle(YAML::EmitterStyle::Flow);
    profile.push_back(pn);
  }
  orders["profile"] = profile;
  orders["lines_per_order"] = count_node(s.orders.stream.lines_per_order);
  orders["units_per_line"] = count_node(s.orders.stream.units_per_line);
  YAML::Node functions;
  functions["pick"] = s.orders.stream.functions.pick;
  functions["place"] = s.orders.stream.functions.place;
  functions["maintenance"] = s.orders.stream.functions.maintenance;
  orders["functions"] = functions;
  orders["due_after"] = duration_node(s.orders.stream.due_after);
  orders["priority_share"] = s.orders.stream.priority_share;
  root["orders"] = orders;

  YAML::Node server;
  server["totes_per_robot"] = s.order_server.totes_per_robot;
  server["sequencing"] = name_of(kSequencing, s.order_server.sequencing);
  root["order_server"] = server;

  for (const auto& [key, st] : {std::pair{"induction", &s.induction}, std::pair{"packing", &s.packing}}) {
    YAML::Node n;
    n["lanes"] = st->lanes;
    n["time"] = dist_node(st->time_s);
    root[key] = n;
  }

  YAML::Node robots;
  robots["count"] = s.robots.count;
  robots["speed"] = s.robots.speed_mps;
  root["robots"] = robots;

  YAML::Node pickers;
  pickers["count"] = s.pickers.count;
  pickers["speed"] = s.pickers.speed_mps;
  pickers["dispatch"] = name_of(kDispatch, s.pickers.dispatch);
  pickers["awareness"] = name_of(kAwareness, s.pickers.awareness);
  pickers["zones"] = s.pickers.zones;
  pickers["visibility_radius"] = s.pickers.visibility_radius_m;
  pickers["visibility_fallback"] = duration_node(s.pickers.visibility_fallback);
  pickers["pick_time_per_line"] = dist_node(s.pickers.pick_time_per_line_s);
  pickers["pick_time_per_unit"] = dist_node(s.pickers.pick_time_per_unit_s);
  pickers["place_time_per_line"] = dist_node(s.pickers.place_time_per_line_s);
  pickers["maintenance_time_per_line"] = dist_node(s.pickers.maintenance_time_per_line_s);
  root["pickers"] = pickers;

  YAML::Node policy;
  policy["skipping"] = s.policy.skipping_enabled;
  policy["max_dwell"] = duration_node(s.policy.max_dwell);
  policy["radius"] = s.policy.region_radius_m;
  policy["rule"] = std::string(to_string(s.policy.rule));
  policy["resequence"] = std::string(to_string(s.policy.resequence));
  YAML::Node weights;
  weights["population"] = s.policy.weights.population;
  weights["density"] = s.policy.weights.density;
  weights["ratio"] = s.policy.weights.ratio;
  weights["active_locations"] = s.policy.weights.active_locations;
  policy["weights"] = weights;
  policy["max_skips_per_item"] = s.policy.max_skips_per_item;
  root["policy"] = policy;

  YAML::Node output;
  output["time_series_interval"] = duration_node(s.output.time_series_interval);
  output["event_log"] = s.output.event_log;
  root["output"] = output;
  return root;
}

// Keys whose value is replaced whole rather than merged key by key.
bool is_leaf_path(const std::string& path) {
  static const std::set<std::string> leaves = {
      "orders.lines_per_order", "orders.units_per_line", "induction.time", "packing.time",
      "pickers.pick_time_per_line", "pickers.pick_time_per_unit", "pickers.place_time_per_line",
      "pickers.maintenance_time_per_line"};
  return leaves.count(path) > 0;
}

// Overlays user onto defaults; every user key must exist in defaults.
Result<YAML::Node> merge(const Reader& r, const YAML::Node& defaults, const YAML::Node& user,
                         const std::string& path) {
  if (!defaults.IsMap() || is_leaf_path(path)) return user;
  if (user.IsNull()) return defaults;
  if (!user.IsMap()) return r.error(user, path.empty() ? "(document)" : path, "expected a mapping");
  YAML::Node result(YAML::NodeType::Map);
  for (const auto& kv : defaults) result[kv.first.Scalar()] = kv.second;
  for (const auto& kv : user) {
    const std::string key = kv.first.Scalar();
    const std::string child = path.empty() ? key : fmt::format("{}.{}", path, key);
    if (!defaults[key]) {
      std::string names;
      for (const auto& d : defaults) {
        if (!names.empty()) names += ", ";
        names += d.first.Scalar();
      }
      return r.error(kv.first, child, fmt::format("unknown key (expected one of {})", names));
    }
    auto merged = merge(r, defaults[key], kv.second, child);
    if (!merged) return merged.error();
    result[key] = *merged;
  }
  return result;
}

Result<std::optional<Point2>> read_point(const Reader& r, const YAML::Node& n, const std::string& path) {
  if (n.IsNull()) return std::optional<Point2>{};
  if (!n.IsSequence() || n.size() != 2) return r.error(n, path, "expected [x, y] in metres or null");
  FP_TRY(x, r.number(n[0], path + "[0]"));
  FP_TRY(y, r.number(n[1], path + "[1]"));
  return std::optional<Point2>{Point2{x, y}};
}

Result<Scenario> from_node(const Reader& r, const YAML::Node& root) {
  Scenario s;
  FP_TRY(name, r.scalar(root["name"], "name"));
  s.name = name;
  FP_TRY(seed, r.integer(root["seed"], "seed"));
  if (seed < 0) return r.error(root["seed"], "seed", "expected an integer >= 0");
  s.seed = static_cast<uint64_t>(seed);
  FP_TRY(shift, r.duration(root["shift"], "shift"));
  s.shift = shift;

  const YAML::Node layout = root["layout"];
  FP_TRY(source, r.choice(layout["source"], "layout.source", kLayoutSources));
  s.layout.source = source;
  FP_TRY(path, r.scalar(layout["path"], "layout.path"));
  s.layout.path = path;
  FP_TRY(fid, r.scalar(layout["fiducials"], "layout.fiducials"));
  s.layout.fiducials = fid;
  FP_TRY(bins, r.scalar(layout["bins"], "layout.bins"));
  s.layout.bins = bins;
  FP_TRY(stations, r.scalar(layout["stations"], "layout.stations"));
  s.layout.stations = stations;
  FP_TRY(slotting_csv, r.scalar(layout["slotting_csv"], "layout.slotting_csv"));
  s.layout.slotting_csv = slotting_csv;
  FP_TRY(res, r.distance(layout["routing_resolution"], "layout.routing_resolution"));
  s.layout.routing_resolution_m = res;

  const YAML::Node gen = layout["generate"];
  LayoutParams& g = s.layout.generate;
  FP_TRY(gname, r.scalar(gen["name"], "layout.generate.name"));
  g.name = gname;
  auto int_key = [&](const char* key, int& out) -> Status {
    auto v = r.integer(gen[key], std::string("layout.generate.") + key);
    if (!v) return v.error();
    out = static_cast<int>(*v);
    return {};
  };
  auto dist_key = [&](const char* key, double& out) -> Status {
    auto v = r.distance(gen[key], std::string("layout.generate.") + key);
    if (!v) return v.error();
    out = *v;
    return {};
  };
  for (auto [key, out] : {std::pair{"aisles", &g.aisles}, std::pair{"bays_per_side", &g.bays_per_side},
                          std::pair{"middle_cross_aisles", &g.middle_cross_aisles},
                          std::pair{"bins_per_face", &g.bins_per_face},
                          std::pair{"induction_stations", &g.induction_stations},
                          std::pair{"packing_stations", &g.packing_stations},
                          std::pair{"chargers", &g.chargers}})
    if (auto st = int_key(key, *out); !st) return st.error();
  for (auto [key, out] : {std::pair{"bay_width", &g.bay_width_m}, std::pair{"shelf_depth", &g.shelf_depth_m},
                          std::pair{"aisle_width", &g.aisle_width_m},
                          std::pair{"front_cross_aisle", &g.front_cross_aisle_m},
                          std::pair{"back_cross_aisle", &g.back_cross_aisle_m},
                          std::pair{"middle_cross_aisle_width", &g.middle_cross_aisle_m},
                          std::pair{"fiducial_offset", &g.fiducial_offset_m},
                          std::pair{"station_zone_depth", &g.station_zone_depth_m},
                          std::pair{"station_spacing", &g.station_spacing_m},
                          std::pair{"charger_spacing", &g.charger_spacing_m}})
    if (auto st = dist_key(key, *out); !st) return st.error();
  FP_TRY(ind_at, read_point(r, gen["induction_at"], "layout.generate.induction_at"));
  g.induction_at = ind_at;
  FP_TRY(pack_at, read_point(r, gen["packing_at"], "layout.generate.packing_at"));
  g.packing_at = pack_at;
  FP_TRY(chg_at, read_point(r, gen["charging_at"], "layout.generate.charging_at"));
  g.charging_at = chg_at;
  FP_TRY(desks, r.boolean(gen["station_desks"], "layout.generate.station_desks"));
  g.station_desks = desks;

  const YAML::Node slot = layout["slotting"];
  SlottingParams& sl = s.layout.slotting;
  if (slot["sku_count"].IsNull()) {
    sl.sku_count.reset();
  } else {
    FP_TRY(n, r.integer(slot["sku_count"], "layout.slotting.sku_count"));
    if (n < 1) return r.error(slot["sku_count"], "layout.slotting.sku_count", "expected an integer >= 1 or null");
    sl.sku_count = static_cast<size_t>(n);
  }
  FP_TRY(pop, r.choice(slot["popularity"], "layout.slotting.popularity", kPopularity));
  sl.popularity = pop;
  FP_TRY(zipf, r.number(slot["zipf_exponent"], "layout.slotting.zipf_exponent"));
  sl.zipf_exponent = zipf;
  const YAML::Node classes = slot["abc_classes"];
  if (!classes.IsSequence()) return r.error(classes, "layout.slotting.abc_classes", "expected a list");
  sl.abc_classes.clear();
  for (size_t i = 0; i < classes.size(); ++i) {
    const std::string p = fmt::format("layout.slotting.abc_classes[{}]", i);
    if (auto st = check_keys(r, classes[i], p, {"sku_share", "demand_share"}); !st) return st.error();
    FP_TRY(a, r.number(classes[i]["sku_share"], p + ".sku_share"));
    FP_TRY(b, r.number(classes[i]["demand_share"], p + ".demand_share"));
    sl.abc_classes.push_back(AbcClass{a, b});
  }
  FP_TRY(fast, r.boolean(slot["fast_movers_near_front"], "layout.slotting.fast_movers_near_front"));
  sl.fast_movers_near_front = fast;
  FP_TRY(minq, r.integer(slot["min_quantity"], "layout.slotting.min_quantity"));
  sl.min_quantity = minq;
  FP_TRY(maxq, r.integer(slot["max_quantity"], "layout.slotting.max_quantity"));
  sl.max_quantity = maxq;
  FP_TRY(sseed, r.integer(slot["seed"], "layout.slotting.seed"));
  sl.seed = static_cast<uint64_t>(sseed);

  const YAML::Node orders = root["orders"];
  FP_TRY(osrc, r.choice(orders["source"], "orders.source", kOrderSources));
  s.orders.source = osrc;
  FP_TRY(csv, r.scalar(orders["csv"], "orders.csv"));
  s.orders.csv = csv;
  FP_TRY(rate, r.number(orders["rate_per_hour"], "orders.rate_per_hour"));
  if (rate < 0) return r.error(orders["rate_per_hour"], "orders.rate_per_hour", "expected a number >= 0");
  s.orders.stream.orders_per_hour = rate;
  const YAML::Node profile = orders["profile"];
  if (!profile.IsSequence()) return r.error(profile, "orders.profile", "expected a list of {from, factor}");
  s.orders.stream.profile.clear();
  for (size_t i = 0; i < profile.size(); ++i) {
    const std::string p = fmt::format("orders.profile[{}]", i);
    if (auto st = check_keys(r, profile[i], p, {"from", "factor"}); !st) return st.error();
    if (!profile[i]["from"] || !profile[i]["factor"]) return r.error(profile[i], p, "needs 'from' and 'factor'");
    FP_TRY(from, r.duration(profile[i]["from"], p + ".from"));
    FP_TRY(factor, r.number(profile[i]["factor"], p + ".factor"));
    if (factor < 0) return r.error(profile[i]["factor"], p + ".factor", "expected a factor >= 0");
    if (i == 0 && from.count() != 0) return r.error(profile[i]["from"], p + ".from", "the first piece must start at 0");
    if (i > 0 && from <= s.orders.stream.profile.back().from)
      return r.error(profile[i]["from"], p + ".from", "pieces must start in increasing order");
    s.orders.stream.profile.push_back(RatePiece{from, factor});
  }
  FP_TRY(lpo, read_count_dist(r, orders["lines_per_order"], "orders.lines_per_order"));
  s.orders.stream.lines_per_order = lpo;
  FP_TRY(upl, read_count_dist(r, orders["units_per_line"], "orders.units_per_line"));
  s.orders.stream.units_per_line = upl;
  const YAML::Node functions = orders["functions"];
  FP_TRY(fpick, r.number(functions["pick"], "orders.functions.pick"));
  FP_TRY(fplace, r.number(functions["place"], "orders.functions.place"));
  FP_TRY(fmaint, r.number(functions["maintenance"], "orders.functions.maintenance"));
  if (fpick < 0 || fplace < 0 || fmaint < 0 || fpick + fplace + fmaint <= 0)
    return r.error(functions, "orders.functions", "expected non-negative shares with a positive sum");
  s.orders.stream.functions = FunctionMix{fpick, fplace, fmaint};
  FP_TRY(due, r.duration(orders["due_after"], "orders.due_after"));
  s.orders.stream.due_after = due;
  FP_TRY(prio, r.number(orders["priority_share"], "orders.priority_share"));
  if (prio < 0 || prio > 1) return r.error(orders["priority_share"], "orders.priority_share", "expected a share in [0, 1]");
  s.orders.stream.priority_share = prio;

  const YAML::Node server = root["order_server"];
  FP_TRY(totes, r.integer(server["totes_per_robot"], "order_server.totes_per_robot"));
  if (totes < 1 || totes > 64)
    return r.error(server["totes_per_robot"], "order_server.totes_per_robot", "expected an integer in 1..64");
  s.order_server.totes_per_robot = static_cast<int>(totes);
  FP_TRY(seq, r.choice(server["sequencing"], "order_server.sequencing", kSequencing));
  s.order_server.sequencing = seq;

  for (auto [key, st] : {std::pair{"induction", &s.induction}, std::pair{"packing", &s.packing}}) {
    const YAML::Node n = root[key];
    FP_TRY(lanes, r.integer(n["lanes"], std::string(key) + ".lanes"));
    if (lanes < 1) return r.error(n["lanes"], std::string(key) + ".lanes", "expected an integer >= 1");
    st->lanes = static_cast<int>(lanes);
    FP_TRY(t, read_duration_dist(r, n["time"], std::string(key) + ".time"));
    st->time_s = t;
  }

  const YAML::Node robots = root["robots"];
  FP_TRY(rcount, r.integer(robots["count"], "robots.count"));
  if (rcount < 1 || rcount > 100000) return r.error(robots["count"], "robots.count", "expected an integer in 1..100000");
  s.robots.count = static_cast<int>(rcount);
  FP_TRY(rspeed, r.speed(robots["speed"], "robots.speed"));
  s.robots.speed_mps = rspeed;

  const YAML::Node pickers = root["pickers"];
  FP_TRY(pcount, r.integer(pickers["count"], "pickers.count"));
  if (pcount < 0 || pcount > 100000) return r.error(pickers["count"], "pickers.count", "expected an integer in 0..100000");
  s.pickers.count = static_cast<int>(pcount);
  FP_TRY(pspeed, r.speed(pickers["speed"], "pickers.speed"));
  s.pickers.speed_mps = pspeed;
  FP_TRY(dispatch, r.choice(pickers["dispatch"], "pickers.dispatch", kDispatch));
  s.pickers.dispatch = dispatch;
  FP_TRY(aware, r.choice(pickers["awareness"], "pickers.awareness", kAwareness));
  s.pickers.awareness = aware;
  FP_TRY(zones, r.integer(pickers["zones"], "pickers.zones"));
  if (zones < 1) return r.error(pickers["zones"], "pickers.zones", "expected an integer >= 1");
  s.pickers.zones = static_cast<int>(zones);
  FP_TRY(vis, r.distance(pickers["visibility_radius"], "pickers.visibility_radius"));
  s.pickers.visibility_radius_m = vis;
  FP_TRY(fallback, r.duration(pickers["visibility_fallback"], "pickers.visibility_fallback"));
  s.pickers.visibility_fallback = fallback;
  for (auto [key, out] : {std::pair{"pick_time_per_line", &s.pickers.pick_time_per_line_s},
                          std::pair{"pick_time_per_unit", &s.pickers.pick_time_per_unit_s},
                          std::pair{"place_time_per_line", &s.pickers.place_time_per_line_s},
                          std::pair{"maintenance_time_per_line", &s.pickers.maintenance_time_per_line_s}}) {
    FP_TRY(d, read_duration_dist(r, pickers[key], std::string("pickers.") + key));
    *out = d;
  }

  const YAML::Node policy = root["policy"];
  FP_TRY(skipping, r.boolean(policy["skipping"], "policy.skipping"));
  s.policy.skipping_enabled = skipping;
  FP_TRY(max_dwell, r.duration(policy["max_dwell"], "policy.max_dwell"));
  s.policy.max_dwell = max_dwell;
  FP_TRY(radius, r.distance(policy["radius"], "policy.radius"));
  s.policy.region_radius_m = radius;
  FP_TRY(rule_text, r.scalar(policy["rule"], "policy.rule"));
  auto rule = parse_next_item_rule(rule_text);
  if (!rule) return r.error(policy["rule"], "policy.rule", rule.error().message);
  s.policy.rule = *rule;
  FP_TRY(reseq_text, r.scalar(policy["resequence"], "policy.resequence"));
  auto reseq = parse_resequence(reseq_text);
  if (!reseq) return r.error(policy["resequence"], "policy.resequence", reseq.error().message);
  s.policy.resequence = *reseq;
  const YAML::Node weights = policy["weights"];
  for (auto [key, out] : {std::pair{"population", &s.policy.weights.population},
                          std::pair{"density", &s.policy.weights.density},
                          std::pair{"ratio", &s.policy.weights.ratio},
                          std::pair{"active_locations", &s.policy.weights.active_locations}}) {
    FP_TRY(w, r.number(weights[key], std::string("policy.weights.") + key));
    if (w < 0) return r.error(weights[key], std::string("policy.weights.") + key, "expected a weight >= 0");
    *out = w;
  }
  FP_TRY(max_skips, r.integer(policy["max_skips_per_item"], "policy.max_skips_per_item"));
  if (max_skips < 0) return r.error(policy["max_skips_per_item"], "policy.max_skips_per_item", "expected an integer >= 0");
  s.policy.max_skips_per_item = static_cast<int>(max_skips);

  const YAML::Node output = root["output"];
  FP_TRY(interval, r.duration(output["time_series_interval"], "output.time_series_interval"));
  s.output.time_series_interval = interval;
  FP_TRY(log, r.boolean(output["event_log"], "output.event_log"));
  s.output.event_log = log;
  return s;
}

Result<Scenario> apply_node(const Scenario& base, const YAML::Node& user, const std::string& source) {
  const Reader reader{source};
  auto merged = merge(reader, to_node(base), user, "");
  if (!merged) return merged.error();
  auto scenario = from_node(reader, *merged);
  if (!scenario) return scenario.error();
  if (auto st = validate_scenario(*scenario); !st) return Error{fmt::format("{}: {}", source, st.error().message)};
  return scenario;
}

// yaml-cpp writes doubles with 17 digits (1.3999999999999999); rewrite them
// in the shortest form that reads back to the same double (1.4).
void tidy_numbers(YAML::Node node) {
  if (node.IsMap()) {
    for (auto kv : node) tidy_numbers(kv.second);
  } else if (node.IsSequence()) {
    for (auto item : node) tidy_numbers(item);
  } else if (node.IsScalar()) {
    const std::string text = node.Scalar();
    if (text.find('.') == std::string::npos && text.find('e') == std::string::npos) return;
    double value = 0;
    auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec == std::errc{} && ptr == text.data() + text.size()) node = fmt::format("{}", value);
  }
}

}  // namespace

Scenario default_scenario() {
  Scenario s;
  s.orders.stream.orders_per_hour = 1500;
  const double hourly[] = {0.8, 1.0, 1.15, 1.15, 0.75, 1.05, 1.2, 0.9};
  s.orders.stream.profile.clear();
  for (int h = 0; h < 8; ++h) s.orders.stream.profile.push_back(RatePiece{Millis{h * 3'600'000LL}, hourly[h]});
  return s;
}

Result<Scenario> apply_scenario_yaml(const Scenario& base, const std::string& yaml_text,
                                     const std::string& source) {
  YAML::Node user;
  try {
    user = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    return Error{fmt::format("{}:{}:{}: malformed YAML: {}", source, e.mark.line + 1, e.mark.column + 1, e.msg)};
  }
  if (user.IsNull()) return base;
  try {
    auto result = apply_node(base, user, source);
    if (!result) return result.error();
    // Relative paths in the file resolve against the file's folder.
    Scenario s = std::move(result).value();
    const auto folder = std::filesystem::path(source).parent_path();
    auto resolve = [&](std::string& p) {
      if (!p.empty() && std::filesystem::path(p).is_relative() && user.IsMap()) p = (folder / p).string();
    };
    if (user["layout"]) {
      const std::pair<const char*, std::string*> paths[] = {{"path", &s.layout.path},
                                                            {"fiducials", &s.layout.fiducials},
                                                            {"bins", &s.layout.bins},
                                                            {"stations", &s.layout.stations},
                                                            {"slotting_csv", &s.layout.slotting_csv}};
      for (const auto& [key, target] : paths)
        if (user["layout"][key]) resolve(*target);
    }
    if (user["orders"] && user["orders"]["csv"]) resolve(s.orders.csv);
    return s;
  } catch (const YAML::Exception& e) {
    return Error{fmt::format("{}:{}:{}: {}", source, e.mark.line + 1, e.mark.column + 1, e.msg)};
  }
}

Result<Scenario> load_scenario_file(const std::string& path) {
  auto text = read_text_file(path);
  if (!text) return text.error();
  return apply_scenario_yaml(default_scenario(), *text, path);
}

Result<Scenario> apply_override(const Scenario& base, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    return Error{fmt::format("--set '{}': expected key=value, e.g. policy.max_dwell=120s", assignment)};
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  YAML::Node value_node;
  try {
    value_node = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    return Error{fmt::format("--set {}: malformed value '{}': {}", key, value, e.msg)};
  }
  if (value.empty()) value_node = YAML::Node(std::string());
  // Build {a: {b: {c: value}}} and apply it like a file.
  YAML::Node root = value_node;
  size_t end = key.size();
  while (true) {
    const size_t dot = key.rfind('.', end - 1);
    const std::string part = key.substr(dot == std::string::npos ? 0 : dot + 1,
                                        end - (dot == std::string::npos ? 0 : dot + 1));
    if (part.empty()) return Error{fmt::format("--set '{}': empty key component", assignment)};
    YAML::Node parent(YAML::NodeType::Map);
    parent[part] = root;
    root = parent;
    if (dot == std::string::npos) break;
    end = dot;
  }
  try {
    return apply_node(base, root, "--set " + key);
  } catch (const YAML::Exception& e) {
    return Error{fmt::format("--set {}: {}", key, e.msg)};
  }
}

Status validate_scenario(const Scenario& s) {
  if (s.shift.count() <= 0) return Error{"shift: expected a duration > 0"};
  if (s.layout.routing_resolution_m < 0.05 || s.layout.routing_resolution_m > 5)
    return Error{"layout.routing_resolution: expected 0.05 .. 5 m"};
  if (s.layout.source != LayoutSource::kGenerate && s.layout.path.empty())
    return Error{"layout.path: required when layout.source is folder or ros_map"};
  if (s.layout.source == LayoutSource::kRosMap && (s.layout.fiducials.empty() || s.layout.bins.empty()))
    return Error{"layout.fiducials, layout.bins: required when layout.source is ros_map"};
  if (s.orders.source == OrderSource::kCsv && s.orders.csv.empty())
    return Error{"orders.csv: required when orders.source is csv"};
  if (s.policy.max_dwell.count() <= 0) return Error{"policy.max_dwell: expected a duration > 0"};
  if (s.output.time_series_interval.count() < 1000)
    return Error{"output.time_series_interval: expected at least 1s"};
  if (s.policy.rule == NextItemRule::kWeighted) {
    const auto& w = s.policy.weights;
    if (w.population + w.density + w.ratio + w.active_locations <= 0)
      return Error{"policy.weights: the weighted rule needs at least one weight > 0"};
  }
  return {};
}

std::string scenario_to_yaml(const Scenario& scenario) {
  YAML::Node root = to_node(scenario);
  tidy_numbers(root);
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

}  // namespace fleetpick::sim
