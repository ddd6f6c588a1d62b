// What only the PostgreSQL store has: concurrent submitters get dense ids with
// no gaps, a close and reopen on the same database keeps everything, a refused
// request in a group does not fail the others, one writer per database, the
// schema version check (on open and on every reconnect), the URI choice and
// its errors (password hidden), the backoff options and their doubling, and
// a lost connection (a terminated session, a restarted or stopped server) is
// survived without losing, duplicating or skipping anything.
// (The shared contract runs on both stores in order_store_test.cpp.)
#include "fleetpick/store/pg_store.h"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <pqxx/pqxx>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "store/store_test_util.h"

namespace fleetpick::store {
namespace {

using ::testing::HasSubstr;
using testing::make_order;
using testing::make_submission;
using ::testing::Not;

class PgStore : public testing::StoreFixture {};

// The backend pids of the sessions named `application_name` on uri's database.
std::vector<int> sessions(const std::string& uri, const std::string& application_name) {
  pqxx::connection c(uri);
  pqxx::nontransaction tx(c);
  std::vector<int> pids;
  for (const auto& row :
       tx.exec_params("SELECT pid FROM pg_stat_activity WHERE datname = current_database() "
                      "AND application_name = $1 AND pid <> pg_backend_pid() ORDER BY pid",
                      application_name)) {
    pids.push_back(row[0].as<int>());
  }
  return pids;
}

// Ends those sessions from another one, as an operator or a failover would;
// returns once they are gone (pg_terminate_backend waits up to 10 s).
size_t terminate(const std::string& uri, const std::string& application_name) {
  const std::vector<int> pids = sessions(uri, application_name);
  pqxx::connection c(uri);
  pqxx::nontransaction tx(c);
  for (const int pid : pids) {
    EXPECT_TRUE(tx.exec_params("SELECT pg_terminate_backend($1, 10000)", pid)[0][0].as<bool>())
        << "session " << pid << " did not end";
  }
  return pids.size();
}

constexpr const char* kWriterSession = "fleetpick writer";
constexpr const char* kReaderSession = "fleetpick";

// The store's backoff clock (PostgresOptions::clock_for_testing), moved by
// the test alone; it must outlive the store.
class FakeClock {
 public:
  std::function<std::chrono::steady_clock::time_point()> clock() {
    return [this] { return start_ + Millis{offset_ms_.load()}; };
  }
  void advance(Millis d) { offset_ms_ += d.count(); }

 private:
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::atomic<int64_t> offset_ms_{0};
};

void set_schema_version(const std::string& uri, int version) {
  pqxx::connection c(uri);
  pqxx::nontransaction tx(c);
  tx.exec_params("UPDATE fleetpick.schema_version SET version = $1", version);
}

int64_t orders_in(const std::string& uri) {
  pqxx::connection c(uri);
  pqxx::nontransaction tx(c);
  return tx.exec("SELECT count(*) FROM fleetpick.orders")[0][0].as<int64_t>();
}

TEST_P(PgStore, ConcurrentSubmittersGetDenseIdsWithoutGaps) {
  auto store = open_store();
  ASSERT_TRUE(store);
  constexpr int kThreads = 8, kPerThread = 20;
  std::vector<std::vector<SubmitResult>> results(kThreads);
  std::vector<std::string> errors(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kPerThread; ++i) {
        // 1..3 orders per submission, so that ranges of different sizes interleave.
        std::vector<NewOrder> orders;
        for (int k = 0; k <= (t + i) % 3; ++k)
          orders.push_back(make_order(fmt::format("T{}-{}-{}", t, i, k), 1));
        auto r = store->submit(make_submission(fmt::format("key-{}-{}", t, i), orders));
        if (!r.ok()) {
          errors[t] = r.error().message;
          return;
        }
        results[t].push_back(*r);
      }
    });
  }
  for (auto& th : threads) th.join();
  std::set<uint32_t> ids;
  size_t total = 0;
  for (int t = 0; t < kThreads; ++t) {
    ASSERT_EQ(errors[t], "") << "thread " << t;
    for (const SubmitResult& r : results[t]) {
      for (size_t k = 0; k < r.orders.size(); ++k) {
        ids.insert(r.orders[k].id.value);
        // A submission's orders are consecutive.
        EXPECT_EQ(r.orders[k].id.value, r.orders[0].id.value + k);
      }
      total += r.orders.size();
    }
  }
  ASSERT_EQ(ids.size(), total);  // no id given twice
  EXPECT_EQ(*ids.begin(), 0u);
  EXPECT_EQ(*ids.rbegin(), total - 1);  // and none skipped
  EXPECT_EQ(store->count_orders()->total(), static_cast<int64_t>(total));
  EXPECT_GT(store->stats().largest_group, 1u) << "the submitters should have shared groups";
}

