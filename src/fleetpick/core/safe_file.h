// Output files that are never seen half-written, and interrupts that leave
// no litter behind.
//
// A file is written under a temporary name in its target's folder
// (".NAME.fleetpick-tmp.PID.N"), fsync'd, then renamed over the target, so a
// reader sees the old file or the new one, never a mix; on any failure the
// temporary is removed. Every temporary that exists is listed in a process-wide
// registry, so the SIGINT/SIGTERM handler (install_interrupt_handlers) and the
// std::terminate handler can delete them before the process exits.
//
// Thread safety: every function may be called concurrently. The registry is
// guarded by a spin lock held only with SIGINT/SIGTERM blocked in the holding
// thread, so a handler running on another thread waits a few instructions at
// most and never deadlocks.
#pragma once

#include <signal.h>

#include <string>
#include <string_view>

#include "fleetpick/core/result.h"

namespace fleetpick {

// A written, fsync'd temporary waiting to be renamed over its target. Move
// only; destroying an uncommitted one deletes the temporary.
class PendingFile {
 public:
  // Writes content to a fresh temporary beside `path`. Errors name `path`.
  static Result<PendingFile> write(const std::string& path, std::string_view content);
  // A file written in pieces (streamed during a run): open() creates the
  // temporary, append() writes to it, close() fsyncs and closes it. Only a
  // closed file can be committed; a failed or abandoned one is deleted like
  // any other (destructor, interrupt).
  static Result<PendingFile> open(const std::string& path);
  Status append(std::string_view data);
  Status close();

  PendingFile(PendingFile&& other) noexcept;
  PendingFile& operator=(PendingFile&& other) noexcept;
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;
  ~PendingFile();

  // Renames the temporary over the target (atomic on POSIX). The folder entry
  // is made durable by sync_folder(), which callers run once after a batch.
  Status commit();

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_path_; }

 private:
  PendingFile() = default;
  void discard();

  std::string path_, temp_path_;
  int slot_ = -1;  // registry slot, -1 when nothing is pending
  int fd_ = -1;    // open() until close()
};

// PendingFile::write + commit + sync_folder: `path` holds either its old
// content or `content`, whatever happens.
Status write_file_atomically(const std::string& path, std::string_view content);

// fsync of a folder, so that renames and deletions in it survive a crash.
Status sync_folder(const std::string& dir);

// True for a name this module gives temporaries (".NAME.fleetpick-tmp.PID.N");
// then *target is NAME and *pid the writer's process id.
bool parse_temp_name(std::string_view file_name, std::string* target, long* pid);

// Deletes every registered temporary. Async-signal-safe.
void remove_pending_temp_files() noexcept;

// SIGINT and SIGTERM: delete the registered temporaries, print
// "fleetpick: interrupted", and _exit(128 + signal number), e.g. 130. Inside a
// CommitSection the signal is held back until the section ends.
void install_interrupt_handlers();

// While alive, SIGINT and SIGTERM do not stop the process: they are blocked
// in this thread, and a handler running on another thread only records them.
// When the last section ends, a recorded signal exits as above; so a commit
// runs either wholly before the exit or not at all.
class CommitSection {
 public:
  CommitSection();
  ~CommitSection();
  CommitSection(const CommitSection&) = delete;
  CommitSection& operator=(const CommitSection&) = delete;

 private:
  sigset_t saved_mask_;
};

}  // namespace fleetpick
