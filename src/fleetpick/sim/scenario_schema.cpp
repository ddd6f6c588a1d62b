#include "fleetpick/sim/scenario_schema.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "fleetpick/config/yaml.h"
#include "fleetpick/core/csv.h"

namespace fleetpick::sim {

Error ReadContext::error(const YAML::Node& node, std::string_view key,
                         std::string_view what) const {
  if (has_marks) return yaml::error_at(source, node, key, what);
  return Error{fmt::format("{}: {}: {}", source, key, what)};
}

namespace {

// ------------------------------------------------------------ scalars -----

std::string got(const YAML::Node& node) { return yaml::describe(node); }

Result<std::string> scalar_text(const ReadContext& ctx, const YAML::Node& node,
                                std::string_view key, std::string_view expected) {
  if (!node.IsScalar())
    return ctx.error(node, key, fmt::format("expected {}, got {}", expected, got(node)));
  return node.Scalar();
}

// A quoted scalar ("12", '12') is a string in YAML, and in the JSON a tool
// makes of the file: a count or a switch written so is a slip worth naming.
bool is_quoted(const YAML::Node& node) { return node.IsScalar() && node.Tag() == "!"; }

Error quoted_value(const ReadContext& ctx, const YAML::Node& node, std::string_view key,
                   std::string_view expected) {
  return ctx.error(node, key,
                   fmt::format("expected {}, got the quoted string \"{}\": write it without quotes",
                               expected, node.Scalar()));
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  return s;
}

std::optional<double> to_double(std::string_view s) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double v = 0;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc{} || ptr != s.data() + s.size() || !std::isfinite(v))
    return std::nullopt;
  return v;
}

// A number with an optional unit suffix from `units` ("10m", "1.2m/s", "10").
std::optional<double> to_double_with_unit(std::string_view s,
                                          const std::vector<std::string_view>& units) {
  s = trim(s);
  for (std::string_view unit : units) {
    if (s.size() > unit.size() && s.substr(s.size() - unit.size()) == unit) {
      if (auto v = to_double(s.substr(0, s.size() - unit.size()))) return v;
    }
  }
  return to_double(s);
}

// Shortest text that reads back as the same double (1.4, not 1.3999999999999999).
std::string number_text(double v) { return fmt::format("{}", v); }

YAML::Node text_node(std::string text) { return YAML::Node(std::move(text)); }

YAML::Node flow(YAML::Node n) {
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

std::string range_text(double lo, double hi, std::string_view unit) {
  return unit.empty() ? fmt::format("{}..{}", lo, hi) : fmt::format("{}..{} {}", lo, hi, unit);
}

// ----------------------------------------------------- field binding -----

// The distributions' own checks name the key; ctx.error names it too.
std::string without_key(const std::string& message, const std::string& key) {
  const std::string prefix = key + ": ";
  return message.rfind(prefix, 0) == 0 ? message.substr(prefix.size()) : message;
}

// A key binds to a field through an accessor `[](auto& s) -> auto& {...}`,
// which works on both `Scenario&` (reading) and `const Scenario&` (writing).
#define FP_FIELD(member) \
  [](auto& s) -> auto& { return s.member; }

template <typename Access>
using FieldOf = std::remove_cvref_t<decltype(std::declval<Access>()(std::declval<Scenario&>()))>;

template <typename T>
std::string integer_type_name() {
  return fmt::format("integer ({}int{})", std::is_signed_v<T> ? "" : "u", sizeof(T) * 8);
}

template <typename Access>
KeyDef integer_key(std::string path, Access access, int64_t lo, int64_t hi, std::string unit,
                   std::string doc) {
  using T = FieldOf<Access>;
  static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>);
  // A range wider than the field would narrow silently: refuse the schema.
  if (std::cmp_less(lo, std::numeric_limits<T>::min()) ||
      std::cmp_greater(hi, std::numeric_limits<T>::max()))
    throw std::logic_error("scenario schema: range of " + path + " does not fit its field");
  KeyDef k;
  k.path = std::move(path);
  k.type = integer_type_name<T>();
  k.unit = std::move(unit);
  k.range = fmt::format("{}..{}", lo, hi);
  k.doc = std::move(doc);
  k.read = [access, lo, hi, key = k.path](const ReadContext& ctx, const YAML::Node& node,
                                          Scenario& s) -> Status {
    const std::string expected = fmt::format("an integer in {}..{}", lo, hi);
    auto text = scalar_text(ctx, node, key, expected);
    if (!text) return text.error();
    if (is_quoted(node)) return quoted_value(ctx, node, key, expected);
    std::string_view t = trim(*text);
    if (!t.empty() && t.front() == '+') t.remove_prefix(1);
    int64_t v = 0;
    auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || ec != std::errc{} || ptr != t.data() + t.size() || v < lo || v > hi)
      return ctx.error(node, key, fmt::format("expected {}, got '{}'", expected, *text));
    access(s) = static_cast<T>(v);
    return {};
  };
  k.write = [access](const Scenario& s) { return text_node(fmt::format("{}", access(s))); };
  return k;
}

// Physical dimension of a plain number key: which unit suffixes it accepts.
enum class Dim { kNone, kDistance, kSpeed };

std::vector<std::string_view> units_of(Dim dim) {
  switch (dim) {
    case Dim::kDistance:
      return {"m"};
    case Dim::kSpeed:
      return {"m/s"};
    case Dim::kNone:
      break;
  }
  return {};
}

const char* type_of(Dim dim) {
  switch (dim) {
    case Dim::kDistance:
      return "a distance";
    case Dim::kSpeed:
      return "a speed";
    case Dim::kNone:
      break;
  }
  return "a number";
}

template <typename Access>
KeyDef number_key(std::string path, Access access, Dim dim, double lo, double hi, std::string unit,
                  std::string doc) {
  static_assert(std::is_same_v<FieldOf<Access>, double>);
  KeyDef k;
  k.path = std::move(path);
  k.type = std::string(type_of(dim)).substr(2);  // "distance", not "a distance"
  k.unit = std::move(unit);
  k.range = range_text(lo, hi, k.unit);
  k.doc = std::move(doc);
  k.read = [access, dim, lo, hi, key = k.path, unit = k.unit](
               const ReadContext& ctx, const YAML::Node& node, Scenario& s) -> Status {
    const std::string expected = fmt::format("{} in {}", type_of(dim), range_text(lo, hi, unit));
    auto text = scalar_text(ctx, node, key, expected);
    if (!text) return text.error();
    // "10m" is text with a unit, quoted or not; a quoted bare "10" is not.
    if (is_quoted(node) && to_double(*text)) return quoted_value(ctx, node, key, expected);
    const auto v = to_double_with_unit(*text, units_of(dim));
    if (!v || *v < lo || *v > hi)
      return ctx.error(node, key, fmt::format("expected {}, got '{}'", expected, *text));
    access(s) = *v;
    return {};
  };
  k.write = [access](const Scenario& s) { return text_node(number_text(access(s))); };
  return k;
}

// A number with no unit other than 0. For keys of shift length ("shift: 8")
// a bare number read as seconds is never what was meant, so they need one.
bool is_bare_nonzero_number(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  return !text.empty() && end == text.c_str() + text.size() && v != 0;
}

Error unit_needed(const ReadContext& ctx, const YAML::Node& node, const std::string& key,
                  const std::string& text) {
  return ctx.error(node, key,
                   fmt::format("'{}' has no unit: write {}h, {}min or {}s (a bare number would be "
                               "seconds)",
                               text, text, text, text));
}

enum class BareNumber { kSeconds, kRefused };