TEST_P(PgStore, ARestartOnTheSameDatabaseKeepsEverything) {
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    ASSERT_TRUE(
        store->submit(make_submission("k1", {make_order("A", 2), make_order("B", 1)})).ok());
    ASSERT_TRUE(store->record({OrderAssigned{OrderId{0}, RobotId{3}, Millis{5}},
                               LinePicked{OrderId{0}, 0, PickerId{1}, 1, Millis{6}},
                               AuditEntry{Millis{6}, "ops", "assign", "order 0", "{}"}}));
    ASSERT_TRUE(store->record(OrderCancelled{OrderId{1}, Millis{7}}));
  }
  auto store = open_store();
  ASSERT_TRUE(store);
  auto a = store->get(OrderId{0});
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->state, OrderState::kAssigned);
  EXPECT_EQ(a->robot, RobotId{3});
  EXPECT_EQ(a->lines[0].state, LineState::kPicked);
  EXPECT_EQ(a->lines[1].state, LineState::kOpen);
  EXPECT_EQ(store->get(OrderId{1})->state, OrderState::kCancelled);
  auto log = store->audit_log(10);
  ASSERT_TRUE(log.ok());
  ASSERT_EQ(log->size(), 1u);
  EXPECT_EQ((*log)[0].entry.actor, "ops");
  // The key still replays, and ids go on from where they were.
  auto again = store->submit(make_submission("k1", {make_order("A", 2), make_order("B", 1)}));
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->replayed);
  auto next = store->submit(make_submission("k2", {make_order("C")}));
  ASSERT_TRUE(next.ok()) << next.error().message;
  EXPECT_EQ(next->orders[0].id, OrderId{2});
}

TEST_P(PgStore, ARefusedRequestInAGroupDoesNotFailTheOthers) {
  // Hold the first group open so that the next requests share one.
  std::promise<void> entered, release;
  auto released = release.get_future().share();
  StoreOptions options;
  int groups = 0;
  options.before_commit_for_testing = [&, released](size_t) -> StoreStatus {
    if (++groups == 1) {
      entered.set_value();
      released.wait();
    }
    return {};
  };
  auto store = open_store(options);
  ASSERT_TRUE(store);
  auto first = store->submit_async(make_submission("k0", {make_order("X")}));
  entered.get_future().wait();
  std::vector<std::future<StoreResult<SubmitResult>>> good;
  good.push_back(store->submit_async(make_submission("k1", {make_order("G1")})));
  auto clash = store->submit_async(make_submission("k2", {make_order("X")}));
  // X is queued, not on a robot: packing it is refused (reported in the background).
  ASSERT_TRUE(store->record(OrderPacked{OrderId{0}, Millis{1}}, Ack::kQueued));
  good.push_back(store->submit_async(make_submission("k3", {make_order("G3")})));
  release.set_value();
  ASSERT_TRUE(first.get().ok());
  auto refused = clash.get();
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, StoreErrc::kConflict);
  std::vector<uint32_t> ids;
  for (auto& f : good) {
    auto r = f.get();
    ASSERT_TRUE(r.ok()) << r.error().message;
    ids.push_back(r->orders[0].id.value);
  }
  EXPECT_EQ(ids, (std::vector<uint32_t>{1, 2}));  // the refused one used no id
  ASSERT_TRUE(store->flush());
  const StoreStats stats = store->stats();
  EXPECT_EQ(stats.transactions, 2u);  // the first request's group, then the other four's
  EXPECT_EQ(stats.largest_group, 4u);
  EXPECT_EQ(stats.failed_transactions, 0u);
  EXPECT_EQ(stats.background_failures, 1u);
}

TEST_P(PgStore, ASecondStoreOnTheSameDatabaseIsRefused) {
  auto store = open_store();
  ASSERT_TRUE(store);
  auto second = open_postgres_store(uri_);
  ASSERT_FALSE(second.ok());
  EXPECT_THAT(second.error().message, HasSubstr("in use by another fleetpick serve"));
  EXPECT_THAT(second.error().message, HasSubstr(uri_));
  store->close();
  EXPECT_TRUE(open_postgres_store(uri_).ok()) << "the lock goes with the first store's session";
}

