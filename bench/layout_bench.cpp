// Layout generation and validation (issue targets: the default site < 1 s;
// ~20,000 bay faces < 10 s and < 2 GB). "Validate" is everything
// `fleetpick layout validate` does: geometry checks, rasterising a 0.5 m
// occupancy grid and the reachability search from every induction and
// packing station. peak_rss_MB is the process's peak resident set so far
// (getrusage), so it only grows across benchmarks; run one with
// --benchmark_filter to see its own peak.
//
// The large site is 99 aisles x 102 bays per side (20,196 faces): bin codes
// hold a 2-digit aisle, so 100 aisles are not representable (docs/layout.md);
// 102 bays per side keeps the face count above the 100 x 100 x 2.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "fleetpick/routing/routing.h"
#include "fleetpick/warehouse/generator.h"
#include "fleetpick/warehouse/layout_io.h"
#include "fleetpick/warehouse/validate.h"

namespace fleetpick {
namespace {

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

// Generates, slots and validates; aborts the benchmark on any error.
bool generate_and_validate(benchmark::State& state, const LayoutParams& params, size_t& faces,
                           size_t& fiducials) {
  auto w = generate_layout(params);
  if (!w) {
    state.SkipWithError(w.error().message.c_str());
    return false;
  }
  if (auto s = generate_slotting(*w, SlottingParams{}); !s) {
    state.SkipWithError(s.error().message.c_str());
    return false;
  }
  if (auto s = validate_geometry(*w, "bench"); !s) {
    state.SkipWithError(s.error().message.c_str());
    return false;
  }
  const OccupancyGrid grid = OccupancyGrid::from_warehouse(*w, 0.5);
  if (auto s = validate_reachability(*w, grid, "bench"); !s) {
    state.SkipWithError(s.error().message.c_str());
    return false;
  }
  faces = w->bins.size() / static_cast<size_t>(params.bins_per_face);
  fiducials = w->fiducials.size();
  benchmark::DoNotOptimize(w->bins.size());
  return true;
}

void run(benchmark::State& state, const LayoutParams& params) {
  size_t faces = 0, fiducials = 0;
  for (auto _ : state) {
    if (!generate_and_validate(state, params, faces, fiducials)) return;
  }
  state.counters["faces"] = static_cast<double>(faces);
  state.counters["fiducials"] = static_cast<double>(fiducials);
  state.counters["peak_rss_MB"] = peak_rss_mb();
}

void BM_DefaultLayoutGenerateValidate(benchmark::State& state) { run(state, LayoutParams{}); }
BENCHMARK(BM_DefaultLayoutGenerateValidate)->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_LargeLayoutGenerateValidate(benchmark::State& state) {
  LayoutParams p;
  p.name = "large";
  p.aisles = 99;
  p.bays_per_side = 102;
  run(state, p);
}
BENCHMARK(BM_LargeLayoutGenerateValidate)->Unit(benchmark::kMillisecond)->Iterations(2);

// Saving and loading the large layout folder (YAML + CSV with ~121k bins).
void BM_LargeLayoutSaveLoad(benchmark::State& state) {
  LayoutParams p;
  p.aisles = 99;
  p.bays_per_side = 102;
  auto w = generate_layout(p);
  if (!w || !generate_slotting(*w, SlottingParams{}).ok()) {
    state.SkipWithError("generation failed");
    return;
  }
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("fleetpick-layout-bench-" + std::to_string(::getpid())))
                              .string();
  for (auto _ : state) {
    if (auto s = save_layout(*w, dir); !s) {
      state.SkipWithError(s.error().message.c_str());
      break;
    }
    auto loaded = load_layout(dir);
    if (!loaded) {
      state.SkipWithError(loaded.error().message.c_str());
      break;
    }
    benchmark::DoNotOptimize(loaded->bins.size());
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  state.counters["bins"] = static_cast<double>(w->bins.size());
  state.counters["peak_rss_MB"] = peak_rss_mb();
}
BENCHMARK(BM_LargeLayoutSaveLoad)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace
}  // namespace fleetpick

BENCHMARK_MAIN();