template <typename Access>
KeyDef duration_key(std::string path, Access access, Millis lo, Millis hi, std::string doc,
                    BareNumber bare = BareNumber::kSeconds) {
  static_assert(std::is_same_v<FieldOf<Access>, Millis>);
  KeyDef k;
  k.path = std::move(path);
  k.type = "duration";
  k.range = fmt::format("{}..{}", format_duration(lo), format_duration(hi));
  k.doc = std::move(doc);
  k.read = [access, lo, hi, bare, key = k.path, range = k.range](
               const ReadContext& ctx, const YAML::Node& node, Scenario& s) -> Status {
    const std::string expected =
        fmt::format("a duration in {} (like 90s, 1.5min, 8h, 250ms)", range);
    auto text = scalar_text(ctx, node, key, expected);
    if (!text) return text.error();
    if (bare == BareNumber::kRefused && is_bare_nonzero_number(*text))
      return unit_needed(ctx, node, key, *text);
    auto d = parse_duration(*text);
    if (!d || *d < lo || *d > hi)
      return ctx.error(node, key, fmt::format("expected {}, got '{}'", expected, *text));
    access(s) = *d;
    return {};
  };
  k.write = [access](const Scenario& s) { return text_node(format_duration(access(s))); };
  return k;
}

template <typename Access>
KeyDef bool_key(std::string path, Access access, std::string doc) {
  KeyDef k;
  k.path = std::move(path);
  k.type = "boolean";
  k.doc = std::move(doc);
  k.read = [access, key = k.path](const ReadContext& ctx, const YAML::Node& node,
                                  Scenario& s) -> Status {
    auto text = scalar_text(ctx, node, key, "true or false");
    if (!text) return text.error();
    if (is_quoted(node)) return quoted_value(ctx, node, key, "true or false");
    if (*text == "true" || *text == "yes" || *text == "on") {
      access(s) = true;
    } else if (*text == "false" || *text == "no" || *text == "off") {
      access(s) = false;
    } else {
      return ctx.error(node, key, fmt::format("expected true or false, got '{}'", *text));
    }
    return {};
  };
  k.write = [access](const Scenario& s) { return text_node(access(s) ? "true" : "false"); };
  return k;
}

// A string; a path (is_path) given in a file resolves against the file's folder.
template <typename Access>
KeyDef string_key(std::string path, Access access, bool is_path, std::string doc) {
  KeyDef k;
  k.path = std::move(path);
  k.type = is_path ? "path" : "string";
  k.range = "up to 4096 characters";
  k.doc = std::move(doc);
  k.read = [access, is_path, key = k.path](const ReadContext& ctx, const YAML::Node& node,
                                           Scenario& s) -> Status {
    auto text = scalar_text(ctx, node, key, is_path ? "a file path" : "a string");
    if (!text) return text.error();
    if (text->size() > 4096) return ctx.error(node, key, "expected at most 4096 characters");
    std::string value = *text;
    if (is_path && !value.empty() && std::filesystem::path(value).is_relative()) {
      if (!ctx.base_dir.empty()) {
        value = (ctx.base_dir / value).string();
        s.file_dir = ctx.base_dir.string();
      } else if (!s.file_dir.empty()) {
        // A --set path is the current folder's: written relative to the
        // file's, it would read as another file.
        std::error_code ec;
        const auto absolute = std::filesystem::absolute(value, ec);
        if (!ec) value = absolute.string();
      }
    }
    access(s) = std::move(value);
    return {};
  };
  k.write = [access, is_path](const Scenario& s) {
    const std::string& value = access(s);
    const std::string prefix = s.file_dir + "/";
    if (is_path && !s.file_dir.empty() && value.starts_with(prefix))
      return text_node(value.substr(prefix.size()));
    return text_node(value);
  };
  return k;
}

template <typename E>
using Options = std::vector<std::pair<std::string, E>>;

template <typename E>
std::string option_names(const Options<E>& options) {
  std::string names;
  for (const auto& [name, value] : options) names += (names.empty() ? "" : ", ") + name;
  return names;
}

template <typename Access>
KeyDef choice_key(std::string path, Access access, Options<FieldOf<Access>> options,
                  std::string doc) {
  KeyDef k;
  k.path = std::move(path);
  k.type = "choice";
  k.range = option_names(options);
  k.doc = std::move(doc);
  k.read = [access, options, key = k.path](const ReadContext& ctx, const YAML::Node& node,
                                           Scenario& s) -> Status {
    const std::string expected = "one of " + option_names(options);
    auto text = scalar_text(ctx, node, key, expected);
    if (!text) return text.error();
    for (const auto& [name, value] : options) {
      if (*text == name) {
        access(s) = value;
        return {};
      }
    }
    return ctx.error(node, key, fmt::format("expected {}, got '{}'", expected, *text));
  };
  k.write = [access, options](const Scenario& s) {
    for (const auto& [name, value] : options)
      if (value == access(s)) return text_node(name);
    return text_node("?");
  };
  return k;
}

constexpr double kPointLimit = 100'000;  // metres: a 100 km site is no warehouse

template <typename Access>
KeyDef point_key(std::string path, Access access, std::string doc) {
  KeyDef k;
  k.path = std::move(path);
  k.type = "point or ~";
  k.unit = "m";
  k.range = fmt::format("[x, y], each in -{0}..{0} m", kPointLimit);
  k.doc = std::move(doc);
  k.read = [access, key = k.path, range = k.range](const ReadContext& ctx, const YAML::Node& node,
                                                   Scenario& s) -> Status {
    if (node.IsNull() || (node.IsScalar() && (node.Scalar() == "~" || node.Scalar() == "null"))) {
      access(s).reset();
      return {};
    }
    if (!node.IsSequence() || node.size() != 2)
      return ctx.error(node, key, fmt::format("expected [x, y] in metres or ~, got {}", got(node)));
    double xy[2];
    for (size_t i = 0; i < 2; ++i) {
      const auto v =
          node[i].IsScalar() ? to_double_with_unit(node[i].Scalar(), {"m"}) : std::nullopt;
      if (!v || std::abs(*v) > kPointLimit)
        return ctx.error(node[i], fmt::format("{}[{}]", key, i),
                         fmt::format("expected a coordinate in -{0}..{0} m, got {1}", kPointLimit,
                                     got(node[i])));
      xy[i] = *v;
    }
    access(s) = Point2{xy[0], xy[1]};
    return {};
  };
  k.write = [access](const Scenario& s) {
    const auto& p = access(s);
    if (!p) return YAML::Node(YAML::NodeType::Null);
    YAML::Node n(YAML::NodeType::Sequence);
    n.push_back(number_text(p->x));
    n.push_back(number_text(p->y));
    return flow(n);
  };
  return k;
}

// ------------------------------------------------------ distributions -----

Status check_dist_keys(const ReadContext& ctx, const YAML::Node& node, const std::string& key,
                       std::initializer_list<std::string_view> allowed) {
  std::set<std::string> seen;
  for (const auto& kv : node) {
    const std::string name = kv.first.Scalar();
    bool ok = false;
    for (std::string_view a : allowed) ok = ok || a == name;
    if (!ok) {
      std::string list;
      for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      return ctx.error(kv.first, key + "." + name,
                       fmt::format("unknown key (expected one of {})", list));
    }
    if (!seen.insert(name).second) return ctx.error(kv.first, key + "." + name, "duplicate key");
  }
  return {};
}

constexpr size_t kMaxEmpiricalValues = 1'000'000;

