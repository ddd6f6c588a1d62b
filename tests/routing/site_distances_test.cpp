// SiteDistances: exact (float-equal) to a full grid search on generated
// layouts (default, one-lane aisles, middle cross aisles, misdeclared and
// blocked aisles), the shipped ROS SLAM map and a small layout's all pairs;
// symmetric; independent of the thread count; safe for concurrent queries;
// its memory plan matches what it holds and stays small at 99 x 102 bays.

#include "fleetpick/routing/site_distances.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "fleetpick/core/rng.h"
#include "fleetpick/routing/routing.h"
#include "fleetpick/warehouse/generator.h"
#include "fleetpick/warehouse/ros_map.h"

namespace fleetpick {
namespace {

struct TestSite {
  Warehouse warehouse;
  OccupancyGrid grid;
  std::vector<Point2> sites;
};

// The fiducials, then `extra` random points: half on random free cells
// (anywhere: cross aisles, aisle mouths, corners), half over the bounds (some
// in shelves, i.e. not on a free cell); copies of some fiducials; and two
// points outside the map.
std::vector<Point2> sites_of(const Warehouse& w, const OccupancyGrid& grid, int extra,
                             uint64_t seed) {
  std::vector<Point2> s;
  for (const Fiducial& f : w.fiducials.all()) s.push_back(f.pose.position2d());
  Rng rng(seed, StreamKind::kLayout, 11);
  std::vector<Cell> free_cells;
  for (int row = 0; row < grid.height(); ++row)
    for (int col = 0; col < grid.width(); ++col)
      if (grid.is_free(Cell{col, row})) free_cells.push_back(Cell{col, row});
  const Rect& b = w.bounds;
  for (int i = 0; i < extra; ++i) {
    if (i % 2 == 0 && !free_cells.empty()) {
      const auto k = rng.uniform_int(0, static_cast<int64_t>(free_cells.size()) - 1);
      s.push_back(grid.center_of(free_cells[static_cast<size_t>(k)]));
    } else {
      s.push_back(
          Point2{b.min_x + rng.uniform01() * b.width(), b.min_y + rng.uniform01() * b.height()});
    }
  }
  // Sites sharing a cell, next to each other and apart.
  const size_t fiducials = w.fiducials.size();
  for (size_t i = 0; i < fiducials && i < 40; i += 7) s.push_back(s[fiducials - 1 - i]);
  s.push_back(s.back());
  s.push_back(s.back());
  s.push_back(Point2{b.min_x - 5, b.min_y + 1});
  s.push_back(Point2{b.max_x + 1, b.max_y + 7});
  return s;
}

TestSite generated(const LayoutParams& p, int extra = 300, double resolution = 0.5) {
  auto w = generate_layout(p);
  if (!w) throw std::runtime_error(w.error().message);
  OccupancyGrid grid = OccupancyGrid::from_warehouse(*w, resolution);
  std::vector<Point2> sites = sites_of(*w, grid, extra, 3);
  return TestSite{std::move(*w), std::move(grid), std::move(sites)};
}

std::unique_ptr<SiteDistances> build(const TestSite& s, SiteDistancesOptions options = {}) {
  auto d = SiteDistances::build(s.grid, s.sites, s.warehouse.aisles, options, s.warehouse.name);
  if (!d) throw std::runtime_error(d.error().message);
  return std::move(d).value();
}

// The full search's value: distance_field from a's cell read at b's cell,
// +inf if either is not on a free cell, 0 for a == b (as SiteModel's matrix).
struct Reference {
  explicit Reference(const TestSite& s) : site(s) {}
  const std::vector<float>* field(size_t a) {
    const auto cell = site.grid.cell_of(site.sites[a]);
    if (!cell || !site.grid.is_free(*cell)) return nullptr;
    if (cached_site != a) {
      cached = distance_field(site.grid, *cell);
      cached_site = a;
    }
    return &cached;
  }
  float at(size_t a, size_t b) {
    const std::vector<float>* f = field(a);
    const auto cb = site.grid.cell_of(site.sites[b]);
    if (!f || !cb || !site.grid.is_free(*cb)) return std::numeric_limits<float>::infinity();
    if (a == b) return 0.0f;
    return (*f)[site.grid.index(*cb)];
  }
  const TestSite& site;
  std::vector<float> cached;
  size_t cached_site = static_cast<size_t>(-1);
};

struct Checked {
  size_t pairs = 0, finite = 0, infinite = 0;
};

// `sources` random sites (seeded) against every site, both directions: at
// least sources x sites pairs per direction, compared for float equality.
Checked expect_exact_from_random_sources(const TestSite& s, const SiteDistances& d, int sources,
                                         uint64_t seed) {
  Reference ref(s);
  Rng rng(seed, StreamKind::kReplication, 5);
  Checked c;
  const size_t n = s.sites.size();
  for (int k = 0; k < sources; ++k) {
    const size_t a = static_cast<size_t>(rng.uniform_int(0, static_cast<int64_t>(n) - 1));
    for (size_t b = 0; b < n; ++b) {
      const float want = ref.at(a, b);
      EXPECT_EQ(d.distance(a, b), want) << s.warehouse.name << ": " << a << " -> " << b;
      EXPECT_EQ(d.distance(b, a), want) << s.warehouse.name << ": " << b << " -> " << a;
      ++c.pairs;
      (std::isinf(want) ? c.infinite : c.finite) += 1;
    }
  }
  return c;
}

// The number of cells across a 3 m aisle at 0.5 m, at each of its two ends.
constexpr size_t kMouthCells = 6;

TEST(SiteDistances, DefaultLayoutIsExactOnRandomPairs) {
  const TestSite s = generated(LayoutParams{});
  const auto d = build(s);
  // The aisles were used: one region per aisle, one row of 6 cells per end.
  EXPECT_EQ(d->stats().regions, s.warehouse.aisles.size());
  EXPECT_EQ(d->stats().cut_cells, s.warehouse.aisles.size() * 2 * kMouthCells);
  EXPECT_GE(d->stats().region_sites, s.warehouse.fiducials.size() - s.warehouse.stations.size());
  const Checked c = expect_exact_from_random_sources(s, *d, 30, 1);
  EXPECT_GE(c.pairs, 2000u);
  EXPECT_GT(c.finite, 2000u);
  EXPECT_GT(c.infinite, 0u);  // the random points in shelves and outside
}

TEST(SiteDistances, EqualsSiteModelsMatrixOnEveryDefaultPair) {
  // SiteModel fills its matrix from DistanceOracle rows as
  // d ? float(*d) : +inf; every fiducial pair of the default site must match.
  const auto w = generate_layout(LayoutParams{});
  ASSERT_TRUE(w.ok()) << w.error().message;
  const OccupancyGrid grid = OccupancyGrid::from_warehouse(*w, 0.5);
  std::vector<Point2> points;
  for (const Fiducial& f : w->fiducials.all()) points.push_back(f.pose.position2d());
  const size_t n = points.size();
  DistanceOracle oracle(grid, points);
  std::vector<size_t> all(n);
  for (size_t i = 0; i < n; ++i) all[i] = i;
  oracle.warm_parallel(all, 2);
  auto d = SiteDistances::build(grid, points, w->aisles);
  ASSERT_TRUE(d.ok()) << d.error().message;
  size_t mismatches = 0;
  for (size_t a = 0; a < n; ++a)
    for (size_t b = 0; b < n; ++b) {
      const auto want = oracle.distance(a, b);
      const float matrix =
          want ? static_cast<float>(*want) : std::numeric_limits<float>::infinity();
      if ((*d)->distance(a, b) != matrix && ++mismatches < 10)
        ADD_FAILURE() << a << " -> " << b << ": " << (*d)->distance(a, b) << " vs " << matrix;
    }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_EQ(oracle.rows_computed(), n);  // the oracle held every row: no recomputation
}

TEST(SiteDistances, OneLaneAislesAreExact) {
  LayoutParams p;
  p.name = "narrow";
  p.aisles = 12;
  p.bays_per_side = 25;
  p.aisle_width_m = 1.2;  // two cells wide; both faces' fiducials share cells
  const TestSite s = generated(p);
  const auto d = build(s);
  EXPECT_EQ(d->stats().regions, s.warehouse.aisles.size());
  EXPECT_LE(d->stats().cut_cells, s.warehouse.aisles.size() * 2 * 2);
  const Checked c = expect_exact_from_random_sources(s, *d, 30, 2);
  EXPECT_GE(c.pairs, 2000u);
}

TEST(SiteDistances, MiddleCrossAislesSplitAislesAndStayExact) {
  LayoutParams p;
  p.name = "cross";
  p.aisles = 10;
  p.bays_per_side = 30;
  p.middle_cross_aisles = 2;
  const TestSite s = generated(p);
  const auto d = build(s);
  // Each aisle is three enclosed segments.
  EXPECT_EQ(d->stats().regions, s.warehouse.aisles.size() * 3);
  EXPECT_EQ(d->stats().cut_cells, s.warehouse.aisles.size() * 3 * 2 * kMouthCells);
  const Checked c = expect_exact_from_random_sources(s, *d, 30, 3);
  EXPECT_GE(c.pairs, 2000u);
}

TEST(SiteDistances, FinerResolutionIsExact) {
  LayoutParams p;
  p.name = "fine";
  p.aisles = 6;
  p.bays_per_side = 20;
  p.aisle_width_m = 2.3;  // not a multiple of the cell: partly blocked edge cells
  const TestSite s = generated(p, 300, 0.25);
  const auto d = build(s);
  EXPECT_EQ(d->stats().regions, s.warehouse.aisles.size());
  const Checked c = expect_exact_from_random_sources(s, *d, 20, 4);
  EXPECT_GE(c.pairs, 2000u);
}

TEST(SiteDistances, MisdeclaredAislesStayExact) {
  // Aisle 1's corridor shifted onto a shelf (its sides are not walled: no
  // region), aisle 2's widened over aisle 3 (one region of two aisles and the
  // shelf between, 24 cut cells; aisle 3's own corridor then overlaps it and
  // is not used), aisle 4's extended into both cross aisles (the same region
  // as declared right).
  LayoutParams p;
  p.name = "misdeclared";
  p.aisles = 8;
  p.bays_per_side = 20;
  TestSite s = generated(p);
  std::vector<Aisle>& aisles = s.warehouse.aisles;
  aisles[0].corridor.min_x += 1.5;
  aisles[0].corridor.max_x += 1.5;
  aisles[1].corridor.max_x = aisles[2].corridor.max_x;
  aisles[3].corridor.min_y -= 4;
  aisles[3].corridor.max_y += 4;
  const auto d = build(s);
  EXPECT_EQ(d->stats().regions, aisles.size() - 2);
  EXPECT_EQ(d->stats().cut_cells, 4 * kMouthCells + (aisles.size() - 3) * 2 * kMouthCells);
  const Checked c = expect_exact_from_random_sources(s, *d, 30, 5);
  EXPECT_GE(c.pairs, 2000u);
}

TEST(SiteDistances, AnAisleCoveringTheWholeSiteIsExact) {
  // Every row of the whole map is "walled" by the map edge: one region with
  // no way out, so every pair comes from its in-region table.
  LayoutParams p;
  p.name = "whole";
  p.aisles = 4;
  p.bays_per_side = 10;
  TestSite s = generated(p, 200);
  s.warehouse.aisles.insert(s.warehouse.aisles.begin(), Aisle{99, s.warehouse.bounds});
  const auto d = build(s);
  EXPECT_EQ(d->stats().regions, 1u);
  EXPECT_EQ(d->stats().cut_cells, 0u);
  EXPECT_EQ(d->stats().open_rows, 0u);
  const Checked c = expect_exact_from_random_sources(s, *d, 30, 8);
  EXPECT_GE(c.pairs, 2000u);
}

TEST(SiteDistances, ClosedAndSplitAislesGiveUnreachableAndDetours) {
  // Aisle 2 is closed at both ends (its sites reach only each other); aisle 4
  // has a wall across its middle (its halves meet only around the outside).
  LayoutParams p;
  p.name = "closed";
  p.aisles = 6;
  p.bays_per_side = 20;
  auto w = generate_layout(p);
  ASSERT_TRUE(w.ok()) << w.error().message;
  const Rect a2 = w->aisles[1].corridor, a4 = w->aisles[3].corridor;
  w->walls.push_back(Rect{a2.min_x, a2.min_y, a2.max_x, a2.min_y + 0.5});
  w->walls.push_back(Rect{a2.min_x, a2.max_y - 0.5, a2.max_x, a2.max_y});
  const double mid = (a4.min_y + a4.max_y) / 2;
  w->walls.push_back(Rect{a4.min_x, mid, a4.max_x, mid + 0.5});
  OccupancyGrid grid = OccupancyGrid::from_warehouse(*w, 0.5);
  TestSite s{std::move(*w), std::move(grid), {}};
  s.sites = sites_of(s.warehouse, s.grid, 100, 6);
  const auto d = build(s);
  EXPECT_EQ(d->stats().regions, s.warehouse.aisles.size());
  const Checked c = expect_exact_from_random_sources(s, *d, 40, 6);
  EXPECT_GE(c.pairs, 2000u);

  // Explicitly: a face of aisle 2 to a station and to another face of aisle 2.
  const auto site_of = [&](uint32_t fid) {
    return *s.warehouse.fiducials.index_of(FiducialId{fid});
  };
  EXPECT_TRUE(std::isinf(d->distance(site_of(2001), site_of(1))));
  EXPECT_TRUE(std::isinf(d->distance(site_of(1), site_of(2005))));
  Reference ref(s);
  EXPECT_FALSE(std::isinf(d->distance(site_of(2001), site_of(2030))));
  EXPECT_EQ(d->distance(site_of(2001), site_of(2030)), ref.at(site_of(2001), site_of(2030)));
  // Across the wall in aisle 4: finite, and longer than the straight line.
  const size_t front = site_of(4001), back = site_of(4020);
  EXPECT_EQ(d->distance(front, back), ref.at(front, back));
  // Out of the aisle and back in through another: at least two aisle pitches
  // (5 m) more than the straight line.
  EXPECT_GT(d->distance(front, back), distance(s.sites[front], s.sites[back]) + 8);
}

TEST(SiteDistances, RosSlamMapIsExact) {
  const std::string dir = FLEETPICK_SOURCE_DIR "/scenarios/maps/aws-small-warehouse/";
  RosMapSources src{FLEETPICK_SOURCE_DIR "/data/maps/aws-robomaker-small-warehouse-002/map.yaml",
                    dir + "fiducials.csv",
                    dir + "bins.csv",
                    dir + "stations.csv",
                    {}};
  auto w = import_ros_map(src);
  ASSERT_TRUE(w.ok()) << w.error().message;
  OccupancyGrid grid = OccupancyGrid::from_warehouse(*w, 0.25);  // the scenario's resolution
  TestSite s{std::move(*w), std::move(grid), {}};
  s.sites = sites_of(s.warehouse, s.grid, 300, 7);
  const auto d = build(s);
  // No aisles in a SLAM map: every free site has its own row.
  EXPECT_EQ(d->stats().regions, 0u);
  EXPECT_EQ(d->stats().cut_cells, 0u);
  EXPECT_GT(d->stats().open_rows, s.warehouse.fiducials.size() / 2);
  const Checked c = expect_exact_from_random_sources(s, *d, 20, 7);
  EXPECT_GE(c.pairs, 2000u);
  EXPECT_GT(c.finite, 1000u);
  EXPECT_GT(c.infinite, 0u);
}

TEST(SiteDistances, SmallLayoutAllPairsAreExact) {
  LayoutParams p;
  p.name = "small";
  p.aisles = 3;
  p.bays_per_side = 6;
  p.chargers = 2;
  const TestSite s = generated(p, 120);
  const auto d = build(s);
  EXPECT_EQ(d->stats().regions, 3u);
  Reference ref(s);
  size_t pairs = 0;
  for (size_t a = 0; a < s.sites.size(); ++a)
    for (size_t b = 0; b < s.sites.size(); ++b, ++pairs)
      ASSERT_EQ(d->distance(a, b), ref.at(a, b)) << a << " -> " << b;
  EXPECT_GT(pairs, 20000u);
}

TEST(SiteDistances, ResultsDoNotDependOnThreads) {
  LayoutParams p;
  p.aisles = 8;
  p.bays_per_side = 15;
  const TestSite s = generated(p, 50);
  SiteDistancesOptions one;
  one.threads = 1;
  SiteDistancesOptions three;
  three.threads = 3;
  const auto d1 = build(s, one), d3 = build(s, three);
  for (size_t a = 0; a < s.sites.size(); ++a)
    for (size_t b = 0; b < s.sites.size(); ++b) ASSERT_EQ(d1->distance(a, b), d3->distance(a, b));
}

TEST(SiteDistances, ConcurrentQueriesAgreeWithSerialOnes) {
  const TestSite s = generated(LayoutParams{}, 50);
  const auto d = build(s);
  Rng rng(9, StreamKind::kReplication, 1);
  const auto n = static_cast<int64_t>(s.sites.size());
  std::vector<std::pair<size_t, size_t>> pairs(200000);
  for (auto& pr : pairs)
    pr = {static_cast<size_t>(rng.uniform_int(0, n - 1)),
          static_cast<size_t>(rng.uniform_int(0, n - 1))};
  std::vector<float> serial(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i)
    serial[i] = d->distance(pairs[i].first, pairs[i].second);
  // Two threads over the same pairs, in opposite orders, at the same time.
  std::vector<float> t1(pairs.size()), t2(pairs.size());
  {
    std::jthread a([&] {
      for (size_t i = 0; i < pairs.size(); ++i)
        t1[i] = d->distance(pairs[i].first, pairs[i].second);
    });
    std::jthread b([&] {
      for (size_t i = pairs.size(); i-- > 0;) t2[i] = d->distance(pairs[i].first, pairs[i].second);
    });
  }
  EXPECT_EQ(t1, serial);
  EXPECT_EQ(t2, serial);
}

TEST(SiteDistances, PlanMatchesTheBuiltStructure) {
  for (const int middle : {0, 1}) {
    LayoutParams p;
    p.middle_cross_aisles = middle;
    const TestSite s = generated(p, 40);
    const SiteDistancesPlan plan = SiteDistances::plan(s.grid, s.sites, s.warehouse.aisles);
    const auto d = build(s);
    EXPECT_EQ(plan.bytes, d->memory_bytes());
    EXPECT_EQ(plan.cut_cells, d->stats().cut_cells);
    EXPECT_EQ(plan.regions, d->stats().regions);
    // Below the all-pairs floats even here (the gap grows with bays per aisle).
    EXPECT_LT(d->memory_bytes(), s.sites.size() * s.sites.size() * sizeof(float));
  }
}

TEST(SiteDistances, NinetyNineByOneHundredTwoBaysStaysWellUnderOneGigabyte) {
  LayoutParams p;
  p.name = "large";
  p.aisles = 99;
  p.bays_per_side = 102;
  auto w = generate_layout(p);
  ASSERT_TRUE(w.ok()) << w.error().message;
  const OccupancyGrid grid = OccupancyGrid::from_warehouse(*w, 0.5);
  std::vector<Point2> sites;
  for (const Fiducial& f : w->fiducials.all()) sites.push_back(f.pose.position2d());
  const SiteDistancesPlan plan = SiteDistances::plan(grid, sites, w->aisles);
  EXPECT_EQ(plan.sites, 20202u);
  EXPECT_EQ(plan.regions, 99u);
  EXPECT_EQ(plan.cut_cells, 99u * 2 * kMouthCells);
  EXPECT_LE(plan.open_rows, w->stations.size());
  // The all-pairs matrix was 1.52 GiB; this is the rows of the cut cells.
  EXPECT_LT(plan.bytes, size_t{300} << 20) << plan.bytes;
  std::printf("99 x 102 bays: %zu sites, %zu cut cells, %zu open rows, %.1f MiB\n", plan.sites,
              plan.cut_cells, plan.open_rows, static_cast<double>(plan.bytes) / (1 << 20));
}

TEST(SiteDistances, OverTheMemoryLimitIsAnErrorNamingTheSizes) {
  LayoutParams p;
  p.name = "tiny-limit";
  const TestSite s = generated(p, 0);
  SiteDistancesOptions o;
  o.memory_limit_bytes = 1 << 20;
  auto d = SiteDistances::build(s.grid, s.sites, s.warehouse.aisles, o, "layout.yaml");
  ASSERT_FALSE(d.ok());
  const std::string& m = d.error().message;
  const std::string head =
      "layout.yaml: exact distances between " + std::to_string(s.sites.size()) + " sites need";
  EXPECT_EQ(m.rfind(head, 0), 0u) << m;
  EXPECT_NE(m.find("over the 1 MB limit"), std::string::npos) << m;
  // With no aisles every free site needs a full row: the old all-pairs size.
  const SiteDistancesPlan open = SiteDistances::plan(s.grid, s.sites, {});
  EXPECT_EQ(open.regions, 0u);
  EXPECT_EQ(open.open_rows, s.warehouse.fiducials.size());
  EXPECT_GE(open.bytes, open.open_rows * s.sites.size() * sizeof(float));
}

TEST(SiteDistances, ProgressIsMonotoneOnTheCallingThreadAndEndsAtOne) {
  const TestSite s = generated(LayoutParams{}, 0);
  std::vector<double> seen;
  bool other_thread = false;
  const auto me = std::this_thread::get_id();
  SiteDistancesOptions o;
  o.progress = [&](double f) {
    other_thread |= std::this_thread::get_id() != me;
    seen.push_back(f);
  };
  (void)build(s, o);
  ASSERT_FALSE(seen.empty());
  EXPECT_FALSE(other_thread);
  EXPECT_EQ(seen.back(), 1.0);
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_LE(seen[i - 1], seen[i]);
  EXPECT_GE(seen.front(), 0.0);
  EXPECT_LT(seen.size(), 400u);
}

}  // namespace
}  // namespace fleetpick
