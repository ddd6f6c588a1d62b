#include "fleetpick/sim/run_folder.h"

#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <optional>

#include "fleetpick/core/csv.h"
#include "fleetpick/core/safe_file.h"
#include "fleetpick/core/sha256.h"

namespace fleetpick::sim {
namespace fs = std::filesystem;

namespace {

bool is_own_name(std::string_view name) {
  const auto& names = run_folder_file_names();
  return std::find(names.begin(), names.end(), name) != names.end();
}

// Temporaries of our own files left by a process that no longer runs
// (SIGKILL, power loss): nobody else will ever delete them.
void remove_dead_temporaries(const fs::path& dir) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    std::string target;
    long pid = 0;
    if (!parse_temp_name(entry.path().filename().string(), &target, &pid)) continue;
    if (!is_own_name(target) || pid == static_cast<long>(::getpid())) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    std::error_code ignored;
    fs::remove(entry.path(), ignored);
  }
}

Status remove_if_file(const fs::path& path) {
  std::error_code ec;
  const auto status = fs::symlink_status(path, ec);
  if (ec || !(fs::is_regular_file(status) || fs::is_symlink(status))) return {};
  if (::unlink(path.c_str()) != 0 && errno != ENOENT)
    return Error{fmt::format("{}: cannot delete: {}", path.string(), std::strerror(errno))};
  return {};
}

bool is_plain_name(const std::string& name) {
  return !name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos;
}