TEST_P(PgStore, ASchemaNewerThanThisBuildIsRefusedNamingBothVersions) {
  ASSERT_TRUE(open_store());  // creates the schema, then closes
  {
    pqxx::connection c(uri_);
    pqxx::nontransaction tx(c);
    tx.exec("UPDATE fleetpick.schema_version SET version = 99");
  }
  auto store = open_postgres_store(uri_);
  ASSERT_FALSE(store.ok());
  EXPECT_THAT(store.error().message,
              HasSubstr(fmt::format("schema version 99 is newer than this fleetpick supports "
                                    "(up to {})",
                                    postgres_schema_version())));
}

TEST_P(PgStore, TheSchemaHasItsOwnNamespaceAndVersion) {
  ASSERT_TRUE(open_store());
  pqxx::connection c(uri_);
  pqxx::nontransaction tx(c);
  EXPECT_EQ(tx.exec("SELECT version FROM fleetpick.schema_version")[0][0].as<int>(),
            postgres_schema_version());
  EXPECT_EQ(tx.exec("SELECT count(*) FROM information_schema.tables WHERE table_schema = "
                    "'public'")[0][0]
                .as<int>(),
            0);
}

// Version 3 (as SQLite's 6): of the orders an older version cancelled with a
// robot, only one with a unit picked, no unload in the audit log and no
// order packed by its robot since keeps it, and the migration renumbers no
// order. The database is made a version-2 one by hand: version 3's indexes
// dropped, robots put back.
TEST_P(PgStore, AVersionTwoDatabaseKeepsTheRobotOnlyOfCancelledUnitsStillAboard) {
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    std::vector<NewOrder> batch;
    for (int i = 0; i < 6; ++i) batch.push_back(make_order(fmt::format("OLD-{}", i), 1));
    ASSERT_TRUE(store->submit(make_submission("k", batch)).ok());
    // Order 4, packed by robot 7 after order 3 was cancelled on it.
    for (uint32_t i = 0; i < 4; ++i) {
      ASSERT_TRUE(store->record(OrderAssigned{OrderId{i}, RobotId{4 + i}, Millis{1}}));
      if (i != 1) {
        ASSERT_TRUE(store->record(LinePicked{OrderId{i}, 0, PickerId{1}, 1, Millis{2}}));
      }
      ASSERT_TRUE(store->record(OrderCancelled{OrderId{i}, Millis{3}}));
    }
    ASSERT_TRUE(store->record(OrderAssigned{OrderId{4}, RobotId{7}, Millis{4}}));
    ASSERT_TRUE(store->record(LinePicked{OrderId{4}, 0, PickerId{1}, 1, Millis{5}}));
    ASSERT_TRUE(store->record(OrderPacked{OrderId{4}, Millis{6}}));
    // Order 5, packed by robot 4 with nothing picked (no tour): order 0's
    // units are still aboard robot 4.
    ASSERT_TRUE(store->record(OrderAssigned{OrderId{5}, RobotId{4}, Millis{7}}));
    ASSERT_TRUE(store->record(LineShort{OrderId{5}, 0, std::nullopt, "gone", Millis{8}}));
    ASSERT_TRUE(store->record(OrderPacked{OrderId{5}, Millis{9}}));
    ASSERT_TRUE(store->record(AuditEntry{Millis{4}, "site", "unload_cancelled", "OLD-2", ""}));
  }
  {
    pqxx::connection c(uri_);
    pqxx::nontransaction tx(c);
    tx.exec(
        "DROP INDEX fleetpick.orders_units_aboard; DROP INDEX fleetpick.audit_by_action; "
        "DROP TABLE fleetpick.commit_marker; "  // version 4's
        "UPDATE fleetpick.orders SET robot = 4 + id WHERE id = 1");
  }
  std::vector<int64_t> revisions;
  {
    auto before = open_store();
    ASSERT_TRUE(before);
    for (uint32_t i = 0; i < 6; ++i) revisions.push_back(before->get(OrderId{i})->revision);
  }
  set_schema_version(uri_, 2);
  auto store = open_store();
  ASSERT_TRUE(store);
  auto loaded = store->load_unfinished();
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  ASSERT_EQ(loaded->size(), 1u);
  EXPECT_EQ((*loaded)[0].external_id, "OLD-0");
  EXPECT_EQ((*loaded)[0].robot, RobotId{4});
  EXPECT_FALSE(store->get(OrderId{1})->robot.has_value()) << "nothing of it was picked";
  EXPECT_FALSE(store->get(OrderId{2})->robot.has_value()) << "unloaded, the audit log says";
  EXPECT_FALSE(store->get(OrderId{3})->robot.has_value()) << "its robot packed an order since";
  for (uint32_t i = 0; i < 6; ++i)
    EXPECT_EQ(store->get(OrderId{i})->revision, revisions[i]) << "order " << i << " renumbered";
  pqxx::connection c(uri_);
  pqxx::nontransaction tx(c);
  EXPECT_EQ(tx.exec("SELECT version FROM fleetpick.schema_version")[0][0].as<int>(),
            postgres_schema_version());
  EXPECT_EQ(tx.exec("SELECT count(*) FROM pg_indexes WHERE schemaname = 'fleetpick' AND "
                    "indexname IN ('orders_units_aboard', 'audit_by_action')")[0][0]
                .as<int>(),
            2);
}

