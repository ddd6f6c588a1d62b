#include "fleetpick/sim/scenario.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <set>

#include "fleetpick/config/yaml.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/sim/scenario_schema.h"

namespace fleetpick::sim {
namespace {

// ---------------------------------------------------------------- units ----

Result<double> parse_number(std::string_view text) {
  double value = 0;
  while (!text.empty() && text.front() == ' ') text.remove_prefix(1);
  while (!text.empty() && text.back() == ' ') text.remove_suffix(1);
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc{} || ptr != text.data() + text.size() ||
      !std::isfinite(value))
    return Error{fmt::format("expected a number, got '{}'", text)};
  return value;
}

// Splits "12.5min" into (12.5, "min").
std::pair<std::string, std::string> split_unit(const std::string& text) {
  size_t i = 0;
  while (i < text.size() &&
         (std::isdigit(static_cast<unsigned char>(text[i])) || text[i] == '.' || text[i] == '-' ||
          text[i] == '+' || text[i] == 'e' || text[i] == 'E')) {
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
  if (!value)
    return Error{fmt::format("expected a duration like 90s, 1.5min, 8h or 250ms, got '{}'", text)};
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

// The schema's key paths as a tree of groups: "" -> {name, seed, ..., layout},
// "layout" -> {source, ..., generate, slotting}; each group's children in
// declaration order.
const std::map<std::string, std::vector<std::string>, std::less<>>& schema_groups() {
  static const auto groups = [] {
    std::map<std::string, std::vector<std::string>, std::less<>> g;
    for (const KeyDef& key : scenario_schema()) {
      std::string_view path = key.path;
      size_t start = 0;
      while (true) {
        const size_t dot = path.find('.', start);
        const std::string parent(path.substr(0, start == 0 ? 0 : start - 1));
        const std::string child(path.substr(
            start, dot == std::string_view::npos ? std::string_view::npos : dot - start));
        auto& children = g[parent];
        if (std::find(children.begin(), children.end(), child) == children.end())
          children.push_back(child);
        if (dot == std::string_view::npos) break;
        start = dot + 1;
      }
    }
    return g;
  }();
  return groups;
}

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// Edit distance (insertions, deletions, substitutions), for suggestions.
size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1] ? 1 : 0)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

// " (did you mean 'robots.count'?)" for the closest key or group, when it is
// close: a slip of a few letters, not another key.
std::string suggestion(std::string_view path) {
  std::string best;
  size_t best_distance = std::max<size_t>(1, std::min<size_t>(3, path.size() / 3)) + 1;
  auto consider = [&](const std::string& candidate) {
    const size_t d = edit_distance(path, candidate);
    if (d < best_distance) {
      best_distance = d;
      best = candidate;
    }
  };
  for (const KeyDef& key : scenario_schema()) consider(key.path);
  for (const auto& [group, children] : schema_groups())
    if (!group.empty()) consider(group);
  return best.empty() ? "" : fmt::format(" (did you mean '{}'?)", best);
}

std::string child_path(std::string_view group, std::string_view child) {
  return group.empty() ? std::string(child) : fmt::format("{}.{}", group, child);
}

// Reads a mapping that holds the keys of `group` into the scenario. Unknown and
// duplicate keys are errors; a key left out keeps the scenario's value.
Status apply_group(const ReadContext& ctx, const YAML::Node& node, const std::string& group,
                   Scenario& s) {
  const auto& children = schema_groups().at(group);
  const std::string shown = group.empty() ? "the scenario" : group;
  if (node.IsNull()) return {};  // "policy:" with nothing under it
  if (!node.IsMap())
    return ctx.error(node, group.empty() ? "(document)" : group,
                     fmt::format("expected a mapping of {}, got {}", join_names(children),
                                 yaml::describe(node)));
  std::map<std::string, YAML::Mark> seen;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar())
      return ctx.error(kv.first, shown,
                       fmt::format("expected a key name, got {}", yaml::describe(kv.first)));
    const std::string name = kv.first.Scalar();
    const std::string path = child_path(group, name);
    if (auto [it, fresh] = seen.emplace(name, kv.first.Mark()); !fresh) {
      const std::string first = ctx.has_marks && !it->second.is_null()
                                    ? fmt::format(" (first given at line {})", it->second.line + 1)
                                    : "";
      return ctx.error(kv.first, path, "duplicate key" + first);
    }
    if (const KeyDef* key = find_scenario_key(path)) {
      if (auto st = key->read(ctx, kv.second, s); !st) return st;
    } else if (schema_groups().count(path)) {
      if (auto st = apply_group(ctx, kv.second, path, s); !st) return st;
    } else {
      return ctx.error(kv.first, path,
                       fmt::format("unknown key{} (expected one of {})", suggestion(path),
                                   join_names(children)));
    }
  }
  return {};
}

