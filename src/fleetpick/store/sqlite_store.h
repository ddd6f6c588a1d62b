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
#include <memory>
#include <string>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/store/order_store.h"
#include "fleetpick/store/store_rules.h"

namespace fleetpick::store {

enum class Synchronous {
  kFull,    // WAL fsync'd at every commit: durable across power loss (default)
  kNormal,  // WAL fsync'd at checkpoints only: survives a process crash, not a power loss
};

// The write path's options (queue, groups, limits, hooks) are StoreOptions'.
struct SqliteOptions : StoreOptions {
  Synchronous synchronous = Synchronous::kFull;
  Millis busy_timeout{5000};
  uint32_t checkpoint_frames = 1000;  // WAL frames (pages) that call for a checkpoint
  // PRAGMA quick_check at open: finds corruption anywhere, but reads every page
  // (about 2 s for 56 MB, 300 000 orders). Off, the open checks the header and
  // the file's length only, and a bad page fails the query that reads it.
  bool quick_check_on_open = false;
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
