#include "fleetpick/core/safe_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <limits.h>
#include <pthread.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <utility>

namespace fleetpick {
namespace {

constexpr std::string_view kTempMarker = ".fleetpick-tmp.";

// The registry: fixed storage, because the signal handler may neither
// allocate nor take a mutex. A CLI run has a handful of files pending at once.
constexpr int kSlots = 64;
struct Slot {
  bool used = false;
  char path[PATH_MAX];
};
Slot g_slots[kSlots];
std::atomic_flag g_lock = ATOMIC_FLAG_INIT;
std::atomic<unsigned> g_counter{0};

std::atomic<int> g_commit_depth{0};
std::atomic<int> g_held_signal{0};

sigset_t interrupt_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

// Blocks SIGINT/SIGTERM in this thread for its lifetime.
class BlockInterrupts {
 public:
  BlockInterrupts() {
    const sigset_t set = interrupt_signals();
    pthread_sigmask(SIG_BLOCK, &set, &old_);
  }
  ~BlockInterrupts() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
  BlockInterrupts(const BlockInterrupts&) = delete;
  BlockInterrupts& operator=(const BlockInterrupts&) = delete;

 private:
  sigset_t old_;
};

// Held only with interrupts blocked in the holder, so a handler on this
// thread cannot spin on a lock its own thread holds.
class RegistryLock {
 public:
  RegistryLock() {
    while (g_lock.test_and_set(std::memory_order_acquire)) {
    }
  }
  ~RegistryLock() { g_lock.clear(std::memory_order_release); }
  RegistryLock(const RegistryLock&) = delete;
  RegistryLock& operator=(const RegistryLock&) = delete;

 private:
  BlockInterrupts block_;
};

int claim_slot(const std::string& absolute_path) {
  if (absolute_path.size() >= PATH_MAX) return -1;
  RegistryLock lock;
  for (int i = 0; i < kSlots; ++i) {
    if (g_slots[i].used) continue;
    std::memcpy(g_slots[i].path, absolute_path.c_str(), absolute_path.size() + 1);
    g_slots[i].used = true;
    return i;
  }
  return -1;
}

void release_slot(int slot) {
  RegistryLock lock;
  g_slots[slot].used = false;
}

[[noreturn]] void exit_for_signal(int sig) noexcept {
  remove_pending_temp_files();
  static const char kMessage[] = "\nfleetpick: interrupted\n";
  [[maybe_unused]] const ssize_t ignored = ::write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
  ::_exit(128 + sig);
}

extern "C" void on_interrupt(int sig) {
  if (g_commit_depth.load() > 0) {
    g_held_signal.store(sig);
    // The section may have ended between the two loads without seeing the
    // signal; then nobody else will act on it.
    if (g_commit_depth.load() > 0) return;
  }
  exit_for_signal(sig);
}

std::string error_text(int err) { return std::strerror(err); }

}  // namespace

Result<PendingFile> PendingFile::open(const std::string& path) {
  const std::filesystem::path target(path);
  const std::string name = target.filename().string();
  if (name.empty() || name == "." || name == "..")
    return Error{fmt::format("{}: cannot write file: not a file name", path)};
  const std::string temp =
      (target.parent_path() / fmt::format(".{}{}{}.{}", name, kTempMarker, ::getpid(), g_counter++))
          .string();
  std::error_code ec;
  const std::string absolute = std::filesystem::absolute(temp, ec).string();
  if (ec) return Error{fmt::format("{}: cannot write file: {}", path, ec.message())};

  PendingFile file;
  file.path_ = path;
  file.temp_path_ = temp;
  // Registered before it exists, so no moment has an unlisted temporary.
  file.slot_ = claim_slot(absolute);
  if (file.slot_ < 0)
    return Error{fmt::format("{}: cannot write file: too many files pending at once", path)};
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) {
    const int err = errno;
    // Not created by us (O_EXCL), so not ours to delete.
    release_slot(file.slot_);
    file.slot_ = -1;
    return Error{fmt::format("{}: cannot write file: {}", path, error_text(err))};
  }
  file.fd_ = fd;
  return file;
}

Status PendingFile::append(std::string_view content) {
  if (fd_ < 0) return Error{fmt::format("{}: write error: the file is not open", path_)};
  const char* data = content.data();
  size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return Error{fmt::format("{}: write error: {}", path_, error_text(errno))};
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
  return {};
}

Status PendingFile::close() {
  if (fd_ < 0) return Error{fmt::format("{}: write error: the file is not open", path_)};
  int err = ::fsync(fd_) == 0 ? 0 : errno;
  if (::close(fd_) != 0 && err == 0) err = errno;
  fd_ = -1;
  if (err != 0) return Error{fmt::format("{}: write error: {}", path_, error_text(err))};
  return {};
}

