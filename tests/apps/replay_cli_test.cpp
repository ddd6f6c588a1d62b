// `fleetpick replay` (the real binary) against a stand-in server on a free
// loopback port that answers GET /v1/site with a site clock and counts the
// POST /v1/orders it gets: a refused token stops it at the first answer, a
// server that is not there is named with its URL, and SIGINT ends it with
// the summary of what it submitted.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>

#include "cli_runner.h"
#include "process.h"

namespace fleetpick {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// Answers the site clock (site time 0, speed 1, started 2026-01-01) and
// gives every order submission `post_status`.
class StandInServer {
 public:
  explicit StandInServer(int post_status) {
    server_.Get("/v1/site", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(
          R"({"now":"2026-01-01T00:00:00.000Z","started_at":"2026-01-01T00:00:00.000Z","speed":1})",
          "application/json");
    });
    server_.Post(
        "/v1/orders", [this, post_status](const httplib::Request&, httplib::Response& res) {
          {
            std::lock_guard lock(mu_);
            ++posts_;
          }
          posted_.notify_all();
          res.status = post_status;
          res.set_content(post_status == 201 ? R"({"id":1,"created":true})"
                                             : R"({"error":"forbidden","message":"role viewer"})",
                          "application/json");
        });
    // bind_to_any_port listens already: connections wait in the backlog
    // until the thread accepts them, so nothing needs to wait here.
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
  }
  ~StandInServer() {
    server_.stop();
    thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  int posts() {
    std::lock_guard lock(mu_);
    return posts_;
  }
  // Waits until `n` orders were posted, or 30 s passed; the count seen.
  int wait_for_posts(int n) {
    std::unique_lock lock(mu_);
    posted_.wait_for(lock, std::chrono::seconds(30), [&] { return posts_ >= n; });
    return posts_;
  }

 private:
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
  std::mutex mu_;
  std::condition_variable posted_;
  int posts_ = 0;
};

class ReplayCli : public clitest::CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    scenario_ = write("small.yaml",
                      "shift: 1h\nlayout:\n  generate:\n    aisles: 4\n    bays_per_side: 10\n");
  }
  // `n` orders: the first released at once, the others `gap_s` apart.
  std::string orders(int n, int gap_s) const {
    std::string csv = "order_id,release_s,sku,quantity\n";
    for (int i = 0; i < n; ++i)
      csv += "O" + std::to_string(i) + "," + std::to_string(i * gap_s) + ",SKU000001,1\n";
    return write("orders.csv", csv);
  }
  std::string args(const std::string& url, const std::string& orders_csv) const {
    return "replay --url " + url + " --token some-token --orders " + orders_csv + " --scenario " +
           scenario_;
  }
  std::string scenario_;
};

TEST_F(ReplayCli, ARefusedTokenStopsAtTheFirstAnswer) {
  for (int status : {403, 401}) {
    SCOPED_TRACE(status);
    StandInServer server(status);
    const clitest::CliRun r = run(args(server.url(), orders(5, 0)));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_EQ(server.posts(), 1) << "it went on after the first " << status;
    EXPECT_THAT(r.err, HasSubstr("error: POST " + server.url() + "/v1/orders (order 'O0'): HTTP " +
                                 std::to_string(status)));
    EXPECT_THAT(r.err, HasSubstr(status == 403 ? "the token's role may not submit orders: give a "
                                                 "wms or admin token"
                                               : "the server does not accept the token"));
    EXPECT_THAT(r.err, Not(HasSubstr("order 'O1'")));
    EXPECT_THAT(r.out, HasSubstr("replay: stopped after 1 of 5 orders: 0 created"));
  }
}

TEST_F(ReplayCli, NoServerIsConnectionRefusedNamingTheUrl) {
  // A port nothing listens on: bound by us, then closed.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  socklen_t len = sizeof addr;
  ASSERT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  ::close(fd);
  const std::string url = "http://127.0.0.1:" + std::to_string(ntohs(addr.sin_port));
  const clitest::CliRun r = run(args(url, orders(1, 0)));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("error: GET " + url + "/v1/site: connection refused"));
}

TEST_F(ReplayCli, SigintEndsItWithTheSummarySoFar) {
  StandInServer server(201);
  // The second order is due an hour later: the replay waits for it.
  const std::string csv = orders(2, 3600);
  const std::string bin = FLEETPICK_BIN;
  const pid_t pid = clitest::spawn({bin, "replay", "--url", server.url(), "--token", "t",
                                    "--orders", csv, "--scenario", scenario_},
                                   path("out.txt"), path("err.txt"));
  ASSERT_GT(pid, 0);
  ASSERT_EQ(server.wait_for_posts(1), 1);
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  const int status = clitest::wait_for(pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_THAT(clitest::slurp(dir_ / "out.txt"),
              HasSubstr("replay: interrupted after 1 of 2 orders: 1 created, 0 already present, "
                        "0 refused"));
  EXPECT_EQ(server.posts(), 1);
}

// A malformed flag is a usage error (exit 2), found before any file is read
// or any request sent.
TEST_F(ReplayCli, BadFlagsAreUsageErrors) {
  StandInServer server(201);
  clitest::CliRun r = run(args(server.url(), path("missing.csv")) + " --lead soon");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("error: --lead: expected a duration like 0s or 60s, got 'soon'"));
  ::unsetenv("FLEETPICK_TOKEN");  // the fallback for --token
  r = run("replay --url " + server.url() + " --token '' --orders " + orders(1, 0));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("error: --token: expected a wms token"));
  EXPECT_EQ(server.posts(), 0);
}

}  // namespace
}  // namespace fleetpick
