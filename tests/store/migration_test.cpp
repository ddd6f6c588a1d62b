// Opening a store: an empty or absent file is migrated to the latest schema, a
// version-1 database is upgraded keeping its orders, and a database that is too
// new, not a database, truncated, damaged (with quick_check_on_open), another
// program's, or already open is refused with an error naming the path.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "store/store_test_util.h"

namespace fleetpick::store {
namespace {

using ::testing::HasSubstr;
using testing::make_order;
using testing::make_submission;

class StoreOpen : public testing::StoreFolder {
 protected:
  // Runs SQL on the database file directly, as another program would.
  void raw_exec(const std::string& sql) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(db_path().c_str(), &db), SQLITE_OK);
    char* message = nullptr;
    const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &message);
    const std::string text = message != nullptr ? message : "";
    sqlite3_free(message);
    sqlite3_close(db);
    ASSERT_EQ(rc, SQLITE_OK) << text;
  }
  int64_t raw_int(const std::string& sql) {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(db_path().c_str(), &db), SQLITE_OK);
    sqlite3_stmt* stmt = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr), SQLITE_OK)
        << sqlite3_errmsg(db);
    int64_t value = -1;
    if (sqlite3_step(stmt) == SQLITE_ROW) value = sqlite3_column_int64(stmt, 0);
    sqlite3_finalize(stmt);
    sqlite3_close(db);
    return value;
  }
  std::string raw_text(const std::string& sql) {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(db_path().c_str(), &db), SQLITE_OK);
    sqlite3_stmt* stmt = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt, nullptr), SQLITE_OK)
        << sqlite3_errmsg(db);
    std::string value;
    if (sqlite3_step(stmt) == SQLITE_ROW) {
      value = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0));
    }
    sqlite3_finalize(stmt);
    sqlite3_close(db);
    return value;
  }
  // SQLite's plan for `sql`: the detail column of each step, one a line.
  std::string raw_plan(const std::string& sql) {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(db_path().c_str(), &db), SQLITE_OK);
    sqlite3_stmt* stmt = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, ("EXPLAIN QUERY PLAN " + sql).c_str(), -1, &stmt, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db);
    std::string plan;
    while (sqlite3_step(stmt) == SQLITE_ROW)
      plan += std::string(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 3))) + "\n";
    sqlite3_finalize(stmt);
    sqlite3_close(db);
    return plan;
  }
  std::string open_error(SqliteOptions options = {}) {
    auto store = open_sqlite_store(db_path(), std::move(options));
    EXPECT_FALSE(store.ok());
    return store.ok() ? std::string() : store.error().message;
  }
};

TEST_F(StoreOpen, AnAbsentOrEmptyFileIsMigratedToTheLatestSchema) {
  const int latest = sqlite_schema_version();
  ASSERT_GE(latest, 2);
  EXPECT_EQ(sqlite_migrations().size(), static_cast<size_t>(latest));
  for (bool create_empty_file : {false, true}) {
    std::filesystem::remove(db_path());
    if (create_empty_file) std::ofstream(db_path()).close();
    {
      auto store = open_store();
      ASSERT_TRUE(store);
      ASSERT_TRUE(store->submit(make_submission("k", {make_order("A")})).ok());
    }
    EXPECT_EQ(raw_int("PRAGMA user_version"), latest);
    EXPECT_EQ(raw_int("PRAGMA application_id"), kSqliteApplicationId);
    EXPECT_EQ(raw_text("PRAGMA journal_mode"), "wal");  // WAL is persistent
    EXPECT_EQ(raw_int("SELECT count(*) FROM orders"), 1);
    EXPECT_EQ(raw_int("SELECT count(*) FROM sqlite_schema WHERE name = 'audit_log'"), 1);
    EXPECT_EQ(raw_int("SELECT count(*) FROM sqlite_schema WHERE name = 'orders_by_state'"), 1);
  }
}

