// A mosquitto broker for tests: /usr/sbin/mosquitto on 127.0.0.1 and a free
// port, with a generated configuration, killed on destruction.
//
//   auto broker = TestBroker::start();                     // anonymous
//   auto broker = TestBroker::start({.extra = "password_file ...\n"});
//   auto broker = TestBroker::start_with_conf(path, port); // a given config
//   broker->restart();                                     // same port
//
// Ready means mosquitto's stderr shows "running" (it logs after binding);
// the harness waits on its pipe with a deadline, never sleeps. A port taken
// between choosing and binding is retried with another.
#pragma once

#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "fleetpick/core/result.h"

#ifndef MOSQUITTO_BIN
#define MOSQUITTO_BIN "/usr/sbin/mosquitto"
#endif

namespace fleetpick::vda5050::testing {

// A port the OS says is free now (bind 0, read it, close).
inline int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  int port = 0;
  socklen_t len = sizeof(addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  ::close(fd);
  return port;
}

inline std::filesystem::path make_temp_dir(const std::string& prefix) {
  std::string templ = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
  if (::mkdtemp(templ.data()) == nullptr) return {};
  return templ;
}

class TestBroker {
 public:
  struct Options {
    std::string extra;  // appended to the generated conf (e.g. password_file, acl_file)
    bool anonymous = true;
    std::chrono::milliseconds ready_timeout{10'000};
  };

  static Result<std::unique_ptr<TestBroker>> start() { return start(Options{}); }
  static Result<std::unique_ptr<TestBroker>> start(Options options) {
    std::unique_ptr<TestBroker> b(new TestBroker);
    b->dir_ = make_temp_dir("fleetpick-broker");
    if (b->dir_.empty()) return Error{"broker: mkdtemp failed"};
    b->options_ = options;
    std::string last;
    for (int attempt = 0; attempt < 5; ++attempt) {
      b->port_ = free_loopback_port();
      b->conf_ = b->dir_ / "mosquitto.conf";
      std::ofstream(b->conf_)
          << "listener " << b->port_ << " 127.0.0.1\n"
          << "allow_anonymous " << (options.anonymous ? "true" : "false")
          << "\npersistence false\nlog_dest stderr\n"
          << "log_type error\nlog_type warning\nlog_type notice\nlog_type information\n"
          << options.extra;
      const Status st = b->launch();
      if (st) return b;
      last = st.error().message;
    }
    return Error{"broker: could not start after 5 ports: " + last};
  }
  // Runs mosquitto with an existing configuration that listens on `port`.
  static Result<std::unique_ptr<TestBroker>> start_with_conf(const std::filesystem::path& conf,
                                                             int port) {
    std::unique_ptr<TestBroker> b(new TestBroker);
    b->conf_ = conf;
    b->port_ = port;
    const Status st = b->launch();
    if (!st) return st.error();
    return b;
  }

  ~TestBroker() {
    stop(SIGTERM);
    if (!dir_.empty()) {
      std::error_code ec;
      std::filesystem::remove_all(dir_, ec);
    }
  }
  TestBroker(const TestBroker&) = delete;
  TestBroker& operator=(const TestBroker&) = delete;

  int port() const { return port_; }
  const std::filesystem::path& dir() const { return dir_; }
  std::string log() {
    std::lock_guard lock(mu_);
    return log_;
  }

  // Kills the broker (SIGKILL: a crash, no goodbye to the clients) and
  // starts it again on the same port, with the same configuration.
  Status restart() {
    stop(SIGKILL);
    return launch();
  }
  // Sends `signal` and waits for the exit. mosquitto loses a SIGTERM that
  // lands after its "running" line but before its main loop starts (the loop
  // sets its run flag again), so a polite signal is repeated every 100 ms
  // and becomes SIGKILL after 5 s: stopping never hangs a test.
  void stop(int signal) {
    if (pid_ > 0) {
      const int pidfd = static_cast<int>(::syscall(SYS_pidfd_open, pid_, 0));
      ::kill(pid_, signal);
      if (signal != SIGKILL && pidfd >= 0) {
        bool exited = false;
        for (int attempt = 0; attempt < 50 && !exited; ++attempt) {
          pollfd p{pidfd, POLLIN, 0};
          exited = ::poll(&p, 1, 100) > 0;
          if (!exited) ::kill(pid_, signal);
        }
        if (!exited) ::kill(pid_, SIGKILL);
      }
      if (pidfd >= 0) ::close(pidfd);
      int status = 0;
      while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
      }
      pid_ = -1;
    }
    if (reader_.joinable()) reader_.join();
  }

 private:
  TestBroker() = default;

  Status launch() {
    int err[2];
    if (::pipe2(err, O_CLOEXEC) != 0) return Error{std::string("pipe: ") + std::strerror(errno)};
    std::string bin = MOSQUITTO_BIN, c = "-c", conf = conf_.string();
    char* argv[] = {bin.data(), c.data(), conf.data(), nullptr};
    const pid_t pid = ::fork();
    if (pid < 0) return Error{std::string("fork: ") + std::strerror(errno)};
    if (pid == 0) {
      if (::dup2(err[1], STDERR_FILENO) < 0) ::_exit(127);
      const int devnull = ::open("/dev/null", O_WRONLY);
      if (devnull >= 0) ::dup2(devnull, STDOUT_FILENO);
      ::execv(argv[0], argv);
      ::_exit(127);
    }
    ::close(err[1]);
    pid_ = pid;
    {
      std::lock_guard lock(mu_);
      log_.clear();
      eof_ = false;
    }
    reader_ = std::thread([this, fd = err[0]] {
      char buf[2048];
      while (true) {
        const ssize_t n = ::read(fd, buf, sizeof(buf));
        if (n < 0 && errno == EINTR) continue;
        std::lock_guard lock(mu_);
        if (n <= 0) {
          eof_ = true;
          cv_.notify_all();
          break;
        }
        log_.append(buf, static_cast<size_t>(n));
        cv_.notify_all();
      }
      ::close(fd);
    });
    std::unique_lock lock(mu_);
    const bool done = cv_.wait_for(lock, options_.ready_timeout, [this] {
      return log_.find(" running") != std::string::npos || eof_;
    });
    if (done && log_.find(" running") != std::string::npos) return Status::Ok();
    const std::string text = log_;
    lock.unlock();
    stop(SIGKILL);
    return Error{"mosquitto did not start on port " + std::to_string(port_) + ": " + text};
  }

  Options options_;
  std::filesystem::path dir_;
  std::filesystem::path conf_;
  int port_ = 0;
  pid_t pid_ = -1;
  std::thread reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::string log_;
  bool eof_ = false;
};

}  // namespace fleetpick::vda5050::testing