// The values of an empirical distribution: a list, or a CSV column.
Result<std::vector<std::pair<std::string, YAML::Node>>> empirical_values(const ReadContext& ctx,
                                                                         const YAML::Node& node,
                                                                         const std::string& key) {
  std::vector<std::pair<std::string, YAML::Node>> values;  // (where, value node)
  if (node["values"]) {
    const YAML::Node list = node["values"];
    if (!list.IsSequence() || list.size() == 0)
      return ctx.error(list, key + ".values",
                       fmt::format("expected a non-empty list, got {}", got(list)));
    if (list.size() > kMaxEmpiricalValues)
      return ctx.error(list, key + ".values",
                       fmt::format("expected at most {} values", kMaxEmpiricalValues));
    for (size_t i = 0; i < list.size(); ++i)
      values.emplace_back(fmt::format("{}.values[{}]", key, i), list[i]);
    return values;
  }
  if (!node["csv"] || !node["column"])
    return ctx.error(node, key, "empirical distribution needs 'values', or 'csv' and 'column'");
  auto file = scalar_text(ctx, node["csv"], key + ".csv", "a file path");
  if (!file) return file.error();
  auto column = scalar_text(ctx, node["column"], key + ".column", "a column name");
  if (!column) return column.error();
  std::filesystem::path p(*file);
  if (p.is_relative() && !ctx.base_dir.empty()) p = ctx.base_dir / p;
  auto table = read_csv_file(p.string());
  if (!table) return table.error();
  auto c = table->column(*column);
  if (!c) return c.error();
  if (table->rows.empty())
    return ctx.error(node["csv"], key + ".csv", fmt::format("{}: no rows", p.string()));
  if (table->rows.size() > kMaxEmpiricalValues)
    return ctx.error(node["csv"], key + ".csv",
                     fmt::format("{}: expected at most {} rows", p.string(), kMaxEmpiricalValues));
  for (const auto& row : table->rows)
    values.emplace_back(fmt::format("{}:{}: column '{}'", p.string(), row.line, *column),
                        YAML::Node(table->text(row, *c)));
  return values;
}

// A duration distribution (seconds), every parameter within [lo, hi].
template <typename Access>
KeyDef duration_dist_key(std::string path, Access access, Millis lo, Millis hi, std::string doc) {
  static_assert(std::is_same_v<FieldOf<Access>, ContinuousDist>);
  KeyDef k;
  k.path = std::move(path);
  k.type = "duration distribution";
  k.unit = "s";
  k.range = fmt::format("parameters in {}..{}", format_duration(lo), format_duration(hi));
  k.doc = std::move(doc);
  k.read = [access, lo, hi, key = k.path](const ReadContext& ctx, const YAML::Node& node,
                                          Scenario& s) -> Status {
    const std::string range = fmt::format("{}..{}", format_duration(lo), format_duration(hi));
    auto seconds = [&](const YAML::Node& n, const std::string& where,
                       bool in_file) -> Result<double> {
      const std::string expected = fmt::format("a duration in {}", range);
      if (!n.IsScalar())
        return ctx.error(n, where, fmt::format("expected {}, got {}", expected, got(n)));
      auto d = parse_duration(n.Scalar());
      if (!d || *d < lo || *d > hi) {
        if (in_file)
          return Error{fmt::format("{}: expected {}, got '{}'", where, expected, n.Scalar())};
        return ctx.error(n, where, fmt::format("expected {}, got '{}'", expected, n.Scalar()));
      }
      return to_seconds(*d);
    };
    ContinuousDist dist;
    if (node.IsScalar()) {  // shorthand: a fixed duration
      auto v = seconds(node, key, false);
      if (!v) return v.error();
      dist = Fixed{*v};
    } else {
      if (!node.IsMap() || !node["dist"])
        return ctx.error(
            node, key,
            fmt::format("expected a duration or {{dist: NAME, ...}}, got {}", got(node)));
      auto kind = scalar_text(ctx, node["dist"], key + ".dist", "a distribution name");
      if (!kind) return kind.error();
      auto param = [&](const char* name) -> Result<double> {
        if (!node[name])
          return ctx.error(node, key, fmt::format("distribution '{}' needs '{}'", *kind, name));
        return seconds(node[name], key + "." + name, false);
      };
#define FP_PARAM(var, name)   \
  auto var##_r = param(name); \
  if (!var##_r) return var##_r.error();
      if (*kind == "fixed") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "value"}); !st) return st;
        FP_PARAM(v, "value");
        dist = Fixed{*v_r};
      } else if (*kind == "uniform") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "lo", "hi"}); !st) return st;
        FP_PARAM(a, "lo");
        FP_PARAM(b, "hi");
        dist = Uniform{*a_r, *b_r};
      } else if (*kind == "triangular") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "lo", "mode", "hi"}); !st) return st;
        FP_PARAM(a, "lo");
        FP_PARAM(m, "mode");
        FP_PARAM(b, "hi");
        dist = Triangular{*a_r, *m_r, *b_r};
      } else if (*kind == "exponential") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "mean"}); !st) return st;
        FP_PARAM(m, "mean");
        dist = Exponential{*m_r};
      } else if (*kind == "lognormal") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "mean", "sd"}); !st) return st;
        FP_PARAM(m, "mean");
        FP_PARAM(sd, "sd");
        dist = Lognormal{*m_r, *sd_r};
      } else if (*kind == "empirical") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "values", "csv", "column"}); !st)
          return st;
        auto values = empirical_values(ctx, node, key);
        if (!values) return values.error();
        Empirical e;
        e.values.reserve(values->size());
        for (const auto& [where, n] : *values) {
          auto v = seconds(n, where, !node["values"]);
          if (!v) return v.error();
          e.values.push_back(*v);
        }
        dist = std::move(e);
      } else {
        return ctx.error(
            node["dist"], key + ".dist",
            fmt::format("expected one of fixed, uniform, triangular, exponential, lognormal, "
                        "empirical, got '{}'",
                        *kind));
      }
#undef FP_PARAM
    }
    if (auto st = validate(dist, key); !st)
      return ctx.error(node, key, without_key(st.error().message, key));
    access(s) = std::move(dist);
    return {};
  };
  k.write = [access](const Scenario& s) {
    auto secs = [](double v) {
      const Millis ms = from_seconds(v);
      if (std::abs(to_seconds(ms) - v) < 1e-9) return format_duration(ms);
      return fmt::format("{}s", v);
    };
    YAML::Node n;
    std::visit(
        [&](const auto& d) {
          using T = std::decay_t<decltype(d)>;
          if constexpr (std::is_same_v<T, Fixed>) {
            n["dist"] = "fixed";
            n["value"] = secs(d.value);
          } else if constexpr (std::is_same_v<T, Uniform>) {
            n["dist"] = "uniform";
            n["lo"] = secs(d.lo);
            n["hi"] = secs(d.hi);
          } else if constexpr (std::is_same_v<T, Triangular>) {
            n["dist"] = "triangular";
            n["lo"] = secs(d.lo);
            n["mode"] = secs(d.mode);
            n["hi"] = secs(d.hi);
          } else if constexpr (std::is_same_v<T, Exponential>) {
            n["dist"] = "exponential";
            n["mean"] = secs(d.mean);
          } else if constexpr (std::is_same_v<T, Lognormal>) {
            n["dist"] = "lognormal";
            n["mean"] = secs(d.mean);
            n["sd"] = secs(d.sd);
          } else {
            n["dist"] = "empirical";
            YAML::Node values(YAML::NodeType::Sequence);
            for (double v : d.values) values.push_back(secs(v));
            n["values"] = flow(values);
          }
        },
        access(s));
    return n;
  };
  return k;
}