TEST_P(PgStore, OnceTheSchemaExistsAUserThatOnlyReadsAndWritesCanRunTheStore) {
  ASSERT_TRUE(open_store());  // the schema's owner creates it, then closes
  const std::string db = uri_.substr(uri_.rfind('/') + 1);
  const std::string role = "clerk_" + db;
  {
    pqxx::connection c(uri_);
    pqxx::nontransaction tx(c);
    // What docs/server.md lists; no CREATE on the database or the schema.
    tx.exec("CREATE ROLE " + role + " LOGIN; GRANT USAGE ON SCHEMA fleetpick TO " + role +
            "; GRANT SELECT, INSERT, UPDATE ON ALL TABLES IN SCHEMA fleetpick TO " + role +
            "; GRANT USAGE ON ALL SEQUENCES IN SCHEMA fleetpick TO " + role);
  }
  std::string clerk_uri = uri_;
  clerk_uri.replace(clerk_uri.find("postgres@"), 8, role);
  {
    auto store = open_postgres_store(clerk_uri);
    ASSERT_TRUE(store.ok()) << store.error().message;
    auto r = (*store)->submit(make_submission("k", {make_order("A")}));
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_TRUE((*store)->record({OrderAssigned{OrderId{0}, RobotId{1}, Millis{1}},
                                  AuditEntry{Millis{1}, "ops", "assign", "order 0", ""}}));
    EXPECT_EQ((*store)->get(OrderId{0})->state, OrderState::kAssigned);
  }
  pqxx::connection c(uri_);
  pqxx::nontransaction tx(c);
  tx.exec("DROP OWNED BY " + role + "; DROP ROLE " + role);
}

TEST_P(PgStore, ATerminatedWriterSessionIsReplacedBeforeTheNextGroup) {
  auto store = open_store();
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->submit(make_submission("k1", {make_order("A"), make_order("B")})).ok());
  const std::vector<int> before = sessions(uri_, kWriterSession);
  ASSERT_EQ(before.size(), 1u);
  ASSERT_EQ(terminate(uri_, kWriterSession), 1u);

  // The loss shows at the group's BEGIN, before anything ran: it reconnects
  // and the group goes on.
  auto r = store->submit(make_submission("k2", {make_order("C")}));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->orders[0].id, OrderId{2});
  ASSERT_TRUE(store->record(OrderAssigned{OrderId{2}, RobotId{1}, Millis{3}}));
  const std::vector<int> after = sessions(uri_, kWriterSession);
  ASSERT_EQ(after.size(), 1u);
  EXPECT_NE(after[0], before[0]);
  // The new session holds the one-writer lock again.
  auto second = open_postgres_store(uri_);
  ASSERT_FALSE(second.ok());
  EXPECT_THAT(second.error().message, HasSubstr("in use by another fleetpick serve"));
  const StoreStats stats = store->stats();
  EXPECT_EQ(stats.connection_losses, 1u);
  EXPECT_EQ(stats.reconnects, 1u);
  EXPECT_EQ(stats.reconnect_failures, 0u);
  EXPECT_EQ(stats.failed_transactions, 0u);
  auto again = store->submit(make_submission("k1", {make_order("A"), make_order("B")}));
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->replayed);
  EXPECT_EQ(store->get(OrderId{2})->state, OrderState::kAssigned);
}

