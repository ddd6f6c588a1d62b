// SiteDistances (issue 11, "Site build"): build time and memory for the
// default layout and for 99 aisles x 102 bays per side (20 202 fiducials,
// whose all-pairs matrix SiteModel refused at 1.5 GB), and query time.
// Targets: 99 x 102 build < 5 s and < 1 GB. Figures go to docs/benchmarks.md.
//
// MiB is SiteDistances::memory_bytes(); peak_rss_MB is the process's peak
// resident set so far (getrusage), so it only grows across benchmarks: run
// one with --benchmark_filter to see its own peak. Builds use 2 threads (the
// machine has 2 cores) unless the argument says otherwise; times are wall
// clock.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

#include "fleetpick/core/rng.h"
#include "fleetpick/routing/routing.h"
#include "fleetpick/routing/site_distances.h"
#include "fleetpick/warehouse/generator.h"

namespace fleetpick {
namespace {

double peak_rss_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB on Linux
}

struct Site {
  Warehouse warehouse;
  OccupancyGrid grid;
  std::vector<Point2> fiducials;
};

Site make_site(const LayoutParams& params) {
  Result<Warehouse> w = generate_layout(params);
  if (!w.ok()) {
    std::fprintf(stderr, "generate_layout: %s\n", w.error().message.c_str());
    std::exit(1);
  }
  OccupancyGrid grid = OccupancyGrid::from_warehouse(*w, 0.5);
  std::vector<Point2> fiducials;
  for (const Fiducial& f : w->fiducials.all()) fiducials.push_back(f.pose.position2d());
  return Site{std::move(*w), std::move(grid), std::move(fiducials)};
}

const Site& default_site() {
  static const Site site = make_site(LayoutParams{});
  return site;
}

// As bench/layout_bench.cpp's large layout.
const Site& large_site() {
  static const Site site = [] {
    LayoutParams p;
    p.name = "large";
    p.aisles = 99;
    p.bays_per_side = 102;
    return make_site(p);
  }();
  return site;
}

std::unique_ptr<SiteDistances> build(benchmark::State& state, const Site& s, int threads) {
  SiteDistancesOptions o;
  o.threads = threads;
  auto d = SiteDistances::build(s.grid, s.fiducials, s.warehouse.aisles, o, s.warehouse.name);
  if (!d.ok()) {
    state.SkipWithError(d.error().message.c_str());
    return nullptr;
  }
  return std::move(d).value();
}

void build_bench(benchmark::State& state, const Site& s) {
  const int threads = static_cast<int>(state.range(0));
  size_t bytes = 0;
  SiteDistancesPlan stats;
  for (auto _ : state) {
    auto d = build(state, s, threads);
    if (!d) return;
    bytes = d->memory_bytes();
    stats = d->stats();
    benchmark::DoNotOptimize(d->distance(0, 1));
  }
  state.counters["sites"] = static_cast<double>(stats.sites);
  state.counters["cut_cells"] = static_cast<double>(stats.cut_cells);
  state.counters["open_rows"] = static_cast<double>(stats.open_rows);
  state.counters["overlay_cells"] = static_cast<double>(stats.overlay_cells);
  state.counters["free_cells"] = static_cast<double>(s.grid.free_cell_count());
  state.counters["MiB"] = static_cast<double>(bytes) / (1 << 20);
  state.counters["allpairs_MiB"] =
      static_cast<double>(stats.sites) * static_cast<double>(stats.sites) * 4 / (1 << 20);
  state.counters["peak_rss_MB"] = peak_rss_mb();
}

void BM_SiteDistancesBuildDefault(benchmark::State& state) { build_bench(state, default_site()); }
BENCHMARK(BM_SiteDistancesBuildDefault)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_SiteDistancesBuildLarge(benchmark::State& state) { build_bench(state, large_site()); }
BENCHMARK(BM_SiteDistancesBuildLarge)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);

// Random pairs from a precomputed list, as a simulator asks them.
void query_bench(benchmark::State& state, const Site& s) {
  auto d = build(state, s, 2);
  if (!d) return;
  constexpr size_t kPairs = 1 << 16;
  std::vector<std::pair<size_t, size_t>> pairs(kPairs);
  Rng rng(1, StreamKind::kReplication, 0);
  const auto n = static_cast<int64_t>(d->site_count());
  for (auto& p : pairs)
    p = {static_cast<size_t>(rng.uniform_int(0, n - 1)),
         static_cast<size_t>(rng.uniform_int(0, n - 1))};
  size_t i = 0;
  for (auto _ : state) {
    const auto& [a, b] = pairs[i++ & (kPairs - 1)];
    benchmark::DoNotOptimize(d->distance(a, b));
  }
  state.counters["sites"] = static_cast<double>(d->site_count());
}
void BM_SiteDistancesQueryDefault(benchmark::State& state) { query_bench(state, default_site()); }
BENCHMARK(BM_SiteDistancesQueryDefault);
void BM_SiteDistancesQueryLarge(benchmark::State& state) { query_bench(state, large_site()); }
BENCHMARK(BM_SiteDistancesQueryLarge);

}  // namespace
}  // namespace fleetpick

BENCHMARK_MAIN();