// A count distribution whose every value (and mean) lies in [lo, hi].
template <typename Access>
KeyDef count_dist_key(std::string path, Access access, int64_t lo, int64_t hi, std::string unit,
                      std::string doc) {
  static_assert(std::is_same_v<FieldOf<Access>, DiscreteDist>);
  KeyDef k;
  k.path = std::move(path);
  k.type = "count distribution";
  k.unit = std::move(unit);
  k.range = fmt::format("values in {}..{}", lo, hi);
  k.doc = std::move(doc);
  k.read = [access, lo, hi, key = k.path](const ReadContext& ctx, const YAML::Node& node,
                                          Scenario& s) -> Status {
    const std::string expected = fmt::format("an integer in {}..{}", lo, hi);
    auto count = [&](const YAML::Node& n, const std::string& where,
                     bool in_file) -> Result<int64_t> {
      std::string_view t = n.IsScalar() ? trim(n.Scalar()) : std::string_view{};
      int64_t v = 0;
      auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
      if (t.empty() || ec != std::errc{} || ptr != t.data() + t.size() || v < lo || v > hi) {
        if (in_file) return Error{fmt::format("{}: expected {}, got {}", where, expected, got(n))};
        return ctx.error(n, where, fmt::format("expected {}, got {}", expected, got(n)));
      }
      return v;
    };
    DiscreteDist dist;
    if (node.IsScalar()) {
      auto v = count(node, key, false);
      if (!v) return v.error();
      dist = FixedCount{*v};
    } else {
      if (!node.IsMap() || !node["dist"])
        return ctx.error(
            node, key,
            fmt::format("expected an integer or {{dist: NAME, ...}}, got {}", got(node)));
      auto kind = scalar_text(ctx, node["dist"], key + ".dist", "a distribution name");
      if (!kind) return kind.error();
      auto param = [&](const char* name) -> Result<int64_t> {
        if (!node[name])
          return ctx.error(node, key, fmt::format("distribution '{}' needs '{}'", *kind, name));
        return count(node[name], key + "." + name, false);
      };
      if (*kind == "fixed") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "value"}); !st) return st;
        auto v = param("value");
        if (!v) return v.error();
        dist = FixedCount{*v};
      } else if (*kind == "uniform") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "lo", "hi"}); !st) return st;
        auto a = param("lo");
        if (!a) return a.error();
        auto b = param("hi");
        if (!b) return b.error();
        dist = UniformCount{*a, *b};
      } else if (*kind == "geometric" || *kind == "poisson") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "mean", "min"}); !st) return st;
        int64_t min = *kind == "geometric" ? 1 : 0;
        if (node["min"]) {
          auto m = count(node["min"], key + ".min", false);
          if (!m) return m.error();
          min = *m;
        }
        if (min < lo)
          return ctx.error(node, key + ".min",
                           fmt::format("expected an integer in {}..{}", lo, hi));
        if (!node["mean"])
          return ctx.error(node, key, fmt::format("distribution '{}' needs 'mean'", *kind));
        const YAML::Node mean_node = node["mean"];
        const auto mean = mean_node.IsScalar() ? to_double(mean_node.Scalar()) : std::nullopt;
        if (!mean || *mean < static_cast<double>(min) || *mean > static_cast<double>(hi))
          return ctx.error(mean_node, key + ".mean",
                           fmt::format("expected a mean in {}..{} (min..{}), got {}", min, hi, hi,
                                       got(mean_node)));
        if (*kind == "geometric") {
          dist = GeometricCount{*mean, min};
        } else {
          dist = PoissonCount{*mean, min};
        }
      } else if (*kind == "empirical") {
        if (auto st = check_dist_keys(ctx, node, key, {"dist", "values", "csv", "column"}); !st)
          return st;
        auto values = empirical_values(ctx, node, key);
        if (!values) return values.error();
        EmpiricalCount e;
        e.values.reserve(values->size());
        for (const auto& [where, n] : *values) {
          auto v = count(n, where, !node["values"]);
          if (!v) return v.error();
          e.values.push_back(*v);
        }
        dist = std::move(e);
      } else {
        return ctx.error(
            node["dist"], key + ".dist",
            fmt::format("expected one of fixed, uniform, geometric, poisson, empirical, got '{}'",
                        *kind));
      }
    }
    if (auto st = validate(dist, key); !st)
      return ctx.error(node, key, without_key(st.error().message, key));
    access(s) = std::move(dist);
    return {};
  };
  k.write = [access](const Scenario& s) {
    YAML::Node n;
    std::visit(
        [&](const auto& d) {
          using T = std::decay_t<decltype(d)>;
          if constexpr (std::is_same_v<T, FixedCount>) {
            n["dist"] = "fixed";
            n["value"] = fmt::format("{}", d.value);
          } else if constexpr (std::is_same_v<T, UniformCount>) {
            n["dist"] = "uniform";
            n["lo"] = fmt::format("{}", d.lo);
            n["hi"] = fmt::format("{}", d.hi);
          } else if constexpr (std::is_same_v<T, GeometricCount> ||
                               std::is_same_v<T, PoissonCount>) {
            n["dist"] = std::is_same_v<T, GeometricCount> ? "geometric" : "poisson";
            n["mean"] = number_text(d.mean);
            n["min"] = fmt::format("{}", d.min);
          } else {
            n["dist"] = "empirical";
            YAML::Node values(YAML::NodeType::Sequence);
            for (auto v : d.values) values.push_back(fmt::format("{}", v));
            n["values"] = flow(values);
          }
        },
        access(s));
    return n;
  };
  return k;
}

// ------------------------------------------------------ special keys -----

constexpr Millis kMaxShift{Millis{7LL * 24 * 3'600'000}};  // one week
constexpr size_t kMaxProfilePieces = 10'000;

KeyDef profile_key() {
  KeyDef k;
  k.path = "orders.profile";
  k.type = "list of {from, factor}";
  k.range = fmt::format("from in 0..{}, increasing, first 0; factor in 0..100; at most {} pieces",
                        format_duration(kMaxShift), kMaxProfilePieces);
  k.doc = "piecewise-constant multipliers of rate_per_hour; [] = flat";
  k.read = [key = k.path](const ReadContext& ctx, const YAML::Node& node, Scenario& s) -> Status {
    if (!node.IsSequence() && !node.IsNull())
      return ctx.error(node, key,
                       fmt::format("expected a list of {{from, factor}}, got {}", got(node)));
    if (node.size() > kMaxProfilePieces)
      return ctx.error(node, key, fmt::format("expected at most {} pieces", kMaxProfilePieces));
    std::vector<RatePiece> pieces;
    for (size_t i = 0; i < node.size(); ++i) {
      const std::string p = fmt::format("{}[{}]", key, i);
      const YAML::Node item = node[i];
      if (!item.IsMap())
        return ctx.error(item, p, fmt::format("expected {{from, factor}}, got {}", got(item)));
      if (auto st = check_dist_keys(ctx, item, p, {"from", "factor"}); !st) return st;
      if (!item["from"] || !item["factor"]) return ctx.error(item, p, "needs 'from' and 'factor'");
      if (item["from"].IsScalar() && is_bare_nonzero_number(item["from"].Scalar()))
        return unit_needed(ctx, item["from"], p + ".from", item["from"].Scalar());
      auto from = item["from"].IsScalar() ? parse_duration(item["from"].Scalar())
                                          : Result<Millis>(Error{""});
      if (!from || *from > kMaxShift)
        return ctx.error(item["from"], p + ".from",
                         fmt::format("expected a duration in 0s..{}, got {}",
                                     format_duration(kMaxShift), got(item["from"])));
      const auto factor =
          item["factor"].IsScalar() ? to_double(item["factor"].Scalar()) : std::nullopt;
      if (!factor || *factor < 0 || *factor > 100)
        return ctx.error(item["factor"], p + ".factor",
                         fmt::format("expected a factor in 0..100, got {}", got(item["factor"])));
      if (i == 0 && from->count() != 0)
        return ctx.error(item["from"], p + ".from",
                         "expected 0s: the first piece starts at the shift start");
      if (i > 0 && *from <= pieces.back().from)
        return ctx.error(item["from"], p + ".from",
                         fmt::format("expected a start after the previous piece's {}",
                                     format_duration(pieces.back().from)));
      pieces.push_back(RatePiece{*from, *factor});
    }
    s.orders.stream.profile = std::move(pieces);
    return {};
  };
  k.write = [](const Scenario& s) {
    YAML::Node list(YAML::NodeType::Sequence);
    for (const auto& p : s.orders.stream.profile) {
      YAML::Node n;
      n["from"] = format_duration(p.from);
      n["factor"] = number_text(p.factor);
      list.push_back(flow(n));
    }
    return list;
  };
  return k;
}

