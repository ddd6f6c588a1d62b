#include "fleetpick/report/html_report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <vector>

#include "fleetpick/core/safe_file.h"
#include "fleetpick/core/text.h"
#include "fleetpick/report/html_bundle.h"

namespace fleetpick {
namespace {

using nlohmann::json;

constexpr std::string_view kTitleMarker = "@@FLEETPICK_TITLE@@";
constexpr std::string_view kDataMarker = "@@FLEETPICK_REPORT_DATA@@";
constexpr size_t kMaxProblems = 10;

std::string type_words(const json& v) {
  switch (v.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::object:
      return "an object";
    case json::value_t::array:
      return "an array";
    case json::value_t::string:
      return "a string";
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
      return "an integer";
    case json::value_t::number_float:
      return "a number";
    default:
      return v.type_name();
  }
}

// Walks the document and collects problems; each check names the key path.
// Optional keys that are missing or null are skipped (docs/report-data.md:
// missing and null mean the same).
class Checker {
 public:
  std::vector<std::string> problems;

  void fail(const std::string& path, const std::string& what) {
    if (problems.size() < kMaxProblems) problems.push_back(fmt::format("key '{}': {}", path, what));
  }

  // The member, or nullptr when it is missing or null (a problem if required).
  const json* member(const json& obj, const std::string& parent, std::string_view key,
                     bool required) {
    const std::string path = join(parent, key);
    auto it = obj.find(key);
    if (it == obj.end() || it->is_null()) {
      if (required) fail(path, "missing");
      return nullptr;
    }
    return &*it;
  }

  static std::string join(const std::string& parent, std::string_view key) {
    return parent.empty() ? std::string(key) : fmt::format("{}.{}", parent, key);
  }
  static std::string index(const std::string& parent, size_t i) {
    return fmt::format("{}[{}]", parent, i);
  }

  bool is(const json& v, const std::string& path, bool ok, std::string_view expected) {
    if (!ok) fail(path, fmt::format("expected {}, got {}", expected, type_words(v)));
    return ok;
  }
  bool object(const json& v, const std::string& path) {
    return is(v, path, v.is_object(), "an object");
  }
  bool array(const json& v, const std::string& path) {
    return is(v, path, v.is_array(), "an array");
  }
  bool number(const json& v, const std::string& path) {
    return is(v, path, v.is_number(), "a number");
  }
  bool integer(const json& v, const std::string& path) {
    return is(v, path, v.is_number_integer(), "an integer");
  }
  bool string(const json& v, const std::string& path) {
    return is(v, path, v.is_string(), "a string");
  }

  // Optional typed members.
  void opt_string(const json& obj, const std::string& p, std::string_view key) {
    if (const json* v = member(obj, p, key, false)) string(*v, join(p, key));
  }
  void opt_number(const json& obj, const std::string& p, std::string_view key) {
    if (const json* v = member(obj, p, key, false)) number(*v, join(p, key));
  }
  void req_number(const json& obj, const std::string& p, std::string_view key) {
    if (const json* v = member(obj, p, key, true)) number(*v, join(p, key));
  }
  void req_integer(const json& obj, const std::string& p, std::string_view key) {
    if (const json* v = member(obj, p, key, true)) integer(*v, join(p, key));
  }

  // An array of numbers; returns its size (0 if not an array).
  size_t numbers(const json& v, const std::string& path) {
    if (!array(v, path)) return 0;
    for (size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_null()) number(v[i], index(path, i));
    }
    return v.size();
  }

  // [min_x, min_y, max_x, max_y] with min <= max.
  void rect(const json& v, const std::string& path) {
    if (!is(v, path, v.is_array() && v.size() == 4, "[min_x, min_y, max_x, max_y]")) return;
    for (const auto& x : v) {
      if (!is(x, path, x.is_number(), "[min_x, min_y, max_x, max_y] of numbers")) return;
    }
    if (v[0].get<double>() > v[2].get<double>() || v[1].get<double>() > v[3].get<double>()) {
      fail(path, "expected min_x <= max_x and min_y <= max_y");
    }
  }
  void rects(const json& obj, const std::string& p, std::string_view key) {
    const json* v = member(obj, p, key, false);
    if (v == nullptr || !array(*v, join(p, key))) return;
    for (size_t i = 0; i < v->size(); ++i) rect((*v)[i], index(join(p, key), i));
  }