// Applies `node` at `path` (a key or a group) on top of `base`, without the
// cross-key checks. yaml-cpp throws on some malformed trees; none escapes.
Result<Scenario> apply_unvalidated(const Scenario& base, const ReadContext& ctx,
                                   const YAML::Node& node, const std::string& path) {
  Scenario s = base;
  // Relative paths of this file resolve against its folder, and are
  // written back relative to it: also those a later --set gives.
  if (!ctx.base_dir.empty()) s.file_dir = ctx.base_dir.string();
  try {
    if (const KeyDef* key = find_scenario_key(path)) {
      if (auto st = key->read(ctx, node, s); !st) return st.error();
    } else if (schema_groups().count(path)) {
      if (auto st = apply_group(ctx, node, path, s); !st) return st.error();
    } else {
      const auto parent =
          path.rfind('.') == std::string::npos ? std::string() : path.substr(0, path.rfind('.'));
      const auto it = schema_groups().find(parent);
      const std::string expected = it == schema_groups().end()
                                       ? "a key starting with one of " +
                                             join_names(schema_groups().at("")) +
                                             "; docs/scenario.md"
                                       : "one of " + join_names(it->second);
      return Error{fmt::format("{}: {}: unknown key{} (expected {})", ctx.source, path,
                               suggestion(path), expected)};
    }
  } catch (const YAML::Exception& e) {
    return Error{fmt::format("{}: {}: {}", ctx.source, path.empty() ? "(document)" : path, e.msg)};
  }
  return s;
}

Result<Scenario> apply_document_unvalidated(const Scenario& base, const YAML::Node& doc,
                                            const std::string& source) {
  ReadContext ctx;
  ctx.source = source;
  if (!source.empty() && source.front() != '<')
    ctx.base_dir = std::filesystem::path(source).parent_path();
  return apply_unvalidated(base, ctx, doc, "");
}

Result<Scenario> apply_text_unvalidated(const Scenario& base, const std::string& yaml_text,
                                        const std::string& source) {
  auto doc = yaml::parse(yaml_text, source);
  if (!doc) return doc.error();
  return apply_document_unvalidated(base, *doc, source);
}

// A scenario file's document. A folder, or a file with no mapping at all, is
// a mistake, not a request for the default.
Result<YAML::Node> read_scenario_document(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return Error{fmt::format("{}: is a folder, expected a scenario YAML file", path)};
  auto text = read_text_file(path);
  if (!text) return text.error();
  auto doc = yaml::parse(*text, path);
  if (!doc) return doc.error();
  if (doc->IsNull())
    return Error{
        fmt::format("{}: the file is empty, expected a scenario mapping (docs/scenario.md)", path)};
  return doc;
}

