#include "fleetpick/core/csv.h"

#include <fmt/format.h>

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "fleetpick/core/safe_file.h"
#include "fleetpick/core/text.h"

namespace fleetpick {

std::optional<size_t> CsvTable::find_column(std::string_view name) const {
  for (size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  return std::nullopt;
}

Result<size_t> CsvTable::column(std::string_view name) const {
  if (auto i = find_column(name)) return *i;
  if (!expected_header.empty())
    return Error{fmt::format("{}:1: missing column '{}' in header (expected a header row: {})",
                             source, name, expected_header)};
  return Error{fmt::format("{}:1: missing column '{}' in header", source, name)};
}

Result<double> CsvTable::number(const CsvRow& row, size_t column) const {
  const std::string& f = row.fields[column];
  double value = 0;
  const char* end = f.data() + f.size();
  auto [ptr, ec] = std::from_chars(f.data(), end, value);
  if (f.empty() || ec != std::errc{} || ptr != end || !std::isfinite(value)) {
    return Error{fmt::format("{}:{}: column '{}': expected a number, got '{}'", source, row.line,
                             header[column], f)};
  }
  return value;
}

Result<int64_t> CsvTable::integer(const CsvRow& row, size_t column) const {
  const std::string& f = row.fields[column];
  int64_t value = 0;
  const char* end = f.data() + f.size();
  auto [ptr, ec] = std::from_chars(f.data(), end, value);
  if (f.empty() || ec != std::errc{} || ptr != end) {
    return Error{fmt::format("{}:{}: column '{}': expected an integer, got '{}'", source, row.line,
                             header[column], f)};
  }
  return value;
}

namespace {

bool is_number(std::string_view field) {
  double value = 0;
  const char* end = field.data() + field.size();
  auto [ptr, ec] = std::from_chars(field.data(), end, value);
  return !field.empty() && ec == std::errc{} && ptr == end;
}

// The names in "order_id,release_s[,function,priority]".
std::vector<std::string> expected_column_names(std::string_view expected_header) {
  std::vector<std::string> names;
  std::string name;
  for (const char c : expected_header) {
    if (c == ',' || c == '[' || c == ']') {
      if (!name.empty()) names.push_back(std::move(name));
      name.clear();
    } else {
      name += c;
    }
  }
  if (!name.empty()) names.push_back(std::move(name));
  return names;
}

bool equal_ignoring_case(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  return true;
}

}  // namespace

Result<CsvTable> parse_csv(std::string_view text, std::string source,
                           std::string_view expected_header) {
  CsvTable table;
  table.source = std::move(source);
  table.expected_header = std::string(expected_header);
  std::vector<std::vector<std::string>> records;
  std::vector<size_t> record_lines;

  size_t line = 1;
  size_t i = 0;
  const size_t n = text.size();
  if (text.starts_with("\xEF\xBB\xBF")) i = 3;  // UTF-8 BOM
  while (i < n) {
    std::vector<std::string> fields;
    const size_t record_line = line;
    std::string field;
    bool in_record = true;
    while (in_record) {
      field.clear();
      if (i < n && text[i] == '"') {
        ++i;
        bool closed = false;
        while (i < n) {
          if (text[i] == '"') {
            if (i + 1 < n && text[i + 1] == '"') {
              field += '"';
              i += 2;
            } else {
              ++i;
              closed = true;
              break;
            }
          } else {
            if (text[i] == '\n') ++line;
            field += text[i++];
          }
        }
        if (!closed)
          return Error{fmt::format("{}:{}: unterminated quoted field", table.source, record_line)};
        if (i < n && text[i] != ',' && text[i] != '\n' && text[i] != '\r')
          return Error{
              fmt::format("{}:{}: unexpected character after closing quote", table.source, line)};
      } else {
        while (i < n && text[i] != ',' && text[i] != '\n' && text[i] != '\r') {
          if (text[i] == '"')
            return Error{
                fmt::format("{}:{}: stray quote inside an unquoted field", table.source, line)};
          field += text[i++];
        }
      }
      fields.push_back(field);
      if (i < n && text[i] == ',') {
        ++i;
        continue;
      }
      if (i < n && text[i] == '\r') ++i;
      if (i < n && text[i] == '\n') {
        ++i;
        ++line;
      }
      in_record = false;
    }
    // Blank lines carry no record.
    if (fields.size() == 1 && fields[0].empty()) continue;
    records.push_back(std::move(fields));
    record_lines.push_back(record_line);
  }
  if (records.empty())
    return Error{fmt::format("{}:1: empty file, expected a header row", table.source)};
  table.header = std::move(records[0]);
  for (auto& h : table.header) {
    while (!h.empty() && (h.back() == ' ' || h.back() == '\t')) h.pop_back();
    while (!h.empty() && (h.front() == ' ' || h.front() == '\t')) h.erase(h.begin());
  }
  // With the expected header known, a bad first row reads as what it most
  // likely is: data where the header row should be.
  const auto header_error = [&](const std::string& problem) {
    if (table.expected_header.empty()) return Error{fmt::format("{}:1: {}", table.source, problem)};
    std::string got;
    for (const auto& h : table.header) got += (got.empty() ? "" : ",") + h;
    return Error{fmt::format("{}:1: expected a header row: {}; got '{}' ({})", table.source,
                             table.expected_header, got, problem)};
  };
  for (size_t c = 0; c < table.header.size(); ++c) {
    if (table.header[c].empty())
      return header_error(fmt::format("header column {} is empty", c + 1));
    for (size_t d = 0; d < c; ++d)
      if (table.header[d] == table.header[c])
        return header_error(fmt::format("duplicate header column '{}'", table.header[c]));
    if (!table.expected_header.empty() && is_number(table.header[c]))
      return header_error(fmt::format("header column '{}' is a number", table.header[c]));
  }
  // Column names are exact: "Priority" beside an expected "priority" would
  // otherwise be an unknown column, ignored, and its values with it.
  for (const std::string& expected : expected_column_names(table.expected_header))
    for (const std::string& h : table.header)
      if (h != expected && equal_ignoring_case(h, expected))
        return Error{fmt::format(
            "{}:1: header column '{}': expected '{}' (column names are exact, in lower case)",
            table.source, h, expected)};
  // Names and SKUs end up in JSON, which must be Unicode.
  for (size_t c = 0; c < table.header.size(); ++c)
    if (const auto bad = invalid_utf8(table.header[c]))
      return header_error(fmt::format("header column {} is not UTF-8 (byte 0x{:02X} at {})", c + 1,
                                      bad->byte, bad->offset + 1));
  for (size_t r = 1; r < records.size(); ++r) {
    if (records[r].size() != table.header.size()) {
      return Error{fmt::format("{}:{}: expected {} fields (as in the header), got {}", table.source,
                               record_lines[r], table.header.size(), records[r].size())};
    }
    for (size_t c = 0; c < records[r].size(); ++c)
      if (const auto bad = invalid_utf8(records[r][c]))
        return Error{fmt::format(
            "{}:{}: column '{}': expected UTF-8 text, got the byte 0x{:02X} at byte {} "
            "of the field",
            table.source, record_lines[r], table.header[c], bad->byte, bad->offset + 1)};
    table.rows.push_back(CsvRow{record_lines[r], std::move(records[r])});
  }
  return table;
}

Result<std::string> read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{fmt::format("{}: cannot open file: {}", path, std::strerror(errno))};
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Error{fmt::format("{}: read error", path)};
  return ss.str();
}

Status write_text_file(const std::string& path, std::string_view content) {
  return write_file_atomically(path, content);
}

Result<CsvTable> read_csv_file(const std::string& path, std::string_view expected_header) {
  auto text = read_text_file(path);
  if (!text) return text.error();
  return parse_csv(*text, path, expected_header);
}

void append_seconds(std::string& out, int64_t ms) {
  if (ms < 0) {
    out += '-';
    ms = -ms;
  }
  char digits[24];
  char* end = digits + sizeof digits;
  char* p = end;
  int64_t whole = ms / 1000;
  int fraction = static_cast<int>(ms % 1000);
  do {
    *--p = static_cast<char>('0' + whole % 10);
    whole /= 10;
  } while (whole > 0);
  out.append(p, end);
  if (fraction == 0) return;
  char tail[4] = {'.', static_cast<char>('0' + fraction / 100),
                  static_cast<char>('0' + fraction / 10 % 10),
                  static_cast<char>('0' + fraction % 10)};
  size_t length = 4;
  while (tail[length - 1] == '0') --length;
  out.append(tail, length);
}

std::string csv_escape(std::string_view field) {
  if (field.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(field);
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
  return out;
}

}  // namespace fleetpick
