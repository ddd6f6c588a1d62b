#include "fleetpick/server/json_io.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <initializer_list>
#include <set>

namespace fleetpick::server {

using nlohmann::json;

namespace {

constexpr int64_t kMaxId = 4'294'967'295;
constexpr int64_t kPriorityLimit = 1'000'000;
constexpr size_t kMaxTextLength = 100;
constexpr size_t kMaxReasonLength = 200;

// What a value is, for "got ..." in messages: short scalars verbatim.
std::string describe(const json& v) {
  switch (v.type()) {
    case json::value_t::object:
      return "an object";
    case json::value_t::array:
      return "an array";
    case json::value_t::null:
      return "null";
    default: {
      std::string text = v.dump();
      if (text.size() > 40) text = text.substr(0, 37) + "...";
      return text;
    }
  }
}

// Code points of a UTF-8 string (nlohmann has checked the encoding).
size_t utf8_length(std::string_view s) {
  return static_cast<size_t>(std::count_if(
      s.begin(), s.end(), [](char c) { return (static_cast<unsigned char>(c) & 0xC0) != 0x80; }));
}

// C0, DEL and C1 (U+0080..U+009F, UTF-8 C2 80..C2 9F).
bool has_control_character(std::string_view s) {
  for (size_t i = 0; i < s.size(); ++i) {
    const auto u = static_cast<unsigned char>(s[i]);
    if (u < 0x20 || u == 0x7F) return true;
    if (u == 0xC2 && i + 1 < s.size() && static_cast<unsigned char>(s[i + 1]) <= 0x9F) return true;
  }
  return false;
}

// Identifiers (external ids, SKUs, bins) are compared byte for byte: a WMS
// that pads " SO-1 " would get a second order beside "SO-1", so spaces
// around one are refused. A short pick's reason is free text.
enum class TextKind { kIdentifier, kFreeText };

std::string text_expectation(size_t max_length, TextKind kind = TextKind::kIdentifier) {
  return fmt::format("a string of 1..{} characters without control characters{}", max_length,
                     kind == TextKind::kIdentifier ? " or leading or trailing spaces" : "");
}

// What is wrong with a text value, as "got ..." names it; nullopt: nothing.
std::optional<std::string> text_problem(std::string_view s, size_t max_length,
                                        TextKind kind = TextKind::kIdentifier) {
  const size_t length = utf8_length(s);
  if (length == 0) return "an empty string";
  if (length > max_length) return fmt::format("{} characters", length);
  if (has_control_character(s)) return "a control character";
  const auto space = [](char c) { return c == ' '; };
  if (kind == TextKind::kIdentifier && (space(s.front()) || space(s.back())))
    return fmt::format("'{}' (spaces around it)", s);
  return std::nullopt;
}

std::string where(const std::string& pointer) { return pointer.empty() ? "body" : pointer; }

class Validator {
 public:
  void add(const std::string& pointer, std::string what, std::string expected) {
    if (errors_.size() < kMaxFieldErrors) {
      errors_.push_back(
          {ParamIn::kBody, pointer, where(pointer) + ": " + std::move(what), std::move(expected)});
    }
  }
  void expected(const std::string& pointer, const std::string& expected, const json& got) {
    add(pointer, fmt::format("expected {}, got {}", expected, describe(got)), expected);
  }
  bool ok() const { return errors_.empty(); }
  std::vector<FieldError> take() { return std::move(errors_); }

  // True if v is an object; every member not in `known` is an error.
  bool object(const json& v, const std::string& pointer,
              std::initializer_list<std::string_view> known) {
    if (!v.is_object()) {
      expected(pointer, "an object", v);
      return false;
    }
    for (const auto& [key, value] : v.items()) {
      if (std::find(known.begin(), known.end(), key) == known.end()) {
        std::string names;
        for (const auto name : known) names += fmt::format("{}{}", names.empty() ? "" : ", ", name);
        add(pointer + "/" + pointer_escape(key), "unknown member",
            fmt::format("one of: {}", names));
      }
    }
    return true;
  }

  // The member, or nullptr (an error if required).
  const json* member(const json& object, const std::string& pointer, const char* key,
                     bool required) {
    const auto it = object.find(key);
    if (it == object.end()) {
      if (required) add(pointer + "/" + key, "missing", "a value (required)");
      return nullptr;
    }
    return &*it;
  }

  std::optional<std::string> text(const json& v, const std::string& pointer, size_t max_length,
                                  TextKind kind = TextKind::kIdentifier) {
    const std::string expect = text_expectation(max_length, kind);
    if (!v.is_string()) {
      expected(pointer, expect, v);
      return std::nullopt;
    }
    const auto& s = v.get_ref<const std::string&>();
    if (const auto problem = text_problem(s, max_length, kind)) {
      add(pointer, fmt::format("expected {}, got {}", expect, *problem), expect);
      return std::nullopt;
    }
    return s;
  }