Result<PendingFile> PendingFile::write(const std::string& path, std::string_view content) {
  auto file = open(path);
  if (!file) return file.error();
  // On an error the destructor of `file` deletes the temporary.
  if (auto st = file->append(content); !st) return st.error();
  if (auto st = file->close(); !st) return st.error();
  return file;
}

PendingFile::PendingFile(PendingFile&& other) noexcept
    : path_(std::move(other.path_)),
      temp_path_(std::move(other.temp_path_)),
      slot_(std::exchange(other.slot_, -1)),
      fd_(std::exchange(other.fd_, -1)) {}

PendingFile& PendingFile::operator=(PendingFile&& other) noexcept {
  if (this != &other) {
    discard();
    path_ = std::move(other.path_);
    temp_path_ = std::move(other.temp_path_);
    slot_ = std::exchange(other.slot_, -1);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

PendingFile::~PendingFile() { discard(); }

void PendingFile::discard() {
  if (fd_ >= 0) ::close(std::exchange(fd_, -1));
  if (slot_ < 0) return;
  ::unlink(temp_path_.c_str());
  release_slot(slot_);
  slot_ = -1;
}

Status PendingFile::commit() {
  if (slot_ < 0) return Error{fmt::format("{}: nothing pending to commit", path_)};
  if (fd_ >= 0) return Error{fmt::format("{}: cannot commit a file still being written", path_)};
  if (::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    discard();
    return Error{fmt::format("{}: cannot replace file: {}", path_, error_text(err))};
  }
  release_slot(slot_);
  slot_ = -1;
  return {};
}

Status sync_folder(const std::string& dir) {
  const std::string d = dir.empty() ? "." : dir;
  const int fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return Error{fmt::format("{}: cannot open folder: {}", d, error_text(errno))};
  int err = ::fsync(fd) == 0 ? 0 : errno;
  ::close(fd);
  // Some file systems cannot fsync a folder; the rename is then as durable
  // as they make it.
  if (err != 0 && err != EINVAL && err != ENOTSUP)
    return Error{fmt::format("{}: cannot sync folder: {}", d, error_text(err))};
  return {};
}

Status write_file_atomically(const std::string& path, std::string_view content) {
  auto file = PendingFile::write(path, content);
  if (!file) return file.error();
  if (auto st = file->commit(); !st) return st;
  return sync_folder(std::filesystem::path(path).parent_path().string());
}

bool parse_temp_name(std::string_view file_name, std::string* target, long* pid) {
  if (file_name.size() < 2 || file_name[0] != '.') return false;
  const size_t marker = file_name.rfind(kTempMarker);
  if (marker == std::string_view::npos || marker < 2) return false;
  const std::string_view rest = file_name.substr(marker + kTempMarker.size());
  const size_t dot = rest.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 == rest.size()) return false;
  long p = 0;
  if (auto [ptr, ec] = std::from_chars(rest.data(), rest.data() + dot, p);
      ec != std::errc{} || ptr != rest.data() + dot || p <= 0)
    return false;
  unsigned long n = 0;
  if (auto [ptr, ec] = std::from_chars(rest.data() + dot + 1, rest.data() + rest.size(), n);
      ec != std::errc{} || ptr != rest.data() + rest.size())
    return false;
  if (target) *target = std::string(file_name.substr(1, marker - 1));
  if (pid) *pid = p;
  return true;
}

void remove_pending_temp_files() noexcept {
  BlockInterrupts block;
  while (g_lock.test_and_set(std::memory_order_acquire)) {
  }
  for (Slot& slot : g_slots) {
    if (!slot.used) continue;
    ::unlink(slot.path);
    slot.used = false;
  }
  g_lock.clear(std::memory_order_release);
}

void install_interrupt_handlers() {
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  action.sa_mask = interrupt_signals();
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

CommitSection::CommitSection() {
  const sigset_t set = interrupt_signals();
  pthread_sigmask(SIG_BLOCK, &set, &saved_mask_);
  g_commit_depth.fetch_add(1);
}

CommitSection::~CommitSection() {
  if (g_commit_depth.fetch_sub(1) == 1) {
    if (const int sig = g_held_signal.exchange(0); sig != 0) exit_for_signal(sig);
  }
  // A signal pending on this thread is delivered here, outside the section.
  pthread_sigmask(SIG_SETMASK, &saved_mask_, nullptr);
}

}  // namespace fleetpick