  // [[x, y], ...] pairs of numbers.
  void pairs(const json& v, const std::string& path) {
    if (!array(v, path)) return;
    for (size_t i = 0; i < v.size(); ++i) {
      const json& e = v[i];
      if (!is(e, index(path, i),
              e.is_array() && e.size() == 2 && e[0].is_number() && e[1].is_number(),
              "a pair [number, number]")) {
        return;
      }
    }
  }

  // A sequence of objects, each checked by `each`.
  template <typename F>
  void objects(const json& obj, const std::string& p, std::string_view key, bool required, F each) {
    const json* v = member(obj, p, key, required);
    const std::string path = join(p, key);
    if (v == nullptr || !array(*v, path)) return;
    for (size_t i = 0; i < v->size(); ++i) {
      const std::string ip = index(path, i);
      if (object((*v)[i], ip)) each((*v)[i], ip);
    }
  }

  void kpi_meta(const json& data) {
    objects(data, "", "kpi_meta", false, [&](const json& m, const std::string& p) {
      if (const json* k = member(m, p, "key", true)) string(*k, join(p, "key"));
      if (const json* l = member(m, p, "label", true)) string(*l, join(p, "label"));
      opt_string(m, p, "unit");
      for (std::string_view flag : {"higher_is_better", "headline", "judged"}) {
        if (const json* b = member(m, p, flag, false))
          is(*b, join(p, flag), b->is_boolean(), "a boolean");
      }
    });
  }

  void layout(const json& data, bool required) {
    const json* l = member(data, "", "layout", required);
    if (l == nullptr || !object(*l, "layout")) return;
    const std::string p = "layout";
    if (const json* b = member(*l, p, "bounds", true);
        b != nullptr && object(*b, "layout.bounds")) {
      for (std::string_view k : {"min_x", "min_y", "max_x", "max_y"})
        req_number(*b, "layout.bounds", k);
      if (problems.empty() && ((*b)["max_x"].get<double>() <= (*b)["min_x"].get<double>() ||
                               (*b)["max_y"].get<double>() <= (*b)["min_y"].get<double>())) {
        fail("layout.bounds", "expected max_x > min_x and max_y > min_y");
      }
    }
    for (std::string_view k : {"shelves", "walls", "obstacles"}) rects(*l, p, k);
    objects(*l, p, "aisles", false, [&](const json& a, const std::string& ap) {
      req_integer(a, ap, "number");
      if (const json* c = member(a, ap, "corridor", true)) rect(*c, join(ap, "corridor"));
    });
    objects(*l, p, "stations", false, [&](const json& s, const std::string& sp) {
      if (const json* n = member(s, sp, "name", true)) string(*n, join(sp, "name"));
      if (const json* k = member(s, sp, "kind", true);
          k != nullptr && string(*k, join(sp, "kind"))) {
        const auto kind = k->get<std::string>();
        if (kind != "induction" && kind != "packing" && kind != "charging") {
          fail(
              join(sp, "kind"),
              fmt::format("expected \"induction\", \"packing\" or \"charging\", got \"{}\"", kind));
        }
      }
      req_number(s, sp, "x");
      req_number(s, sp, "y");
    });
    std::set<int64_t> ids;
    objects(*l, p, "fiducials", true, [&](const json& f, const std::string& fp) {
      if (const json* id = member(f, fp, "id", true);
          id != nullptr && integer(*id, join(fp, "id"))) {
        if (!ids.insert(id->get<int64_t>()).second) {
          fail(join(fp, "id"), fmt::format("fiducial id {} appears twice", id->get<int64_t>()));
        }
      }
      req_number(f, fp, "x");
      req_number(f, fp, "y");
    });
    if (const json* g = member(*l, p, "grid", false); g != nullptr && object(*g, "layout.grid")) {
      const std::string gp = "layout.grid";
      req_number(*g, gp, "resolution");
      req_integer(*g, gp, "width");
      req_integer(*g, gp, "height");
      if (const json* o = member(*g, gp, "origin", true)) {
        is(*o, join(gp, "origin"),
           o->is_array() && o->size() == 2 && (*o)[0].is_number() && (*o)[1].is_number(), "[x, y]");
      }
      if (const json* r = member(*g, gp, "blocked_runs", true);
          r != nullptr && array(*r, join(gp, "blocked_runs"))) {
        for (size_t i = 0; i < r->size(); ++i) integer((*r)[i], index(join(gp, "blocked_runs"), i));
      }
    }
  }

