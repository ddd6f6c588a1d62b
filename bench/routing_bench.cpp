// Routing benchmarks: distance fields, oracle queries and warm-up on generated
// layouts. Figures go to docs/routing.md and docs/benchmarks.md.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

#include "fleetpick/core/rng.h"
#include "fleetpick/routing/routing.h"
#include "fleetpick/warehouse/generator.h"

namespace fleetpick {
namespace {

// A generated site and its grid, built once per layout.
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
  OccupancyGrid grid = OccupancyGrid::from_warehouse(*w);
  std::vector<Point2> fiducials;
  for (const Fiducial& f : w->fiducials.all()) {
    fiducials.push_back(f.pose.position2d());
  }
  return Site{std::move(*w), std::move(grid), std::move(fiducials)};
}

const Site& default_site() {
  static const Site site = make_site(LayoutParams{});
  return site;
}

const Site& large_site() {
  static const Site site = [] {
    LayoutParams p;
    p.name = "large";
    p.aisles = 99;  // the generator's maximum (two-digit aisle numbers)
    p.bays_per_side = 100;
    return make_site(p);
  }();
  return site;
}

Cell first_station_cell(const Site& s) {
  const auto pose = s.warehouse.fiducials.pose(s.warehouse.stations.front().fiducial);
  return *s.grid.cell_of(pose->position2d());
}

void field_bench(benchmark::State& state, const Site& s) {
  const Cell source = first_station_cell(s);
  for (auto _ : state) {
    std::vector<float> field = distance_field(s.grid, source);
    benchmark::DoNotOptimize(field.data());
  }
  state.counters["cells"] = static_cast<double>(s.grid.cell_count());
  state.counters["free_cells"] = static_cast<double>(s.grid.free_cell_count());
}

void BM_DistanceFieldDefault(benchmark::State& state) { field_bench(state, default_site()); }
BENCHMARK(BM_DistanceFieldDefault)->Unit(benchmark::kMillisecond);

void BM_DistanceFieldLarge(benchmark::State& state) { field_bench(state, large_site()); }
BENCHMARK(BM_DistanceFieldLarge)->Unit(benchmark::kMillisecond);

// One oracle row (a Dijkstra with the oracle's scratch, no float field): the
// unit of warm-up work. The budget of one row forces a recomputation per query.
void row_bench(benchmark::State& state, const Site& s) {
  DistanceOracle oracle(s.grid, s.fiducials, 0);
  size_t a = 0;
  for (auto _ : state) {
    a = (a + 7919) % oracle.site_count();
    benchmark::DoNotOptimize(oracle.distance(a, 0));
  }
  state.counters["sites"] = static_cast<double>(oracle.site_count());
}
void BM_OracleRowDefault(benchmark::State& state) { row_bench(state, default_site()); }
BENCHMARK(BM_OracleRowDefault)->Unit(benchmark::kMillisecond);
void BM_OracleRowLarge(benchmark::State& state) { row_bench(state, large_site()); }
BENCHMARK(BM_OracleRowLarge)->Unit(benchmark::kMillisecond);

std::vector<size_t> all_sites(size_t n) {
  std::vector<size_t> v(n);
  for (size_t i = 0; i < n; ++i) {
    v[i] = i;
  }
  return v;
}

// Query between two fiducials after warm-up, random pairs from a precomputed list.
void BM_OracleQueryWarm(benchmark::State& state) {
  const Site& s = default_site();
  DistanceOracle oracle(s.grid, s.fiducials);
  oracle.warm_parallel(all_sites(oracle.site_count()), 2);
  constexpr size_t kPairs = 1 << 16;
  std::vector<std::pair<size_t, size_t>> pairs(kPairs);
  Rng rng(1, StreamKind::kReplication, 0);
  const auto n = static_cast<int64_t>(oracle.site_count());
  for (auto& p : pairs) {
    p = {static_cast<size_t>(rng.uniform_int(0, n - 1)),
         static_cast<size_t>(rng.uniform_int(0, n - 1))};
  }
  const uint64_t computed = oracle.rows_computed();
  size_t i = 0;
  for (auto _ : state) {
    const auto& [a, b] = pairs[i++ & (kPairs - 1)];
    benchmark::DoNotOptimize(oracle.distance(a, b));
  }
  if (oracle.rows_computed() != computed) {
    state.SkipWithError("a query computed a row");
  }
  state.counters["sites"] = static_cast<double>(oracle.site_count());
  state.counters["MiB"] = static_cast<double>(oracle.memory_bytes()) / (1 << 20);
}
BENCHMARK(BM_OracleQueryWarm);

void BM_WarmParallelDefault(benchmark::State& state) {
  const Site& s = default_site();
  const std::vector<size_t> sites = all_sites(s.fiducials.size());
  for (auto _ : state) {
    DistanceOracle oracle(s.grid, s.fiducials);
    oracle.warm_parallel(sites, static_cast<int>(state.range(0)));
    benchmark::DoNotOptimize(oracle.cached_rows());
  }
  state.counters["sites"] = static_cast<double>(sites.size());
  state.counters["cells"] = static_cast<double>(s.grid.cell_count());
}
BENCHMARK(BM_WarmParallelDefault)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ShortestDistanceLarge(benchmark::State& state) {
  const Site& s = large_site();
  Rng rng(2, StreamKind::kReplication, 0);
  const auto n = static_cast<int64_t>(s.fiducials.size());
  for (auto _ : state) {
    const Point2 a = s.fiducials[static_cast<size_t>(rng.uniform_int(0, n - 1))];
    const Point2 b = s.fiducials[static_cast<size_t>(rng.uniform_int(0, n - 1))];
    benchmark::DoNotOptimize(shortest_distance(s.grid, a, b));
  }
}
BENCHMARK(BM_ShortestDistanceLarge)->Unit(benchmark::kMillisecond);

void BM_ValidateReachabilityLarge(benchmark::State& state) {
  const Site& s = large_site();
  for (auto _ : state) {
    const Status st = validate_reachability(s.warehouse, s.grid, "large");
    if (!st.ok()) {
      state.SkipWithError(st.error().message.c_str());
    }
  }
}
BENCHMARK(BM_ValidateReachabilityLarge)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace fleetpick

BENCHMARK_MAIN();
