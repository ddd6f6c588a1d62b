// Helpers for the orders tests: a warehouse that holds only a slotting
// table (all the order stream and the CSV reader look at), and temp files.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "fleetpick/warehouse/model.h"

namespace fleetpick::orderstest {

// SKUs with the given popularity weights, one bin each.
inline Warehouse warehouse_with_skus(const std::vector<std::pair<std::string, double>>& skus) {
  Warehouse w;
  w.name = "orders-test";
  int bin = 0;
  for (const auto& [sku, weight] : skus) {
    // append, not "B" + to_string(): GCC 12 -O3 warns (-Wrestrict) on that.
    std::string code = "B";
    code.append(std::to_string(++bin));
    EXPECT_TRUE(w.slotting.add(SlotEntry{sku, code, 10}).ok());
    EXPECT_TRUE(w.slotting.set_popularity(sku, weight).ok());
  }
  return w;
}

// A file in a fresh per-test temp folder, removed with the fixture.
class TempFiles {
 public:
  TempFiles() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           (std::string("fleetpick-orders-") + info->test_suite_name() + "-" + info->name() + "-" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~TempFiles() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  TempFiles(const TempFiles&) = delete;
  TempFiles& operator=(const TempFiles&) = delete;

  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write(const std::string& name, const std::string& content) const {
    const auto p = dir_ / name;
    std::ofstream(p, std::ios::binary) << content;
    return p.string();
  }

 private:
  std::filesystem::path dir_;
};

}  // namespace fleetpick::orderstest