TEST_P(PgStore, AConnectionLostAtCommitIsUnavailableAndTheReplayWithTheKeyIsRight) {
  StoreOptions options;
  int groups = 0;
  std::vector<std::string> reported;
  options.on_background_error = [&](const StoreError& e) { reported.push_back(e.message); };
  options.before_commit_for_testing = [&](size_t) -> StoreStatus {
    if (++groups == 2) terminate(uri_, kWriterSession);
    return {};
  };
  auto store = open_store(options);
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->submit(make_submission("k1", {make_order("A")})).ok());

  auto lost = store->submit(make_submission("k2", {make_order("B"), make_order("C")}));
  ASSERT_FALSE(lost.ok());
  EXPECT_EQ(lost.error().code, StoreErrc::kUnavailable);
  EXPECT_THAT(lost.error().message, HasSubstr("lost during COMMIT"));
  EXPECT_THAT(lost.error().message, HasSubstr("whether the request was stored is unknown"));
  EXPECT_THAT(lost.error().message, HasSubstr(uri_));
  ASSERT_EQ(reported.size(), 1u);
  EXPECT_EQ(reported[0], lost.error().message);

  // Here it had not landed: the replay stores it, on the ids it would have had.
  auto replay = store->submit(make_submission("k2", {make_order("B"), make_order("C")}));
  ASSERT_TRUE(replay.ok()) << replay.error().message;
  EXPECT_FALSE(replay->replayed);
  ASSERT_EQ(replay->orders.size(), 2u);
  EXPECT_EQ(replay->orders[0].id, OrderId{1});
  EXPECT_EQ(replay->orders[1].id, OrderId{2});
  // Had it landed, the same call answers with the stored ids.
  auto twice = store->submit(make_submission("k2", {make_order("B"), make_order("C")}));
  ASSERT_TRUE(twice.ok());
  EXPECT_TRUE(twice->replayed);
  EXPECT_EQ(twice->orders[0].id, OrderId{1});
  EXPECT_EQ(store->count_orders()->total(), 3);
  const StoreStats stats = store->stats();
  EXPECT_EQ(stats.failed_transactions, 1u);
  EXPECT_EQ(stats.connection_losses, 1u);
  EXPECT_EQ(stats.reconnects, 1u);
}

TEST_P(PgStore, AfterALostConnectionAWriterThatTookTheLockKeepsThisStoreFromWriting) {
  StoreOptions base;
  std::vector<std::string> reported;
  base.on_background_error = [&](const StoreError& e) { reported.push_back(e.message); };
  PostgresOptions options;
  static_cast<StoreOptions&>(options) = base;
  options.reconnect_backoff = Millis{600'000};  // no second attempt within the test
  options.max_reconnect_backoff = options.reconnect_backoff;
  auto first = open_postgres_store(uri_, options);
  ASSERT_TRUE(first.ok()) << first.error().message;
  ASSERT_TRUE((*first)->submit(make_submission("k1", {make_order("A")})).ok());
  ASSERT_EQ(terminate(uri_, kWriterSession), 1u);
  auto second = open_postgres_store(uri_);  // the lock went with the session
  ASSERT_TRUE(second.ok()) << second.error().message;

  auto refused = (*first)->submit(make_submission("k2", {make_order("B")}));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, StoreErrc::kUnavailable);
  EXPECT_THAT(refused.error().message, HasSubstr("in use by another fleetpick serve"));
  EXPECT_THAT(refused.error().message, HasSubstr("this store writes nothing until it succeeds"));
  // Within the backoff the next group does not try again.
  auto soon = (*first)->submit(make_submission("k2", {make_order("B")}));
  ASSERT_FALSE(soon.ok());
  EXPECT_EQ(soon.error().code, StoreErrc::kUnavailable);
  EXPECT_THAT(soon.error().message, HasSubstr("next attempt in"));
  const StoreStats stats = (*first)->stats();
  EXPECT_EQ(stats.connection_losses, 1u);
  EXPECT_EQ(stats.reconnects, 0u);
  EXPECT_EQ(stats.reconnect_failures, 1u);
  EXPECT_EQ(reported.size(), 2u) << "the loss and the failed attempt";

  auto other = (*second)->submit(make_submission("k3", {make_order("C")}));
  ASSERT_TRUE(other.ok()) << other.error().message;
  EXPECT_EQ(other->orders[0].id, OrderId{1}) << "the first store wrote nothing";
  EXPECT_EQ((*second)->count_orders()->total(), 2);
}