  void simulate(const json& d) {
    layout(d, true);
    if (const json* k = member(d, "", "kpis", true); k != nullptr && object(*k, "kpis")) {
      for (const auto& [key, v] : k->items()) {
        if (!v.is_null()) number(v, join("kpis", key));
      }
    }
    if (const json* dw = member(d, "", "dwell", false); dw != nullptr && object(*dw, "dwell")) {
      if (const json* h = member(*dw, "dwell", "histogram", false);
          h != nullptr && object(*h, "dwell.histogram")) {
        const json* e = member(*h, "dwell.histogram", "bin_edges_s", true);
        const json* c = member(*h, "dwell.histogram", "counts", true);
        const size_t ne = e ? numbers(*e, "dwell.histogram.bin_edges_s") : 0;
        const size_t nc = c ? numbers(*c, "dwell.histogram.counts") : 0;
        if (e && c && e->is_array() && c->is_array() && ne != nc + 1) {
          fail("dwell.histogram",
               fmt::format("expected one more bin edge than counts, got {} edges and {} counts", ne,
                           nc));
        }
      }
      if (const json* c = member(*dw, "dwell", "cdf", false)) pairs(*c, "dwell.cdf");
    }
    if (const json* t = member(d, "", "time_series", false);
        t != nullptr && object(*t, "time_series")) {
      const std::string tp = "time_series";
      req_number(*t, tp, "interval_s");
      const json* ts = member(*t, tp, "t_s", true);
      const size_t n = ts ? numbers(*ts, "time_series.t_s") : 0;
      auto same_length = [&](const json& obj, const std::string& p, std::string_view key) {
        const json* v = member(obj, p, key, false);
        if (v != nullptr && numbers(*v, join(p, key)) != n && v->is_array()) {
          fail(join(p, key), fmt::format("expected {} values (as t_s), got {}", n, v->size()));
        }
      };
      for (std::string_view k : {"units", "lines", "orders", "picker_utilisation"})
        same_length(*t, tp, k);
      if (const json* rs = member(*t, tp, "robot_states", false);
          rs != nullptr && object(*rs, "time_series.robot_states")) {
        for (const auto& [key, v] : rs->items()) {
          (void)v;
          same_length(*rs, "time_series.robot_states", key);
        }
      }
    }
    for (std::string_view k : {"robot_time", "picker_time"}) {
      if (const json* o = member(d, "", k, false); o != nullptr && object(*o, std::string(k))) {
        for (const auto& [key, v] : o->items()) {
          if (!v.is_null()) number(v, join(std::string(k), key));
        }
      }
    }
    objects(d, "", "fiducial_dwell", false, [&](const json& f, const std::string& fp) {
      req_integer(f, fp, "fiducial");
      req_number(f, fp, "mean_dwell_s");
      opt_number(f, fp, "visits");
      opt_number(f, fp, "max_dwell_s");
      opt_number(f, fp, "skips");
    });
    objects(d, "", "skips", false, [&](const json& s, const std::string& sp) {
      req_integer(s, sp, "fiducial");
      req_number(s, sp, "x");
      req_number(s, sp, "y");
      req_number(s, sp, "count");
    });
    if (const json* t = member(d, "", "traffic", false); t != nullptr && object(*t, "traffic")) {
      opt_number(*t, "traffic", "blocked_total_h");
      opt_number(*t, "traffic", "blocked_mean_per_robot_s");
      objects(*t, "traffic", "aisles", false, [&](const json& a, const std::string& ap) {
        req_integer(a, ap, "number");
        if (const json* c = member(a, ap, "corridor", true)) rect(*c, join(ap, "corridor"));
        req_number(a, ap, "blocked_s");
        opt_number(a, ap, "lanes");
        opt_number(a, ap, "blocks");
        opt_number(a, ap, "entries");
      });
    }
  }

