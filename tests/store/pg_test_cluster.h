// The PostgreSQL server of the store tests and a fresh database per test.
//
// Contract:
// - Under ctest, the fixture test store_pg_cluster_start has started one
//   cluster for the whole run (tests/store/pg_cluster.sh) and
//   FLEETPICK_TEST_PG_DIR names its folder; run by hand, the first test that
//   needs PostgreSQL starts a cluster of its own in a temp folder with the same
//   script, and the process stops it at exit (a gtest Environment, so also
//   after failed tests).
// - A cluster that cannot be started is a test failure with the script's
//   message, never a skip.
// - Under ctest, a test that does not require the store_pg fixture runs with
//   FLEETPICK_TEST_NO_PG set (tests/store/CMakeLists.txt): asking for
//   PostgreSQL there is a failure naming the filter the test must match, so
//   that a new PostgreSQL test cannot run without the fixture unnoticed.
// - create_database() makes an empty database (CREATE DATABASE ... TEMPLATE
//   template0) and returns its URI; drop_database() removes it, ending its
//   sessions.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <pqxx/pqxx>
#include <string>

#include "fleetpick/core/result.h"

namespace fleetpick::store::testing {

// Why this test may not use PostgreSQL, if it may not.
inline std::optional<std::string> postgres_forbidden() {
  const char* no_pg = std::getenv("FLEETPICK_TEST_NO_PG");
  if (!no_pg || !*no_pg) return std::nullopt;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return fmt::format(
      "{}.{} uses PostgreSQL but ctest runs it without the store_pg fixture "
      "(FLEETPICK_TEST_NO_PG is set): give it a name that FLEETPICK_PG_TESTS in "
      "tests/store/CMakeLists.txt matches (parametrised .../Postgres, or suite PgStoreOutage)",
      info ? info->test_suite_name() : "?", info ? info->name() : "?");
}

class PgTestCluster {
 public:
  static PgTestCluster& instance() {
    static PgTestCluster cluster;
    return cluster;
  }

  // "postgresql://postgres@127.0.0.1:PORT", or why there is none.
  Result<std::string> server_uri() {
    if (auto forbidden = postgres_forbidden()) return Error{*forbidden};
    std::lock_guard lock(mu_);
    if (!uri_ && !error_) start();
    if (error_) return Error{*error_};
    return *uri_;
  }

  Result<std::string> create_database() {
    auto server = server_uri();
    if (!server) return server.error();
    const std::string name =
        fmt::format("t_{}_{}", ::getpid(), counter_.fetch_add(1, std::memory_order_relaxed));
    try {
      pqxx::connection c(*server + "/postgres");
      pqxx::nontransaction tx(c);
      tx.exec("CREATE DATABASE " + name + " TEMPLATE template0");
    } catch (const std::exception& e) {
      return Error{fmt::format("creating test database {} on {}: {}", name, *server, e.what())};
    }
    return *server + "/" + name;
  }

  void drop_database(const std::string& uri) {
    auto server = server_uri();
    if (!server || uri.rfind(*server + "/", 0) != 0) return;
    try {
      pqxx::connection c(*server + "/postgres");
      pqxx::nontransaction tx(c);
      tx.exec("DROP DATABASE IF EXISTS " + uri.substr(server->size() + 1) + " WITH (FORCE)");
    } catch (const std::exception& e) {
      ADD_FAILURE() << "dropping " << uri << ": " << e.what();
    }
  }

  // Stops a cluster this process started (not the ctest fixture's).
  void stop_own() {
    std::lock_guard lock(mu_);
    if (own_dir_.empty()) return;
    run_script("stop", own_dir_);
    own_dir_.clear();
    uri_.reset();
  }