// A newer fleetpick migrated the database while this store's session was
// gone (a restore would do the same): the store must not write to a schema
// it does not know.
TEST_P(PgStore, AfterALostConnectionASchemaNewerThanThisBuildIsRefusedNamingBothVersions) {
  FakeClock clock;
  PostgresOptions options;
  options.clock_for_testing = clock.clock();
  auto opened = open_postgres_store(uri_, options);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  OrderStore& store = **opened;
  ASSERT_TRUE(store.submit(make_submission("k1", {make_order("A")})).ok());
  ASSERT_EQ(terminate(uri_, kWriterSession), 1u);
  set_schema_version(uri_, 99);

  auto refused = store.submit(make_submission("k2", {make_order("B")}));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, StoreErrc::kUnavailable);
  EXPECT_THAT(refused.error().message,
              HasSubstr(fmt::format("order store {}: schema version 99 is newer than this "
                                    "fleetpick supports (up to {}); run a newer fleetpick on it",
                                    uri_, postgres_schema_version())));
  EXPECT_THAT(refused.error().message, HasSubstr("this store writes nothing until it succeeds"));
  EXPECT_FALSE(store.record(OrderCancelled{OrderId{0}, Millis{2}}).ok());
  StoreStats stats = store.stats();
  EXPECT_EQ(stats.connection_losses, 1u);
  EXPECT_EQ(stats.reconnects, 0u);
  EXPECT_EQ(stats.reconnect_failures, 1u);
  EXPECT_EQ(orders_in(uri_), 1);
  EXPECT_EQ(store.get(OrderId{0})->state, OrderState::kQueued);

  // Back at this build's version, the first attempt after the backoff writes.
  set_schema_version(uri_, postgres_schema_version());
  clock.advance(Millis{100});
  auto written = store.submit(make_submission("k2", {make_order("B")}));
  ASSERT_TRUE(written.ok()) << written.error().message;
  EXPECT_EQ(written->orders[0].id, OrderId{1});
  stats = store.stats();
  EXPECT_EQ(stats.reconnects, 1u);
  EXPECT_EQ(stats.reconnect_failures, 1u);
}

// An older version than the one open() migrated to: the database was
// restored or replaced; migrating behind the running server's back would
// hide that, so the store refuses until it is restarted.
TEST_P(PgStore, AfterALostConnectionAnOlderSchemaIsRefusedNamingBothVersions) {
  auto store = open_store();
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->submit(make_submission("k1", {make_order("A")})).ok());
  ASSERT_EQ(terminate(uri_, kWriterSession), 1u);
  set_schema_version(uri_, 0);

  auto refused = store->submit(make_submission("k2", {make_order("B")}));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, StoreErrc::kUnavailable);
  EXPECT_THAT(refused.error().message,
              HasSubstr(fmt::format("schema version 0 is older than the version {} this store "
                                    "opened",
                                    postgres_schema_version())));
  EXPECT_THAT(refused.error().message, HasSubstr("restart fleetpick serve to migrate it"));
  EXPECT_EQ(store->stats().reconnect_failures, 1u);
  EXPECT_EQ(orders_in(uri_), 1);
}

TEST_P(PgStore, AReadOnADeadPooledConnectionRetriesOnAFreshOne) {
  auto store = open_store();
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->submit(make_submission("k1", {make_order("A")})).ok());
  ASSERT_TRUE(store->get(OrderId{0}).ok());  // opens a read connection
  ASSERT_GE(terminate(uri_, kReaderSession), 1u);
  auto order = store->get(OrderId{0});
  ASSERT_TRUE(order.ok()) << order.error().message;
  EXPECT_EQ(order->external_id, "A");
  EXPECT_EQ(store->count_orders()->total(), 1);
}