  void mean_ci(const json& obj, const std::string& p, std::string_view key) {
    const json* k = member(obj, p, key, key == "kpis");
    const std::string kp = join(p, key);
    if (k == nullptr || !object(*k, kp)) return;
    for (const auto& [name, v] : k->items()) {
      const std::string vp = join(kp, name);
      if (v.is_null() || !object(v, vp)) continue;
      req_number(v, vp, "mean");
      opt_number(v, vp, "ci95");
    }
  }

  void compare(const json& d) {
    layout(d, false);
    if (const json* r = member(d, "", "replications", false)) integer(*r, "replications");
    std::set<std::string> names;
    objects(d, "", "policies", true, [&](const json& pol, const std::string& pp) {
      if (const json* n = member(pol, pp, "name", true);
          n != nullptr && string(*n, join(pp, "name"))) {
        if (!names.insert(n->get<std::string>()).second) {
          fail(join(pp, "name"), fmt::format("policy \"{}\" appears twice", n->get<std::string>()));
        }
      }
      opt_string(pol, pp, "description");
      mean_ci(pol, pp, "kpis");
      mean_ci(pol, pp, "diff_vs_baseline");
      if (const json* c = member(pol, pp, "dwell_cdf", false)) pairs(*c, join(pp, "dwell_cdf"));
    });
    if (const json* p = member(d, "", "policies", true);
        p != nullptr && p->is_array() && p->empty()) {
      fail("policies", "expected at least one policy");
    }
    if (const json* b = member(d, "", "baseline", true); b != nullptr && string(*b, "baseline")) {
      if (problems.empty() && !names.contains(b->get<std::string>())) {
        fail("baseline", fmt::format("\"{}\" is not the name of a policy", b->get<std::string>()));
      }
    }
    if (const json* v = member(d, "", "skip_verdict", false);
        v != nullptr && object(*v, "skip_verdict")) {
      if (const json* a = member(*v, "skip_verdict", "answer", true);
          a != nullptr && string(*a, "skip_verdict.answer")) {
        static const std::set<std::string> answers = {"pays", "trade_off", "costs",
                                                      "no_clear_difference", "cannot_tell"};
        if (!answers.contains(a->get<std::string>()))
          fail("skip_verdict.answer",
               fmt::format("expected pays, trade_off, costs, no_clear_difference or cannot_tell, "
                           "got \"{}\"",
                           a->get<std::string>()));
      }
      if (const json* t = member(*v, "skip_verdict", "text", true)) string(*t, "skip_verdict.text");
      opt_string(*v, "skip_verdict", "command");
      if (const json* n = member(*v, "skip_verdict", "notes", false);
          n != nullptr && array(*n, "skip_verdict.notes")) {
        for (size_t i = 0; i < n->size(); ++i) string((*n)[i], index("skip_verdict.notes", i));
      }
    }
  }

