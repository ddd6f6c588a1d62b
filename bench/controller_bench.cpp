// The controller's decision latency at fleet scale (docs/benchmarks.md):
//   BM_ControllerDecisions  1000 robots, 300 pickers, 99 aisles
//                           (bench/scenarios/large.yaml), the first 2 h of
//                           the shift; every Controller::handle call is
//                           timed by the world (WorldOptions::time_decisions).
//                           Target: p99 < 1 ms.
// The figures are per call of handle(): one event in, its commands out. That
// is the decision the live server waits for; the world's physics and
// accounting around it are not counted.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "fleetpick/sim/scenario.h"
#include "fleetpick/sim/world.h"
#include "fleetpick/site/site_model.h"

namespace fleetpick::sim {
namespace {

double quantile_us(const std::vector<uint32_t>& sorted, double q) {
  if (sorted.empty()) return 0;
  const auto at =
      std::min(sorted.size() - 1, static_cast<size_t>(q * static_cast<double>(sorted.size())));
  return static_cast<double>(sorted[at]) / 1000.0;
}

void BM_ControllerDecisions(benchmark::State& state) {
  auto scenario = load_scenario_file(FLEETPICK_SOURCE_DIR "/bench/scenarios/large.yaml");
  if (!scenario) {
    state.SkipWithError(scenario.error().message.c_str());
    return;
  }
  auto site = SiteModel::build(*scenario, 2);
  if (!site) {
    state.SkipWithError(site.error().message.c_str());
    return;
  }
  constexpr Millis kSimulated = Millis{2 * 3600 * 1000};
  for (auto _ : state) {
    WorldOptions options;
    options.time_decisions = true;
    auto world = World::create(*scenario, **site, options);
    if (!world) {
      state.SkipWithError(world.error().message.c_str());
      return;
    }
    if (Status st = (*world)->advance_to(kSimulated); !st) {
      state.SkipWithError(st.error().message.c_str());
      return;
    }
    std::vector<uint32_t> ns = (*world)->decision_nanos();
    std::sort(ns.begin(), ns.end());
    state.counters["robots"] = static_cast<double>(scenario->robots.count);
    state.counters["decisions"] = static_cast<double>(ns.size());
    state.counters["p50_us"] = quantile_us(ns, 0.50);
    state.counters["p99_us"] = quantile_us(ns, 0.99);
    state.counters["p999_us"] = quantile_us(ns, 0.999);
    state.counters["max_us"] = ns.empty() ? 0 : static_cast<double>(ns.back()) / 1000.0;
    std::printf(
        "controller decisions: %zu calls, %d robots: p50 %.1f us, p99 %.1f us, p99.9 %.1f us, "
        "max %.1f us\n",
        ns.size(), scenario->robots.count, quantile_us(ns, 0.5), quantile_us(ns, 0.99),
        quantile_us(ns, 0.999), ns.empty() ? 0.0 : static_cast<double>(ns.back()) / 1000.0);
  }
}
BENCHMARK(BM_ControllerDecisions)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace fleetpick::sim

BENCHMARK_MAIN();