  std::optional<int64_t> integer(const json& v, const std::string& pointer, int64_t min,
                                 int64_t max) {
    const std::string expect = fmt::format("an integer in {}..{}", min, max);
    if (v.is_number_integer()) {
      // Unsigned values above int64 compare as out of range.
      if (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(max)) {
        expected(pointer, expect, v);
        return std::nullopt;
      }
      const auto value = v.get<int64_t>();
      if (value >= min && value <= max) return value;
    } else if (v.is_number_float()) {
      // JSON Schema (OpenAPI 3.1) counts 3.0 as the integer 3: a client
      // whose numbers are doubles may write it so.
      const double d = v.get<double>();
      if (std::isfinite(d) && d == std::floor(d) && d >= static_cast<double>(min) &&
          d <= static_cast<double>(max))
        return static_cast<int64_t>(d);
    }
    expected(pointer, expect, v);
    return std::nullopt;
  }

  std::optional<bool> boolean(const json& v, const std::string& pointer) {
    if (v.is_boolean()) return v.get<bool>();
    expected(pointer, "true or false", v);
    return std::nullopt;
  }

  std::optional<Millis> timestamp(const json& v, const std::string& pointer) {
    const std::string expect = "an RFC 3339 date-time with offset, e.g. 2025-06-01T17:00:00Z";
    if (!v.is_string()) {
      expected(pointer, expect, v);
      return std::nullopt;
    }
    auto t = parse_timestamp(v.get_ref<const std::string&>());
    if (!t.ok()) {
      add(pointer, t.error().message, expect);
      return std::nullopt;
    }
    return *t;
  }

