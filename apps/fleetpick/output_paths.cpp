#include "output_paths.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <optional>

#include "fleetpick/config/yaml.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/sim/run_folder.h"

namespace fleetpick::cli {
namespace fs = std::filesystem;

namespace {

std::string resolve(const fs::path& base_dir, const std::string& p) {
  const fs::path path(p);
  return (path.is_relative() ? base_dir / path : path).string();
}

// The string child `key` of a map node, or "" when absent or not a string.
std::string string_child(const YAML::Node& node, const char* key) {
  if (!node.IsDefined() || !node.IsMap()) return {};
  const YAML::Node child = node[key];
  // A missing key gives an invalid node, on which anything but IsDefined throws.
  return child.IsDefined() && child.IsScalar() ? child.Scalar() : std::string();
}

Result<YAML::Node> read_yaml(const std::string& path) {
  auto text = read_text_file(path);
  if (!text) return text.error();
  return yaml::parse(*text, path);
}

Status check_writable(std::string_view flag, const std::string& shown, const fs::path& dir) {
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    return Error{fmt::format("{} {}: folder {} is not writable: {}", flag, shown, dir.string(),
                             std::strerror(errno))};
  return {};
}

}  // namespace

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::equivalent(a, b, ec) && !ec) return true;
  const fs::path ca = fs::weakly_canonical(a, ec);
  if (ec) return false;
  const fs::path cb = fs::weakly_canonical(b, ec);
  return !ec && ca == cb;
}

void add_ros_map_inputs(const std::string& map_yaml, const std::string& what, InputFiles& inputs) {
  inputs.push_back({what, map_yaml});
  auto yaml = read_yaml(map_yaml);
  if (!yaml) return;
  if (const std::string image = string_child(*yaml, "image"); !image.empty())
    inputs.push_back({"the image of " + what, resolve(fs::path(map_yaml).parent_path(), image)});
}

void add_layout_inputs(const std::string& path, const std::string& what, InputFiles& inputs) {
  std::error_code ec;
  const std::string yaml_path =
      fs::is_directory(path, ec) ? (fs::path(path) / "layout.yaml").string() : path;
  inputs.push_back({what, yaml_path});
  auto yaml = read_yaml(yaml_path);
  if (!yaml || !yaml->IsMap()) return;
  const fs::path base = fs::path(yaml_path).parent_path();
  const YAML::Node& root = *yaml;
  if (const YAML::Node tables = root["tables"]; tables.IsDefined() && tables.IsMap()) {
    for (const char* key : {"fiducials", "bins", "slotting", "stations"}) {
      if (const std::string p = string_child(tables, key); !p.empty())
        inputs.push_back({fmt::format("the {} table of {}", key, what), resolve(base, p)});
    }
  }
  if (const std::string map = string_child(root, "ros_map"); !map.empty())
    add_ros_map_inputs(resolve(base, map), "the ROS map of " + what, inputs);
}

InputFiles scenario_inputs(const std::string& scenario_file, const sim::Scenario& scenario) {
  InputFiles inputs;
  if (!scenario_file.empty()) inputs.push_back({"the scenario (--scenario)", scenario_file});
  const sim::LayoutSection& layout = scenario.layout;
  switch (layout.source) {
    case sim::LayoutSource::kGenerate:
      break;
    case sim::LayoutSource::kFolder:
      add_layout_inputs(layout.path, "the layout (layout.path)", inputs);
      break;
    case sim::LayoutSource::kRosMap:
      add_ros_map_inputs(layout.path, "the ROS map (layout.path)", inputs);
      for (const auto& [key, p] :
           {std::pair{"layout.fiducials", &layout.fiducials},
            std::pair{"layout.bins", &layout.bins}, std::pair{"layout.stations", &layout.stations},
            std::pair{"layout.slotting_csv", &layout.slotting_csv}}) {
        if (!p->empty()) inputs.push_back({fmt::format("the table {}", key), *p});
      }
      break;
  }
  if (scenario.orders.source == sim::OrderSource::kCsv && !scenario.orders.csv.empty())
    inputs.push_back({"the orders CSV named by the scenario (orders.csv)", scenario.orders.csv});
  return inputs;
}

