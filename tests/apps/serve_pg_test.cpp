// The real `fleetpick serve --db postgresql://...` process on the store tests'
// PostgreSQL cluster: an order submitted over HTTP is in the database, and a
// restarted server on the same database answers it (and its key's replay)
// from there; a server whose database sessions are terminated keeps taking
// and serving orders and logs the loss; a server that cannot connect exits
// non-zero naming the URI without its password.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <httplib.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <pqxx/pqxx>
#include <string>

#include "server/serve_process.h"
#include "store/pg_test_cluster.h"

namespace {

using fleetpick::server::testing::ServeProcess;
using fleetpick::store::testing::PgTestCluster;
using json = nlohmann::json;
namespace fs = std::filesystem;

const std::string kWms = "wms-token-0123456789abcdef";

class ServePg : public ::testing::Test {
 protected:
  void SetUp() override {
    state_ = fs::temp_directory_path() / ("fleetpick-serve-pg-" + std::to_string(::getpid()));
    fs::remove_all(state_);
    auto db = PgTestCluster::instance().create_database();
    ASSERT_TRUE(db.ok()) << db.error().message;
    uri_ = *db;
  }
  void TearDown() override {
    fs::remove_all(state_);
    if (!uri_.empty()) PgTestCluster::instance().drop_database(uri_);
  }
  fleetpick::Result<std::unique_ptr<ServeProcess>> serve(const std::string& db) {
    ServeProcess::Options options;
    options.env["FLEETPICK_TOKENS"] = "wms:wms:" + kWms;
    return ServeProcess::start(
        FLEETPICK_BIN,
        {"serve", "--port", "0", "--scenario",
         std::string(FLEETPICK_SOURCE_DIR) + "/scenarios/wms-orders.yaml", "--orders", "api",
         "--speed", "50", "--state-dir", state_.string(), "--db", db},
        options);
  }
  fs::path state_;
  std::string uri_;
};

TEST_F(ServePg, AnOrderSubmittedOverHttpSurvivesARestartOnTheSameDatabase) {
  const json body = {{"external_id", "PG-1"},
                     {"lines", json::array({{{"sku", "SKU000370"}, {"quantity", 1}}})}};
  const httplib::Headers headers = {{"Authorization", "Bearer " + kWms},
                                    {"Idempotency-Key", "pg-key-1"}};
  std::string location;
  {
    auto server = serve(uri_);
    ASSERT_TRUE(server.ok()) << server.error().message;
    httplib::Client c("127.0.0.1", (*server)->port());
    c.set_read_timeout(10, 0);
    auto created = c.Post("/v1/orders", headers, body.dump(), "application/json");
    ASSERT_TRUE(created);
    ASSERT_EQ(created->status, 201) << created->body;
    location = created->get_header_value("Location");
    ASSERT_FALSE(location.empty());
  }  // SIGTERM: a clean stop
  {
    // It is PostgreSQL that holds it, not a file in the state folder.
    pqxx::connection conn(uri_);
    pqxx::nontransaction tx(conn);
    EXPECT_EQ(
        tx.exec("SELECT count(*) FROM fleetpick.orders WHERE external_id = 'PG-1'")[0][0].as<int>(),
        1);
  }
  EXPECT_FALSE(fs::exists(state_ / "orders.db"));
  auto server = serve(uri_);
  ASSERT_TRUE(server.ok()) << server.error().message;
  httplib::Client c("127.0.0.1", (*server)->port());
  c.set_read_timeout(10, 0);
  auto got = c.Get(location, httplib::Headers{{"Authorization", "Bearer " + kWms}});
  ASSERT_TRUE(got);
  ASSERT_EQ(got->status, 200) << got->body;
  EXPECT_EQ(json::parse(got->body)["external_id"], "PG-1");
  auto again = c.Post("/v1/orders", headers, body.dump(), "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 200) << again->body;  // a replay: nothing created
}

TEST_F(ServePg, TerminatedDatabaseSessionsAreReplacedAndTheLossIsLogged) {
  auto server = serve(uri_);
  ASSERT_TRUE(server.ok()) << server.error().message;
  httplib::Client c("127.0.0.1", (*server)->port());
  c.set_read_timeout(10, 0);
  const auto post = [&](const std::string& id) {
    const json body = {{"external_id", id},
                       {"lines", json::array({{{"sku", "SKU000370"}, {"quantity", 1}}})}};
    return c.Post("/v1/orders",
                  {{"Authorization", "Bearer " + kWms}, {"Idempotency-Key", "key-" + id}},
                  body.dump(), "application/json");
  };
  auto first = post("PG-1");
  ASSERT_TRUE(first);
  ASSERT_EQ(first->status, 201) << first->body;
  const std::string location = first->get_header_value("Location");
  {
    // As an operator or a failover would: every session of the server.
    pqxx::connection conn(uri_);
    pqxx::nontransaction tx(conn);
    const auto ended = tx.exec(
        "SELECT count(*) FILTER (WHERE pg_terminate_backend(pid, 10000)) FROM pg_stat_activity "
        "WHERE datname = current_database() AND application_name LIKE 'fleetpick%'");
    ASSERT_GE(ended[0][0].as<int>(), 1);
  }
  auto second = post("PG-2");
  ASSERT_TRUE(second);
  EXPECT_EQ(second->status, 201) << second->body;
  auto got = c.Get(location, httplib::Headers{{"Authorization", "Bearer " + kWms}});
  ASSERT_TRUE(got);
  EXPECT_EQ(got->status, 200) << got->body;
  EXPECT_TRUE((*server)->wait_for_output("event=store_error", std::chrono::seconds(5)))
      << (*server)->stderr_text();
  EXPECT_THAT((*server)->stderr_text(),
              ::testing::HasSubstr("the connection to the database was lost"));
}

TEST_F(ServePg, AnUnreachableDatabaseIsAClearErrorWithoutThePassword) {
  auto server = serve("postgresql://fleet:s3cret@127.0.0.1:1/orders");
  ASSERT_FALSE(server.ok());
  const std::string& message = server.error().message;
  EXPECT_THAT(message, ::testing::HasSubstr("postgresql://fleet:***@127.0.0.1:1/orders"));
  EXPECT_THAT(message, ::testing::HasSubstr("cannot connect"));
  EXPECT_THAT(message, ::testing::Not(::testing::HasSubstr("s3cret")));
  EXPECT_THAT(message, ::testing::HasSubstr("it exited with status 1"));
}

}  // namespace