Result<Scenario> override_unvalidated(const Scenario& base, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    return Error{
        fmt::format("--set '{}': expected key=value, e.g. policy.max_dwell=120s", assignment)};
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  ReadContext ctx;
  ctx.source = "--set " + assignment;
  ctx.has_marks = false;
  for (size_t start = 0;;) {
    const size_t dot = key.find('.', start);
    if (dot == start || start == key.size())
      return Error{fmt::format("--set '{}': empty key component in '{}'", assignment, key)};
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  YAML::Node node;
  if (value.empty()) {
    node = YAML::Node(std::string());
  } else {
    auto parsed = yaml::parse(value, "--set " + key);
    if (!parsed)
      return Error{
          fmt::format("--set {}: malformed value '{}': {}", key, value, parsed.error().message)};
    node = *parsed;
  }
  return apply_unvalidated(base, ctx, node, key);
}

// Adds `value` at the dotted `path` under the map `parent`, creating groups.
void set_path(YAML::Node parent, std::string_view path, const YAML::Node& value) {
  const size_t dot = path.find('.');
  if (dot == std::string_view::npos) {
    parent[std::string(path)] = value;
    return;
  }
  set_path(parent[std::string(path.substr(0, dot))], path.substr(dot + 1), value);
}

// Orders a scenario would release, estimated from the rate and profile.
double expected_orders(const Scenario& s) {
  const auto& stream = s.orders.stream;
  if (stream.profile.empty()) return stream.orders_per_hour * to_seconds(s.shift) / 3600.0;
  double hours = 0;  // factor-weighted hours within the shift
  for (size_t i = 0; i < stream.profile.size(); ++i) {
    const Millis from = std::min(stream.profile[i].from, s.shift);
    const Millis to =
        i + 1 < stream.profile.size() ? std::min(stream.profile[i + 1].from, s.shift) : s.shift;
    hours += stream.profile[i].factor * to_seconds(to - from) / 3600.0;
  }
  return stream.orders_per_hour * hours;
}

}  // namespace

Scenario default_scenario() {
  Scenario s;
  s.orders.stream.orders_per_hour = 1500;
  const double hourly[] = {0.8, 1.0, 1.15, 1.15, 0.75, 1.05, 1.2, 0.9};
  s.orders.stream.profile.clear();
  for (int h = 0; h < 8; ++h)
    s.orders.stream.profile.push_back(RatePiece{Millis{h * 3'600'000LL}, hourly[h]});
  return s;
}

Result<Scenario> apply_scenario_yaml(const Scenario& base, const std::string& yaml_text,
                                     const std::string& source) {
  auto s = apply_text_unvalidated(base, yaml_text, source);
  if (!s) return s;
  if (auto st = validate_scenario(*s); !st)
    return Error{fmt::format("{}: {}", source, st.error().message)};
  return s;
}

Result<Scenario> load_scenario_file(const std::string& path) {
  auto doc = read_scenario_document(path);
  if (!doc) return doc.error();
  auto s = apply_document_unvalidated(default_scenario(), *doc, path);
  if (!s) return s;
  if (auto st = validate_scenario(*s); !st)
    return Error{fmt::format("{}: {}", path, st.error().message)};
  return s;
}

Result<Scenario> apply_override(const Scenario& base, const std::string& assignment) {
  auto s = override_unvalidated(base, assignment);
  if (!s) return s;
  if (auto st = validate_scenario(*s); !st)
    return Error{fmt::format("--set {}: {}", assignment, st.error().message)};
  return s;
}

Result<Scenario> resolve_scenario(const std::string& scenario_file,
                                  const std::vector<std::string>& overrides) {
  Scenario s = default_scenario();
  std::string source = "the default scenario";
  if (!scenario_file.empty()) {
    auto doc = read_scenario_document(scenario_file);
    if (!doc) return doc.error();
    auto loaded = apply_document_unvalidated(s, *doc, scenario_file);
    if (!loaded) return loaded.error();
    s = std::move(loaded).value();
    source = scenario_file;
  }
  // A repeated key in a file is an error; a repeated --set is too, rather
  // than the last one silently winning.
  std::map<std::string, std::string_view> given;
  for (const auto& assignment : overrides) {
    const std::string key = assignment.substr(0, assignment.find('='));
    if (auto [it, fresh] = given.emplace(key, assignment); !fresh)
      return Error{fmt::format("--set {}: given twice ('{}' and '{}'): give it once", key,
                               it->second, assignment)};
  }
  for (const auto& assignment : overrides) {
    auto next = override_unvalidated(s, assignment);
    if (!next) return next.error();
    s = std::move(next).value();
  }
  // Cross-key checks once, after every override: `--set layout.source=folder
  // --set layout.path=site/` is valid although its first half alone is not.
  if (auto st = validate_scenario(s); !st) {
    if (overrides.empty()) return Error{fmt::format("{}: {}", source, st.error().message)};
    return Error{fmt::format("{} with the --set overrides: {}", source, st.error().message)};
  }
  return s;
}

