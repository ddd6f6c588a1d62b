// The simulator against closed-form queueing results.
//
// With one SKU (every robot visits the same stop), one line per order, one
// tote per robot, exponential pick times, pickers who walk no distance, and
// stations with a lane per robot, the site is the machine-repairman model
// M/M/c//N: N robots "think" for a fixed time Z (drive stop -> packing,
// unload, drive to induction, induct, drive to the stop) and then queue for
// one of c pickers with service rate mu. Its stationary distribution is the
// product form below (insensitive to the think-time distribution), which
// gives the mean dwell Wq and the picker utilisation exactly.
// Over 40 simulated hours the sampling error of the mean dwell is about 2-4 %
// (replications 0-4 of the first case: 6.12, 5.88, 5.97, 6.04, 6.12 s against
// 5.99 s), hence the 8 % tolerance.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "fleetpick/sim/metrics.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

struct MachineRepairman {
  double wq = 0;           // mean wait for a server
  double utilisation = 0;  // busy share per server
  double throughput = 0;   // services per unit time
};

MachineRepairman machine_repairman(int robots, int servers, double think, double service) {
  std::vector<double> p(static_cast<size_t>(robots) + 1);
  p[0] = 1;
  const double r = service / think;  // (1/Z) / mu
  for (int n = 1; n <= robots; ++n)
    p[static_cast<size_t>(n)] =
        p[static_cast<size_t>(n - 1)] * (robots - n + 1) * r / std::min(n, servers);
  double total = 0;
  for (double x : p) total += x;
  double lq = 0, busy = 0;
  for (int n = 0; n <= robots; ++n) {
    const double pn = p[static_cast<size_t>(n)] / total;
    lq += std::max(0, n - servers) * pn;
    busy += std::min(n, servers) * pn;
  }
  MachineRepairman m;
  m.throughput = busy / service;
  m.wq = lq / m.throughput;
  m.utilisation = busy / servers;
  return m;
}

Scenario repairman_scenario(int robots, int pickers, double mean_service_s) {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{40LL * 3'600'000};
  s.layout.slotting.sku_count = 1;
  s.orders.stream.orders_per_hour = 1500;  // always work queued: a closed system
  s.orders.stream.lines_per_order = FixedCount{1};
  s.orders.stream.units_per_line = FixedCount{1};
  s.order_server.totes_per_robot = 1;
  s.induction = StationSection{robots, Fixed{5}};
  s.packing = StationSection{robots, Fixed{5}};
  s.robots.count = robots;
  // The theory's think time is distance / speed: no per-stop dock/departure.
  s.robots.dock_time = s.robots.departure_time = Millis{0};
  s.pickers.count = pickers;
  s.pickers.pick_time_per_line_s = Exponential{mean_service_s};
  s.pickers.pick_time_per_unit_s = Fixed{0};
  s.policy.skipping_enabled = false;
  s.output.time_series_interval = Millis{3'600'000};
  return s;
}

class RepairmanTest : public ::testing::TestWithParam<std::tuple<int, int, double>> {};

TEST_P(RepairmanTest, MeanDwellAndUtilisationMatchTheory) {
  const auto [robots, pickers, service] = GetParam();
  const Scenario s = repairman_scenario(robots, pickers, service);
  const simtest::SimRun run = simtest::run_scenario(s);
  ASSERT_TRUE(run.site);
  const SiteModel& site = *run.site;
  const size_t stop = site.site_of_sku(size_t{0});
  auto drive_s = [&](size_t a, size_t b) {
    return std::ceil(site.distance(a, b) / s.robots.speed_mps * 1000.0 - 1e-9) / 1000.0;
  };
  const double think = drive_s(stop, site.packing_site()) + 5 +
                       drive_s(site.packing_site(), site.induction_site()) + 5 +
                       drive_s(site.induction_site(), stop);
  const MachineRepairman theory = machine_repairman(robots, pickers, think, service);

  const std::vector<double> dwell = visit_dwells_s(run.result, true);
  double mean_dwell = 0;
  for (double d : dwell) mean_dwell += d;
  mean_dwell /= static_cast<double>(dwell.size());
  const double T = to_seconds(run.result.horizon);
  const double utilisation =
      static_cast<double>(run.result.picker_state_ms[static_cast<size_t>(PickerState::kPicking)]) /
      1000.0 / (pickers * T);
  const double throughput = static_cast<double>(dwell.size()) / T;
  std::printf(
      "M/M/%d//%d: Z=%.3f s, 1/mu=%.1f s | Wq theory %.3f s, sim %.3f s | U theory %.4f, sim "
      "%.4f\n",
      pickers, robots, think, service, theory.wq, mean_dwell, theory.utilisation, utilisation);
  SCOPED_TRACE(::testing::Message()
               << "Z=" << think << " s, Wq theory " << theory.wq << " s, sim " << mean_dwell
               << " s; U theory " << theory.utilisation << ", sim " << utilisation);
  EXPECT_GT(dwell.size(), 2000u);
  EXPECT_NEAR(mean_dwell, theory.wq, 0.08 * theory.wq + 0.3);
  EXPECT_NEAR(utilisation, theory.utilisation, 0.02);
  EXPECT_NEAR(throughput, theory.throughput, 0.02 * theory.throughput);
}

INSTANTIATE_TEST_SUITE_P(Sites, RepairmanTest,
                         ::testing::Values(std::make_tuple(8, 3, 20.0),
                                           std::make_tuple(12, 2, 10.0),
                                           std::make_tuple(5, 1, 15.0)));

}  // namespace
}  // namespace fleetpick::sim
