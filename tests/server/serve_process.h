// The harness of the real-process API tests: starts a server binary (the
// `fleetpick serve` process, or any binary that behaves like it) with given
// arguments and environment, waits with a deadline for the line
//   ... listening on http://127.0.0.1:PORT
// on its stdout, and stops it at the end. It never sleeps: it waits on its
// pipes (a reader thread per stream) and on a pidfd for the exit.
//
//   auto server = ServeProcess::start(FLEETPICK_BIN, {"serve", "--port", "0"});
//   ASSERT_TRUE(server.ok()) << server.error().message;
//   httplib::Client c("127.0.0.1", (*server)->port());
//
// Destruction sends SIGTERM, waits up to 10 s, then SIGKILL. kill() is for
// crash tests (SIGKILL at a chosen moment).
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "fleetpick/core/result.h"

extern char** environ;

namespace fleetpick::server::testing {

// The port of the first complete "listening on http://127.0.0.1:PORT" line
// in `out`. Hand-parsed: GCC 12's std::regex trips -Wmaybe-uninitialized
// under the ASan preset.
inline std::optional<int> listening_port(std::string_view out) {
  constexpr std::string_view kPrefix = "listening on http://127.0.0.1:";
  const size_t at = out.find(kPrefix);
  if (at == std::string_view::npos) return std::nullopt;
  size_t end = at + kPrefix.size();
  int port = 0;
  const size_t digits_from = end;
  while (end < out.size() && out[end] >= '0' && out[end] <= '9' && end - digits_from < 6)
    port = port * 10 + (out[end++] - '0');
  if (end == digits_from || end >= out.size()) return std::nullopt;
  if (out[end] == '\r') ++end;
  if (end >= out.size() || out[end] != '\n') return std::nullopt;
  return port;
}

class ServeProcess {
 public:
  struct Options {
    std::map<std::string, std::string> env;  // added to (or replacing in) this process's
    std::chrono::milliseconds ready_timeout{30'000};
  };

  static Result<std::unique_ptr<ServeProcess>> start(const std::string& binary,
                                                     const std::vector<std::string>& args) {
    return start(binary, args, Options{});
  }
  static Result<std::unique_ptr<ServeProcess>> start(const std::string& binary,
                                                     const std::vector<std::string>& args,
                                                     Options options) {
    std::unique_ptr<ServeProcess> p(new ServeProcess);
    int out[2], err[2];
    if (::pipe2(out, O_CLOEXEC) != 0 || ::pipe2(err, O_CLOEXEC) != 0) {
      return Error{std::string("pipe: ") + std::strerror(errno)};
    }
    std::vector<std::string> argv_s = {binary};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::map<std::string, std::string> env;
    for (char** e = environ; *e != nullptr; ++e) {
      const std::string kv = *e;
      const size_t eq = kv.find('=');
      if (eq != std::string::npos) env[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
    for (const auto& [k, v] : options.env) env[k] = v;
    std::vector<std::string> env_s;
    for (const auto& [k, v] : env) env_s.push_back(k + "=" + v);
    std::vector<char*> envp;
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);

    const pid_t pid = ::fork();
    if (pid < 0) return Error{std::string("fork: ") + std::strerror(errno)};
    if (pid == 0) {
      // The child: only async-signal-safe calls until exec.
      if (::dup2(out[1], STDOUT_FILENO) < 0 || ::dup2(err[1], STDERR_FILENO) < 0) ::_exit(127);
      ::execve(argv[0], argv.data(), envp.data());
      ::_exit(127);
    }
    ::close(out[1]);
    ::close(err[1]);
    p->pid_ = pid;
    p->pidfd_ = static_cast<int>(::syscall(SYS_pidfd_open, pid, 0));
    p->readers_.emplace_back(
        [raw = p.get(), fd = out[0]] { raw->read_stream(fd, raw->out_, raw->out_eof_); });
    p->readers_.emplace_back(
        [raw = p.get(), fd = err[0]] { raw->read_stream(fd, raw->err_, raw->err_eof_); });

    // Ready when stdout has the line; failed when stdout ends first (the
    // process exited) or at the deadline.
    std::unique_lock lock(p->mu_);
    std::optional<int> port;
    const bool ready = p->cv_.wait_for(lock, options.ready_timeout, [&] {
      port = listening_port(p->out_);
      return port.has_value() || p->out_eof_;
    });
    if (port) {
      p->port_ = *port;
      return p;
    }
    const std::string why =
        ready ? "its stdout ended (it exited?)"
              : "no line within " + std::to_string(options.ready_timeout.count()) + " ms";
    lock.unlock();
    // The output is read once the readers are joined: stdout's end does not
    // mean stderr's reader has read everything yet.
    const int status = p->terminate();
    return Error{binary + ": not ready: " + why +
                 "; expected 'listening on http://127.0.0.1:PORT'" + describe_status(status) +
                 "\nstdout:\n" + p->out_ + "\nstderr:\n" + p->err_};
  }

  ~ServeProcess() { terminate(); }
  ServeProcess(const ServeProcess&) = delete;
  ServeProcess& operator=(const ServeProcess&) = delete;

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_); }

