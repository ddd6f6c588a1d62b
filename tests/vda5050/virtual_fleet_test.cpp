// The independent vehicle fleet (tests/vda5050/virtual_agv_fleet.mjs: npm
// vda-5050-lib 1.4.0 VirtualAgvAdapter vehicles with our waitForTrigger and
// fleetpick.trigger added) driven by that library's own MasterController
// (tests/vda5050/interop_master.mjs, VDA 5050 2.0.0): an order with a
// waitForTrigger pick that the master triggers, then a skip (cancelOrder
// fails the running wait) followed by a new order from the vehicle's node.
// The fleet then stops cleanly on SIGTERM. This is the harness the master
// control (`fleetpick serve --robots vda5050`) is run against.
#include <gtest/gtest.h>

#include <chrono>
#include <string>

#include "vda5050/broker.h"
#include "vda5050/child_process.h"

namespace fleetpick::vda5050 {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;

TEST(VirtualAgvFleet, VdaLibMasterDrivesAPickAndASkip) {
  auto broker = testing::TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  const std::string port = std::to_string((*broker)->port());
  auto fleet = ChildProcess::start(NODE_BIN, {VALIDATE_DIR "/virtual_agv_fleet.mjs",
                                              "--broker",
                                              "127.0.0.1:" + port,
                                              "--count",
                                              "3",
                                              "--manufacturer",
                                              "acme",
                                              "--node",
                                              "P1",
                                              "--x",
                                              "1",
                                              "--y",
                                              "2",
                                              "--theta",
                                              "0",
                                              "--speed",
                                              "2",
                                              "--time-lapse",
                                              "4",
                                              "--state-interval",
                                              "1"});
  ASSERT_TRUE(fleet.ok());
  ASSERT_TRUE((*fleet)->wait_for_output("virtual-agv: 3 vehicles online", 30s))
      << (*fleet)->output();
  // The second vehicle, so that the serial numbering is exercised too.
  auto master = ChildProcess::start(NODE_BIN, {VALIDATE_DIR "/interop_master.mjs", port, "acme",
                                               "amr-002", "1", "2", "P1", "horizon"});
  ASSERT_TRUE(master.ok());
  const int status = (*master)->wait_exit(90s);
  const std::string out = (*master)->output();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out << "\n--- fleet:\n"
                                                             << (*fleet)->output();
  EXPECT_NE(out.find("interop: order 1 completed with its pick"), std::string::npos) << out;
  EXPECT_NE(out.find("interop: instant fleetpick.trigger FINISHED"), std::string::npos) << out;
  EXPECT_NE(out.find("interop: order 2 canceled while waiting (skip)"), std::string::npos) << out;
  // The skipped pick's wait was failed by the cancel, not finished.
  const size_t skip = out.find("interop: order 1 completed");
  ASSERT_NE(skip, std::string::npos);
  EXPECT_NE(out.find(" FAILED", skip), std::string::npos) << out;
  EXPECT_NE(out.find("interop: order 3 (after the skip) completed"), std::string::npos) << out;
  EXPECT_NE(out.find("interop: ok"), std::string::npos) << out;

  const int fleet_status = (*fleet)->terminate();
  EXPECT_TRUE(WIFEXITED(fleet_status) && WEXITSTATUS(fleet_status) == 0) << (*fleet)->output();
  EXPECT_NE((*fleet)->output().find("virtual-agv: stopped"), std::string::npos)
      << (*fleet)->output();
  std::printf("%s", out.c_str());
}

// Bad arguments are refused with a message naming the option.
TEST(VirtualAgvFleet, BadArgumentsNameTheOption) {
  auto p = ChildProcess::start(
      NODE_BIN, {VALIDATE_DIR "/virtual_agv_fleet.mjs", "--broker", "127.0.0.1:1", "--count", "0",
                 "--node", "P1", "--x", "0", "--y", "0"});
  ASSERT_TRUE(p.ok());
  const int status = (*p)->wait_exit(30s);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << (*p)->output();
  EXPECT_NE((*p)->output().find("--count"), std::string::npos) << (*p)->output();
}

}  // namespace
}  // namespace fleetpick::vda5050