  // kind "sweep" (docs/report-data.md): axes, points with per-KPI mean ± CI,
  // and the best point; index references must point at existing entries.
  void sweep(const json& d) {
    if (const json* r = member(d, "", "replications", false)) integer(*r, "replications");
    if (const json* o = member(d, "", "objective", true); o != nullptr && object(*o, "objective")) {
      if (const json* k = member(*o, "objective", "kpi", true)) string(*k, "objective.kpi");
      if (const json* dir = member(*o, "objective", "direction", true);
          dir != nullptr && string(*dir, "objective.direction") && *dir != "max" && *dir != "min") {
        fail("objective.direction",
             fmt::format("expected \"max\" or \"min\", got \"{}\"", dir->get<std::string>()));
      }
    }
    std::vector<std::string> keys;
    objects(d, "", "axes", true, [&](const json& a, const std::string& ap) {
      if (const json* k = member(a, ap, "key", true); k != nullptr && string(*k, join(ap, "key"))) {
        keys.push_back(k->get<std::string>());
      }
      if (const json* v = member(a, ap, "values", true);
          v != nullptr && array(*v, join(ap, "values"))) {
        if (v->empty()) fail(join(ap, "values"), "expected at least one value");
        for (size_t i = 0; i < v->size(); ++i) string((*v)[i], index(join(ap, "values"), i));
      }
      if (const json* n = member(a, ap, "numeric", false)) numbers(*n, join(ap, "numeric"));
    });
    if (const json* a = member(d, "", "axes", true); a != nullptr && a->is_array() && a->empty()) {
      fail("axes", "expected at least one swept key");
    }
    objects(d, "", "points", true, [&](const json& pt, const std::string& pp) {
      if (const json* v = member(pt, pp, "values", true);
          v != nullptr && object(*v, join(pp, "values"))) {
        for (const auto& key : keys) {
          const json* x = member(*v, join(pp, "values"), key, true);
          if (x != nullptr) string(*x, join(join(pp, "values"), key));
        }
      }
      mean_ci(pt, pp, "kpis");
    });
    const json* pts = member(d, "", "points", true);
    const size_t n = pts != nullptr && pts->is_array() ? pts->size() : 0;
    if (pts != nullptr && pts->is_array() && n == 0) fail("points", "expected at least one point");
    if (const json* b = member(d, "", "best", false); b != nullptr && object(*b, "best")) {
      for (const char* key : {"point", "runner_up"}) {
        const json* i = member(*b, "best", key, std::string_view(key) == "point");
        if (i != nullptr && integer(*i, join("best", key)) && n > 0 &&
            (i->get<int64_t>() < 0 || static_cast<size_t>(i->get<int64_t>()) >= n)) {
          fail(join("best", key),
               fmt::format("expected a point index below {}, got {}", n, i->get<int64_t>()));
        }
      }
    }
  }

  void document(const json& d) {
    if (!d.is_object()) {
      problems.push_back(
          fmt::format("expected a JSON object at the top level, got {}", type_words(d)));
      return;
    }
    const json* schema = member(d, "", "schema", true);
    if (schema != nullptr && string(*schema, "schema") &&
        schema->get<std::string>() != kReportSchema) {
      fail("schema",
           fmt::format("expected \"{}\", got \"{}\"", kReportSchema, schema->get<std::string>()));
    }
    if (!problems.empty()) return;  // another schema: the rest would only add noise
    opt_string(d, "", "title");
    opt_string(d, "", "generated_by");
    if (const json* s = member(d, "", "seed", false)) integer(*s, "seed");
    if (const json* s = member(d, "", "scenario", false)) object(*s, "scenario");
    kpi_meta(d);
    const json* kind = member(d, "", "kind", true);
    if (kind == nullptr || !string(*kind, "kind")) return;
    const auto k = kind->get<std::string>();
    if (k == "simulate") {
      simulate(d);
    } else if (k == "compare") {
      compare(d);
    } else if (k == "sweep") {
      sweep(d);
    } else {
      fail("kind", fmt::format("expected \"simulate\", \"compare\" or \"sweep\", got \"{}\"", k));
    }
  }
};

// Replaces the first occurrence; the build checks each marker occurs once.
void replace_marker(std::string& page, std::string_view marker, std::string_view with) {
  const size_t at = page.find(marker);
  if (at != std::string::npos) page.replace(at, marker.size(), with);
}

// "parse error at line 3, column 5: syntax error ..." -> "syntax error ...".
std::string parse_reason(const std::string& what) {
  const size_t column = what.find("column ");
  const size_t colon = what.find(": ", column == std::string::npos ? 0 : column);
  return colon == std::string::npos ? what : what.substr(colon + 2);
}

}  // namespace

Status validate_report_data(const nlohmann::json& data, std::string_view source) {
  Checker checker;
  checker.document(data);
  if (checker.problems.empty()) return Status::Ok();
  std::string message;
  for (const auto& p : checker.problems) {
    if (!message.empty()) message += '\n';
    message += fmt::format("{}: {}", source, p);
  }
  return Error{message};
}

