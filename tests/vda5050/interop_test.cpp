// agv-sim against a third-party master: npm vda-5050-lib 1.4.0's
// MasterController (VDA 5050 2.0.0) drives one simulated vehicle through an
// order with a waitForTrigger and a skip (cancelOrder, then a new order);
// tests/vda5050/interop_master.mjs is that master.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <string>

#include "vda5050/broker.h"
#include "vda5050/child_process.h"

namespace fleetpick::vda5050 {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;

TEST(Interop, VdaLibMasterDrivesAgvSimOnVersion200) {
  auto broker = testing::TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  const auto starts = (*broker)->dir() / "starts.json";
  std::ofstream(starts) << R"([{"nodeId": "P1", "x": 1.0, "y": 2.0}])";
  const std::string port = std::to_string((*broker)->port());
  auto sim = ChildProcess::start(
      FLEETPICK_BIN, {"agv-sim",        "--broker", "127.0.0.1:" + port, "--robots", "1",
                      "--manufacturer", "acme",     "--protocol",        "2.0.0",    "--pickers",
                      "master",         "--start",  starts.string(),     "--speed",  "10",
                      "--velocity",     "1.5",      "--state-interval",  "0.5",      "--verbose"});
  ASSERT_TRUE(sim.ok());
  ASSERT_TRUE((*sim)->wait_for_output("agv-sim: 1 vehicles online", 20s)) << (*sim)->output();
  auto master = ChildProcess::start(
      NODE_BIN, {VALIDATE_DIR "/interop_master.mjs", port, "acme", "amr-001", "1", "2", "P1"});
  ASSERT_TRUE(master.ok());
  const int status = (*master)->wait_exit(90s);
  const std::string out = (*master)->output();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out << "\n--- agv-sim:\n"
                                                             << (*sim)->output();
  EXPECT_NE(out.find("interop: ok"), std::string::npos) << out;
  std::printf("%s", out.c_str());
}

}  // namespace
}  // namespace fleetpick::vda5050