KeyDef abc_classes_key() {
  KeyDef k;
  k.path = "layout.slotting.abc_classes";
  k.type = "list of {sku_share, demand_share}";
  k.range = "shares in 0..1, 1 to 26 classes";
  k.doc = "for popularity abc: the SKU and demand share of each class, fastest first";
  k.read = [key = k.path](const ReadContext& ctx, const YAML::Node& node, Scenario& s) -> Status {
    if (!node.IsSequence() || node.size() == 0 || node.size() > 26)
      return ctx.error(
          node, key,
          fmt::format("expected a list of 1 to 26 {{sku_share, demand_share}}, got {}", got(node)));
    std::vector<AbcClass> classes;
    for (size_t i = 0; i < node.size(); ++i) {
      const std::string p = fmt::format("{}[{}]", key, i);
      const YAML::Node item = node[i];
      if (!item.IsMap())
        return ctx.error(item, p,
                         fmt::format("expected {{sku_share, demand_share}}, got {}", got(item)));
      if (auto st = check_dist_keys(ctx, item, p, {"sku_share", "demand_share"}); !st) return st;
      double share[2];
      const char* names[2] = {"sku_share", "demand_share"};
      for (int j = 0; j < 2; ++j) {
        const YAML::Node v = item[names[j]];
        const auto d = v.IsScalar() ? to_double(v.Scalar()) : std::nullopt;
        if (!d || *d < 0 || *d > 1)
          return ctx.error(v.IsDefined() ? v : item, p + "." + names[j],
                           fmt::format("expected a share in 0..1, got {}", got(v)));
        share[j] = *d;
      }
      classes.push_back(AbcClass{share[0], share[1]});
    }
    s.layout.slotting.abc_classes = std::move(classes);
    return {};
  };
  k.write = [](const Scenario& s) {
    YAML::Node list(YAML::NodeType::Sequence);
    for (const auto& c : s.layout.slotting.abc_classes) {
      YAML::Node n;
      n["sku_share"] = number_text(c.sku_share);
      n["demand_share"] = number_text(c.demand_share);
      list.push_back(flow(n));
    }
    return list;
  };
  return k;
}

constexpr int64_t kMaxSkus = 10'000'000;

KeyDef sku_count_key() {
  KeyDef k;
  k.path = "layout.slotting.sku_count";
  k.type = "integer (uint64) or ~";
  k.range = fmt::format("1..{}, at most the bins", kMaxSkus);
  k.doc = "SKUs slotted, one per bin; ~ = 80 % of the bins";
  k.read = [key = k.path](const ReadContext& ctx, const YAML::Node& node, Scenario& s) -> Status {
    if (node.IsNull() || (node.IsScalar() && (node.Scalar() == "~" || node.Scalar() == "null"))) {
      s.layout.slotting.sku_count.reset();
      return {};
    }
    std::string_view t = node.IsScalar() ? trim(node.Scalar()) : std::string_view{};
    int64_t v = 0;
    auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || ec != std::errc{} || ptr != t.data() + t.size() || v < 1 || v > kMaxSkus)
      return ctx.error(
          node, key, fmt::format("expected an integer in 1..{} or ~, got {}", kMaxSkus, got(node)));
    s.layout.slotting.sku_count = static_cast<size_t>(v);
    return {};
  };
  k.write = [](const Scenario& s) {
    const auto& n = s.layout.slotting.sku_count;
    return n ? text_node(fmt::format("{}", *n)) : YAML::Node(YAML::NodeType::Null);
  };
  return k;
}

// A choice whose names live with the enum (the dwell module's rules).
template <typename E, typename Access>
KeyDef named_choice_key(std::string path, Access access, std::vector<E> values, std::string doc) {
  Options<E> options;
  for (E v : values) options.emplace_back(std::string(to_string(v)), v);
  return choice_key(std::move(path), access, std::move(options), std::move(doc));
}

// --------------------------------------------------------------- keys -----