namespace {

// Deeper documents are refused before the parser sees them: the DOM and the
// recursive dump() of the page would otherwise overflow the stack on e.g.
// 100k nested arrays. The real documents nest at most 6 levels.
constexpr size_t kMaxReportDepth = 64;

struct TextPosition {
  size_t line = 1, column = 1;
};

// 1-based line and column of byte `at` (0-based) of text.
TextPosition position_of(std::string_view text, size_t at) {
  TextPosition p;
  size_t line_start = 0;
  for (size_t i = 0; i < std::min(at, text.size()); ++i) {
    if (text[i] == '\n') {
      ++p.line;
      line_start = i + 1;
    }
  }
  p.column = at - line_start + 1;
  return p;
}

// Byte offset of the first '[' or '{' (outside strings) that opens level
// limit + 1. A linear scan with no recursion, so it is safe on any input;
// malformed JSON is left for the parser to report.
std::optional<size_t> nesting_exceeds(std::string_view text, size_t limit) {
  size_t depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character cannot end the string
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > limit) return i;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return std::nullopt;
}

// "[json.exception.parse_error.101] parse error at line 3, column 5: syntax
// error ..." -> "syntax error ..."; "[json.exception.out_of_range.406] number
// overflow parsing '1e400'" -> "number overflow parsing '1e400'".
std::string exception_reason(const std::string& what) {
  std::string reason = what;
  if (reason.rfind("[json.exception.", 0) == 0) {
    const size_t close = reason.find("] ");
    if (close != std::string::npos) reason = reason.substr(close + 2);
  }
  if (reason.rfind("parse error", 0) == 0) return parse_reason(reason);
  return reason;
}

// Builds the DOM through nlohmann's SAX interface so that every parser
// error (syntax, and number overflow, which json::parse throws as
// out_of_range) arrives here with its position and the key path being read,
// instead of as an exception. No recursion: containers are kept on a stack.
class ReportDomBuilder : public nlohmann::json_sax<json> {
 public:
  explicit ReportDomBuilder(json& root) : root_(root) {}

  bool null() override { return put(nullptr); }
  bool boolean(bool v) override { return put(v); }
  bool number_integer(number_integer_t v) override { return put(v); }
  bool number_unsigned(number_unsigned_t v) override { return put(v); }
  bool number_float(number_float_t v, const string_t& text) override {
    if (!std::isfinite(v)) return fail(fmt::format("expected a finite number, got '{}'", text));
    return put(v);
  }
  bool string(string_t& v) override { return put(std::move(v)); }
  bool binary(binary_t& v) override { return put(json::binary(std::move(v))); }
  bool start_object(std::size_t) override { return open(json::object()); }
  bool key(string_t& k) override {
    if (stack_.back().value->contains(k)) return fail("the key appears twice", k);
    stack_.back().key = std::move(k);
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(json::array()); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t position, const std::string&,
                   const nlohmann::json::exception& ex) override {
    position_ = position;
    path_ = current_path("");
    reason_ = exception_reason(ex.what());
    return false;
  }

  bool failed() const { return !reason_.empty(); }
  // 1-based offset of the character being read when the parser reported the
  // error, or 0 for errors found by the builder (which has no position).
  size_t position() const { return position_; }
  // The error, followed by the key path when inside the document.
  std::string message() const {
    return path_.empty() ? reason_ : fmt::format("{} (at key '{}')", reason_, path_);
  }

 private:
  struct Level {
    json* value;
    std::string key;  // the pending key of an object
  };

  // The path of the value being read, e.g. "layout.fiducials[3].x".
  std::string current_path(const std::string& last_key) const {
    std::string path;
    for (size_t i = 0; i < stack_.size(); ++i) {
      const Level& level = stack_[i];
      if (level.value->is_array()) {
        path += fmt::format("[{}]", level.value->size() - (i + 1 < stack_.size() ? 1 : 0));
      } else {
        const std::string& k = i + 1 == stack_.size() && !last_key.empty() ? last_key : level.key;
        if (k.empty()) continue;  // between members
        if (!path.empty()) path += '.';
        path += k;
      }
    }
    return path;
  }

  bool fail(std::string reason, const std::string& key = "") {
    path_ = current_path(key);
    reason_ = std::move(reason);
    return false;
  }

