#include "fleetpick/config/yaml.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <map>
#include <optional>

#include "fleetpick/core/text.h"

namespace fleetpick::yaml {

std::string where(std::string_view source, const YAML::Node& node) {
  if (!node.IsDefined()) return std::string(source);
  const YAML::Mark m = node.Mark();
  if (m.is_null()) return std::string(source);
  return fmt::format("{}:{}:{}", source, m.line + 1, m.column + 1);
}

Error error_at(std::string_view source, const YAML::Node& node, std::string_view key,
               std::string_view what) {
  if (key.empty()) return Error{fmt::format("{}: {}", where(source, node), what)};
  return Error{fmt::format("{}: {}: {}", where(source, node), key, what)};
}

namespace {

// yaml-cpp keeps both entries of a repeated key and lookups see the first:
// a file that says a thing twice is ambiguous, so it is refused. (yaml-cpp
// bounds the nesting depth while parsing, so this recursion is bounded too.)
// The message names the key's whole path (robots.count, stations[2].name)
// and the line of its first use.
Status reject_duplicate_keys(std::string_view source, const YAML::Node& node,
                             const std::string& path) {
  if (node.IsMap()) {
    std::map<std::string, YAML::Mark> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string();
      if (kv.first.IsScalar()) {
        if (auto [it, fresh] = seen.emplace(key, kv.first.Mark()); !fresh)
          return error_at(
              source, kv.first, join(path, key),
              it->second.is_null()
                  ? std::string("duplicate key")
                  : fmt::format("duplicate key (first given at line {})", it->second.line + 1));
      }
      if (auto st = reject_duplicate_keys(source, kv.second, join(path, key)); !st) return st;
    }
  } else if (node.IsSequence()) {
    size_t i = 0;
    for (const auto& item : node)
      if (auto st = reject_duplicate_keys(source, item, index(path, i++)); !st) return st;
  }
  return {};
}

// The line (1-based) where a second document's content starts, if any. A
// "---" or "..." at the start of a line is a document marker: YAML forbids
// one inside a document, even inside a quoted scalar, so the text alone
// tells. A leading "---" (after comments and %directives) opens the first.
std::optional<size_t> second_document_line(std::string_view text) {
  bool content = false, after_marker = false;
  size_t line_no = 0;
  for (size_t start = 0; start <= text.size();) {
    const size_t end = std::min(text.find('\n', start), text.size());
    std::string_view line = text.substr(start, end - start);
    ++line_no;
    start = end + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const bool marker = (line.starts_with("---") || line.starts_with("...")) &&
                        (line.size() == 3 || line[3] == ' ' || line[3] == '\t');
    std::string_view rest = marker ? line.substr(3) : line;
    const size_t first = rest.find_first_not_of(" \t");
    const bool blank = first == std::string_view::npos || rest[first] == '#' ||
                       (!content && !after_marker && !marker && rest[first] == '%');
    if (marker) {
      if (content) after_marker = true;
      if (!blank && after_marker) return line_no;  // "--- {a: 1}"
      if (!blank) content = true;                  // the first: "--- {a: 1}"
      continue;
    }
    if (blank) continue;
    if (after_marker) return line_no;
    content = true;
  }
  return std::nullopt;
}

}  // namespace

Result<YAML::Node> parse(std::string_view text, std::string_view source) {
  // YAML is Unicode text; yaml-cpp passes any bytes on, and a name that is
  // not UTF-8 would break the JSON written from it much later.
  if (text.starts_with("\xFF\xFE") || text.starts_with("\xFE\xFF") ||
      text.starts_with(std::string_view("\0\0\xFE\xFF", 4)))
    return Error{fmt::format(
        "{}:1:1: expected UTF-8 text, got a UTF-16 or UTF-32 byte-order mark: save the file as "
        "UTF-8",
        source)};
  if (const auto bad = invalid_utf8(text))
    return Error{fmt::format("{}:{}:{}: expected UTF-8 text, got the byte 0x{:02X}", source,
                             bad->line, bad->column, bad->byte)};
  try {
    // yaml-cpp's Load reads the first document and drops the rest without a
    // word: a file that goes on after a "---" would be half read. (Its
    // LoadAll would tell, but never returns on some malformed input: the
    // fuzzers found it.)
    if (const auto line = second_document_line(text))
      return Error{fmt::format(
          "{}:{}:1: a second YAML document (after '---'): expected one document per file", source,
          *line)};
    YAML::Node doc = YAML::Load(std::string(text));
    if (auto st = reject_duplicate_keys(source, doc, ""); !st) return st.error();
    return doc;
  } catch (const YAML::Exception& e) {
    if (e.mark.is_null()) return Error{fmt::format("{}: malformed YAML: {}", source, e.msg)};
    return Error{fmt::format("{}:{}:{}: malformed YAML: {}", source, e.mark.line + 1,
                             e.mark.column + 1, e.msg)};
  }
}