  std::string stdout_text() {
    std::lock_guard lock(mu_);
    return out_;
  }
  std::string stderr_text() {
    std::lock_guard lock(mu_);
    return err_;
  }
  // True once stdout or stderr contains `needle`.
  bool wait_for_output(const std::string& needle, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, timeout, [&] {
      return out_.find(needle) != std::string::npos || err_.find(needle) != std::string::npos;
    });
  }

  // Sends `signal` and waits (up to `timeout`) for the exit; the raw wait
  // status, or -1 if it did not exit in time.
  int signal_and_wait(int signal, std::chrono::milliseconds timeout) {
    if (exited_) return status_;
    ::kill(pid_, signal);
    return wait_exit(timeout);
  }
  // SIGKILL now; the wait status.
  int kill() { return signal_and_wait(SIGKILL, std::chrono::milliseconds(10'000)); }

  // SIGTERM, then SIGKILL after 10 s; joins the readers. Idempotent.
  int terminate() {
    if (!exited_) {
      int status = signal_and_wait(SIGTERM, std::chrono::milliseconds(10'000));
      if (status == -1) status = kill();
    }
    for (auto& t : readers_) {
      if (t.joinable()) t.join();
    }
    if (pidfd_ >= 0) {
      ::close(pidfd_);
      pidfd_ = -1;
    }
    return status_;
  }

  static std::string describe_status(int status) {
    if (status == -1) return "";
    if (WIFEXITED(status)) return "; it exited with status " + std::to_string(WEXITSTATUS(status));
    if (WIFSIGNALED(status)) return "; it was killed by signal " + std::to_string(WTERMSIG(status));
    return "";
  }

 private:
  ServeProcess() = default;

  void read_stream(int fd, std::string& into, bool& eof) {
    char buf[4096];
    while (true) {
      const ssize_t n = ::read(fd, buf, sizeof(buf));
      if (n < 0 && errno == EINTR) continue;
      std::lock_guard lock(mu_);
      if (n <= 0) {
        eof = true;
        cv_.notify_all();
        break;
      }
      into.append(buf, static_cast<size_t>(n));
      cv_.notify_all();
    }
    ::close(fd);
  }

  int wait_exit(std::chrono::milliseconds timeout) {
    if (exited_) return status_;
    if (pidfd_ >= 0) {
      pollfd pfd{pidfd_, POLLIN, 0};
      const int ready = ::poll(&pfd, 1, static_cast<int>(timeout.count()));
      if (ready <= 0) return -1;
    } else {
      // No pidfd (old kernel): the exit closes the pipes.
      std::unique_lock lock(mu_);
      if (!cv_.wait_for(lock, timeout, [&] { return out_eof_ && err_eof_; })) return -1;
    }
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0) {
      if (errno != EINTR) return -1;
    }
    exited_ = true;
    status_ = status;
    return status_;
  }

  pid_t pid_ = -1;
  int pidfd_ = -1;
  int port_ = 0;
  bool exited_ = false;
  int status_ = -1;
  std::mutex mu_;
  std::condition_variable cv_;
  std::string out_, err_;
  bool out_eof_ = false, err_eof_ = false;
  std::vector<std::thread> readers_;
};

}  // namespace fleetpick::server::testing
