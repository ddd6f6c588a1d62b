// A child process for tests (fleetpick agv-sim, fleetpick vda5050 ...):
// stdout and stderr captured by reader threads; wait_for_output() waits on
// them with a deadline (no sleeping); destruction sends SIGTERM, then
// SIGKILL after 10 s.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fleetpick/core/result.h"

namespace fleetpick::vda5050::testing {

class ChildProcess {
 public:
  static Result<std::unique_ptr<ChildProcess>> start(const std::string& binary,
                                                     const std::vector<std::string>& args) {
    std::unique_ptr<ChildProcess> p(new ChildProcess);
    int out[2];
    if (::pipe2(out, O_CLOEXEC) != 0) return Error{std::string("pipe: ") + std::strerror(errno)};
    std::vector<std::string> argv_s = {binary};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) return Error{std::string("fork: ") + std::strerror(errno)};
    if (pid == 0) {
      if (::dup2(out[1], STDOUT_FILENO) < 0 || ::dup2(out[1], STDERR_FILENO) < 0) ::_exit(127);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    p->pid_ = pid;
    p->reader_ = std::thread([raw = p.get(), fd = out[0]] {
      char buf[4096];
      while (true) {
        const ssize_t n = ::read(fd, buf, sizeof(buf));
        if (n < 0 && errno == EINTR) continue;
        std::lock_guard lock(raw->mu_);
        if (n <= 0) {
          raw->eof_ = true;
          raw->cv_.notify_all();
          break;
        }
        raw->out_.append(buf, static_cast<size_t>(n));
        raw->cv_.notify_all();
      }
      ::close(fd);
    });
    return p;
  }

  ~ChildProcess() { terminate(); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  std::string output() {
    std::lock_guard lock(mu_);
    return out_;
  }
  // True once the output contains `needle` (false at the deadline or when
  // the output ended without it).
  bool wait_for_output(const std::string& needle, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, timeout, [&] {
      return out_.find(needle) != std::string::npos || eof_;
    }) && out_.find(needle) != std::string::npos;
  }
  // Waits for the output to end (the process exited) and returns the wait status.
  int wait_exit(std::chrono::milliseconds timeout) {
    {
      std::unique_lock lock(mu_);
      if (!cv_.wait_for(lock, timeout, [&] { return eof_; })) return -1;
    }
    return reap();
  }
  // SIGTERM; SIGKILL if not gone within 10 s. The wait status.
  int terminate() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      if (wait_exit(std::chrono::milliseconds(10'000)) == -1) {
        ::kill(pid_, SIGKILL);
        reap();
      }
    }
    if (reader_.joinable()) reader_.join();
    return status_;
  }

 private:
  ChildProcess() = default;
  int reap() {
    if (pid_ > 0) {
      ::waitpid(pid_, &status_, 0);
      pid_ = -1;
    }
    return status_;
  }

  pid_t pid_ = -1;
  int status_ = -1;
  std::thread reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::string out_;
  bool eof_ = false;
};

}  // namespace fleetpick::vda5050::testing
