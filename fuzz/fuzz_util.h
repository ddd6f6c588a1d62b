// Helpers shared by the libFuzzer targets. Contract: a target writes no file
// at all (so nothing outside /tmp): inputs for readers that take a path are
// handed over through an in-memory file (MemFile).
#pragma once

#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

namespace fleetpick::fuzz {

inline std::string_view as_text(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// A broken harness must not pass for a clean run: stop loudly.
[[noreturn]] inline void harness_failure(const std::string& what) {
  std::fprintf(stderr, "fuzz harness: %s\n", what.c_str());
  std::abort();
}

// A property of our own code that the input broke: reported as a crash, with
// libFuzzer saving the input.
inline void check(bool ok, const std::string& what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz property violated: %s\n", what.c_str());
  std::abort();
}

// An in-memory file (memfd) that readers taking a path open as
// /proc/self/fd/<n>. Inputs for such readers go here rather than to disk:
// rewriting a file on ext4 costs a flush per input (auto_da_alloc), which cut
// the orders target to a few hundred inputs a second.
class MemFile {
 public:
  explicit MemFile(const char* name) : fd_(::memfd_create(name, 0)) {
    if (fd_ < 0) harness_failure(std::string("memfd_create: ") + std::strerror(errno));
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~MemFile() { ::close(fd_); }
  MemFile(const MemFile&) = delete;
  MemFile& operator=(const MemFile&) = delete;

  // Replaces the content; returns the path to open.
  const std::string& write(std::string_view bytes) const {
    if (::ftruncate(fd_, 0) != 0) harness_failure("ftruncate failed");
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n =
          ::pwrite(fd_, bytes.data() + done, bytes.size() - done, static_cast<off_t>(done));
      if (n <= 0) harness_failure("pwrite failed");
      done += static_cast<size_t>(n);
    }
    return path_;
  }

 private:
  int fd_;
  std::string path_;
};

}  // namespace fleetpick::fuzz
