// RFC 4180 CSV with a header row. Every error names the source (file name),
// the 1-based line and, where it applies, the column and what was expected.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"

namespace fleetpick {

struct CsvRow {
  size_t line = 0;  // 1-based line where the record starts
  std::vector<std::string> fields;
};

class CsvTable {
 public:
  std::string source;
  std::vector<std::string> header;
  std::vector<CsvRow> rows;
  // For messages: the header the reader expects, e.g.
  // "order_id,release_s,sku,quantity[,function,priority,due_s]"; "" = any.
  std::string expected_header;

  // Index of a header column, or an error naming the source and column.
  Result<size_t> column(std::string_view name) const;
  std::optional<size_t> find_column(std::string_view name) const;

  // Typed field access; errors read "source:line: column 'x': expected ..., got '...'".
  Result<double> number(const CsvRow& row, size_t column) const;
  Result<int64_t> integer(const CsvRow& row, size_t column) const;
  const std::string& text(const CsvRow& row, size_t column) const { return row.fields[column]; }
};

// Parses text; every record must have as many fields as the header. With
// `expected_header` (see CsvTable), a header row with an empty, repeated or
// numeric column, and a missing column, are reported as "expected a header
// row: <expected_header>": a file whose first row is data.
Result<CsvTable> parse_csv(std::string_view text, std::string source,
                           std::string_view expected_header = {});
Result<CsvTable> read_csv_file(const std::string& path, std::string_view expected_header = {});

// Quotes a field if it needs it.
std::string csv_escape(std::string_view field);

// Appends ms / 1000 in seconds, exactly as fmt's "{}" writes the double
// ms / 1000.0 (the shortest text that reads back as it: the decimal with its
// trailing zeros cut, since no shorter decimal is as near for |ms| < 2^53),
// in a tenth of the time: run records are written by the million.
// REQUIRES: |ms| < 10^15 (below fmt's switch to exponent notation).
void append_seconds(std::string& out, int64_t ms);

// Whole-file helpers that name the path in their errors.
Result<std::string> read_text_file(const std::string& path);
// Replaces the file atomically (safe_file.h): a reader, a crash or a signal
// sees the old content or the new, never a truncated file; a failure leaves
// no temporary behind. The folder must exist.
Status write_text_file(const std::string& path, std::string_view content);

}  // namespace fleetpick
