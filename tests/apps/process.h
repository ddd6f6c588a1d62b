// Starts the fleetpick binary as a child process (fork + exec) for tests that
// must signal it or limit its resources, and reads folders back as a whole.
#pragma once

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace fleetpick::clitest {

// Runs argv with stdout/stderr redirected to files (or /dev/null when empty)
// and, if given, an address-space limit in bytes. Returns the child's pid.
inline pid_t spawn(const std::vector<std::string>& args, const std::string& out = {},
                   const std::string& err = {},
                   std::optional<rlim_t> address_space = std::nullopt) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const std::string out_path = out.empty() ? "/dev/null" : out;
  const std::string err_path = err.empty() ? "/dev/null" : err;
  const pid_t pid = fork();
  if (pid != 0) return pid;
  // The child: only async-signal-safe calls until exec.
  const int o = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const int e = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (o < 0 || e < 0 || dup2(o, STDOUT_FILENO) < 0 || dup2(e, STDERR_FILENO) < 0) _exit(127);
  if (address_space) {
    const rlimit limit{*address_space, *address_space};
    if (setrlimit(RLIMIT_AS, &limit) != 0) _exit(127);
  }
  execv(argv[0], argv.data());
  _exit(127);
}

// Waits for the child; the raw status for WIFEXITED & co.
inline int wait_for(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return status;
}

// Every entry of a folder: file name -> content ("<folder>" for folders).
using FolderState = std::map<std::string, std::string>;

inline FolderState read_folder(const std::filesystem::path& dir) {
  FolderState state;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory()) {
      state[name] = "<folder>";
      continue;
    }
    std::ifstream in(entry.path(), std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    state[name] = ss.str();
  }
  return state;
}

inline void write_folder(const std::filesystem::path& dir, const FolderState& state) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  for (const auto& [name, content] : state) std::ofstream(dir / name, std::ios::binary) << content;
}

}  // namespace fleetpick::clitest
