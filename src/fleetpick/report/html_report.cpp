#include "fleetpick/report/html_report.h"

#include "fleetpick/core/text.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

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
      for (std::string_view flag : {"higher_is_better", "headline"}) {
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
    } else {
      fail("kind", fmt::format("expected \"simulate\" or \"compare\", got \"{}\"", k));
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

Result<nlohmann::json> load_report_data(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{fmt::format("{}: cannot open: {}", path, std::strerror(errno))};
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  nlohmann::json data;
  try {
    data = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is 1-based: the position of the character that failed.
    const size_t at = e.byte == 0 ? 0 : std::min(e.byte - 1, text.size());
    size_t line = 1;
    size_t line_start = 0;
    for (size_t i = 0; i < at; ++i) {
      if (text[i] == '\n') {
        ++line;
        line_start = i + 1;
      }
    }
    return Error{fmt::format("{}:{}:{}: invalid JSON: {}", path, line, at - line_start + 1,
                             parse_reason(e.what()))};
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

Status write_page(const std::string& page, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Error{fmt::format("{}: cannot write: {}", path, std::strerror(errno))};
  out.write(page.data(), static_cast<std::streamsize>(page.size()));
  out.close();
  if (!out) return Error{fmt::format("{}: write failed: {}", path, std::strerror(errno))};
  return Status::Ok();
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
