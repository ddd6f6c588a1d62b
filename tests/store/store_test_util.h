// Shared by the store tests: a fresh folder per test (SQLite), a fresh
// database per test (PostgreSQL, on the test cluster of pg_test_cluster.h), a
// fixture that runs a test on either store, and small order builders.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "fleetpick/store/order_store.h"
#include "fleetpick/store/pg_store.h"
#include "fleetpick/store/sqlite_store.h"
#include "store/pg_test_cluster.h"

namespace fleetpick::store::testing {

class StoreFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           (std::string("fleetpick-store-") + info->test_suite_name() + "-" + info->name() + "-" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::string db_path() const { return (dir_ / "orders.db").string(); }

  std::unique_ptr<OrderStore> open_store(SqliteOptions options = {}) {
    auto store = open_sqlite_store(db_path(), std::move(options));
    EXPECT_TRUE(store.ok()) << store.error().message;
    if (!store.ok()) return nullptr;
    return std::move(*store);
  }

  std::filesystem::path dir_;
};

enum class Backend { kSqlite, kPostgres };
inline void PrintTo(Backend b, std::ostream* os) {
  *os << (b == Backend::kSqlite ? "SQLite" : "PostgreSQL");
}
inline std::string backend_name(const ::testing::TestParamInfo<Backend>& info) {
  return info.param == Backend::kSqlite ? "Sqlite" : "Postgres";
}

// A contract test on the store GetParam() names: INSTANTIATE_TEST_SUITE_P with
// ::testing::Values(Backend::kSqlite, Backend::kPostgres).
class StoreFixture : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "-" + info->name();
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    dir_ = std::filesystem::temp_directory_path() /
           ("fleetpick-store-" + name + "-" + std::to_string(::getpid()));
    fresh_location();
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
    if (!uri_.empty()) PgTestCluster::instance().drop_database(uri_);
  }

  // An empty store location: a new folder, or a new database.
  void fresh_location() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
    std::filesystem::create_directories(dir_);
    if (GetParam() != Backend::kPostgres) return;
    if (!uri_.empty()) PgTestCluster::instance().drop_database(uri_);
    uri_.clear();
    auto db = PgTestCluster::instance().create_database();
    ASSERT_TRUE(db.ok()) << db.error().message;
    uri_ = *db;
  }

  std::unique_ptr<OrderStore> open_store(const StoreOptions& options = {}) {
    Result<std::unique_ptr<OrderStore>> store = Error{"no store location"};
    if (GetParam() == Backend::kSqlite) {
      SqliteOptions o;
      static_cast<StoreOptions&>(o) = options;
      store = open_sqlite_store((dir_ / "orders.db").string(), std::move(o));
    } else if (!uri_.empty()) {
      PostgresOptions o;
      static_cast<StoreOptions&>(o) = options;
      store = open_postgres_store(uri_, std::move(o));
    }
    EXPECT_TRUE(store.ok()) << store.error().message;
    if (!store.ok()) return nullptr;
    return std::move(*store);
  }

  std::filesystem::path dir_;
  std::string uri_;  // PostgreSQL: the test's database
};

inline NewOrder make_order(const std::string& external_id, int lines = 3, int priority = 0) {
  NewOrder o;
  o.external_id = external_id;
  o.priority = priority;
  for (int i = 0; i < lines; ++i) {
    o.lines.push_back(
        OrderLine{fmt::format("SKU-{}-{}", external_id, i), 1 + i, LineFunction::kPick});
  }
  return o;
}

inline Submission make_submission(const std::string& key, std::vector<NewOrder> orders,
                                  Millis received_at = Millis{1'700'000'000'000}) {
  return Submission{key, received_at, std::move(orders)};
}

}  // namespace fleetpick::store::testing
