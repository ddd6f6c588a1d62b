// Simulator benchmarks (docs/benchmarks.md):
//   BM_HoldModel      the engine alone: pop one event, schedule one (classic
//                     hold model) with N pending; target >= 10 M events/s.
//   BM_DefaultShift   the embedded default scenario, 8 h: site build + run;
//                     target < 1 s wall.
//   BM_LargeShift     1000 robots, 300 pickers, 99 aisles, 8 h
//                     (bench/scenarios/large.yaml); target < 30 s, < 2 GB.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>

#include "fleetpick/core/rng.h"
#include "fleetpick/sim/engine.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim {
namespace {

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

void BM_HoldModel(benchmark::State& state) {
  const auto pending = static_cast<int>(state.range(0));
  EventQueue q;
  Rng rng(1);
  // Exponential-ish increments from a precomputed table: measure the queue,
  // not the random number generator.
  std::vector<int64_t> increments(4096);
  for (auto& inc : increments) inc = 1 + static_cast<int64_t>(-1000.0 * std::log(rng.uniform_open0()));
  size_t k = 0;
  for (int i = 0; i < pending; ++i) q.schedule(Millis{increments[k++ & 4095]}, 0, 0, 0);
  for (auto _ : state) {
    auto e = q.pop();
    const int64_t increment = increments[k & 4095];
    q.schedule(e->at + Millis{increment}, static_cast<uint8_t>(k & 3), 0, 0);
    ++k;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["events_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_HoldModel)->Arg(100)->Arg(1000)->Arg(10000);

void run_shift(benchmark::State& state, const Scenario& scenario) {
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    auto site = SiteModel::build(scenario, 2);
    if (!site) {
      state.SkipWithError(site.error().message.c_str());
      return;
    }
    auto result = simulate(scenario, **site);
    if (!result) {
      state.SkipWithError(result.error().message.c_str());
      return;
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.SetIterationTime(wall);
    state.counters["site_build_s"] = (*site)->build_seconds();
    state.counters["run_s"] = result->wall_seconds;
    state.counters["events"] = static_cast<double>(result->events);
    state.counters["events_per_s"] = static_cast<double>(result->events) / result->wall_seconds;
    state.counters["units_per_hour"] = compute_kpis(*result).get("units_per_hour");
  }
  state.counters["peak_rss_mb"] = peak_rss_mb();
}

void BM_DefaultShift(benchmark::State& state) { run_shift(state, default_scenario()); }
BENCHMARK(BM_DefaultShift)->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(3);

void BM_LargeShift(benchmark::State& state) {
  auto scenario = load_scenario_file(FLEETPICK_SOURCE_DIR "/bench/scenarios/large.yaml");
  if (!scenario) {
    state.SkipWithError(scenario.error().message.c_str());
    return;
  }
  run_shift(state, *scenario);
}
BENCHMARK(BM_LargeShift)->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(1);

}  // namespace
}  // namespace fleetpick::sim

BENCHMARK_MAIN();