TEST_F(StoreOpen, AVersionOneDatabaseIsUpgradedKeepingItsOrders) {
  const SqliteMigration& v1 = sqlite_migrations().front();
  ASSERT_EQ(v1.version, 1);
  raw_exec(std::string("BEGIN;") + v1.sql +
           "PRAGMA application_id = " + std::to_string(kSqliteApplicationId) +
           "; PRAGMA user_version = 1;"
           "INSERT INTO submissions VALUES (1, 'old-key', 'f', 1000, 0, 1);"
           "INSERT INTO orders(id, external_id, submission_id, priority, received_at, state, "
           "updated_at) VALUES (0, 'OLD-1', 1, 2, 1000, 'queued', 1000);"
           "INSERT INTO order_lines(order_id, line_no, sku, quantity, function) "
           "VALUES (0, 0, 'SKU-9', 4, 'pick');"
           "COMMIT;");
  ASSERT_EQ(raw_int("SELECT count(*) FROM sqlite_schema WHERE name = 'audit_log'"), 0);

  auto store = open_store();
  ASSERT_TRUE(store);
  auto unfinished = store->load_unfinished();
  ASSERT_TRUE(unfinished.ok()) << unfinished.error().message;
  ASSERT_EQ(unfinished->size(), 1u);
  EXPECT_EQ((*unfinished)[0].external_id, "OLD-1");
  EXPECT_EQ((*unfinished)[0].idempotency_key, "old-key");
  ASSERT_EQ((*unfinished)[0].lines.size(), 1u);
  EXPECT_EQ((*unfinished)[0].lines[0].line.quantity, 4);
  // What version 2 added works, and ids continue after the old ones.
  ASSERT_TRUE(store->record(AuditEntry{Millis{1}, "admin", "upgrade", "", ""}));
  auto r = store->submit(make_submission("new-key", {make_order("NEW-1")}));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->orders[0].id, OrderId{1});
  // Listing needs version 4's index (its statements name it).
  OrderListQuery queued;
  queued.states = {OrderState::kQueued};
  auto listed = store->list_orders(queued);
  ASSERT_TRUE(listed.ok()) << listed.error().message;
  ASSERT_EQ(listed->size(), 2u);
  EXPECT_EQ((*listed)[0].external_id, "OLD-1");
  // Version 5 numbered the old order (id + 1) and the triggers number every
  // write since: the new order, then the old one's assignment.
  EXPECT_EQ((*listed)[0].revision, 1);
  EXPECT_EQ((*listed)[1].revision, 2);
  ASSERT_TRUE(store->record(OrderAssigned{OrderId{0}, RobotId{3}, Millis{2}}));
  OrderListQuery feed;
  feed.changed_after = 1;
  auto changed = store->list_orders(feed);
  ASSERT_TRUE(changed.ok()) << changed.error().message;
  ASSERT_EQ(changed->size(), 2u);
  EXPECT_EQ((*changed)[0].external_id, "NEW-1");
  EXPECT_EQ((*changed)[1].external_id, "OLD-1");
  EXPECT_EQ((*changed)[1].revision, 3);
  store->close();
  EXPECT_EQ(raw_int("PRAGMA user_version"), sqlite_schema_version());
}

// Version 6: a cancelled order keeps its robot only while units of it are
// aboard. Of the orders an older version cancelled with a robot, the one
// with a unit picked, no unload in the audit log and no order packed by its
// robot since keeps it (a restart has it unloaded); one with nothing
// picked, one the log says was unloaded, and one whose robot packed an
// order after the cancel (emptying its totes) lose it.
TEST_F(StoreOpen, AVersionFiveDatabaseKeepsTheRobotOnlyOfCancelledUnitsStillAboard) {
  std::string v5 = "BEGIN;";
  for (const SqliteMigration& m : sqlite_migrations())
    if (m.version <= 5) v5 += m.sql;
  ASSERT_EQ(sqlite_migrations().at(4).version, 5);
  v5 += "PRAGMA application_id = " + std::to_string(kSqliteApplicationId) +
        "; PRAGMA user_version = 5;"
        "INSERT INTO submissions VALUES (1, 'old-key', 'f', 1000, 0, 7);";
  // 0 aboard (its robot packed order 4 before the cancel, and order 6, with
  // nothing picked, after it: a restart's packing, no tour); 1 nothing
  // picked; 2 unloaded (the audit log says so); 3 its robot packed order 5
  // after the cancel.
  struct Row {
    const char* state;
    int robot, finished_at, picked;
    const char* line_state;
  };
  const Row rows[] = {{"cancelled", 4, 2000, 1, "open"}, {"cancelled", 5, 2000, 0, "open"},
                      {"cancelled", 6, 2000, 1, "open"}, {"cancelled", 7, 2000, 1, "open"},
                      {"packed", 4, 1500, 2, "picked"},  {"packed", 7, 2500, 2, "picked"},
                      {"packed", 4, 3000, 0, "short"}};
  for (int id = 0; id < 7; ++id) {
    const Row& r = rows[id];
    v5 += fmt::format(
        "INSERT INTO orders(id, external_id, submission_id, priority, received_at, state, robot, "
        "finished_at, updated_at, revision) VALUES ({0}, 'OLD-{0}', 1, 0, 1000, '{1}', {2}, {3}, "
        "{3}, {4});"
        "INSERT INTO order_lines(order_id, line_no, sku, quantity, function, picked_quantity, "
        "state) VALUES ({0}, 0, 'SKU-9', 2, 'pick', {5}, '{6}');",
        id, r.state, r.robot, r.finished_at, id + 1, r.picked, r.line_state);
  }
  v5 +=
      "INSERT INTO audit_log(at, actor, action, target, detail) VALUES (2500, 'site', "
      "'unload_cancelled', 'OLD-2', '');"
      "COMMIT;";
  raw_exec(v5);

  auto store = open_store();
  ASSERT_TRUE(store);
  EXPECT_EQ(raw_int("PRAGMA user_version"), sqlite_schema_version());
  auto loaded = store->load_unfinished();
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  ASSERT_EQ(loaded->size(), 1u);
  EXPECT_EQ((*loaded)[0].external_id, "OLD-0");
  EXPECT_EQ((*loaded)[0].robot, RobotId{4});
  for (uint32_t id : {1u, 2u, 3u}) {
    auto gone = store->get(OrderId{id});
    ASSERT_TRUE(gone.ok());
    EXPECT_FALSE(gone->robot.has_value()) << "order " << id;
    EXPECT_EQ(gone->revision, id + 1) << "the migration renumbers nothing";
  }
  // The index of the log by action serves the newest entry of one.
  auto last = store->last_audit("unload_cancelled");
  ASSERT_TRUE(last.ok());
  ASSERT_TRUE(last->has_value());
  EXPECT_EQ((*last)->entry.target, "OLD-2");
  store->close();
  EXPECT_THAT(raw_plan("SELECT seq FROM audit_log WHERE action = 'x' ORDER BY seq DESC LIMIT 1"),
              HasSubstr("audit_by_action"));
}