std::string string_at(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

bool is_hex_digest(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

}  // namespace

const std::vector<std::string>& run_folder_file_names() {
  static const std::vector<std::string> names = {
      "summary.json", "visits.csv", "orders.csv", "timeseries.csv",          "events.csv",
      "compare.json", "sweep.csv",  "sweep.json", std::string(kManifestName)};
  return names;
}

std::string run_id(const RunIdentity& identity) {
  return sha256_hex(fmt::format("fleetpick.run/1\n{}\n{}\n{}", identity.command,
                                identity.scenario_sha256, identity.parameters.dump()))
      .substr(0, 16);
}

namespace {
// A manifest's entry for one file.
struct ManifestEntry {
  const std::string& name;
  uint64_t size;
  const std::string& sha256;
};

nlohmann::ordered_json manifest_of(const RunIdentity& identity,
                                   const std::vector<ManifestEntry>& files) {
  nlohmann::ordered_json j;
  j["schema"] = kManifestSchema;
  j["run_id"] = run_id(identity);
  j["command"] = identity.command;
  j["scenario_sha256"] = identity.scenario_sha256;
  j["parameters"] = identity.parameters;
  auto& list = j["files"];
  list = nlohmann::ordered_json::array();
  for (const auto& f : files)
    list.push_back({{"name", f.name}, {"size", f.size}, {"sha256", f.sha256}});
  return j;
}

nlohmann::ordered_json manifest_of(const RunIdentity& identity,
                                   const std::vector<PreparedRunFile>& files) {
  std::vector<ManifestEntry> entries;
  entries.reserve(files.size());
  for (const auto& f : files) entries.push_back({f.name, f.size, f.sha256});
  return manifest_of(identity, entries);
}
}  // namespace

nlohmann::ordered_json manifest_json(const RunIdentity& identity,
                                     const std::vector<RunFile>& files) {
  std::vector<std::string> digests;
  digests.reserve(files.size());
  for (const auto& f : files) digests.push_back(sha256_hex(f.content));
  std::vector<ManifestEntry> entries;
  entries.reserve(files.size());
  for (size_t i = 0; i < files.size(); ++i)
    entries.push_back({files[i].name, files[i].content.size(), digests[i]});
  return manifest_of(identity, entries);
}

Status prepare_run_folder(const std::string& dir) {
  const fs::path d(dir);
  std::error_code ec;
  fs::create_directories(d, ec);
  if (ec || !fs::is_directory(d)) {
    return Error{fmt::format("{}: cannot create folder: {}", dir,
                             ec ? ec.message() : "a file of that name exists")};
  }
  remove_dead_temporaries(d);
  return {};
}

Result<PreparedRunFile> prepare_run_file(const std::string& dir, const RunFile& file) {
  auto p = PendingFile::write((fs::path(dir) / file.name).string(), file.content);
  if (!p) return p.error();
  return PreparedRunFile{file.name, std::move(*p), file.content.size(), sha256_hex(file.content)};
}

Status write_run_folder(const std::string& dir, const RunIdentity& identity,
                        const std::vector<RunFile>& files) {
  if (auto st = prepare_run_folder(dir); !st) return st;
  // Phase 1, interruptible: everything goes to temporaries.
  std::vector<PreparedRunFile> prepared;
  for (const auto& f : files) {
    auto p = prepare_run_file(dir, f);
    if (!p) return p.error();
    prepared.push_back(std::move(*p));
  }
  return commit_run_folder(dir, identity, std::move(prepared));
}

Status commit_run_folder(const std::string& dir, const RunIdentity& identity,
                         std::vector<PreparedRunFile> files) {
  const fs::path d(dir);
  auto manifest =
      PendingFile::write((d / kManifestName).string(), manifest_of(identity, files).dump(2) + "\n");
  if (!manifest) return manifest.error();

  // Phase 2, the commit: a signal now takes effect once it is over.
  CommitSection section;
  const auto incomplete = [&](const Error& e) {
    return Error{fmt::format("{}\n{}: the folder is left without {} (incomplete); run again",
                             e.message, dir, kManifestName)};
  };
  if (auto st = remove_if_file(d / kManifestName); !st) return st;
  // The old run stops being complete before any of its files changes.
  if (auto st = sync_folder(dir); !st) return incomplete(st.error());
  for (auto& p : files)
    if (auto st = p.file.commit(); !st) return incomplete(st.error());
  for (const auto& name : run_folder_file_names()) {
    if (name == kManifestName) continue;
    if (std::any_of(files.begin(), files.end(),
                    [&](const PreparedRunFile& f) { return f.name == name; }))
      continue;
    if (auto st = remove_if_file(d / name); !st) return incomplete(st.error());
  }
  if (auto st = sync_folder(dir); !st) return incomplete(st.error());
  if (auto st = manifest->commit(); !st) return incomplete(st.error());
  return sync_folder(dir);
}

Result<VerifiedRun> verify_run_folder(const std::string& dir) {
  const fs::path d(dir);
  const std::string manifest_path = (d / kManifestName).string();
  std::error_code ec;
  const auto status = fs::status(d, ec);
  if (!fs::exists(status)) return Error{fmt::format("{}: does not exist", dir)};
  if (!fs::is_directory(status)) return Error{fmt::format("{}: not a folder", dir)};
  if (!fs::exists(manifest_path, ec))
    return Error{fmt::format(
        "{}: missing: the folder holds no complete run (interrupted, failed, or not a run folder)",
        manifest_path)};
  auto text = read_text_file(manifest_path);
  if (!text) return text.error();
  const auto j = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object())
    return Error{fmt::format("{}: not a JSON object", manifest_path)};
  if (string_at(j, "schema") != kManifestSchema)
    return Error{fmt::format("{}: key 'schema': expected \"{}\"", manifest_path, kManifestSchema)};
  const auto files = j.find("files");
  if (files == j.end() || !files->is_array())
    return Error{fmt::format("{}: key 'files': expected an array", manifest_path)};

  std::vector<std::string> problems;
  std::vector<std::string> listed;
  for (size_t i = 0; i < files->size(); ++i) {
    const auto& f = (*files)[i];
    const auto name = f.is_object() ? f.find("name") : f.end();
    const auto size = f.is_object() ? f.find("size") : f.end();
    const auto sha = f.is_object() ? f.find("sha256") : f.end();
    if (name == f.end() || !name->is_string() || !is_plain_name(name->get<std::string>()) ||
        size == f.end() || !size->is_number_unsigned() || sha == f.end() || !sha->is_string() ||
        !is_hex_digest(sha->get<std::string>())) {
      problems.push_back(fmt::format(
          "{}: key 'files[{}]': expected {{name, size, sha256}} of a file in the folder",
          manifest_path, i));
      continue;
    }
    const std::string file_name = name->get<std::string>();
    listed.push_back(file_name);
    const std::string path = (d / file_name).string();
    if (!fs::is_regular_file(path, ec)) {
      problems.push_back(fmt::format("{}: missing (listed in {})", path, kManifestName));
      continue;
    }
    auto content = read_text_file(path);
    if (!content) {
      problems.push_back(content.error().message);
      continue;
    }
    if (content->size() != size->get<uint64_t>()) {
      problems.push_back(fmt::format("{}: {} bytes, {} says {}", path, content->size(),
                                     kManifestName, size->get<uint64_t>()));
    } else if (sha256_hex(*content) != sha->get<std::string>()) {
      problems.push_back(
          fmt::format("{}: SHA-256 differs from {} (changed after the run)", path, kManifestName));
    }
  }
  for (const auto& own : run_folder_file_names()) {
    if (own == kManifestName || std::find(listed.begin(), listed.end(), own) != listed.end())
      continue;
    const auto status = fs::symlink_status(d / own, ec);
    if (fs::is_regular_file(status) || fs::is_symlink(status))
      problems.push_back(fmt::format("{}: not listed in {} (left from another run)",
                                     (d / own).string(), kManifestName));
  }
  if (!problems.empty()) {
    std::string message;
    for (size_t i = 0; i < std::min<size_t>(problems.size(), 10); ++i)
      message += (i ? "\n" : "") + problems[i];
    return Error{message};
  }
  return VerifiedRun{string_at(j, "run_id"), string_at(j, "command"), listed.size()};
}

}  // namespace fleetpick::sim