  // Stores v at the current place; returns where it went.
  json* store(json v) {
    if (stack_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    Level& top = stack_.back();
    if (top.value->is_array()) {
      top.value->push_back(std::move(v));
      return &top.value->back();
    }
    json& slot = (*top.value)[top.key];
    slot = std::move(v);
    return &slot;
  }
  bool put(json v) {
    store(std::move(v));
    if (!stack_.empty()) stack_.back().key.clear();  // the member is complete
    return true;
  }
  bool open(json container) {
    // The pre-scan refuses deeper input; this guards direct callers.
    if (stack_.size() >= kMaxReportDepth)
      return fail(fmt::format("nested deeper than {} levels", kMaxReportDepth));
    json* at = store(std::move(container));
    stack_.push_back(Level{at, {}});
    return true;
  }
  bool close() {
    stack_.pop_back();
    if (!stack_.empty()) stack_.back().key.clear();
    return true;
  }

  json& root_;
  std::vector<Level> stack_;
  std::string path_, reason_;
  size_t position_ = 0;
};

}  // namespace

Result<nlohmann::json> load_report_data(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{fmt::format("{}: cannot open: {}", path, std::strerror(errno))};
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  if (const auto at = nesting_exceeds(text, kMaxReportDepth)) {
    const TextPosition p = position_of(text, *at);
    return Error{fmt::format("{}:{}:{}: invalid report data: nested deeper than {} levels", path,
                             p.line, p.column, kMaxReportDepth)};
  }
  nlohmann::json data;
  ReportDomBuilder builder(data);
  bool parsed = false;
  try {
    parsed = nlohmann::json::sax_parse(text, &builder);
  } catch (const nlohmann::json::exception& e) {
    // Not expected (the builder turns errors into a result), kept so that no
    // library exception can escape with a bare what().
    return Error{fmt::format("{}: invalid JSON: {}", path, exception_reason(e.what()))};
  }
  if (!parsed || builder.failed()) {
    if (builder.position() == 0)
      return Error{fmt::format("{}: invalid JSON: {}", path, builder.message())};
    // The parser's position is 1-based: the character that failed.
    const TextPosition p = position_of(text, std::min(builder.position() - 1, text.size()));
    return Error{
        fmt::format("{}:{}:{}: invalid JSON: {}", path, p.line, p.column, builder.message())};
  }
  if (Status s = validate_report_data(data, path); !s.ok()) return s.error();
  return data;
}

namespace {

template <typename Json>
std::string script_safe_json_impl(const Json& value) {
  const std::string text = value.dump(-1, ' ', false, Json::error_handler_t::replace);
  std::string out;
  out.reserve(text.size() + text.size() / 16);
  // '<' only occurs inside JSON strings, where \u003c means the same.
  for (char c : text) {
    if (c == '<') {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}

template <typename Json>
std::string render_impl(const Json& report_data) {
  std::string title = "fleetpick report";
  if (report_data.is_object()) {
    if (auto it = report_data.find("title"); it != report_data.end() && it->is_string()) {
      title = it->template get<std::string>();
    }
  }
  std::string page(report_internal::page_template());
  const std::string data = script_safe_json_impl(report_data);
  // Data first, then the title: the title's marker precedes the data in the
  // page, so find() hits it even if the data holds the same text, and a title
  // holding the data marker's text is inserted after that marker is gone.
  replace_marker(page, kDataMarker, data);
  replace_marker(page, kTitleMarker, markup_escape(title));
  return page;
}

// Atomic (temporary + rename, core/safe_file.h): a reader never sees half a page.
Status write_page(const std::string& page, const std::string& path) {
  return write_file_atomically(path, page);
}

}  // namespace

std::string script_safe_json(const nlohmann::json& value) { return script_safe_json_impl(value); }
std::string script_safe_json(const nlohmann::ordered_json& value) {
  return script_safe_json_impl(value);
}

std::string render_html_report(const nlohmann::json& report_data) {
  return render_impl(report_data);
}
std::string render_html_report(const nlohmann::ordered_json& report_data) {
  return render_impl(report_data);
}

Status write_html_report(const nlohmann::json& report_data, const std::string& path) {
  return write_page(render_impl(report_data), path);
}
Status write_html_report(const nlohmann::ordered_json& report_data, const std::string& path) {
  return write_page(render_impl(report_data), path);
}

bool html_report_has_bundle() { return report_internal::page_has_bundle(); }

}  // namespace fleetpick