Status check_output_folder(std::string_view flag, const std::string& dir) {
  std::error_code ec;
  const auto status = fs::status(dir, ec);
  if (fs::exists(status)) {
    if (!fs::is_directory(status))
      return Error{fmt::format("{} {}: exists and is not a folder", flag, dir)};
    return check_writable(flag, dir, dir);
  }
  // Not there yet: the nearest existing ancestor must let us create it.
  fs::path ancestor = fs::absolute(dir, ec).parent_path();
  while (!ancestor.empty() && !fs::exists(ancestor, ec) && ancestor != ancestor.root_path())
    ancestor = ancestor.parent_path();
  if (!fs::is_directory(ancestor, ec))
    return Error{fmt::format("{} {}: cannot create the folder: {} is not a folder", flag, dir,
                             ancestor.string())};
  return check_writable(flag, dir, ancestor);
}

namespace {

// The weakly canonical absolute form of `p`, without a trailing separator.
std::optional<fs::path> canonical_folder(const std::string& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
  if (ec) return std::nullopt;
  c = c.lexically_normal();
  if (c.filename().empty() && c.has_parent_path() && c != c.root_path()) c = c.parent_path();
  return c;
}

// True when `folder` is `out_dir` or one of its ancestors.
bool is_made_for(const std::string& folder, const std::string& out_dir) {
  if (out_dir.empty()) return false;
  const auto f = canonical_folder(folder), out = canonical_folder(out_dir);
  if (!f || !out) return false;
  // create_directories makes out_dir and every missing folder above it, so
  // out_dir and each of its ancestors exist once the run folder is made.
  auto fi = f->begin(), oi = out->begin();
  for (; fi != f->end() && oi != out->end(); ++fi, ++oi)
    if (*fi != *oi) return false;
  return fi == f->end();
}

}  // namespace

Status check_output_file(std::string_view flag, const std::string& path,
                         const std::string& made_by_out) {
  std::error_code ec;
  if (fs::is_directory(path, ec))
    return Error{fmt::format("{} {}: is a folder; expected a file name", flag, path)};
  const fs::path parent =
      fs::path(path).parent_path().empty() ? fs::path(".") : fs::path(path).parent_path();
  const auto status = fs::status(parent, ec);
  // A folder the run folder creates: check_output_folder covered it.
  if (!fs::exists(status) && is_made_for(parent.string(), made_by_out)) return {};
  if (!fs::exists(status))
    return Error{fmt::format("{} {}: folder {} does not exist", flag, path, parent.string())};
  if (!fs::is_directory(status))
    return Error{fmt::format("{} {}: {} is not a folder", flag, path, parent.string())};
  return check_writable(flag, path, parent);
}

Status check_not_an_input(std::string_view flag, const std::string& output,
                          const InputFiles& inputs) {
  for (const auto& input : inputs) {
    if (!same_file(output, input.path)) continue;
    return Error{fmt::format(
        "{}: {} is the same file as {}, {}, an input of this run; write elsewhere, or give --force "
        "to overwrite it",
        flag, output, input.what, input.path)};
  }
  return {};
}

Status check_distinct_outputs(std::string_view flag, const std::string& output,
                              std::string_view other_flag, const std::string& other) {
  if (!same_file(output, other)) return {};
  return Error{
      fmt::format("{} {}: the same file is written by {} ({})", flag, output, other_flag, other)};
}

Status check_run_outputs(const std::string& out_dir, const std::vector<OutputFile>& files,
                         bool force, const InputFiles& inputs) {
  if (!out_dir.empty()) {
    if (auto st = check_output_folder("--out", out_dir); !st) return st;
    for (const auto& name : sim::run_folder_file_names()) {
      const std::string file = (std::filesystem::path(out_dir) / name).string();
      if (!force)
        if (auto st = check_not_an_input("--out " + out_dir, file, inputs); !st) return st;
      for (const OutputFile& f : files)
        if (!f.path.empty())
          if (auto st = check_distinct_outputs(f.flag, f.path, "--out", file); !st) return st;
    }
  }
  for (size_t i = 0; i < files.size(); ++i) {
    const OutputFile& f = files[i];
    if (f.path.empty()) continue;
    // A file inside the --out folder (or next to it, in a folder --out
    // creates) is fine: that folder exists before the file is written.
    if (auto st = check_output_file(f.flag, f.path, out_dir); !st) return st;
    if (!force)
      if (auto st = check_not_an_input(f.flag, f.path, inputs); !st) return st;
    for (size_t j = 0; j < i; ++j)
      if (!files[j].path.empty())
        if (auto st = check_distinct_outputs(f.flag, f.path, files[j].flag, files[j].path); !st)
          return st;
  }
  return {};
}

}  // namespace fleetpick::cli
