// The PostgreSQL OrderStore: `fleetpick serve --db postgresql://...`.
//
// Contract (docs/server.md, "Choosing the store", explains the choices):
// - The same OrderStore contract as the SQLite store (order_store.h): the
//   shared committer (group_committer.h) and rules (store_rules.h) make both
//   behave alike; only the SQL differs.
// - Durability: the writer's session runs with synchronous_commit = on, so a
//   commit returns once the server has flushed its WAL (and, with synchronous
//   standbys configured on the server, once they have it too).
// - Tables live in the schema `fleetpick` (created if absent), with
//   `fleetpick.schema_version` holding the schema version; it is migrated on
//   open in one transaction, and a database newer than this binary is refused
//   naming both versions.
// - One writer per database: the writer's session holds an advisory lock, so a
//   second store on the same database is refused with a clear error, and every
//   group also takes LOCK TABLE orders IN EXCLUSIVE MODE (readers are not
//   blocked) before it reads the next order id, so ids stay dense even if the
//   lock were lost on a reconnect.
// - A lost writer connection (server restart, failover, a terminated
//   backend): the group that finds it out fails with kUnavailable (nothing of
//   it stored; during COMMIT the message says the outcome is unknown, and a
//   replay with the same idempotency key answers either way). A loss found at
//   the group's BEGIN reconnects at once and the group goes on. Before the
//   next group the store opens a new writer connection (session settings,
//   the advisory lock, a check of the schema version, the prepared
//   statements); while that fails, groups fail with kUnavailable without
//   trying again before a backoff has passed (reconnect_backoff doubling up
//   to max_reconnect_backoff, on the monotonic clock). If another writer took
//   the lock meanwhile, this store does not write; nor does it if the schema
//   version is no longer the one it opened (a restore, or a newer fleetpick
//   migrated it during the outage): the attempt fails naming both versions,
//   as open does for a newer schema. StoreStats counts losses, reconnects and
//   failed attempts, and on_background_error hears of each failure.
// - A read that finds its pooled connection broken drops the idle ones and
//   retries once on a fresh connection; a second failure is kUnavailable.
// - Errors name the URI without its password.
// - Client library: libpqxx 6.4 (its headers are clean under g++ 12 and
//   clang 14 with -std=c++20 -Wall -Wextra -Wpedantic -Werror).
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/store/order_store.h"
#include "fleetpick/store/store_rules.h"

namespace fleetpick::store {

// The write path's options (queue, groups, limits, hooks) are StoreOptions'.
struct PostgresOptions : StoreOptions {
  Millis connect_timeout{10'000};  // added to the URI unless it names one
  // The wait after a failed reconnect, doubled after each further failure up
  // to max_reconnect_backoff. open_postgres_store refuses a reconnect_backoff
  // under 1 ms (0 would retry on every group of an outage) and a maximum
  // below it.
  Millis reconnect_backoff{100};
  Millis max_reconnect_backoff{2000};
  // Tests only: the monotonic clock the backoff is measured on (empty:
  // std::chrono::steady_clock::now), called on the committer thread.
  std::function<std::chrono::steady_clock::time_point()> clock_for_testing;
};

// True for "postgresql://..." and "postgres://...": what selects this store.
bool is_postgres_uri(std::string_view db);
// The URI with any password (user:PASSWORD@ or password=...) replaced by "***".
std::string redact_postgres_uri(std::string_view uri);

// Connects to the database at `uri`, creates or migrates the schema and
// starts the committer. Errors name the redacted URI and what failed.
Result<std::unique_ptr<OrderStore>> open_postgres_store(const std::string& uri,
                                                        PostgresOptions options = {});

int postgres_schema_version();

}  // namespace fleetpick::store
