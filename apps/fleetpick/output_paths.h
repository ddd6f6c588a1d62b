// Checks on output paths, made before any work starts: a run that could not
// write its results is refused before it runs, and no output may replace one
// of the run's inputs (unless --force). Errors name the option, the path and,
// for an input, which input it is.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/sim/scenario.h"

namespace fleetpick::cli {

struct InputFile {
  std::string what;  // for messages: "the scenario (--scenario)"
  std::string path;
};
using InputFiles = std::vector<InputFile>;

// A layout folder or layout YAML, the tables it names and its ROS map. The
// YAML is read leniently here: the loader reports its errors later.
void add_layout_inputs(const std::string& path, const std::string& what, InputFiles& inputs);
// A ROS map YAML and the image it names.
void add_ros_map_inputs(const std::string& map_yaml, const std::string& what, InputFiles& inputs);
// The scenario file (if any), the layout files and the orders CSV it names.
InputFiles scenario_inputs(const std::string& scenario_file, const sim::Scenario& scenario);

// `flag dir` names a folder to write into: it is a folder we may write to,
// or does not exist and can be created (its nearest existing ancestor is a
// writable folder).
Status check_output_folder(std::string_view flag, const std::string& dir);
// `flag path` names a file to write: not a folder, in an existing writable
// folder, or in a missing folder that the run folder `made_by_out` (if
// given, and checked with check_output_folder) creates: `made_by_out` itself
// or a folder above it. The caller writes the file after the run folder.
Status check_output_file(std::string_view flag, const std::string& path,
                         const std::string& made_by_out = "");
// Refuses `output` when it is the same file as one of `inputs`
// (std::filesystem::equivalent, or equal weakly_canonical paths).
Status check_not_an_input(std::string_view flag, const std::string& output,
                          const InputFiles& inputs);
// Refuses `output` when it is the same file as `other`, written by `other_flag`.
Status check_distinct_outputs(std::string_view flag, const std::string& output,
                              std::string_view other_flag, const std::string& other);

// True when a and b name the same file (both may be missing).
bool same_file(const std::string& a, const std::string& b);

// A file a run writes besides its run folder, named by `flag` in messages;
// an empty path is not written.
struct OutputFile {
  std::string flag;  // "--report"
  std::string path;
};

// The checks every run makes before it starts: the run folder `out_dir` (may
// be empty) and every file of `files` can be written, replace none of
// `inputs` (unless `force`) and do not collide with each other.
Status check_run_outputs(const std::string& out_dir, const std::vector<OutputFile>& files,
                         bool force, const InputFiles& inputs);

}  // namespace fleetpick::cli