std::string describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Undefined:
      return "nothing";
    case YAML::NodeType::Null:
      return "null";
    case YAML::NodeType::Scalar:
      return fmt::format("'{}'", node.Scalar());
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Map:
      return "a map";
  }
  return "?";
}

Result<double> number(std::string_view source, const YAML::Node& node, std::string_view key) {
  if (node.IsScalar()) {
    std::string_view s = node.Scalar();
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    double v = 0;
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (!s.empty() && ec == std::errc{} && ptr == s.data() + s.size() && std::isfinite(v)) return v;
  }
  return error_at(source, node, key, fmt::format("expected a number, got {}", describe(node)));
}

Result<int64_t> integer(std::string_view source, const YAML::Node& node, std::string_view key) {
  if (node.IsScalar()) {
    std::string_view s = node.Scalar();
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    int64_t v = 0;
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (!s.empty() && ec == std::errc{} && ptr == s.data() + s.size()) return v;
  }
  return error_at(source, node, key, fmt::format("expected an integer, got {}", describe(node)));
}

Result<std::string> string(std::string_view source, const YAML::Node& node, std::string_view key) {
  if (node.IsScalar()) return node.Scalar();
  return error_at(source, node, key, fmt::format("expected a string, got {}", describe(node)));
}

Result<bool> boolean(std::string_view source, const YAML::Node& node, std::string_view key) {
  if (node.IsScalar()) {
    const std::string& s = node.Scalar();
    for (const char* t : {"true", "True", "TRUE", "yes", "Yes", "on", "1"})
      if (s == t) return true;
    for (const char* f : {"false", "False", "FALSE", "no", "No", "off", "0"})
      if (s == f) return false;
  }
  return error_at(source, node, key,
                  fmt::format("expected true/false (or 1/0), got {}", describe(node)));
}

Result<Rect> rect(std::string_view source, const YAML::Node& node, std::string_view key) {
  Rect r;
  if (node.IsSequence() && node.size() == 4) {
    double v[4];
    for (size_t i = 0; i < 4; ++i) {
      auto n = number(source, node[i], index(key, i));
      if (!n) return n.error();
      v[i] = *n;
    }
    r = Rect{v[0], v[1], v[2], v[3]};
  } else if (node.IsMap()) {
    if (auto s = check_keys(source, node, key, {"min_x", "min_y", "max_x", "max_y"}); !s)
      return s.error();
    double* fields[4] = {&r.min_x, &r.min_y, &r.max_x, &r.max_y};
    const char* names[4] = {"min_x", "min_y", "max_x", "max_y"};
    for (int i = 0; i < 4; ++i) {
      auto child = required(source, node, key, names[i]);
      if (!child) return child.error();
      auto n = number(source, *child, join(key, names[i]));
      if (!n) return n.error();
      *fields[i] = *n;
    }
  } else {
    return error_at(source, node, key,
                    fmt::format("expected a rectangle [min_x, min_y, max_x, max_y] or "
                                "{{min_x, min_y, max_x, max_y}}, got {}",
                                describe(node)));
  }
  if (!(r.min_x < r.max_x) || !(r.min_y < r.max_y))
    return error_at(source, node, key,
                    fmt::format("expected min_x < max_x and min_y < max_y, got [{}, {}, {}, {}]",
                                r.min_x, r.min_y, r.max_x, r.max_y));
  return r;
}

Status check_keys(std::string_view source, const YAML::Node& node, std::string_view key,
                  std::initializer_list<std::string_view> allowed) {
  if (!node.IsMap())
    return error_at(source, node, key, fmt::format("expected a map, got {}", describe(node)));
  for (const auto& kv : node) {
    const std::string& name = kv.first.Scalar();
    bool ok = false;
    for (std::string_view a : allowed) ok = ok || a == name;
    if (!ok) {
      std::string list;
      for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      return error_at(source, kv.first, join(key, name),
                      fmt::format("unknown key (expected one of {})", list));
    }
  }
  return {};
}

Result<YAML::Node> required(std::string_view source, const YAML::Node& parent,
                            std::string_view parent_key, const char* child) {
  YAML::Node n = parent[child];
  if (!n.IsDefined() || n.IsNull())
    return error_at(source, parent, join(parent_key, child), "missing key");
  return n;
}

std::string join(std::string_view parent, std::string_view child) {
  if (parent.empty()) return std::string(child);
  return fmt::format("{}.{}", parent, child);
}

std::string index(std::string_view parent, size_t i) { return fmt::format("{}[{}]", parent, i); }

}  // namespace fleetpick::yaml
