// Shared by the store tests: a fresh folder per test and small order builders.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "fleetpick/store/order_store.h"
#include "fleetpick/store/sqlite_store.h"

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
