// The scenario schema: every scenario key is declared here once, with its
// path, value type (and the C++ width it is stored in), unit, default, range
// and one line of documentation. That one declaration drives reading (YAML
// files and `--set`), writing (`--print-scenario`), the per-key checks and
// their messages ("file:line:col: key: expected ..., got ..."), and the key
// reference in docs/scenario.md (scenario_reference_markdown(), checked by a
// test).
//
// Ranges are the documented ceilings that keep every value meaningful and
// every run bounded: an integer never narrows silently into its field, a
// speed never makes travel instant, a count never makes a loop endless.
// Cross-key constraints (a path required by a source, the memory a run would
// need) are checked afterwards by validate_scenario().
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/sim/scenario.h"

namespace fleetpick::sim {

// Where the text being read came from, for messages and relative paths.
struct ReadContext {
  std::string source;  // a file name, or "--set key=value"
  // Relative paths in the text resolve against this folder; empty: the
  // current directory (command-line overrides).
  std::filesystem::path base_dir;
  // Nodes parsed from a file carry line:column marks; a --set value does not
  // (its marks would point into the value text, not a file).
  bool has_marks = true;

  // "source:line:col: key: what" (or "source: key: what").
  Error error(const YAML::Node& node, std::string_view key, std::string_view what) const;
};

struct KeyDef {
  std::string path;   // "layout.generate.aisles"
  std::string type;   // "integer (int32)", "duration", "distance", ...
  std::string unit;   // "m", "m/s", "orders/h", ... or empty
  std::string range;  // "1..99", "0.05..5 m/s", or empty
  std::string doc;
  // Reads `node` into the field of `scenario`, checking type and range.
  std::function<Status(const ReadContext&, const YAML::Node&, Scenario&)> read;
  // The field's value as YAML (readable again by `read`).
  std::function<YAML::Node(const Scenario&)> write;
};

// Every key, in the order of --print-scenario and docs/scenario.md.
const std::vector<KeyDef>& scenario_schema();
// The key with exactly this path, or nullptr.
const KeyDef* find_scenario_key(std::string_view path);

// The reference tables of docs/scenario.md (between its GENERATED markers).
std::string scenario_reference_markdown();

}  // namespace fleetpick::sim
