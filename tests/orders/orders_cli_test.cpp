// The orders CSV findings through the real binary: out-of-range values exit
// 1 with a message naming the file, line and column, without running (and
// without hanging on a huge quantity).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "apps/cli_runner.h"

namespace fleetpick {
namespace {

using ::testing::HasSubstr;

class OrdersCsvCli : public clitest::CliTest {
 protected:
  // A small generated site (its slotting has SKU000000...) reading orders.csv.
  std::string scenario_with_orders(const std::string& rows) {
    write("orders.csv", "order_id,release_s,sku,quantity\n" + rows);
    return write(
        "s.yaml",
        "name: csv-cli\nshift: 1h\nlayout:\n  generate:\n    aisles: 4\n    bays_per_side: 10\n"
        "orders:\n  source: csv\n  csv: orders.csv\nrobots:\n  count: 4\npickers:\n  count: 2\n");
  }
};

TEST_F(OrdersCsvCli, GoodFileRuns) {
  const std::string s = scenario_with_orders("A,1,SKU000001,2\nB,5,SKU000002,1\n");
  const clitest::CliRun r = run("simulate --scenario " + s + " --out " + path("out"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST_F(OrdersCsvCli, HugeReleaseIsRefused) {
  const std::string s = scenario_with_orders("A,1,SKU000001,2\nB,1e300,SKU000002,1\n");
  const clitest::CliRun r = run("simulate --scenario " + s + " --out " + path("out"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(path("orders.csv") +
                               ":3: column 'release_s': expected seconds in [0, 31536000], "
                               "got '1e300'"));
}

TEST_F(OrdersCsvCli, HugeQuantityIsRefusedInsteadOfHanging) {
  const std::string s = scenario_with_orders("A,1,SKU000001,9223372036854775807\n");
  const clitest::CliRun r = run("simulate --scenario " + s + " --out " + path("out"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(path("orders.csv") +
                               ":2: column 'quantity': expected an integer in [1, 100000], got "
                               "'9223372036854775807'"));
}

}  // namespace
}  // namespace fleetpick