Status validate_scenario(const Scenario& s) {
  if (s.shift.count() <= 0) return Error{"shift: expected a duration > 0"};
  if (s.warm_up < Millis{0} || s.warm_up >= s.shift)
    return Error{fmt::format("warm_up: expected a duration >= 0 and less than shift ({}), got {}",
                             format_duration(s.shift), format_duration(s.warm_up))};
  if (s.layout.routing_resolution_m < 0.05 || s.layout.routing_resolution_m > 5)
    return Error{"layout.routing_resolution: expected 0.05 .. 5 m"};
  if (s.layout.source != LayoutSource::kGenerate && s.layout.path.empty())
    return Error{"layout.path: required when layout.source is folder or ros_map"};
  if (s.layout.source == LayoutSource::kRosMap &&
      (s.layout.fiducials.empty() || s.layout.bins.empty()))
    return Error{"layout.fiducials, layout.bins: required when layout.source is ros_map"};
  const LayoutParams& g = s.layout.generate;
  if (s.layout.source == LayoutSource::kGenerate) {
    if (g.middle_cross_aisles >= g.bays_per_side)
      return Error{fmt::format(
          "layout.generate.middle_cross_aisles: expected fewer than bays_per_side ({}), got {}",
          g.bays_per_side, g.middle_cross_aisles)};
    if (2 * g.fiducial_offset_m >= g.aisle_width_m)
      return Error{
          fmt::format("layout.generate.fiducial_offset: expected less than half the aisle width "
                      "({} m), got {} m",
                      g.aisle_width_m / 2, g.fiducial_offset_m)};
  }
  if (s.layout.slotting.min_quantity > s.layout.slotting.max_quantity)
    return Error{
        fmt::format("layout.slotting.min_quantity: expected at most max_quantity ({}), got {}",
                    s.layout.slotting.max_quantity, s.layout.slotting.min_quantity)};
  if (s.orders.source == OrderSource::kCsv && s.orders.csv.empty())
    return Error{"orders.csv: required when orders.source is csv"};
  const FunctionMix& f = s.orders.stream.functions;
  if (!(f.pick + f.place + f.maintenance > 0))
    return Error{
        "orders.functions: expected pick, place and maintenance shares with a positive sum"};
  if (s.orders.saturation && s.orders.source != OrderSource::kPoisson)
    return Error{"orders.saturation: needs orders.source poisson (generated orders)"};
  if (s.orders.source == OrderSource::kPoisson) {
    // Every released order keeps its record in the books: bound what a run
    // may hold in memory.
    constexpr double kMaxOrders = 2'000'000, kMaxLines = 20'000'000, kMaxUnits = 200'000'000;
    const double orders =
        s.orders.saturation ? static_cast<double>(saturation_order_count(s)) : expected_orders(s);
    const double lines = orders * mean_of(s.orders.stream.lines_per_order);
    const double units = lines * mean_of(s.orders.stream.units_per_line);
    // Under saturation the pool is sized by what the pickers could serve:
    // orders.rate_per_hour plays no part.
    if (orders > kMaxOrders && s.orders.saturation)
      return Error{fmt::format(
          "orders.saturation: the pool for {} pickers over a {} shift is about {:.3g} orders, over "
          "the limit of {:.0f}: lower pickers.count or shift, or raise orders.lines_per_order",
          s.pickers.count, format_duration(s.shift), orders, kMaxOrders)};
    if (orders > kMaxOrders)
      return Error{fmt::format(
          "orders.rate_per_hour: {} orders/h over a {} shift release about {:.3g} orders, over the "
          "limit of {:.0f}: lower orders.rate_per_hour or shift",
          s.orders.stream.orders_per_hour, format_duration(s.shift), orders, kMaxOrders)};
    if (lines > kMaxLines)
      return Error{
          fmt::format("orders.lines_per_order: about {:.3g} order lines over the shift, over the "
                      "limit of {:.0f}: "
                      "lower orders.lines_per_order, orders.rate_per_hour or shift",
                      lines, kMaxLines)};
    if (units > kMaxUnits)
      return Error{fmt::format(
          "orders.units_per_line: about {:.3g} units over the shift, over the limit of {:.0f}: "
          "lower orders.units_per_line, orders.rate_per_hour or shift",
          units, kMaxUnits)};
  }
  // Every layout has at least one station of each kind; the world checks
  // the layout's real counts (staff per station times stations).
  if (s.induction.staff + s.packing.staff > s.pickers.count)
    return Error{fmt::format(
        "induction.staff, packing.staff: {} + {} staff per station are drawn from pickers.count "
        "({}): expected at most that many",
        s.induction.staff, s.packing.staff, s.pickers.count)};
  if (auto st = validate(s.policy); !st) return Error{"policy." + st.error().message};
  if (s.output.time_series_interval.count() < 1000)
    return Error{"output.time_series_interval: expected at least 1s"};
  if (s.shift / s.output.time_series_interval > 1'000'000)
    return Error{fmt::format(
        "output.time_series_interval: {} over a {} shift gives over 1000000 bins: expected a "
        "longer interval",
        format_duration(s.output.time_series_interval), format_duration(s.shift))};
  if (s.policy.rule == NextItemRule::kWeighted) {
    const auto& w = s.policy.weights;
    if (w.population + w.density + w.ratio + w.active_locations <= 0)
      return Error{"policy.weights: the weighted rule needs at least one weight > 0"};
  }
  return {};
}