// Waits for the server to come back: polls, within a bound.
template <typename F>
auto poll_until_ok(F&& f, std::chrono::seconds bound) {
  const auto deadline = std::chrono::steady_clock::now() + bound;
  for (;;) {
    auto r = f();
    if (r.ok() || std::chrono::steady_clock::now() > deadline) return r;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// On a cluster of its own: restarting the shared one would cut the other
// tests' sessions.
TEST(PgStoreOutage, ARestartedOrStoppedServerIsSurvivedWithoutLossGapOrDuplicate) {
  testing::PrivatePgCluster cluster;
  auto uri = cluster.start("outage");
  ASSERT_TRUE(uri.ok()) << uri.error().message;
  PostgresOptions options;
  options.reconnect_backoff = Millis{50};
  options.max_reconnect_backoff = Millis{200};
  auto opened = open_postgres_store(*uri, options);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  OrderStore& store = **opened;
  ASSERT_TRUE(store.submit(make_submission("k1", {make_order("A"), make_order("B")})).ok());
  ASSERT_TRUE(store.record(OrderAssigned{OrderId{0}, RobotId{7}, Millis{5}}));
  ASSERT_TRUE(store.get(OrderId{0}).ok());  // a pooled read connection

  // A restart (a minor upgrade): every session ends, the next calls reconnect.
  ASSERT_EQ(cluster.run("restart"), "");
  auto c = store.submit(make_submission("k2", {make_order("C")}));
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->orders[0].id, OrderId{2});
  auto a = store.get(OrderId{0});
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->robot, RobotId{7});

  // The server stays down: submits fail with kUnavailable (503), promptly.
  ASSERT_EQ(cluster.run("halt"), "");
  for (int i = 0; i < 3; ++i) {
    const auto start = std::chrono::steady_clock::now();
    auto down = store.submit(make_submission("k3", {make_order("D")}));
    const auto took = std::chrono::steady_clock::now() - start;
    ASSERT_FALSE(down.ok()) << "attempt " << i;
    EXPECT_EQ(down.error().code, StoreErrc::kUnavailable) << down.error().message;
    EXPECT_THAT(down.error().message, HasSubstr(*uri));
    EXPECT_LT(took, std::chrono::seconds(5)) << "attempt " << i << ": " << down.error().message;
  }
  EXPECT_FALSE(store.record(OrderCancelled{OrderId{1}, Millis{9}}).ok());
  EXPECT_GE(store.stats().reconnect_failures, 1u);

  ASSERT_EQ(cluster.run("resume"), "");
  auto d = poll_until_ok([&] { return store.submit(make_submission("k3", {make_order("D")})); },
                         std::chrono::seconds(10));
  ASSERT_TRUE(d.ok()) << d.error().message;
  EXPECT_FALSE(d->replayed);
  EXPECT_EQ(d->orders[0].id, OrderId{3}) << "no id lost to the failed attempts";
  ASSERT_TRUE(store.record(OrderCancelled{OrderId{1}, Millis{9}}));

  // Everything acknowledged is there, once each, with dense ids.
  auto all =
      poll_until_ok([&] { return store.list_orders(OrderListQuery{}); }, std::chrono::seconds(10));
  ASSERT_TRUE(all.ok()) << all.error().message;
  std::vector<std::string> external_ids;
  for (size_t i = 0; i < all->size(); ++i) {
    EXPECT_EQ((*all)[i].id, OrderId{static_cast<uint32_t>(i)});
    external_ids.push_back((*all)[i].external_id);
  }
  EXPECT_EQ(external_ids, (std::vector<std::string>{"A", "B", "C", "D"}));
  EXPECT_EQ((*all)[0].state, OrderState::kAssigned);
  EXPECT_EQ((*all)[1].state, OrderState::kCancelled);
  auto replay = store.submit(make_submission("k1", {make_order("A"), make_order("B")}));
  ASSERT_TRUE(replay.ok());
  EXPECT_TRUE(replay->replayed);
  const StoreStats stats = store.stats();
  EXPECT_GE(stats.connection_losses, 2u);
  EXPECT_GE(stats.reconnects, 2u);
  store.close();
}

// The backoff announced by a failed reconnect attempt ("... next attempt in N
// ms)"), or -1.
int64_t announced_backoff_ms(const std::string& message) {
  std::smatch m;
  static const std::regex kAnnounced(R"(next attempt in (\d+) ms\)$)");
  return std::regex_search(message, m, kAnnounced) ? std::stoll(m[1]) : -1;
}

// On a halted server of its own, so that every attempt fails at once; the
// store's clock is the test's, so no wait is needed and none is timed.
TEST(PgStoreOutage, TheReconnectBackoffDoublesUpToItsMaximumAndASuccessResetsIt) {
  testing::PrivatePgCluster cluster;
  auto uri = cluster.start("backoff");
  ASSERT_TRUE(uri.ok()) << uri.error().message;
  FakeClock clock;
  PostgresOptions options;
  options.reconnect_backoff = Millis{100};
  options.max_reconnect_backoff = Millis{800};
  options.clock_for_testing = clock.clock();
  auto opened = open_postgres_store(*uri, options);
  ASSERT_TRUE(opened.ok()) << opened.error().message;
  OrderStore& store = **opened;
  ASSERT_TRUE(store.submit(make_submission("k1", {make_order("A")})).ok());
  ASSERT_EQ(cluster.run("halt"), "");

  auto refused = [&] {
    auto r = store.submit(make_submission("k2", {make_order("B")}));
    EXPECT_FALSE(r.ok());
    if (r.ok()) return std::string();
    EXPECT_EQ(r.error().code, StoreErrc::kUnavailable) << r.error().message;
    return r.error().message;
  };
  // The loss is found at BEGIN and the first attempt made at once.
  std::vector<int64_t> backoffs{announced_backoff_ms(refused())};
  ASSERT_EQ(store.stats().reconnect_failures, 1u);
  for (uint64_t failures = 1; failures < 5; ++failures) {
    // A millisecond short of the backoff: refused without an attempt.
    clock.advance(Millis{backoffs.back() - 1});
    EXPECT_THAT(refused(), HasSubstr("next attempt in 1 ms; retry later"));
    ASSERT_EQ(store.stats().reconnect_failures, failures);
    // Once it has passed: one attempt, which fails and doubles the backoff.
    clock.advance(Millis{1});
    backoffs.push_back(announced_backoff_ms(refused()));
    ASSERT_EQ(store.stats().reconnect_failures, failures + 1);
  }
  EXPECT_EQ(backoffs, (std::vector<int64_t>{100, 200, 400, 800, 800}));
  EXPECT_EQ(store.stats().reconnects, 0u);

  ASSERT_EQ(cluster.run("resume"), "");
  clock.advance(Millis{800});
  auto written = store.submit(make_submission("k2", {make_order("B")}));
  ASSERT_TRUE(written.ok()) << written.error().message;
  EXPECT_EQ(written->orders[0].id, OrderId{1});
  EXPECT_EQ(store.stats().reconnects, 1u);

  // The next outage starts again from reconnect_backoff.
  ASSERT_EQ(cluster.run("halt"), "");
  EXPECT_EQ(announced_backoff_ms(refused()), 100);
  EXPECT_EQ(store.stats().reconnect_failures, 6u);
  store.close();
}