TEST_F(StoreOpen, ADatabaseNewerThanThisBuildIsRefusedNamingBothVersions) {
  { auto store = open_store(); }
  const int too_new = sqlite_schema_version() + 1;
  raw_exec(fmt::format("PRAGMA user_version = {}", too_new));
  const std::string error = open_error();
  EXPECT_THAT(error, HasSubstr(db_path()));
  EXPECT_THAT(error, HasSubstr(fmt::format("schema version {} is newer", too_new)));
  EXPECT_THAT(error, HasSubstr(fmt::format("up to {}", sqlite_schema_version())));
  EXPECT_EQ(raw_int("PRAGMA user_version"), too_new);  // left alone
}

TEST_F(StoreOpen, AFileThatIsNotADatabaseIsRefused) {
  std::ofstream(db_path()) << "order_id,sku\nA,SKU-1\n" << std::string(4096, 'x');
  const std::string error = open_error();
  EXPECT_THAT(error, HasSubstr(db_path()));
  EXPECT_THAT(error, HasSubstr("not an SQLite database"));
}

// A store of 1000 orders, closed cleanly (no WAL left).
void fill_and_close(const std::string& path) {
  auto store = open_sqlite_store(path);
  ASSERT_TRUE(store.ok()) << store.error().message;
  std::vector<NewOrder> batch;
  batch.reserve(1000);
  for (int i = 0; i < 1000; ++i) batch.push_back(make_order(fmt::format("T{}", i), 3));
  ASSERT_TRUE((*store)->submit(make_submission("k", batch)).ok());
  (*store)->close();
  ASSERT_FALSE(std::filesystem::exists(path + "-wal"));  // checkpointed on close
}

TEST_F(StoreOpen, ATruncatedDatabaseIsRefused) {
  fill_and_close(db_path());
  const auto size = std::filesystem::file_size(db_path());
  ASSERT_GT(size, 64u * 1024);
  // Cut at a page boundary (only the header's page count tells), inside a
  // page, to the first page, and inside the header.
  for (auto keep : {size / 2 / 4096 * 4096, size / 2 + 100, uintmax_t{4096}, uintmax_t{60}}) {
    std::filesystem::resize_file(db_path(), keep);
    const std::string error = open_error();
    EXPECT_THAT(error, HasSubstr(db_path())) << keep;
    EXPECT_THAT(error, HasSubstr(fmt::format("truncated: {} bytes", keep))) << error;
  }
}

TEST_F(StoreOpen, QuickCheckOnOpenFindsADamagedPage) {
  fill_and_close(db_path());
  const auto size = std::filesystem::file_size(db_path());
  {
    std::fstream f(db_path(), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size / 2 / 4096 * 4096));  // a b-tree page's header
    const std::string garbage(64, '\xee');
    f.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
  }
  SqliteOptions checked;
  checked.quick_check_on_open = true;
  const std::string error = open_error(checked);
  EXPECT_THAT(error, HasSubstr(db_path()));
  EXPECT_THAT(error, HasSubstr("corrupt"));
}

TEST_F(StoreOpen, AnotherProgramsDatabaseIsRefused) {
  raw_exec("CREATE TABLE inventory (sku TEXT PRIMARY KEY, qty INTEGER)");
  const std::string error = open_error();
  EXPECT_THAT(error, HasSubstr(db_path()));
  EXPECT_THAT(error, HasSubstr("not a fleetpick order store"));
  EXPECT_EQ(raw_int("SELECT count(*) FROM sqlite_schema WHERE type = 'table'"), 1);  // untouched
}

TEST_F(StoreOpen, AStoreThatIsAlreadyOpenIsRefused) {
  auto first = open_store();
  ASSERT_TRUE(first);
  const std::string error = open_error();
  EXPECT_THAT(error, HasSubstr(db_path()));
  EXPECT_THAT(error, HasSubstr("in use"));
  first->close();
  EXPECT_TRUE(open_store());
}

TEST_F(StoreOpen, AMissingFolderIsNamed) {
  const std::string path = (dir_ / "no-such-folder" / "orders.db").string();
  auto store = open_sqlite_store(path);
  ASSERT_FALSE(store.ok());
  EXPECT_THAT(store.error().message, HasSubstr(path));
}

}  // namespace
}  // namespace fleetpick::store