bool pickers_patrol(const PickerSection& pickers) {
  switch (pickers.patrol) {
    case PatrolMode::kOn:
      return true;
    case PatrolMode::kOff:
      return false;
    case PatrolMode::kAuto:
      break;
  }
  return pickers.awareness == PickerAwareness::kVisibility;
}

size_t saturation_order_count(const Scenario& s) {
  const auto& p = s.pickers;
  const double lines_per_order = std::max(1.0, mean_of(s.orders.stream.lines_per_order));
  const double line_s =
      std::max(0.1, mean_of(p.pick_time_per_line_s) +
                        mean_of(s.orders.stream.units_per_line) * mean_of(p.pick_time_per_unit_s));
  const double servable_lines =
      static_cast<double>(std::max(1, p.count)) * to_seconds(s.shift) / line_s;
  const double orders = 1.5 * servable_lines / lines_per_order +
                        static_cast<double>(s.robots.count) * s.order_server.totes_per_robot + 100;
  return static_cast<size_t>(std::min(orders, 1e9));
}

std::string scenario_to_yaml_with_absolute_paths(const Scenario& scenario) {
  Scenario s = scenario;
  s.file_dir.clear();
  for (std::string* path : {&s.layout.path, &s.layout.fiducials, &s.layout.bins, &s.layout.stations,
                            &s.layout.slotting_csv, &s.orders.csv}) {
    if (path->empty()) continue;
    std::error_code ec;
    const auto absolute = std::filesystem::absolute(*path, ec);
    if (!ec) *path = absolute.lexically_normal().string();
  }
  return scenario_to_yaml(s);
}

std::string scenario_to_yaml(const Scenario& scenario) {
  YAML::Node root(YAML::NodeType::Map);
  for (const KeyDef& key : scenario_schema()) set_path(root, key.path, key.write(scenario));
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

}  // namespace fleetpick::sim