  // Runs `pg_cluster.sh cmd dir`; empty on success, else its output. For the
  // tests that restart a server of their own (PrivatePgCluster).
  static std::string run_script(const std::string& cmd, const std::string& dir) {
    const std::string log = dir + ".log";
    const std::string line =
        fmt::format("'{}' {} '{}' >'{}' 2>&1", FLEETPICK_PG_CLUSTER_SCRIPT, cmd, dir, log);
    const int rc = std::system(line.c_str());
    std::ifstream in(log);
    std::string output((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::filesystem::remove(log);
    if (rc != 0) return output.empty() ? fmt::format("exit status {}", rc) : output;
    return {};
  }

 private:
  void start() {
    std::string dir;
    if (const char* fixture = std::getenv("FLEETPICK_TEST_PG_DIR"); fixture && *fixture) {
      dir = fixture;
    } else {
      dir =
          (std::filesystem::temp_directory_path() / fmt::format("fleetpick-pg-test-{}", ::getpid()))
              .string();
      if (auto failure = run_script("start", dir); !failure.empty()) {
        error_ = fmt::format(
            "cannot start the PostgreSQL test cluster in {} (tests/store/pg_cluster.sh; "
            "scripts/setup installs postgresql): {}",
            dir, failure);
        return;
      }
      own_dir_ = dir;
    }
    std::ifstream port_file(dir + "/port");
    int port = 0;
    if (!(port_file >> port) || port <= 0) {
      error_ = fmt::format(
          "no PostgreSQL test cluster: {}/port is missing (did the ctest fixture "
          "store_pg_cluster_start fail? see its output)",
          dir);
      return;
    }
    uri_ = fmt::format("postgresql://postgres@127.0.0.1:{}", port);
  }

  std::mutex mu_;
  std::optional<std::string> uri_;
  std::optional<std::string> error_;
  std::string own_dir_;
  std::atomic<int> counter_{0};
};

// A cluster of one test's own, for what would disturb the shared one's other
// users (restarting or stopping the server); removed when it goes.
class PrivatePgCluster {
 public:
  PrivatePgCluster()
      : dir_((std::filesystem::temp_directory_path() /
              fmt::format("fleetpick-pg-own-{}-{}", ::getpid(), counter()++))
                 .string()) {}
  ~PrivatePgCluster() { PgTestCluster::run_script("stop", dir_); }
  PrivatePgCluster(const PrivatePgCluster&) = delete;
  PrivatePgCluster& operator=(const PrivatePgCluster&) = delete;

  // Starts it and creates database `db`; its URI, or why not.
  Result<std::string> start(const std::string& db) {
    if (auto forbidden = postgres_forbidden()) return Error{*forbidden};
    if (auto failure = PgTestCluster::run_script("start", dir_); !failure.empty()) {
      return Error{fmt::format("starting a PostgreSQL cluster in {}: {}", dir_, failure)};
    }
    std::ifstream port_file(dir_ + "/port");
    int port = 0;
    if (!(port_file >> port)) return Error{fmt::format("{}/port is missing", dir_)};
    const std::string server = fmt::format("postgresql://postgres@127.0.0.1:{}", port);
    try {
      pqxx::connection c(server + "/postgres");
      pqxx::nontransaction tx(c);
      tx.exec("CREATE DATABASE " + db);
    } catch (const std::exception& e) {
      return Error{fmt::format("creating database {} on {}: {}", db, server, e.what())};
    }
    return server + "/" + db;
  }
  // restart, halt or resume (pg_cluster.sh); empty on success, else why not.
  std::string run(const std::string& cmd) { return PgTestCluster::run_script(cmd, dir_); }

 private:
  static std::atomic<int>& counter() {
    static std::atomic<int> n{0};
    return n;
  }
  std::string dir_;
};

// Stops the process's own cluster after the last test, failed or not.
class PgTestClusterEnvironment : public ::testing::Environment {
 public:
  void TearDown() override { PgTestCluster::instance().stop_own(); }
};
inline ::testing::Environment* const kPgTestClusterEnvironment =
    ::testing::AddGlobalTestEnvironment(new PgTestClusterEnvironment);

}  // namespace fleetpick::store::testing
