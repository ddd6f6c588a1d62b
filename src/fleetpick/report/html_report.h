// Self-contained HTML reports (issue 4): the report data document of
// docs/report-data.md ("fleetpick.report/1") inlined into one HTML page
// together with the page's code (web/, built and embedded into the binary;
// docs/charting.md). The file opens from disk and needs no network.
//
// The data goes into <script type="application/json" id="report-data"> with
// every '<' written as \u003c, so no string in the data can end the element
// ("</script>") or open a comment; JSON.parse restores it. Invalid UTF-8 in
// strings is replaced by U+FFFD rather than failing.
//
// Thread safety: every function may be called concurrently.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "fleetpick/core/result.h"

namespace fleetpick {

inline constexpr std::string_view kReportSchema = "fleetpick.report/1";

// Checks a report data document against docs/report-data.md: the schema
// string, the kind, required keys and the types of the keys that are present
// (a null counts as missing). `source` names the document in messages (a file
// name, or e.g. "report data"); each message names the key path and what was
// expected, e.g. "r.json: key 'layout.fiducials[3].x': expected a number, got
// a string". Reports up to 10 problems, one a line.
Status validate_report_data(const nlohmann::json& data, std::string_view source);

// Reads and validates a report data file. Errors name the file, and for bad
// JSON the line, column and key path being read. Refused before parsing:
// nesting deeper than 64 levels (the DOM and page rendering would exhaust
// the stack); refused while parsing: numbers outside the range of double
// (e.g. 1e400) and an object key given twice. No exception escapes.
Result<nlohmann::json> load_report_data(const std::string& path);

// The whole page. Does not validate: call validate_report_data first for
// user-supplied data (the page itself shows an error for what it cannot read).
// The ordered_json overloads keep the builder's key order in the file.
std::string render_html_report(const nlohmann::json& report_data);
std::string render_html_report(const nlohmann::ordered_json& report_data);

// render_html_report() written to `path` (overwritten). Errors name the path.
Status write_html_report(const nlohmann::json& report_data, const std::string& path);
Status write_html_report(const nlohmann::ordered_json& report_data, const std::string& path);

// The JSON text as it is inlined: compact, '<' escaped as \u003c.
std::string script_safe_json(const nlohmann::json& value);
std::string script_safe_json(const nlohmann::ordered_json& value);

// True when the binary embeds the real page; false when it was built with
// FLEETPICK_BUILD_WEB=OFF and reports carry a text-only fallback page.
bool html_report_has_bundle();

}  // namespace fleetpick