INSTANTIATE_TEST_SUITE_P(Stores, PgStore, ::testing::Values(testing::Backend::kPostgres),
                         testing::backend_name);

TEST(PgUri, ThePrefixSelectsPostgresql) {
  EXPECT_TRUE(is_postgres_uri("postgresql://u@h:5432/db"));
  EXPECT_TRUE(is_postgres_uri("postgres://h/db"));
  EXPECT_FALSE(is_postgres_uri("/var/lib/fleetpick/orders.db"));
  EXPECT_FALSE(is_postgres_uri("postgresql.db"));
  EXPECT_FALSE(is_postgres_uri("mysql://h/db"));
}

TEST(PgUri, PasswordsAreHidden) {
  EXPECT_EQ(redact_postgres_uri("postgresql://fleet:s3cret@db:5432/orders"),
            "postgresql://fleet:***@db:5432/orders");
  EXPECT_EQ(redact_postgres_uri("postgresql://fleet@db/orders?password=s3cret&sslmode=require"),
            "postgresql://fleet@db/orders?password=***&sslmode=require");
  EXPECT_EQ(redact_postgres_uri("postgresql://db/orders"), "postgresql://db/orders");
}

// Checked before connecting: port 1 is never reached.
TEST(PgOptions, AReconnectBackoffBelowOneMillisecondIsRefusedNamingTheOptionAndItsRange) {
  for (const Millis backoff : {Millis{0}, Millis{-5}}) {
    PostgresOptions options;
    options.reconnect_backoff = backoff;
    auto store = open_postgres_store("postgresql://fleet:s3cret@127.0.0.1:1/orders", options);
    ASSERT_FALSE(store.ok()) << backoff.count();
    EXPECT_EQ(store.error().message,
              fmt::format("order store postgresql://fleet:***@127.0.0.1:1/orders: "
                          "reconnect_backoff is {} ms; expected a positive number of "
                          "milliseconds, at most max_reconnect_backoff (2000 ms)",
                          backoff.count()));
  }
  PostgresOptions one;
  one.reconnect_backoff = Millis{1};
  auto store = open_postgres_store("postgresql://127.0.0.1:1/orders", one);
  ASSERT_FALSE(store.ok());
  EXPECT_THAT(store.error().message, HasSubstr("cannot connect")) << "1 ms is accepted";
}

TEST(PgOptions, AMaximumBackoffBelowTheFirstIsRefusedNamingBoth) {
  PostgresOptions options;
  options.reconnect_backoff = Millis{500};
  options.max_reconnect_backoff = Millis{200};
  auto store = open_postgres_store("postgresql://127.0.0.1:1/orders", options);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.error().message,
            "order store postgresql://127.0.0.1:1/orders: max_reconnect_backoff is 200 ms; "
            "expected at least reconnect_backoff (500 ms)");
}

TEST(PgUri, AnUnreachableServerIsAnErrorNamingTheUriWithoutItsPassword) {
  // Port 1 on loopback: nothing listens there, the connection is refused at once.
  auto store = open_postgres_store("postgresql://fleet:s3cret@127.0.0.1:1/orders");
  ASSERT_FALSE(store.ok());
  EXPECT_THAT(store.error().message,
              HasSubstr("order store postgresql://fleet:***@127.0.0.1:1/orders: cannot connect"));
  EXPECT_THAT(store.error().message, Not(HasSubstr("s3cret")));
  auto bad = open_postgres_store("/not/a/uri");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.error().message, HasSubstr("expected a postgresql:// or postgres:// URI"));
}

}  // namespace
}  // namespace fleetpick::store
