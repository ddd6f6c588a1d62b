// A run folder (`simulate --out`, `compare --out`) is all or nothing: it
// holds one complete run, marked by a manifest.json written last that lists
// every file with its size and SHA-256, or no manifest at all.
//
// Commit protocol (docs/output.md): every file goes to a temporary name in
// the folder first (safe_file.h). Then, inside a CommitSection (SIGINT and
// SIGTERM held back): the old manifest is deleted, the files are renamed into
// place, our own files of an earlier run that this run does not produce are
// deleted, and the new manifest is renamed in last. A signal before the
// section leaves the previous run complete; one during it takes effect after.
// Files whose names are not in run_folder_file_names() are never touched.
//
// The manifest holds no wall time, host or path: identical runs give
// byte-identical folders.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/core/safe_file.h"

namespace fleetpick::sim {

inline constexpr std::string_view kManifestName = "manifest.json";
inline constexpr std::string_view kManifestSchema = "fleetpick.manifest/1";

// Every name fleetpick writes into a run folder, manifest.json included.
const std::vector<std::string>& run_folder_file_names();

struct RunFile {
  std::string name;  // a name from run_folder_file_names()
  std::string content;
};

// What makes a run what it is. The run id is derived from it, not from the
// clock: the same scenario, command and parameters give the same id.
struct RunIdentity {
  std::string command;          // "simulate", "compare"
  std::string scenario_sha256;  // of the resolved scenario YAML
  nlohmann::ordered_json parameters = nlohmann::ordered_json::object();
};

std::string run_id(const RunIdentity& identity);

// The manifest document for these files (in the given order).
nlohmann::ordered_json manifest_json(const RunIdentity& identity,
                                     const std::vector<RunFile>& files);

// Writes the files and the manifest into dir (created if missing) by the
// commit protocol above. REQUIRES: file names from run_folder_file_names(),
// other than manifest.json, each at most once.
Status write_run_folder(const std::string& dir, const RunIdentity& identity,
                        const std::vector<RunFile>& files);

// The same protocol in steps, for files streamed during a run (visits.csv,
// orders.csv): prepare_run_folder() creates dir and clears dead temporaries
// before anything is written; each file is then a closed PendingFile in dir
// (prepare_run_file() for one whose content is at hand); commit_run_folder()
// writes the manifest and commits them all. Until the commit, dir holds its
// previous run untouched (and the temporaries, deleted on failure or
// interrupt).
struct PreparedRunFile {
  std::string name;  // a name from run_folder_file_names()
  PendingFile file;  // closed, beside dir/name
  uint64_t size = 0;
  std::string sha256;
};
Status prepare_run_folder(const std::string& dir);
Result<PreparedRunFile> prepare_run_file(const std::string& dir, const RunFile& file);
// REQUIRES: prepare_run_folder(dir) succeeded; the names as for
// write_run_folder. The manifest lists the files in the given order.
Status commit_run_folder(const std::string& dir, const RunIdentity& identity,
                         std::vector<PreparedRunFile> files);

struct VerifiedRun {
  std::string run_id;
  std::string command;
  size_t files = 0;
};

// Checks dir against its manifest: every listed file present with its size
// and SHA-256, and none of our own files present that it does not list.
// Errors name the file and what differs, one problem a line (up to 10).
Result<VerifiedRun> verify_run_folder(const std::string& dir);

}  // namespace fleetpick::sim
