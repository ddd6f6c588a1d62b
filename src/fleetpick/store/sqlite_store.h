// The SQLite OrderStore (the embedded default of `fleetpick serve`).
//
// Contract (docs/server.md, "Store", explains the choices):
// - One database file plus SQLite's "-wal" and "-shm" beside it, and a
//   "-lock" file held with flock() while the store is open, so a second
//   process opening the same store gets a clear error instead of two servers
//   re-queueing the same orders.
// - journal_mode=WAL, synchronous=FULL (the default; an acknowledged order
//   survives power loss), foreign_keys=ON, busy_timeout.
// - The schema is versioned (PRAGMA user_version) and migrated on open, one
//   transaction per step; a database newer than this binary, a file that is not
//   an SQLite database, a truncated one, another program's database (and, with
//   quick_check_on_open, one with a damaged page) are refused with an error
//   naming the path.
// - Writes go through one committer thread and one connection (group commit,
//   prepared statements reused); reads use a small pool of connections. The
//   committer checkpoints the WAL between groups, after releasing the callers,
//   so that the WAL stays small and is reused rather than grown.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/store/order_store.h"

namespace fleetpick::store {

enum class Synchronous {
  kFull,    // WAL fsync'd at every commit: durable across power loss (default)
  kNormal,  // WAL fsync'd at checkpoints only: survives a process crash, not a power loss
};

struct SqliteOptions {
  Synchronous synchronous = Synchronous::kFull;
  size_t max_group_requests = 512;  // requests per transaction
  size_t max_queue = 8192;          // requests waiting for the committer
  Millis enqueue_timeout{2000};     // how long a caller waits for queue space
  size_t reader_connections = 4;
  Millis busy_timeout{5000};
  uint32_t checkpoint_frames = 1000;  // WAL frames (pages) that call for a checkpoint
  // PRAGMA quick_check at open: finds corruption anywhere, but reads every page
  // (about 2 s for 56 MB, 300 000 orders). Off, the open checks the header and
  // the file's length only, and a bad page fails the query that reads it.
  bool quick_check_on_open = false;
  // Limits of a submission (the HTTP body limit is the server's).
  size_t max_orders_per_submission = 1000;
  size_t max_lines_per_order = 1000;
  size_t max_text_bytes = 256;  // idempotency key, external id, sku

  // Failures of Ack::kQueued requests and of checkpoints, called on the
  // committer thread: it must not wait for the store (log, count, return).
  std::function<void(const StoreError&)> on_background_error;
  // Tests only: called on the committer thread inside each group's
  // transaction, before COMMIT; an error fails the whole group as a failed
  // commit would.
  std::function<StoreStatus(size_t group_requests)> before_commit_for_testing;
};

// Opens (creating it if absent) and migrates the store at `path`. Errors name
// the path and what is wrong with it.
Result<std::unique_ptr<OrderStore>> open_sqlite_store(const std::string& path,
                                                      SqliteOptions options = {});

// ---- Schema -------------------------------------------------------------

// 'FLPK': marks a database as a fleetpick order store.
inline constexpr int32_t kSqliteApplicationId = 0x464C504B;

struct SqliteMigration {
  int version;  // PRAGMA user_version after this step
  const char* description;
  const char* sql;  // run in one transaction with the version bump
};

// Every migration, in order; the last one's version is the current schema.
const std::vector<SqliteMigration>& sqlite_migrations();
int sqlite_schema_version();

}  // namespace fleetpick::store