 private:
  std::vector<FieldError> errors_;
};

std::optional<NewOrder> read_order(Validator& check, const json& v, const std::string& pointer) {
  if (!check.object(v, pointer, {"external_id", "priority", "due", "release_at", "lines"}))
    return std::nullopt;
  NewOrder order;
  if (const json* m = check.member(v, pointer, "external_id", true)) {
    if (auto s = check.text(*m, pointer + "/external_id", kMaxTextLength)) order.external_id = *s;
  }
  if (const json* m = check.member(v, pointer, "priority", false)) {
    if (auto p = check.integer(*m, pointer + "/priority", -kPriorityLimit, kPriorityLimit)) {
      order.priority = static_cast<int>(*p);
    }
  }
  if (const json* m = check.member(v, pointer, "due", false)) {
    if (!m->is_null()) order.due = check.timestamp(*m, pointer + "/due");
  }
  if (const json* m = check.member(v, pointer, "release_at", false)) {
    if (!m->is_null()) order.release_at = check.timestamp(*m, pointer + "/release_at");
  }
  if (const json* m = check.member(v, pointer, "lines", true)) {
    const std::string lines_pointer = pointer + "/lines";
    const std::string expect = fmt::format("an array of 1..{} lines", kMaxLinesPerOrder);
    if (!m->is_array() || m->empty() || m->size() > kMaxLinesPerOrder) {
      check.add(lines_pointer,
                fmt::format("expected {}, got {}", expect,
                            m->is_array() ? fmt::format("{} lines", m->size()) : describe(*m)),
                expect);
    } else {
      for (size_t i = 0; i < m->size(); ++i) {
        const json& line = (*m)[i];
        const std::string lp = fmt::format("{}/{}", lines_pointer, i);
        if (!check.object(line, lp, {"sku", "quantity", "function"})) continue;
        NewOrderLine parsed;
        if (const json* f = check.member(line, lp, "sku", true)) {
          if (auto s = check.text(*f, lp + "/sku", kMaxTextLength)) parsed.sku = *s;
        }
        if (const json* f = check.member(line, lp, "quantity", true)) {
          if (auto q = check.integer(*f, lp + "/quantity", 1, kMaxQuantity)) parsed.quantity = *q;
        }
        if (const json* f = check.member(line, lp, "function", false)) {
          const std::string expect_function = "one of: pick, place, maintenance";
          auto function = f->is_string() ? parse_line_function(f->get_ref<const std::string&>())
                                         : Result<LineFunction>(Error{""});
          if (function.ok()) {
            parsed.function = *function;
          } else {
            check.expected(lp + "/function", expect_function, *f);
          }
        }
        order.lines.push_back(std::move(parsed));
      }
    }
  }
  return order;
}

std::optional<ZoneId> read_zone(Validator& check, const json& v, const std::string& pointer) {
  if (v.is_null()) return std::nullopt;
  if (auto z = check.integer(v, pointer, 0, kMaxId)) return ZoneId{static_cast<uint32_t>(*z)};
  return std::nullopt;
}

json nullable_timestamp(const std::optional<Millis>& t) {
  return t ? json(format_timestamp(*t)) : json(nullptr);
}

template <typename Id>
json nullable_id(const std::optional<Id>& id) {
  return id ? json(id->value) : json(nullptr);
}

// Days since 1970-01-01 of a civil date (H. Hinnant's algorithm; the way
// back is core's format_utc_timestamp).
int64_t days_from_civil(int64_t y, unsigned m, unsigned d) {
  y -= m <= 2;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<int64_t>(doe) - 719468;
}

bool is_leap(int64_t y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

unsigned days_in_month(int64_t y, unsigned m) {
  static constexpr std::array<unsigned, 12> kDays = {31, 28, 31, 30, 31, 30,
                                                     31, 31, 30, 31, 30, 31};
  return m == 2 && is_leap(y) ? 29 : kDays[m - 1];
}

}  // namespace

std::string_view to_string(ParamIn in) {
  switch (in) {
    case ParamIn::kBody:
      return "body";
    case ParamIn::kQuery:
      return "query";
    case ParamIn::kPath:
      return "path";
    case ParamIn::kHeader:
      return "header";
  }
  return "body";
}

std::string dump_json(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string pointer_escape(std::string_view key) {
  std::string out;
  out.reserve(key.size());
  for (const char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

Result<Millis> parse_timestamp(std::string_view text) {
  const auto fail = [&](std::string_view what) {
    return Error{fmt::format("'{}' is not an RFC 3339 date-time: {}", text, what)};
  };
  size_t pos = 0;
  const auto digits = [&](size_t n, int64_t& out) {
    if (pos + n > text.size()) return false;
    out = 0;
    for (size_t i = 0; i < n; ++i) {
      const char c = text[pos + i];
      if (c < '0' || c > '9') return false;
      out = out * 10 + (c - '0');
    }
    pos += n;
    return true;
  };
  const auto literal = [&](std::string_view options) {
    if (pos >= text.size() || options.find(text[pos]) == std::string_view::npos) return false;
    ++pos;
    return true;
  };
  int64_t year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0;
  if (!digits(4, year) || !literal("-") || !digits(2, month) || !literal("-") || !digits(2, day)) {
    return fail("expected YYYY-MM-DD first");
  }
  if (!literal("Tt") || !digits(2, hour) || !literal(":") || !digits(2, minute) || !literal(":") ||
      !digits(2, second)) {
    return fail("expected THH:MM:SS after the date");
  }
  int64_t millis = 0;
  if (pos < text.size() && text[pos] == '.') {
    ++pos;
    size_t n = 0;
    int64_t scale = 100;
    while (pos < text.size() && text[pos] >= '0' && text[pos] <= '9') {
      if (n < 3) millis += (text[pos] - '0') * scale;
      scale /= 10;
      ++pos;
      ++n;
    }
    if (n == 0 || n > 9) return fail("expected 1..9 digits after the decimal point");
  }
  int64_t offset_minutes = 0;
  if (literal("Zz")) {
    offset_minutes = 0;
  } else if (pos < text.size() && (text[pos] == '+' || text[pos] == '-')) {
    const int sign = text[pos] == '-' ? -1 : 1;
    ++pos;
    int64_t oh = 0, om = 0;
    if (!digits(2, oh) || !literal(":") || !digits(2, om) || oh > 23 || om > 59) {
      return fail("expected an offset +hh:mm or -hh:mm");
    }
    offset_minutes = sign * (oh * 60 + om);
  } else {
    return fail("expected an offset (Z or +hh:mm) after the time");
  }
  if (pos != text.size()) return fail("unexpected text after the offset");
  if (year < 1970) return fail("expected a year from 1970");
  if (month < 1 || month > 12) return fail("expected a month 01..12");
  if (day < 1 || day > days_in_month(year, static_cast<unsigned>(month))) {
    return fail("no such day in that month");
  }
  if (hour > 23 || minute > 59 || second > 59) return fail("expected a time 00:00:00..23:59:59");
  const int64_t days =
      days_from_civil(year, static_cast<unsigned>(month), static_cast<unsigned>(day));
  const int64_t seconds = days * 86400 + hour * 3600 + minute * 60 + second - offset_minutes * 60;
  // The range holds for the instant, not the local date: with its offset,
  // 1970-01-01T00:00:00+14:00 is 1969 in UTC, which format_timestamp would
  // write and this function refuse (the API echoes what it accepted).
  static const int64_t kLastSecond = days_from_civil(9999, 12, 31) * 86400 + 86399;
  if (seconds < 0 || seconds > kLastSecond) {
    return fail("expected an instant from 1970-01-01T00:00:00Z to 9999-12-31T23:59:59.999Z");
  }
  return Millis{seconds * 1000 + millis};
}

std::string format_timestamp(Millis t) { return format_utc_timestamp(t); }

namespace {

// Finds repeated members while nlohmann parses (its own parser keeps the
// last): the path to where the parser is, one frame per open container.
class RepeatedMemberCheck {
 public:
  struct Found {
    std::string pointer;
  };

  // A json::parser_callback_t; throws Found at the first repeated member.
  bool operator()(int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        frames_.push_back(
            Frame{event == json::parse_event_t::object_start, child_segment(), {}, {}, 0});
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        frames_.pop_back();
        break;
      case json::parse_event_t::key: {
        Frame& object = frames_.back();
        object.key = parsed.get<std::string>();
        if (!object.keys.insert(object.key).second) throw Found{pointer_to(object.key)};
        break;
      }
      case json::parse_event_t::value:
        if (!frames_.empty() && !frames_.back().object) ++frames_.back().elements;
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool object = true;
    std::string segment;  // its name in its parent ("" for the document)
    std::set<std::string> keys;
    std::string key;  // the member being read
    size_t elements = 0;
  };

  // The segment of a container starting now, counting it as an element.
  std::string child_segment() {
    if (frames_.empty()) return "";
    Frame& parent = frames_.back();
    return parent.object ? parent.key : std::to_string(parent.elements++);
  }

  std::string pointer_to(std::string_view key) const {
    // Appended piece by piece: "/" + std::string trips g++ 12's bogus
    // -Wrestrict (GCC bug 105329).
    std::string pointer;
    for (size_t i = 1; i < frames_.size(); ++i) {
      pointer += '/';
      pointer += pointer_escape(frames_[i].segment);
    }
    pointer += '/';
    pointer += pointer_escape(key);
    return pointer;
  }

  std::vector<Frame> frames_;
};

}  // namespace

Result<json> parse_json_body(std::string_view body) {
  try {
    return json::parse(body, RepeatedMemberCheck{});
  } catch (const RepeatedMemberCheck::Found& found) {
    return Error{
        fmt::format("the body repeats the member {}: each member may appear once", found.pointer)};
  } catch (const json::parse_error& e) {
    // e.what() reads "[json.exception.parse_error.101] parse error at line 1,
    // column 9: ..."; keep what follows the tag.
    std::string what = e.what();
    const auto tag_end = what.find("] ");
    if (tag_end != std::string::npos) what = what.substr(tag_end + 2);
    return Error{fmt::format("the body is not valid JSON (byte {}): {}", e.byte, what)};
  } catch (const json::exception& e) {
    // A number too large for any JSON number type (out_of_range.406, found
    // by fuzz_api_requests) throws this instead of a parse_error. Its text
    // quotes the whole number, which the body may make as long as it likes.
    std::string what = e.what();
    const auto tag_end = what.find("] ");
    if (tag_end != std::string::npos) what = what.substr(tag_end + 2);
    if (what.size() > 200) what = what.substr(0, 200) + "...";
    return Error{fmt::format("the body is not valid JSON: {}", what)};
  }
}

Parsed<NewOrder> parse_order(const json& body) {
  Validator check;
  auto order = read_order(check, body, "");
  if (!check.ok()) return check.take();
  return std::move(*order);
}

Parsed<std::vector<NewOrder>> parse_order_batch(const json& body) {
  Validator check;
  std::vector<NewOrder> orders;
  if (check.object(body, "", {"orders"})) {
    if (const json* m = check.member(body, "", "orders", true)) {
      const std::string expect = fmt::format("an array of 1..{} orders", kMaxBatchOrders);
      if (!m->is_array() || m->empty() || m->size() > kMaxBatchOrders) {
        check.add("/orders",
                  fmt::format("expected {}, got {}", expect,
                              m->is_array() ? fmt::format("{} orders", m->size()) : describe(*m)),
                  expect);
      } else {
        for (size_t i = 0; i < m->size(); ++i) {
          if (auto order = read_order(check, (*m)[i], fmt::format("/orders/{}", i))) {
            orders.push_back(std::move(*order));
          }
        }
        // One batch naming an order twice would create it once and report
        // it twice; refuse that rather than guess.
        for (size_t i = 0; i < orders.size(); ++i) {
          for (size_t j = 0; j < i; ++j) {
            if (!orders[i].external_id.empty() && orders[i].external_id == orders[j].external_id) {
              check.add(fmt::format("/orders/{}/external_id", i),
                        fmt::format("'{}' is also the external_id of /orders/{}",
                                    orders[i].external_id, j),
                        "external ids unique within a batch");
              break;
            }
          }
        }
      }
    }
  }
  if (!check.ok()) return check.take();
  return orders;
}

Parsed<OrderUpdate> parse_order_update(const json& body) {
  Validator check;
  OrderUpdate update;
  if (check.object(body, "", {"priority", "due"})) {
    if (const json* m = check.member(body, "", "priority", false)) {
      if (auto p = check.integer(*m, "/priority", -kPriorityLimit, kPriorityLimit)) {
        update.priority = static_cast<int>(*p);
      }
    }
    if (const json* m = check.member(body, "", "due", false)) {
      if (m->is_null()) {
        update.clear_due = true;
      } else {
        update.due = check.timestamp(*m, "/due");
      }
    }
    if (check.ok() && !update.priority && !update.due && !update.clear_due) {
      check.add("", "nothing to change", "at least one of: priority, due");
    }
  }
  if (!check.ok()) return check.take();
  return update;
}

Parsed<std::optional<ZoneId>> parse_login(const json& body) {
  Validator check;
  std::optional<ZoneId> zone;
  if (check.object(body, "", {"zone"})) {
    if (const json* m = check.member(body, "", "zone", false)) zone = read_zone(check, *m, "/zone");
  }
  if (!check.ok()) return check.take();
  return zone;
}

Parsed<std::optional<ZoneId>> parse_zone_change(const json& body) {
  Validator check;
  std::optional<ZoneId> zone;
  if (check.object(body, "", {"zone"})) {
    if (const json* m = check.member(body, "", "zone", true)) zone = read_zone(check, *m, "/zone");
  }
  if (!check.ok()) return check.take();
  return zone;
}

Parsed<PickConfirmation> parse_pick(const json& body, PickerId picker) {
  Validator check;
  PickConfirmation pick;
  pick.picker = picker;
  if (check.object(body, "", {"line_id", "bin", "sku", "quantity"})) {
    if (const json* m = check.member(body, "", "line_id", true)) {
      if (auto id = check.integer(*m, "/line_id", 0, kMaxId)) {
        pick.line = LineId{static_cast<uint32_t>(*id)};
      }
    }
    if (const json* m = check.member(body, "", "bin", true)) {
      if (auto s = check.text(*m, "/bin", kMaxTextLength)) pick.bin = *s;
    }
    if (const json* m = check.member(body, "", "sku", true)) {
      if (auto s = check.text(*m, "/sku", kMaxTextLength)) pick.sku = *s;
    }
    if (const json* m = check.member(body, "", "quantity", true)) {
      if (auto q = check.integer(*m, "/quantity", 1, kMaxQuantity)) pick.quantity = *q;
    }
  }
  if (!check.ok()) return check.take();
  return pick;
}

Parsed<ShortReport> parse_short(const json& body, PickerId picker) {
  Validator check;
  ShortReport report;
  report.picker = picker;
  if (check.object(body, "", {"line_id", "picked_quantity", "reason"})) {
    if (const json* m = check.member(body, "", "line_id", true)) {
      if (auto id = check.integer(*m, "/line_id", 0, kMaxId)) {
        report.line = LineId{static_cast<uint32_t>(*id)};
      }
    }
    if (const json* m = check.member(body, "", "picked_quantity", false)) {
      if (auto q = check.integer(*m, "/picked_quantity", 0, kMaxQuantity - 1)) {
        report.picked_quantity = *q;
      }
    }
    if (const json* m = check.member(body, "", "reason", true)) {
      if (auto s = check.text(*m, "/reason", kMaxReasonLength, TextKind::kFreeText))
        report.reason = *s;
    }
  }
  if (!check.ok()) return check.take();
  return report;
}

Parsed<DwellSettingsPatch> parse_dwell_patch(const json& body) {
  Validator check;
  DwellSettingsPatch patch;
  if (check.object(body, "", {"skipping_enabled", "max_dwell_ms", "rule"})) {
    if (const json* m = check.member(body, "", "skipping_enabled", false)) {
      patch.skipping_enabled = check.boolean(*m, "/skipping_enabled");
    }
    if (const json* m = check.member(body, "", "max_dwell_ms", false)) {
      // The bounds of DwellPolicyDef's validate(): 1 s .. 1 h.
      if (auto ms = check.integer(*m, "/max_dwell_ms", 1000, 3'600'000)) {
        patch.max_dwell = Millis{*ms};
      }
    }
    if (const json* m = check.member(body, "", "rule", false)) {
      std::string names;
      for (int i = 0; i <= static_cast<int>(NextItemRule::kExpectedGain); ++i) {
        names +=
            fmt::format("{}{}", names.empty() ? "" : ", ", to_string(static_cast<NextItemRule>(i)));
      }
      auto rule = m->is_string() ? parse_next_item_rule(m->get_ref<const std::string&>())
                                 : Result<NextItemRule>(Error{""});
      if (rule.ok()) {
        patch.rule = *rule;
      } else {
        check.expected("/rule", "one of: " + names, *m);
      }
    }
    if (check.ok() && !patch.skipping_enabled && !patch.max_dwell && !patch.rule) {
      check.add("", "nothing to change", "at least one of: skipping_enabled, max_dwell_ms, rule");
    }
  }
  if (!check.ok()) return check.take();
  return patch;
}

Parsed<uint32_t> parse_id_param(std::string_view text, ParamIn in, std::string_view name) {
  uint64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc{} || end != text.data() + text.size() ||
      value > static_cast<uint64_t>(kMaxId)) {
    const std::string expect = "a non-negative integer id below 2^32";
    return std::vector<FieldError>{
        {in, std::string(name),
         fmt::format("{} parameter {}: expected {}, got '{}'", to_string(in), name, expect, text),
         expect}};
  }
  return static_cast<uint32_t>(value);
}

namespace {

// A query parameter `limit` in 1..max, or its error.
std::optional<size_t> parse_limit(const std::string& text, size_t max,
                                  std::vector<FieldError>& errors) {
  uint64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc{} || end != text.data() + text.size() || value < 1 ||
      value > max) {
    const std::string expect = fmt::format("an integer in 1..{}", max);
    errors.push_back({ParamIn::kQuery, "limit",
                      fmt::format("query parameter limit: expected {}, got '{}'", expect, text),
                      expect});
    return std::nullopt;
  }
  return static_cast<size_t>(value);
}

// A query parameter holding an id, or its errors.
std::optional<uint32_t> parse_query_id(const std::string& text, std::string_view name,
                                       std::vector<FieldError>& errors) {
  auto id = parse_id_param(text, ParamIn::kQuery, name);
  if (id.ok()) return id.value();
  errors.insert(errors.end(), id.errors().begin(), id.errors().end());
  return std::nullopt;
}

}  // namespace

Parsed<VisitQuery> parse_visit_query(const std::optional<std::string>& limit,
                                     const std::optional<std::string>& robot) {
  std::vector<FieldError> errors;
  VisitQuery query;
  if (limit) {
    if (auto value = parse_limit(*limit, kMaxVisits, errors)) query.limit = *value;
  }
  if (robot) {
    if (auto id = parse_query_id(*robot, "robot", errors)) query.robot = RobotId{*id};
  }
  if (!errors.empty()) return errors;
  return query;
}

Parsed<OrderQuery> parse_order_query(const std::optional<std::string>& external_id,
                                     const std::optional<std::string>& after,
                                     const std::optional<std::string>& limit,
                                     const std::optional<std::string>& state,
                                     const std::optional<std::string>& changed_after) {
  std::vector<FieldError> errors;
  OrderQuery query;
  if (changed_after) {
    int64_t value = 0;
    const std::string& text = *changed_after;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || ec != std::errc{} || end != text.data() + text.size() || value < 0) {
      const std::string expect = "a revision: an integer >= 0 (a page's next_changed_after)";
      errors.push_back(
          {ParamIn::kQuery, "changed_after",
           fmt::format("query parameter changed_after: expected {}, got '{}'", expect, text),
           expect});
    } else if (after || external_id) {
      const std::string expect = "changed_after alone, or after and external_id without it";
      errors.push_back({ParamIn::kQuery, "changed_after",
                        fmt::format("query parameter changed_after: expected {}, got it with {}; "
                                    "the feed follows revisions, a listing ids",
                                    expect, after ? "after" : "external_id"),
                        expect});
    } else {
      query.changed_after = value;
    }
  }
  if (external_id) {
    // As the order's own external_id member is checked.
    if (const auto problem = text_problem(*external_id, kMaxTextLength)) {
      const std::string expect = text_expectation(kMaxTextLength);
      errors.push_back(
          {ParamIn::kQuery, "external_id",
           fmt::format("query parameter external_id: expected {}, got {}", expect, *problem),
           expect});
    } else {
      query.external_id = *external_id;
    }
  }
  if (after) {
    if (auto id = parse_query_id(*after, "after", errors)) query.after = OrderId{*id};
  }
  if (limit) {
    if (auto value = parse_limit(*limit, kMaxOrdersPerPage, errors)) query.limit = *value;
  }
  if (state) {
    std::string names;
    for (int i = 0; i <= static_cast<int>(OrderState::kCancelled); ++i) {
      const auto s = static_cast<OrderState>(i);
      if (*state == to_string(s)) query.state = s;
      names += fmt::format("{}{}", names.empty() ? "" : ", ", to_string(s));
    }
    if (!query.state) {
      const std::string expect = "one of: " + names;
      errors.push_back({ParamIn::kQuery, "state",
                        fmt::format("query parameter state: expected {}, got '{}'", expect, *state),
                        expect});
    }
  }
  if (!errors.empty()) return errors;
  return query;
}

Parsed<EventFilter> parse_event_types(const std::optional<std::string>& types) {
  if (!types) return EventFilter{};
  EventFilter filter{0};
  std::string_view rest = *types;
  while (true) {
    const size_t comma = rest.find(',');
    const std::string_view name = rest.substr(0, comma);
    auto kind = parse_event_kind(name);
    if (!kind.ok()) {
      return std::vector<FieldError>{{ParamIn::kQuery, "types",
                                      "query parameter types: " + kind.error().message,
                                      "a comma-separated list of event types"}};
    }
    filter.kinds |= 1u << static_cast<int>(*kind);
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return filter;
}

Parsed<std::optional<uint64_t>> parse_last_event_id(const std::optional<std::string>& header,
                                                    const std::optional<std::string>& query) {
  const std::string expect = "the decimal id (0..2^64-1) of the last event received";
  std::vector<FieldError> errors;
  const auto parse = [&](const std::optional<std::string>& text, ParamIn in,
                         const char* name) -> std::optional<uint64_t> {
    if (!text || text->empty()) return std::nullopt;
    uint64_t value = 0;
    const auto [end, ec] = std::from_chars(text->data(), text->data() + text->size(), value);
    if (ec != std::errc{} || end != text->data() + text->size()) {
      errors.push_back(
          {in, name,
           fmt::format("{} {}: expected {}, got '{}'",
                       in == ParamIn::kHeader ? "header" : "query parameter", name, expect, *text),
           expect});
      return std::nullopt;
    }
    return value;
  };
  const auto from_header = parse(header, ParamIn::kHeader, "Last-Event-ID");
  const auto from_query = parse(query, ParamIn::kQuery, "last_event_id");
  if (!errors.empty()) return errors;
  if (from_header && from_query && *from_header != *from_query) {
    return std::vector<FieldError>{
        {ParamIn::kQuery, "last_event_id",
         fmt::format("query parameter last_event_id: {} disagrees with header Last-Event-ID: {}; "
                     "expected one of them, or both the same",
                     *from_query, *from_header),
         "the same id as header Last-Event-ID, or only one of the two"}};
  }
  return from_header ? from_header : from_query;
}

Parsed<std::string> parse_idempotency_key(const std::optional<std::string>& header) {
  const std::string expect = "1..200 visible ASCII characters (e.g. a UUID)";
  if (!header) {
    return std::vector<FieldError>{
        {ParamIn::kHeader, "Idempotency-Key",
         "header Idempotency-Key: missing; every submission names itself so that a retry "
         "creates nothing twice",
         expect}};
  }
  const bool visible =
      std::all_of(header->begin(), header->end(), [](char c) { return c > 0x20 && c < 0x7F; });
  if (header->empty() || header->size() > 200 || !visible) {
    return std::vector<FieldError>{
        {ParamIn::kHeader, "Idempotency-Key",
         fmt::format("header Idempotency-Key: expected {}, got {} characters", expect,
                     header->size()),
         expect}};
  }
  return *header;
}

json to_json(const Caller& caller, const std::optional<PickerView>& bound) {
  json picker = nullptr;
  if (bound) picker = {{"picker_id", bound->id.value}, {"label", bound->label}};
  return {{"name", caller.name}, {"role", to_string(caller.role)}, {"picker", picker}};
}

json to_json(const SiteInfo& site) {
  json zones = json::array();
  for (const ZoneId z : site.zones) zones.push_back(z.value);
  return {{"name", site.name},
          {"now", format_timestamp(site.now)},
          {"started_at", format_timestamp(site.started_at)},
          {"speed", site.speed},
          {"robots", site.robots},
          {"pickers", site.pickers},
          {"zones", std::move(zones)},
          {"robots_mode", site.robots_mode},
          {"pickers_mode", site.pickers_mode}};
}

json to_json(const SubmittedOrder& order) {
  return {
      {"order_id", order.id.value}, {"external_id", order.external_id}, {"created", order.created}};
}

json to_json(const SubmitReply& reply) {
  json orders = json::array();
  for (const auto& order : reply.orders) orders.push_back(to_json(order));
  return {{"orders", std::move(orders)}};
}

json to_json(const OrderView& order) {
  json lines = json::array();
  int lines_short = 0;
  int64_t units_short = 0;
  for (const auto& line : order.lines) {
    if (line.state == LineState::kShort) {
      ++lines_short;
      units_short += line.quantity - line.picked_quantity;
    }
    // A cancelled order's lines that were never picked will never be: the
    // controller leaves them queued, which reads as work to come.
    const bool never_picked = line.state == LineState::kQueued ||
                              line.state == LineState::kAssigned ||
                              line.state == LineState::kPicking;
    const std::string_view state = order.state == OrderState::kCancelled && never_picked
                                       ? std::string_view("cancelled")
                                       : to_string(line.state);
    lines.push_back({{"line_id", nullable_id(line.id)},
                     {"sku", line.sku},
                     {"quantity", line.quantity},
                     {"function", to_string(line.function)},
                     {"state", state},
                     {"picked_quantity", line.picked_quantity},
                     {"short_reason",
                      line.state == LineState::kShort ? json(line.short_reason) : json(nullptr)}});
  }
  return {{"order_id", order.id.value},
          {"external_id", order.external_id},
          {"priority", order.priority},
          {"due", nullable_timestamp(order.due)},
          {"state", to_string(order.state)},
          {"robot_id", nullable_id(order.robot)},
          {"received_at", format_timestamp(order.received_at)},
          {"release_at", nullable_timestamp(order.release_at)},
          {"packed_at", nullable_timestamp(order.packed_at)},
          {"lines_short", lines_short},
          {"units_short", units_short},
          {"lines", std::move(lines)}};
}

json to_json(const OrderPage& page) {
  json orders = json::array();
  for (const auto& order : page.orders) orders.push_back(to_json(order));
  json out = {{"orders", std::move(orders)}, {"next_after", nullable_id(page.next_after)}};
  if (page.next_changed_after) out["next_changed_after"] = *page.next_changed_after;
  return out;
}

json to_json(const PickerSession& session) {
  return {{"picker_id", session.picker.value},
          {"label", session.label},
          {"zone", nullable_id(session.zone)},
          {"since", format_timestamp(session.since)}};
}

json to_json(const Location& location) {
  return {{"fiducial", location.fiducial.value},
          {"aisle", location.aisle},
          {"bay", location.bay},
          {"side", location.side},
          {"pose", {{"x", location.x}, {"y", location.y}, {"theta", location.theta}}}};
}

json to_json(const NextTask& next) {
  if (const auto* task = std::get_if<PickTask>(&next)) {
    json lines = json::array();
    for (const auto& line : task->lines) {
      lines.push_back({{"line_id", line.line.value},
                       {"order_id", line.order.value},
                       {"external_order_id", line.external_order_id},
                       {"bin", line.bin},
                       {"sku", line.sku},
                       {"description", line.description},
                       {"quantity", line.quantity}});
    }
    return {{"status", "task"},
            {"task",
             {{"robot_id", task->robot.value},
              {"robot_label", task->robot_label},
              {"location", to_json(task->location)},
              {"walk_m", task->walk_m},
              {"lines", std::move(lines)}}}};
  }
  const auto& none = std::get<NoTask>(next);
  json waiting = json::array();
  for (const auto& robot : none.waiting) {
    waiting.push_back({{"robot_id", robot.robot.value},
                       {"robot_label", robot.robot_label},
                       {"location", to_json(robot.location)},
                       {"waiting_since", format_timestamp(robot.waiting_since)}});
  }
  return {{"status", "none"}, {"reason", none.reason}, {"waiting", std::move(waiting)}};
}

json to_json(const PickReceipt& receipt) {
  return {{"line_id", receipt.line.value},
          {"line_state", to_string(receipt.line_state)},
          {"order_id", receipt.order.value},
          {"order_state", to_string(receipt.order_state)},
          {"lines_left_at_stop", receipt.lines_left_at_stop}};
}

json to_json(const VehicleLink& v) {
  return {{"serial", v.serial},
          {"connection", v.connection},
          {"in_service", v.in_service},
          {"out_reason", v.out_reason},
          {"battery_percent", v.battery_percent ? json(*v.battery_percent) : json(nullptr)},
          {"charging", v.charging},
          {"driving", v.driving},
          {"paused", v.paused},
          {"warnings", v.warnings},
          {"fatal", v.fatal},
          {"last_heard_at", nullable_timestamp(v.last_heard)}};
}

json to_json(const RobotView& robot) {
  json orders = json::array();
  for (const OrderId id : robot.orders) orders.push_back(id.value);
  json cancelled = json::array();
  for (const OrderId id : robot.cancelled_aboard) cancelled.push_back(id.value);
  return {{"robot_id", robot.id.value},
          {"label", robot.label},
          {"state", to_string(robot.state)},
          {"pose", {{"x", robot.x}, {"y", robot.y}, {"theta", robot.theta}}},
          {"current_stop", robot.current_stop ? to_json(*robot.current_stop) : json(nullptr)},
          {"dwell_started_at", nullable_timestamp(robot.dwell_started_at)},
          {"orders", std::move(orders)},
          {"stops_left", robot.stops_left},
          {"cancelled_aboard", std::move(cancelled)},
          {"paused", robot.paused},
          {"pause_requested", robot.pause_requested},
          {"vehicle", robot.vehicle ? to_json(*robot.vehicle) : json(nullptr)}};
}

json to_json(const PickerView& picker) {
  json position = nullptr;
  if (picker.position) {
    position = {{"x", picker.position->x},
                {"y", picker.position->y},
                {"source", to_string(picker.position->source)},
                {"at", format_timestamp(picker.position->at)}};
  }
  return {{"picker_id", picker.id.value},
          {"label", picker.label},
          {"state", to_string(picker.state)},
          {"zone", nullable_id(picker.zone)},
          {"position", std::move(position)},
          {"heading_to", nullable_id(picker.heading_to)},
          {"station", picker.station ? json(*picker.station) : json(nullptr)}};
}

json to_json(const VisitView& visit) {
  return {{"robot_id", visit.robot.value},
          {"robot_label", visit.robot_label},
          {"location", to_json(visit.location)},
          {"arrived_at", format_timestamp(visit.arrived_at)},
          {"left_at", nullable_timestamp(visit.left_at)},
          {"dwell_ms", visit.dwell.count()},
          {"picker_id", nullable_id(visit.picker)},
          {"outcome", to_string(visit.outcome)},
          {"units", visit.units}};
}

json to_json(const Kpis& kpis) {
  return {{"at", format_timestamp(kpis.at)},
          {"window_ms", kpis.window.count()},
          {"units_per_hour", kpis.units_per_hour},
          {"units_per_picker_hour", kpis.units_per_picker_hour},
          {"dwell_mean_ms", kpis.dwell_mean.count()},
          {"dwell_p95_ms", kpis.dwell_p95.count()},
          {"skips_per_hour", kpis.skips_per_hour},
          {"robots_waiting", kpis.robots_waiting},
          {"backlog_orders", kpis.backlog_orders},
          {"late_orders", kpis.late_orders}};
}

json to_json(const KpiHistory& history) {
  json points = json::array();
  for (const Kpis& k : history.points) points.push_back(to_json(k));
  return {{"interval_ms", history.interval.count()}, {"points", std::move(points)}};
}

json to_json(const DwellSettings& settings) {
  return {{"skipping_enabled", settings.skipping_enabled},
          {"max_dwell_ms", settings.max_dwell.count()},
          {"rule", to_string(settings.rule)}};
}

}  // namespace fleetpick::server
