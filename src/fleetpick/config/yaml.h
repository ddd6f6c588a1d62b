// The one YAML reader of fleetpick (layouts, ROS map YAML, scenarios): typed
// access to yaml-cpp nodes with error messages of the form
// "file:line:col: key.path: expected ..., got '...'". yaml-cpp reports
// problems by throwing; parse() converts its exceptions into Errors so none
// escape, and refuses a mapping that repeats a key.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>
#include <string_view>

#include "fleetpick/core/result.h"
#include "fleetpick/geometry/geometry.h"

namespace fleetpick::yaml {

// "source:line:col" for a node from a file (1-based), or just "source".
std::string where(std::string_view source, const YAML::Node& node);

// "where: key: what".
Error error_at(std::string_view source, const YAML::Node& node, std::string_view key,
               std::string_view what);

// Parses a whole document. Syntax errors read "source:line:col: message";
// a repeated key anywhere reads "source:line:col: key: duplicate key"; so
// does a second document, which yaml-cpp alone would drop.
Result<YAML::Node> parse(std::string_view text, std::string_view source);

// A short description of what a node holds, for "got ..." in messages.
std::string describe(const YAML::Node& node);

Result<double> number(std::string_view source, const YAML::Node& node, std::string_view key);
Result<int64_t> integer(std::string_view source, const YAML::Node& node, std::string_view key);
Result<std::string> string(std::string_view source, const YAML::Node& node, std::string_view key);
// true/false/yes/no/on/off/1/0.
Result<bool> boolean(std::string_view source, const YAML::Node& node, std::string_view key);
// [min_x, min_y, max_x, max_y] or {min_x: , min_y: , max_x: , max_y: }; min < max.
Result<Rect> rect(std::string_view source, const YAML::Node& node, std::string_view key);

// Error unless every key of the map `node` is one of `allowed`.
Status check_keys(std::string_view source, const YAML::Node& node, std::string_view key,
                  std::initializer_list<std::string_view> allowed);

// The child `child` of map `parent`, which must be present ("missing key").
Result<YAML::Node> required(std::string_view source, const YAML::Node& parent,
                            std::string_view parent_key, const char* child);

// "parent.child" (or "child" at the top level) and "parent[i]".
std::string join(std::string_view parent, std::string_view child);
std::string index(std::string_view parent, size_t i);

}  // namespace fleetpick::yaml
