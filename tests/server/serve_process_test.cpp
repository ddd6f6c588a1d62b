// The real-process harness (serve_process.h) against a stand-in server
// binary (fake_serve): ready line, HTTP over loopback to the child, clean
// SIGTERM stop, SIGKILL, and the failures it must report within its
// deadline instead of hanging.
#include "serve_process.h"

#include <gtest/gtest.h>
#include <httplib.h>

namespace fleetpick::server::testing {
namespace {

TEST(ListeningPort, NeedsTheWholeLine) {
  EXPECT_EQ(listening_port("fleetpick: listening on http://127.0.0.1:8080\n"), 8080);
  EXPECT_EQ(listening_port("x\nlistening on http://127.0.0.1:41235\r\nmore"), 41235);
  // A line still being written is not ready yet: the port may be cut short.
  EXPECT_EQ(listening_port("listening on http://127.0.0.1:412"), std::nullopt);
  EXPECT_EQ(listening_port("listening on http://127.0.0.1:\n"), std::nullopt);
  EXPECT_EQ(listening_port("listening on http://127.0.0.1:80x\n"), std::nullopt);
  EXPECT_EQ(listening_port("listening on http://0.0.0.0:8080\n"), std::nullopt);
  EXPECT_EQ(listening_port(""), std::nullopt);
}

TEST(ServeProcess, StartsServesAndStopsCleanly) {
  ServeProcess::Options options;
  options.env["FLEETPICK_TOKENS"] = "viewer:harness-viewer-token-1";
  auto server = ServeProcess::start(FAKE_SERVE_BIN, {}, options);
  ASSERT_TRUE(server.ok()) << server.error().message;
  ServeProcess& p = *server.value();
  EXPECT_GT(p.port(), 0);

  httplib::Client c("127.0.0.1", p.port());
  c.set_connection_timeout(std::chrono::seconds(5));
  const auto health = c.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  const auto site = c.Get("/v1/site", {{"Authorization", "Bearer harness-viewer-token-1"}});
  ASSERT_TRUE(site);
  EXPECT_EQ(site->status, 200) << site->body;
  EXPECT_EQ(c.Get("/v1/site")->status, 401);
  // The child logged the request (stderr), by role and name only.
  EXPECT_TRUE(p.wait_for_output("route=/v1/site status=200", std::chrono::seconds(10)))
      << p.stderr_text();
  EXPECT_EQ(p.stderr_text().find("harness-viewer-token-1"), std::string::npos);

  const int status = p.signal_and_wait(SIGTERM, std::chrono::seconds(10));
  ASSERT_NE(status, -1) << "no exit within 10 s of SIGTERM";
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << ServeProcess::describe_status(status);
}

TEST(ServeProcess, KillIsImmediate) {
  auto server = ServeProcess::start(FAKE_SERVE_BIN, {});
  ASSERT_TRUE(server.ok()) << server.error().message;
  const int status = server.value()->kill();
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
}

TEST(ServeProcess, NoReadyLineFailsAtTheDeadline) {
  ServeProcess::Options options;
  options.ready_timeout = std::chrono::milliseconds(300);
  const auto start = std::chrono::steady_clock::now();
  auto server = ServeProcess::start(FAKE_SERVE_BIN, {"--silent"}, options);
  const auto took = std::chrono::steady_clock::now() - start;
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.error().message.find("no line within 300 ms"), std::string::npos)
      << server.error().message;
  // Waited for the deadline, then stopped the child (SIGTERM is enough).
  EXPECT_GE(took, std::chrono::milliseconds(300));
  EXPECT_LT(took, std::chrono::seconds(10));
}

TEST(ServeProcess, AnEarlyExitIsReportedWithItsStderr) {
  auto server = ServeProcess::start(FAKE_SERVE_BIN, {"--exit-early", "3"});
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.error().message.find("exited with status 3"), std::string::npos)
      << server.error().message;
  EXPECT_NE(server.error().message.find("exiting early as asked"), std::string::npos);
}

TEST(ServeProcess, AMissingBinaryIsReported) {
  auto server = ServeProcess::start("/nonexistent/fleetpick", {});
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.error().message.find("exited with status 127"), std::string::npos)
      << server.error().message;
}

}  // namespace
}  // namespace fleetpick::server::testing