std::vector<KeyDef> build_schema() {
  constexpr Millis kHour{3'600'000};
  std::vector<KeyDef> keys;
  auto add = [&keys](KeyDef k) { keys.push_back(std::move(k)); };

  add(string_key("name", FP_FIELD(name), false, "shown in reports"));
  add(integer_key("seed", FP_FIELD(seed), 0, std::numeric_limits<int64_t>::max(), "",
                  "master seed; every entity's random stream derives from it"));
  add(duration_key(
      "shift", FP_FIELD(shift), Millis{1000}, kMaxShift,
      "simulated horizon; orders released after it are ignored, work in progress at the end is "
      "reported as open; needs a unit",
      BareNumber::kRefused));
  add(duration_key("warm_up", FP_FIELD(warm_up), Millis{0}, kMaxShift,
                   "every KPI is measured over [warm_up, shift): the start-up is left out; less "
                   "than `shift`; needs a unit",
                   BareNumber::kRefused));

  // layout
  add(choice_key("layout.source", FP_FIELD(layout.source),
                 {{"generate", LayoutSource::kGenerate},
                  {"folder", LayoutSource::kFolder},
                  {"ros_map", LayoutSource::kRosMap}},
                 "`generate` (parametric), `folder` (a layout folder, docs/layout.md), `ros_map` "
                 "(a ROS map_server "
                 "YAML + CSV tables)"));
  add(string_key("layout.path", FP_FIELD(layout.path), true,
                 "layout folder or `layout.yaml` (folder), map YAML (ros_map)"));
  add(string_key("layout.fiducials", FP_FIELD(layout.fiducials), true,
                 "fiducials CSV for `ros_map`"));
  add(string_key("layout.bins", FP_FIELD(layout.bins), true, "bins CSV for `ros_map`"));
  add(string_key("layout.stations", FP_FIELD(layout.stations), true,
                 "stations CSV for `ros_map` (optional)"));
  add(string_key("layout.slotting_csv", FP_FIELD(layout.slotting_csv), true,
                 "optional slotting table for `ros_map` (`sku,bin,quantity,popularity`); else "
                 "slotting is generated"));
  add(number_key("layout.routing_resolution", FP_FIELD(layout.routing_resolution_m), Dim::kDistance,
                 0.05, 5, "m", "occupancy-grid cell size for travel distances (docs/routing.md)"));

  const char* g = "layout.generate.";
  auto gk = [g](const char* k) { return std::string(g) + k; };
  add(string_key(gk("name"), FP_FIELD(layout.generate.name), false, "the generated layout's name"));
  add(integer_key(gk("aisles"), FP_FIELD(layout.generate.aisles), 1, 99, "",
                  "bin codes have two aisle digits"));
  add(integer_key(gk("bays_per_side"), FP_FIELD(layout.generate.bays_per_side), 1, 499, "",
                  "bays along each side of an aisle (three bay digits for both sides)"));
  add(number_key(gk("bay_width"), FP_FIELD(layout.generate.bay_width_m), Dim::kDistance, 0.2, 10,
                 "m", "width of one bay face"));
  add(number_key(gk("shelf_depth"), FP_FIELD(layout.generate.shelf_depth_m), Dim::kDistance, 0.1,
                 10, "m", "one shelf; between aisles two stand back to back"));
  add(number_key(gk("aisle_width"), FP_FIELD(layout.generate.aisle_width_m), Dim::kDistance, 0.5,
                 50, "m", ""));
  add(number_key(gk("front_cross_aisle"), FP_FIELD(layout.generate.front_cross_aisle_m),
                 Dim::kDistance, 0.5, 50, "m", ""));
  add(number_key(gk("back_cross_aisle"), FP_FIELD(layout.generate.back_cross_aisle_m),
                 Dim::kDistance, 0.5, 50, "m", ""));
  add(integer_key(gk("middle_cross_aisles"), FP_FIELD(layout.generate.middle_cross_aisles), 0, 498,
                  "", "cross aisles cutting every shelf run; fewer than bays_per_side"));
  add(number_key(gk("middle_cross_aisle_width"), FP_FIELD(layout.generate.middle_cross_aisle_m),
                 Dim::kDistance, 0.5, 50, "m", ""));
  add(integer_key(gk("bins_per_face"), FP_FIELD(layout.generate.bins_per_face), 1, 26, "",
                  "bins A.. per bay face (FIG. 7: A-F)"));
  add(number_key(gk("fiducial_offset"), FP_FIELD(layout.generate.fiducial_offset_m), Dim::kDistance,
                 0, 25, "m", "from the shelf face into the aisle; less than the aisle width"));
  add(number_key(gk("station_zone_depth"), FP_FIELD(layout.generate.station_zone_depth_m),
                 Dim::kDistance, 2, 1000, "m", "the area in front holding the stations"));
  add(integer_key(gk("induction_stations"), FP_FIELD(layout.generate.induction_stations), 0, 100,
                  "",
                  "all are used; stations.rule picks one per tour (docs/model.md \"Stations\")"));
  add(integer_key(gk("packing_stations"), FP_FIELD(layout.generate.packing_stations), 0, 100, "",
                  "all are used; stations.rule picks one per tour (docs/model.md \"Stations\")"));
  add(integer_key(gk("chargers"), FP_FIELD(layout.generate.chargers), 0, 1000, "",
                  "charger fiducials; used when charging.enabled (docs/model.md \"Charging\")"));
  add(point_key(gk("induction_at"), FP_FIELD(layout.generate.induction_at),
                "first induction station; ~ = automatic"));
  add(point_key(gk("packing_at"), FP_FIELD(layout.generate.packing_at),
                "first packing station; ~ = automatic"));
  add(point_key(gk("charging_at"), FP_FIELD(layout.generate.charging_at),
                "first charger; ~ = automatic"));
  add(number_key(gk("station_spacing"), FP_FIELD(layout.generate.station_spacing_m), Dim::kDistance,
                 0.5, 100, "m", "between stations of one kind"));
  add(number_key(gk("charger_spacing"), FP_FIELD(layout.generate.charger_spacing_m), Dim::kDistance,
                 0.5, 100, "m", "between chargers"));
  add(bool_key(gk("station_desks"), FP_FIELD(layout.generate.station_desks),
               "a desk obstacle behind each station"));

  add(sku_count_key());
  add(choice_key("layout.slotting.popularity", FP_FIELD(layout.slotting.popularity),
                 {{"zipf", PopularityModel::kZipf}, {"abc", PopularityModel::kAbc}},
                 "SKU popularity model"));
  add(number_key("layout.slotting.zipf_exponent", FP_FIELD(layout.slotting.zipf_exponent),
                 Dim::kNone, 0, 10, "", "weight of rank r is r^-s"));
  add(abc_classes_key());
  add(bool_key("layout.slotting.fast_movers_near_front",
               FP_FIELD(layout.slotting.fast_movers_near_front),
               "most popular SKUs nearest the packing station; else a seeded random placement"));
  add(integer_key("layout.slotting.min_quantity", FP_FIELD(layout.slotting.min_quantity), 1,
                  1'000'000, "units", "stock per bin, lower bound (informational)"));
  add(integer_key("layout.slotting.max_quantity", FP_FIELD(layout.slotting.max_quantity), 0,
                  1'000'000, "units", "stock per bin, upper bound (informational)"));
  add(integer_key("layout.slotting.seed", FP_FIELD(layout.slotting.seed), 0,
                  std::numeric_limits<int64_t>::max(), "",
                  "placement seed when not fast-movers-first"));

  // orders
  add(choice_key("orders.source", FP_FIELD(orders.source),
                 {{"poisson", OrderSource::kPoisson}, {"csv", OrderSource::kCsv}},
                 "`poisson` (generated) or `csv` (a WMS export)"));
  add(string_key("orders.csv", FP_FIELD(orders.csv), true,
                 "CSV with `order_id, release_s, sku, quantity[, function, priority, due_s]` "
                 "(docs/orders-csv.md)"));
  add(bool_key(
      "orders.saturation", FP_FIELD(orders.saturation),
      "an infinite backlog: each generated order is released when the order server takes it, so "
      "units/h is the maximum sustainable rate; rate_per_hour and profile are not used"));
  add(number_key("orders.rate_per_hour", FP_FIELD(orders.stream.orders_per_hour), Dim::kNone, 0,
                 1'000'000, "orders/h",
                 "base arrival rate (the orders a shift releases are also bounded, see below)"));
  add(profile_key());
  add(count_dist_key("orders.lines_per_order", FP_FIELD(orders.stream.lines_per_order), 1, 1000,
                     "lines", "lines per generated order"));
  add(count_dist_key("orders.units_per_line", FP_FIELD(orders.stream.units_per_line), 1, 100'000,
                     "units",
                     "units per generated line; a draw is clipped to 1..100000 like a WMS line"));
  add(number_key("orders.functions.pick", FP_FIELD(orders.stream.functions.pick), Dim::kNone, 0,
                 1e6, "share", "weight of pick lines (claim 2)"));
  add(number_key("orders.functions.place", FP_FIELD(orders.stream.functions.place), Dim::kNone, 0,
                 1e6, "share", "weight of place (put-away) lines"));
  add(number_key("orders.functions.maintenance", FP_FIELD(orders.stream.functions.maintenance),
                 Dim::kNone, 0, 1e6, "share", "weight of maintenance lines (e.g. a cycle count)"));
  add(duration_key("orders.due_after", FP_FIELD(orders.stream.due_after), Millis{0}, kMaxShift,
                   "due time after release (reported); 0s = none; needs a unit",
                   BareNumber::kRefused));
  add(number_key("orders.priority_share", FP_FIELD(orders.stream.priority_share), Dim::kNone, 0, 1,
                 "share", "orders with priority 1, served first by the order server"));

  add(integer_key("order_server.totes_per_robot", FP_FIELD(order_server.totes_per_robot), 1, 64, "",
                  "K: orders per order set (one tote each)"));
  add(choice_key(
      "order_server.sequencing", FP_FIELD(order_server.sequencing),
      {{"nn_2opt", SequencingMethod::kNearestNeighbor2Opt},
       {"s_shape", SequencingMethod::kSShape},
       {"as_given", SequencingMethod::kAsGiven}},
      "`nn_2opt` (nearest neighbour + 2-opt on grid distances), `s_shape` (aisle traversal order), "
      "`as_given`"));

  for (const char* station : {"induction", "packing"}) {
    const bool induction = std::string_view(station) == "induction";
    auto lanes = [induction](auto& s) -> auto& {
      return induction ? s.induction.lanes : s.packing.lanes;
    };
    auto time = [induction](auto& s) -> auto& {
      return induction ? s.induction.time_s : s.packing.time_s;
    };
    add(integer_key(std::string(station) + ".lanes", lanes, 1, 1000, "robots",
                    "robots served at once"));
    add(duration_dist_key(
        std::string(station) + ".time", time, Millis{0}, kHour,
        induction ? "per robot: totes and order set assigned" : "per robot: totes unloaded"));
    auto staff = [induction](auto& s) -> auto& {
      return induction ? s.induction.staff : s.packing.staff;
    };
    add(integer_key(std::string(station) + ".staff", staff, 0, 1000, "pickers",
                    "per station: pickers of pickers.count who serve it, picking between robots "
                    "(docs/model.md \"Staffed stations\"); 0 = it needs nobody"));
  }

  add(choice_key("stations.rule", FP_FIELD(stations.rule),
                 {{"nearest", StationRule::kNearest}, {"least_queued", StationRule::kLeastQueued}},
                 "with several induction or packing stations: `nearest` (packing: the shortest "
                 "tour ending there; induction: the shortest drive from packing) or "
                 "`least_queued` (fewest robots bound for it, then nearest)"));

  add(integer_key("robots.count", FP_FIELD(robots.count), 1, 100'000, "", "robots in the fleet"));
  add(number_key("robots.speed", FP_FIELD(robots.speed_mps), Dim::kSpeed, 0.05, 5, "m/s",
                 "travel speed"));
  add(duration_key("robots.dock_time", FP_FIELD(robots.dock_time), Millis{0}, kHour,
                   "per pick stop: braking and aligning at the face, before the dwell starts"));
  add(duration_key("robots.departure_time", FP_FIELD(robots.departure_time), Millis{0}, kHour,
                   "per pick stop: accelerating away from the face, after the dwell"));

  add(choice_key("traffic.model", FP_FIELD(traffic.model),
                 {{"none", TrafficModel::kNone}, {"zones", TrafficModel::kZones}},
                 "`none`: robots pass through each other; `zones`: a pick aisle holds a "
                 "capacity of robots from its lanes and length, the next waits at its mouth "
                 "(docs/model.md, \"Traffic\")"));
  add(number_key("traffic.lane_width", FP_FIELD(traffic.lane_width_m), Dim::kDistance, 0.3, 100,
                 "m", "with `zones`: an aisle's lanes = max(1, floor(corridor width / this))"));
  add(number_key("traffic.robot_spacing", FP_FIELD(traffic.robot_spacing_m), Dim::kDistance, 0.3,
                 100, "m",
                 "with `zones`: robots per lane of aisle = floor(aisle length / this); an aisle "
                 "of 2+ lanes holds (lanes - 1) lanes of them, 1 lane holds 1 robot"));
  add(integer_key("traffic.report_aisles", FP_FIELD(traffic.report_aisles), 0, 1000, "",
                  "with `zones`: the most blocked aisles listed in the summary"));

  add(bool_key("charging.enabled", FP_FIELD(charging.enabled),
               "robots drain their batteries and charge at the layout's charging stations "
               "(docs/model.md \"Charging\"); needs a layout with chargers"));
  add(number_key("charging.drain_per_km", FP_FIELD(charging.drain_per_km), Dim::kNone, 0, 100,
                 "%/km", "battery drained per km driven (booked when the drive starts)"));
  add(number_key("charging.drain_per_hour", FP_FIELD(charging.drain_per_hour), Dim::kNone, 0, 100,
                 "%/h", "battery drained per hour on shift, in any state but on a charger"));
  add(number_key("charging.threshold", FP_FIELD(charging.threshold), Dim::kNone, 0, 100, "%",
                 "a robot sent back to induction below it charges first"));
  add(number_key("charging.critical", FP_FIELD(charging.critical), Dim::kNone, 0, 100, "%",
                 "a robot arriving at a stop below it, or parked as it falls below it, leaves "
                 "service at once (its orders with nothing picked are requeued, the others wait "
                 "for it), charges, and comes back; at most threshold"));
  add(number_key("charging.rate_per_hour", FP_FIELD(charging.rate_per_hour), Dim::kNone, 0.1,
                 10'000, "%/h", "battery gained per hour on a charger"));
  add(number_key("charging.leave_at", FP_FIELD(charging.leave_at), Dim::kNone, 1, 100, "%",
                 "a robot leaves the charger at this level"));
  add(number_key("charging.initial", FP_FIELD(charging.initial), Dim::kNone, 0, 100, "%",
                 "robot 0's level at the start of the shift"));
  add(number_key("charging.initial_spread", FP_FIELD(charging.initial_spread), Dim::kNone, 0, 100,
                 "%", "robot r of R starts at initial - spread * r / (R - 1) (floored at 0)"));

  add(integer_key("pickers.count", FP_FIELD(pickers.count), 0, 100'000, "", "pickers on shift"));
  add(number_key("pickers.speed", FP_FIELD(pickers.speed_mps), Dim::kSpeed, 0.05, 5, "m/s",
                 "walking speed"));
  add(choice_key(
      "pickers.dispatch", FP_FIELD(pickers.dispatch),
      {{"nearest", PickerDispatch::kNearest}, {"longest_waiting", PickerDispatch::kLongestWaiting}},
      "a free picker goes to the `nearest` (grid distance) or `longest_waiting` robot it is aware "
      "of"));
  add(choice_key(
      "pickers.awareness", FP_FIELD(pickers.awareness),
      {{"all", PickerAwareness::kAll},
       {"zone", PickerAwareness::kZone},
       {"visibility", PickerAwareness::kVisibility}},
      "which waiting robots a picker knows of: `all` (system-directed), `zone`, `visibility`"));
  add(integer_key("pickers.zones", FP_FIELD(pickers.zones), 1, 1000, "",
                  "with `awareness: zone`: aisles split into this many contiguous zones, picker p "
                  "works zone p mod "
                  "zones"));
  add(number_key(
      "pickers.visibility_radius", FP_FIELD(pickers.visibility_radius_m), Dim::kDistance, 0, 1000,
      "m", "with `awareness: visibility` (straight line, the patent's \"next aisle\" picker)"));
  add(duration_key(
      "pickers.visibility_fallback", FP_FIELD(pickers.visibility_fallback), Millis{0}, 24 * kHour,
      "after this, a waiting robot is known to every picker (a supervisor directs someone)"));
  add(choice_key(
      "pickers.position_knowledge", FP_FIELD(pickers.position_knowledge),
      {{"exact", PositionKnowledge::kExact}, {"estimated", PositionKnowledge::kEstimated}},
      "what the controller is told of walking and picking pickers: `exact`, or "
      "`estimated` as on a live site without a position feed (from where a picker "
      "was last, the robot it was sent to, the walking speed and the mean service; "
      "docs/server.md)"));
  add(choice_key(
      "pickers.patrol", FP_FIELD(pickers.patrol),
      {{"auto", PatrolMode::kAuto}, {"on", PatrolMode::kOn}, {"off", PatrolMode::kOff}},
      "idle pickers walk their beat of aisles looking for waiting robots (docs/model.md, "
      "\"Patrol\"); `auto` = on with `awareness: visibility`"));
  add(duration_key("pickers.patrol_pause", FP_FIELD(pickers.patrol_pause), Millis{0}, kHour,
                   "with patrol: a picker stands this long at each look point (a face) of its "
                   "beat"));
  add(duration_dist_key("pickers.pick_time_per_line", FP_FIELD(pickers.pick_time_per_line_s),
                        Millis{0}, kHour, "per pick line"));
  add(duration_dist_key("pickers.pick_time_per_unit", FP_FIELD(pickers.pick_time_per_unit_s),
                        Millis{0}, kHour, "per unit, added"));
  add(duration_dist_key("pickers.place_time_per_line", FP_FIELD(pickers.place_time_per_line_s),
                        Millis{0}, kHour, "put-away / replenishment line"));
  add(duration_dist_key("pickers.maintenance_time_per_line",
                        FP_FIELD(pickers.maintenance_time_per_line_s), Millis{0}, kHour,
                        "e.g. a cycle count"));

  add(bool_key("policy.skipping", FP_FIELD(policy.skipping_enabled),
               "`false` = the baseline: never skip"));
  add(duration_key("policy.max_dwell", FP_FIELD(policy.max_dwell), Millis{1000}, kHour,
                   "leave without service after this long (¶0055: 1-5 min)"));
  add(number_key("policy.radius", FP_FIELD(policy.region_radius_m), Dim::kDistance, 0.1, 1000, "m",
                 "region about each candidate item (¶0058)"));
  add(named_choice_key<NextItemRule>(
      "policy.rule", FP_FIELD(policy.rule),
      {NextItemRule::kNextInSequence, NextItemRule::kPopulation, NextItemRule::kDensity,
       NextItemRule::kPickerRobotRatio, NextItemRule::kActiveLocations, NextItemRule::kWeighted,
       NextItemRule::kPopulationThenRatio, NextItemRule::kRobotPopulation,
       NextItemRule::kOperatorPopulation, NextItemRule::kLiteralRatio, NextItemRule::kExpectedGain},
      "how the next item is chosen (docs/dwell-policy.md)"));
  add(named_choice_key<Resequence>(
      "policy.resequence", FP_FIELD(policy.resequence),
      {Resequence::kSkippedLast, Resequence::kReturnAfterChosen, Resequence::kRerankAll},
      "the sequence after a skip"));
  add(number_key("policy.weights.population", FP_FIELD(policy.weights.population), Dim::kNone, 0,
                 1000, "", "for `weighted` (criteria normalised to [0, 1])"));
  add(number_key("policy.weights.density", FP_FIELD(policy.weights.density), Dim::kNone, 0, 1000,
                 "", "for `weighted`"));
  add(number_key("policy.weights.ratio", FP_FIELD(policy.weights.ratio), Dim::kNone, 0, 1000, "",
                 "for `weighted`"));
  add(number_key("policy.weights.active_locations", FP_FIELD(policy.weights.active_locations),
                 Dim::kNone, 0, 1000, "", "for `weighted`"));
  add(integer_key("policy.max_skips_per_item", FP_FIELD(policy.max_skips_per_item), 0, 1000, "",
                  "0 = no limit; an item skipped this often is waited for"));
  add(duration_key("policy.recheck_interval", FP_FIELD(policy.recheck_interval), Millis{1000},
                   kHour,
                   "after keeping a robot waiting past the limit (picker en route, no gain), ask "
                   "again after this"));
  add(bool_key("policy.skip_if_picker_en_route", FP_FIELD(policy.skip_if_picker_en_route),
               "`false` = a robot whose picker is on the way waits for it"));
  add(duration_key("policy.en_route_eta_threshold", FP_FIELD(policy.en_route_eta_threshold),
                   Millis{0}, kHour,
                   "with `skip_if_picker_en_route`: skip only if the picker's ETA exceeds this"));
  add(bool_key("policy.adaptive_max_dwell", FP_FIELD(policy.adaptive.enabled),
               "derive the limit live from pickers, waiting robots and order rate (¶0055) instead "
               "of `max_dwell`"));
  add(duration_key("policy.adaptive.min_dwell", FP_FIELD(policy.adaptive.min_dwell), Millis{1000},
                   kHour, "lower bound of the adaptive limit"));
  add(duration_key("policy.adaptive.max_dwell", FP_FIELD(policy.adaptive.max_dwell), Millis{1000},
                   kHour, "upper bound of the adaptive limit"));
  add(duration_key("policy.adaptive.picker_cycle", FP_FIELD(policy.adaptive.picker_cycle),
                   Millis{1000}, kHour,
                   "a picker's mean time per robot (walk + pick), the queue's service time"));
  add(number_key("policy.adaptive.wait_multiple", FP_FIELD(policy.adaptive.wait_multiple),
                 Dim::kNone, 0.1, 100, "", "skip after this many expected waits"));
  add(number_key("policy.adaptive.picker_capacity",
                 FP_FIELD(policy.adaptive.picker_capacity_per_hour), Dim::kNone, 0.1, 100000,
                 "orders/h", "orders one busy picker completes per hour (the load basis)"));

  add(duration_key("output.time_series_interval", FP_FIELD(output.time_series_interval),
                   Millis{1000}, 24 * kHour,
                   "bin width of timeseries.csv and the report's charts"));
  add(bool_key("output.event_log", FP_FIELD(output.event_log), "write events.csv"));
  return keys;
}

#undef FP_FIELD

std::string default_text(const KeyDef& key) {
  const YAML::Node n = key.write(default_scenario());
  YAML::Emitter out;
  out.SetMapFormat(YAML::Flow);
  out.SetSeqFormat(YAML::Flow);
  out << n;
  std::string text = out.c_str();
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

std::string escape_cell(std::string text) {
  std::string out;
  for (char c : text) {
    if (c == '|')
      out += "\\|";
    else
      out += c;
  }
  return out;
}

}  // namespace

const std::vector<KeyDef>& scenario_schema() {
  static const std::vector<KeyDef> keys = build_schema();
  return keys;
}

const KeyDef* find_scenario_key(std::string_view path) {
  static const std::map<std::string, const KeyDef*, std::less<>> index = [] {
    std::map<std::string, const KeyDef*, std::less<>> m;
    for (const auto& k : scenario_schema()) m.emplace(k.path, &k);
    return m;
  }();
  auto it = index.find(path);
  return it == index.end() ? nullptr : it->second;
}

std::string scenario_reference_markdown() {
  struct Section {
    std::string prefix, title;
  };
  const std::vector<Section> sections = {
      {"", "Top level"},
      {"layout.", "`layout`"},
      {"orders.", "`orders`"},
      {"order_server.", "`order_server`"},
      {"induction.", "`induction`"},
      {"packing.", "`packing`"},
      {"stations.", "`stations` (several induction / packing stations)"},
      {"robots.", "`robots`"},
      {"traffic.", "`traffic` (robots in aisles, docs/model.md)"},
      {"charging.", "`charging` (robot batteries, docs/model.md \"Charging\")"},
      {"pickers.", "`pickers`"},
      {"policy.", "`policy` (the dwell rule, docs/dwell-policy.md)"},
      {"output.", "`output`"}};
  std::string out;
  for (const auto& section : sections) {
    std::string rows;
    for (const auto& k : scenario_schema()) {
      const bool top = k.path.find('.') == std::string::npos;
      if (section.prefix.empty() ? !top : k.path.rfind(section.prefix, 0) != 0) continue;
      rows += fmt::format("| `{}` | {} | `{}` | {} | {} | {} |\n", k.path, k.type,
                          escape_cell(default_text(k)), k.unit, escape_cell(k.range),
                          escape_cell(k.doc));
    }
    out += fmt::format(
        "## {}\n\n| key | type | default | unit | range | meaning "
        "|\n|---|---|---|---|---|---|\n{}\n",
        section.title, rows);
  }
  return out;
}

}  // namespace fleetpick::sim
