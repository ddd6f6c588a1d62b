// SiteDistances: region analysis, in-region searches, overlay searches from
// the cut cells, and the composed queries. docs/routing.md ("Site distances")
// has the exactness argument.

#include "fleetpick/routing/site_distances.h"

#include <fmt/format.h>
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <thread>
#include <unordered_map>

#include "fleetpick/routing/search.h"

namespace fleetpick {

namespace ri = routing_internal;

namespace {

// Unreachable, in stored integer rows. Two of them still add up without
// overflow, and every real distance is far below: a shortest path visits a
// cell at most once, and 2^62 units are 3e9 diagonal steps, 60 times
// kMaxGridCells.
constexpr uint64_t kInf = uint64_t{1} << 62;
// Cut rows are stored by site in rows padded to kLine entries (one cache
// line), and computed kBlock at a time so that each site's part of a block is
// written as whole, adjacent cache lines (few pages touched per block).
constexpr size_t kLine = 8;
constexpr size_t kBlock = 32;

// An uninitialised array on 2 MiB boundaries, with transparent huge pages
// asked for (Linux; a refusal just leaves 4 KiB pages): the cut rows are
// written with a stride of a few kB, and with 4 KiB pages the page faults and
// TLB misses cost more than the searches that produce the rows.
constexpr size_t kHuge = size_t{2} << 20;
size_t huge_page_bytes(size_t count) {
  return (count * sizeof(uint64_t) + kHuge - 1) / kHuge * kHuge;
}
uint64_t* huge_page_array(size_t count) {
  const size_t bytes = huge_page_bytes(count);
  void* p = std::aligned_alloc(kHuge, bytes);
  if (!p) throw std::bad_alloc();
  (void)madvise(p, bytes, MADV_HUGEPAGE);
  return static_cast<uint64_t*>(p);
}

uint64_t saturate(uint64_t key) { return key >= kInf ? kInf : key; }

float metres(uint64_t key, double resolution) {
  return key >= kInf ? std::numeric_limits<float>::infinity()
                     : ri::to_metres_float(key, resolution);
}

// The cells whose centres lie in [lo, hi] along one axis (inclusive indices,
// clamped to [0, n)); empty when first > last.
std::pair<int, int> centre_span(double lo, double hi, double origin, double res, int n) {
  constexpr double kEps = 1e-9;
  const double first = std::ceil((lo - origin) / res - 0.5 - kEps);
  const double last = std::floor((hi - origin) / res - 0.5 + kEps);
  const auto clamp = [n](double v) {  // before the cast, so wild rectangles cannot overflow
    if (!(v >= -1.0)) return -1;      // also NaN
    return v > n ? n : static_cast<int>(v);
  };
  return {std::max(0, clamp(first)), std::min(n - 1, clamp(last))};
}

// Calls f(v) for every cell v one valid step from the free cell u.
template <typename F>
void for_each_step(const uint8_t* free, int64_t w, int64_t u, F&& f) {
  const bool e = free[u + 1], west = free[u - 1], n = free[u + w], s = free[u - w];
  if (e) f(u + 1, true);
  if (west) f(u - 1, true);
  if (n) f(u + w, true);
  if (s) f(u - w, true);
  if (n && e && free[u + w + 1]) f(u + w + 1, false);
  if (n && west && free[u + w - 1]) f(u + w - 1, false);
  if (s && e && free[u - w + 1]) f(u - w + 1, false);
  if (s && west && free[u - w - 1]) f(u - w - 1, false);
}

struct RegionPlan {
  int c0 = 0, c1 = 0, r0 = 0, r1 = 0;  // its cell rectangle, inclusive
  std::vector<uint32_t> cells;         // member (free) cells, padded indices, row-major
  std::vector<uint32_t> cuts;          // cut cells, ascending
  std::vector<uint32_t> sites;         // sites inside, ascending
};

// Everything build() decides before searching.
struct Analysis {
  explicit Analysis(const OccupancyGrid& grid) : padded(grid) {}

  ri::PaddedGrid padded;
  std::vector<uint32_t> site_cell;  // padded index, or ri::kNoCell
  std::vector<RegionPlan> regions;
  std::vector<int32_t> owner;           // by padded index: accepted region, or -1
  std::vector<int32_t> site_ref;        // by site: region index, -1 open, -2 not on a free cell
  std::vector<uint32_t> open_cells;     // distinct cells of open sites, first-seen order
  std::vector<uint32_t> site_open_row;  // by site: its row in open_cells (open sites)
  std::vector<uint32_t> region_slot;    // by site: index within its region
  size_t local_entries = 0, direct_entries = 0;
  SiteDistancesPlan plan;  // bytes not yet filled in
};

// Candidate regions of one aisle: the runs of its corridor whose lines
// (rows for an aisle along y, columns along x) are walled on both sides.
std::vector<RegionPlan> candidates(const OccupancyGrid& grid, const Rect& corridor) {
  std::vector<RegionPlan> out;
  if (grid.width() == 0 || grid.height() == 0) return out;
  // Plain ints, not structured bindings: lambdas below capture them, which
  // clang 14 does not allow for bindings.
  const std::pair<int, int> cols =
      centre_span(corridor.min_x, corridor.max_x, grid.origin().x, grid.resolution(), grid.width());
  const std::pair<int, int> rows = centre_span(corridor.min_y, corridor.max_y, grid.origin().y,
                                               grid.resolution(), grid.height());
  const int c0 = cols.first, c1 = cols.second, r0 = rows.first, r1 = rows.second;
  if (c0 > c1 || r0 > r1) return out;
  const bool along_y = (r1 - r0) >= (c1 - c0);
  const int lines_begin = along_y ? r0 : c0, lines_end = along_y ? r1 : c1;
  const auto walled = [&](int line) {
    return along_y ? !grid.is_free(Cell{c0 - 1, line}) && !grid.is_free(Cell{c1 + 1, line})
                   : !grid.is_free(Cell{line, r0 - 1}) && !grid.is_free(Cell{line, r1 + 1});
  };
  for (int line = lines_begin; line <= lines_end;) {
    if (!walled(line)) {
      ++line;
      continue;
    }
    int end = line;
    while (end + 1 <= lines_end && walled(end + 1)) ++end;
    RegionPlan r;
    if (along_y) {
      r.c0 = c0, r.c1 = c1, r.r0 = line, r.r1 = end;
    } else {
      r.c0 = line, r.c1 = end, r.r0 = r0, r.r1 = r1;
    }
    out.push_back(std::move(r));
    line = end + 1;
  }
  return out;
}

Analysis analyse(const OccupancyGrid& grid, const std::vector<Point2>& sites,
                 const std::vector<Aisle>& aisles, const SiteDistancesOptions& options) {
  Analysis an(grid);
  const ri::PaddedGrid& pg = an.padded;
  const uint8_t* free = pg.free_data();
  const int64_t w = pg.stride();
  const size_t n = sites.size();

  an.site_cell.assign(n, ri::kNoCell);
  for (size_t i = 0; i < n; ++i) {
    const auto cell = grid.cell_of(sites[i]);
    if (cell && grid.is_free(*cell)) an.site_cell[i] = pg.index(*cell);
  }
  // Sites sorted by cell, to find the sites inside a region quickly.
  std::vector<uint32_t> by_cell;
  for (size_t i = 0; i < n; ++i)
    if (an.site_cell[i] != ri::kNoCell) by_cell.push_back(static_cast<uint32_t>(i));
  std::sort(by_cell.begin(), by_cell.end(), [&](uint32_t a, uint32_t b) {
    return an.site_cell[a] != an.site_cell[b] ? an.site_cell[a] < an.site_cell[b] : a < b;
  });

  an.owner.assign(pg.size(), -1);
  for (const Aisle& aisle : aisles) {
    for (RegionPlan& r : candidates(grid, aisle.corridor)) {
      const int32_t id = static_cast<int32_t>(an.regions.size());
      bool overlaps = false;
      for (int row = r.r0; row <= r.r1 && !overlaps; ++row) {
        for (int col = r.c0; col <= r.c1; ++col) {
          const uint32_t i = pg.index(Cell{col, row});
          if (!free[i]) continue;
          if (an.owner[i] != -1) {
            overlaps = true;
            break;
          }
          r.cells.push_back(i);
        }
      }
      if (overlaps || r.cells.empty()) continue;
      for (uint32_t i : r.cells) an.owner[i] = id;
      // A cut cell has a step out of the region; a step into the region's
      // interior can only come from the region itself.
      for (uint32_t i : r.cells) {
        bool exits = false;
        for_each_step(free, w, i, [&](int64_t v, bool) { exits |= an.owner[v] != id; });
        if (exits) r.cuts.push_back(i);
      }
      size_t distinct = 0;
      for (int row = r.r0; row <= r.r1; ++row) {
        // Sites of this row of the rectangle: their cells form one padded range.
        const uint32_t lo = pg.index(Cell{r.c0, row}), hi = pg.index(Cell{r.c1, row});
        auto it = std::lower_bound(by_cell.begin(), by_cell.end(), lo,
                                   [&](uint32_t s, uint32_t v) { return an.site_cell[s] < v; });
        uint32_t last = ri::kNoCell;
        for (; it != by_cell.end() && an.site_cell[*it] <= hi; ++it) {
          r.sites.push_back(*it);
          if (an.site_cell[*it] != last) ++distinct;
          last = an.site_cell[*it];
        }
      }
      // Worth it only when the region's cut rows replace more site rows.
      if (r.cuts.size() > options.max_cut_cells || r.cuts.size() >= distinct) {
        for (uint32_t i : r.cells) an.owner[i] = -1;
        continue;
      }
      std::sort(r.sites.begin(), r.sites.end());
      an.regions.push_back(std::move(r));
    }
  }

  an.site_ref.assign(n, -2);
  an.site_open_row.assign(n, 0);
  an.region_slot.assign(n, 0);
  for (size_t r = 0; r < an.regions.size(); ++r) {
    const auto& s = an.regions[r].sites;
    for (size_t j = 0; j < s.size(); ++j) {
      an.site_ref[s[j]] = static_cast<int32_t>(r);
      an.region_slot[s[j]] = static_cast<uint32_t>(j);
    }
  }
  // Open sites: one row per distinct cell, in order of first site.
  std::unordered_map<uint32_t, uint32_t> open_row_of_cell;
  for (size_t i = 0; i < n; ++i) {
    const uint32_t cell = an.site_cell[i];
    if (cell == ri::kNoCell || an.owner[cell] != -1) continue;
    an.site_ref[i] = -1;
    const auto [it, added] =
        open_row_of_cell.try_emplace(cell, static_cast<uint32_t>(an.open_cells.size()));
    if (added) an.open_cells.push_back(cell);
    an.site_open_row[i] = it->second;
  }

  SiteDistancesPlan& p = an.plan;
  p.sites = n;
  p.regions = an.regions.size();
  size_t interior = 0, local = 0, direct = 0;
  for (const RegionPlan& r : an.regions) {
    p.region_sites += r.sites.size();
    p.cut_cells += r.cuts.size();
    interior += r.cells.size() - r.cuts.size();
    local += r.sites.size() * r.cuts.size();
    direct += r.sites.size() * r.sites.size();
  }
  p.open_rows = an.open_cells.size();
  p.overlay_cells = grid.free_cell_count() - interior;
  an.local_entries = local;
  an.direct_entries = direct;
  return an;
}

// Runs task(t, worker) for t in [0, count) on `workers` threads (the calling
// thread is worker 0); after_own() runs on the calling thread after each of
// its tasks. Each task writes only its own outputs, so results do not depend
// on which worker ran what.
template <typename Task, typename After>
void parallel_tasks(size_t count, size_t workers, Task&& task, After&& after_own) {
  std::atomic<size_t> next{0};
  const auto work = [&](size_t worker) {
    for (size_t t = next++; t < count; t = next++) {
      task(t, worker);
      if (worker == 0) after_own();
    }
  };
  std::vector<std::jthread> pool;
  for (size_t k = 1; k < workers; ++k) pool.emplace_back([&, k] { work(k); });
  work(0);
}

// The fraction of the build done, reported from the calling thread.
class Progress {
 public:
  Progress(const std::function<void(double)>& fn, double total) : fn_(fn), total_(total) {}
  void add(double units) { done_.fetch_add(units, std::memory_order_relaxed); }
  void report() {
    if (!fn_) return;
    const double f = std::min(1.0, total_ > 0 ? done_.load(std::memory_order_relaxed) / total_ : 0);
    if (f >= last_ + 0.005) {
      last_ = f;
      fn_(f);
    }
  }
  void finish() {
    if (fn_) fn_(1.0);
  }

 private:
  const std::function<void(double)>& fn_;
  double total_;
  std::atomic<double> done_{0};
  double last_ = 0;
};

}  // namespace

struct SiteDistances::Builder {
  Analysis& an;
  SiteDistances& out;
  size_t workers;
  Progress& progress;

  // Per region: in-region distances among its cut cells (k x k), and the
  // edges of it that the overlay needs (edges of cut i: [begin[i], begin[i+1])).
  std::vector<std::vector<uint64_t>> clique;
  struct Edge {
    uint32_t to;  // padded index
    uint64_t cost;
  };
  std::vector<std::vector<uint32_t>> edge_begin;
  std::vector<std::vector<Edge>> clique_edges;
  // All cut cells by global index (region by region), and sorted for lookup.
  std::vector<uint32_t> cut_cell;
  std::vector<uint32_t> cut_region;
  std::vector<std::pair<uint32_t, uint32_t>> cut_lookup;  // (padded index, global cut)
  std::vector<uint8_t> node;                              // 0 no, 1 open cell, 2 cut cell

  // A region's cells as a small grid of their own (non-members blocked),
  // for searches confined to the region with ri::dijkstra itself. Its corner
  // checks see the true free flags: the two cells beside a diagonal step
  // between members lie in the region's rectangle, whose free cells are all
  // members.
  struct LocalGrid {
    LocalGrid(const Analysis& an, const RegionPlan& r)
        : grid(Point2{0, 0}, 1.0, r.c1 - r.c0 + 1, r.r1 - r.r0 + 1), padded(grid_init(an, r)) {}
    const OccupancyGrid& grid_init(const Analysis& an, const RegionPlan& r) {
      for (int row = 0; row < grid.height(); ++row)
        for (int col = 0; col < grid.width(); ++col) grid.set_blocked(Cell{col, row}, true);
      c0 = r.c0, r0 = r.r0;
      for (uint32_t i : r.cells) {
        const Cell c = an.padded.cell_at(i);
        grid.set_blocked(Cell{c.col - c0, c.row - r0}, false);
      }
      return grid;
    }
    uint32_t local(const Analysis& an, uint32_t global) const {
      const Cell c = an.padded.cell_at(global);
      return padded.index(Cell{c.col - c0, c.row - r0});
    }
    int c0 = 0, r0 = 0;
    OccupancyGrid grid;
    ri::PaddedGrid padded;
  };

  // Region r's cut cells to everything in it: the cliques and local_.
  void local_from_cuts(size_t r, ri::SearchScratch& scratch) {
    const RegionPlan& rp = an.regions[r];
    const Region& reg = out.regions_[r];
    const LocalGrid lg(an, rp);
    const size_t k = rp.cuts.size();
    std::vector<uint64_t>& cl = clique[r];
    cl.assign(k * k, kInf);
    for (size_t i = 0; i < k; ++i) {
      ri::dijkstra(lg.padded, lg.local(an, rp.cuts[i]), scratch, [](uint32_t) { return true; });
      for (size_t j = 0; j < k; ++j)
        cl[i * k + j] = saturate(scratch.dist[lg.local(an, rp.cuts[j])]);
      for (size_t s = 0; s < rp.sites.size(); ++s)
        out.local_[reg.local_begin + s * k + i] =
            saturate(scratch.dist[lg.local(an, an.site_cell[rp.sites[s]])]);
    }
    prune_clique(r);
  }

  // The edges of region r's clique that the overlay search needs: an edge
  // i -> j is left out when a grid step between the two cells costs the same
  // (the overlay has that step), or when some other cut cell m gives
  // d(i, m) + d(m, j) <= d(i, j). Both parts are then strictly shorter than
  // d(i, j) (distinct cells are >= one step apart), so by induction on the
  // length every left-out edge is still a path of kept edges and steps.
  void prune_clique(size_t r) {
    const RegionPlan& rp = an.regions[r];
    const std::vector<uint64_t>& cl = clique[r];
    const size_t k = rp.cuts.size();
    const uint8_t* free = an.padded.free_data();
    const int64_t w = an.padded.stride();
    std::vector<uint32_t>& begin = edge_begin[r];
    std::vector<Edge>& edges = clique_edges[r];
    begin.assign(k + 1, 0);
    for (size_t i = 0; i < k; ++i) {
      begin[i] = static_cast<uint32_t>(edges.size());
      for (size_t j = 0; j < k; ++j) {
        const uint64_t d = cl[i * k + j];
        if (j == i || d >= kInf) continue;
        bool redundant = false;
        for_each_step(free, w, rp.cuts[i], [&](int64_t v, bool straight) {
          redundant |= v == rp.cuts[j] && d == (straight ? ri::kStraight : ri::kDiagonal);
        });
        for (size_t m = 0; m < k && !redundant; ++m)
          redundant = m != i && m != j && cl[i * k + m] + cl[m * k + j] <= d;
        if (!redundant) edges.push_back(Edge{rp.cuts[j], d});
      }
    }
    begin[k] = static_cast<uint32_t>(edges.size());
  }

  struct OverlayScratch {
    std::vector<uint64_t> dist;  // by padded index; ri::kUnreached outside the last search
    std::vector<uint32_t> touched;
    ri::RingQueue straight, diagonal;
    std::vector<ri::QueueEntry> heap;  // clique edges: arbitrary costs
    std::vector<uint64_t> cut_dist;    // by global cut, after a search
  };

  // Exact Dijkstra over the overlay: open and cut cells with their grid
  // steps, plus each region's cut-to-cut distances as edges. Grid steps cost
  // two values (a FIFO each, as in ri::dijkstra); clique edges go to a heap.
  // Cells settle in nondecreasing key order, so each FIFO stays sorted and
  // the minimum is the least of the three heads.
  void overlay_search(uint32_t source, OverlayScratch& s) const {
    uint64_t* dist = s.dist.data();
    for (uint32_t i : s.touched) dist[i] = ri::kUnreached;
    s.touched.clear();
    s.straight.clear();
    s.diagonal.clear();
    s.heap.clear();
    const auto heap_after = [](const ri::QueueEntry& a, const ri::QueueEntry& b) {
      return a.key > b.key;
    };
    const uint8_t* free = an.padded.free_data();
    const uint8_t* nd = node.data();
    const int64_t w = an.padded.stride();

    dist[source] = 0;
    s.touched.push_back(source);
    s.straight.push({0, source});
    while (true) {
      // The least of the three heads; the straight FIFO wins ties (any choice is exact).
      int from = -1;
      uint64_t best = ri::kUnreached;
      if (!s.straight.empty()) from = 0, best = s.straight.front().key;
      if (!s.diagonal.empty() && s.diagonal.front().key < best)
        from = 1, best = s.diagonal.front().key;
      if (!s.heap.empty() && s.heap.front().key < best) from = 2, best = s.heap.front().key;
      if (from < 0) break;
      ri::QueueEntry e;
      if (from == 0) {
        e = s.straight.front();
        s.straight.pop();
      } else if (from == 1) {
        e = s.diagonal.front();
        s.diagonal.pop();
      } else {
        e = s.heap.front();
        std::pop_heap(s.heap.begin(), s.heap.end(), heap_after);
        s.heap.pop_back();
      }
      if (e.key != dist[e.index]) continue;

      const int64_t u = e.index;
      const uint64_t ks = e.key + ri::kStraight, kd = e.key + ri::kDiagonal;
      // Inlined by hand: through a generic visitor the compiler kept the
      // relaxation out of line, a fifth of the build time.
      const auto relax = [&](ri::RingQueue & q, int64_t v, uint64_t key)
          __attribute__((always_inline)) {
        if (nd[v] && key < dist[v]) {
          if (dist[v] == ri::kUnreached) s.touched.push_back(static_cast<uint32_t>(v));
          dist[v] = key;
          q.push({key, static_cast<uint32_t>(v)});
        }
      };
      const bool east = free[u + 1], west = free[u - 1], north = free[u + w], south = free[u - w];
      if (east) relax(s.straight, u + 1, ks);
      if (west) relax(s.straight, u - 1, ks);
      if (north) relax(s.straight, u + w, ks);
      if (south) relax(s.straight, u - w, ks);
      // No corner cutting, as in ri::dijkstra.
      if (north && east && free[u + w + 1]) relax(s.diagonal, u + w + 1, kd);
      if (north && west && free[u + w - 1]) relax(s.diagonal, u + w - 1, kd);
      if (south && east && free[u - w + 1]) relax(s.diagonal, u - w + 1, kd);
      if (south && west && free[u - w - 1]) relax(s.diagonal, u - w - 1, kd);
      if (nd[u] == 2) {
        const auto it = std::lower_bound(cut_lookup.begin(), cut_lookup.end(),
                                         std::pair{static_cast<uint32_t>(u), uint32_t{0}});
        const uint32_t g = it->second, r = cut_region[g];
        const uint32_t i = g - out.regions_[r].first_cut;
        const std::vector<Edge>& edges = clique_edges[r];
        for (uint32_t x = edge_begin[r][i]; x < edge_begin[r][i + 1]; ++x) {
          const uint32_t v = edges[x].to;
          const uint64_t key = e.key + edges[x].cost;
          if (key < dist[v]) {
            if (dist[v] == ri::kUnreached) s.touched.push_back(v);
            dist[v] = key;
            s.heap.push_back({key, v});
            std::push_heap(s.heap.begin(), s.heap.end(), heap_after);
          }
        }
      }
    }
    for (size_t g = 0; g < cut_cell.size(); ++g) s.cut_dist[g] = saturate(dist[cut_cell[g]]);
  }

  // After overlay_search: the exact distance from its source to site b.
  uint64_t to_site(size_t b, const OverlayScratch& s) const {
    const SiteRef ref = out.sites_[b];
    if (ref.region == kInvalid) return kInf;
    if (ref.region == kOpen) return saturate(s.dist[an.site_cell[b]]);
    const Region& reg = out.regions_[static_cast<size_t>(ref.region)];
    if (reg.cut_count == 0) return kInf;  // no way into its region
    const uint64_t* cd = &s.cut_dist[reg.first_cut];
    const uint64_t* l =
        &out.local_[reg.local_begin + static_cast<size_t>(ref.slot) * reg.cut_count];
    uint64_t best = kInf;
    for (uint32_t i = 0; i < reg.cut_count; ++i) best = std::min(best, cd[i] + l[i]);
    return saturate(best);
  }

  // Region r's direct table: for each pair of its sites the in-region
  // distance or the way out through a cut cell, whichever is shorter.
  void direct_pairs(size_t r, ri::SearchScratch& scratch) {
    const RegionPlan& rp = an.regions[r];
    const Region& reg = out.regions_[r];
    const LocalGrid lg(an, rp);
    const size_t m = rp.sites.size(), k = reg.cut_count;
    const uint64_t* rows = out.cut_rows_.get();
    float* table = &out.direct_[reg.direct_begin];
    // Row a is filled from a on and mirrored (distances are symmetric), so
    // the entries before a are already there when a comes.
    for (size_t a = 0; a < m; ++a) {
      const uint32_t cell = an.site_cell[rp.sites[a]];
      if (a > 0 && an.site_cell[rp.sites[a - 1]] == cell) {
        // Same cell as the previous site: the same distances.
        for (size_t b = 0; b < m; ++b) {
          table[a * m + b] = table[(a - 1) * m + b];
          table[b * m + a] = table[b * m + a - 1];
        }
        continue;
      }
      ri::dijkstra(lg.padded, lg.local(an, cell), scratch, [](uint32_t) { return true; });
      // A region without cuts (an aisle that covers the whole site) has no
      // local rows and no cut rows: the in-region search is the distance.
      const uint64_t* l = k > 0 ? out.local_.data() + reg.local_begin + a * k : nullptr;
      for (size_t b = a; b < m; ++b) {
        uint64_t best = saturate(scratch.dist[lg.local(an, an.site_cell[rp.sites[b]])]);
        if (k > 0) {
          const uint64_t* t =
              rows + static_cast<size_t>(rp.sites[b]) * out.cut_stride_ + reg.first_cut;
          for (size_t i = 0; i < k; ++i) best = std::min(best, l[i] + t[i]);
        }
        table[a * m + b] = table[b * m + a] = metres(best, out.resolution_);
      }
    }
  }

  void run() {
    const size_t n = out.sites_.size();
    const size_t nregions = an.regions.size();

    // Phase 1: in-region searches from the cut cells.
    clique.resize(nregions);
    edge_begin.resize(nregions);
    clique_edges.resize(nregions);
    std::vector<ri::SearchScratch> scratch(workers);
    parallel_tasks(
        nregions, workers,
        [&](size_t r, size_t wk) {
          local_from_cuts(r, scratch[wk]);
          progress.add(static_cast<double>(an.regions[r].cuts.size() * an.regions[r].cells.size()));
        },
        [&] { progress.report(); });

    // Phase 2: one overlay search per cut cell (blocks of kBlock, written as
    // one cache line per site) and per open row.
    node.assign(an.padded.size(), 0);
    for (size_t i = 0; i < node.size(); ++i)
      if (an.padded.is_free(static_cast<uint32_t>(i)) && an.owner[i] == -1) node[i] = 1;
    for (size_t r = 0; r < nregions; ++r)
      for (uint32_t c : an.regions[r].cuts) {
        node[c] = 2;
        cut_lookup.push_back({c, static_cast<uint32_t>(cut_cell.size())});
        cut_cell.push_back(c);
        cut_region.push_back(static_cast<uint32_t>(r));
      }
    std::sort(cut_lookup.begin(), cut_lookup.end());

    const size_t cut_blocks = (cut_cell.size() + kBlock - 1) / kBlock;
    const size_t open = an.open_cells.size();
    std::vector<OverlayScratch> os(workers);
    std::vector<std::vector<uint64_t>> block(workers);
    for (size_t wk = 0; wk < workers; ++wk) {
      os[wk].dist.assign(an.padded.size(), ri::kUnreached);
      os[wk].cut_dist.assign(cut_cell.size(), kInf);
    }
    const double overlay = static_cast<double>(an.plan.overlay_cells);
    uint64_t* rows = out.cut_rows_.get();
    parallel_tasks(
        cut_blocks + open, workers,
        [&](size_t t, size_t wk) {
          OverlayScratch& s = os[wk];
          if (t < cut_blocks) {
            const size_t g0 = t * kBlock, g1 = std::min(cut_cell.size(), g0 + kBlock);
            const size_t width = std::min(kBlock, out.cut_stride_ - g0);  // a multiple of kLine
            std::vector<uint64_t>& buf = block[wk];
            buf.assign(n * kBlock, kInf);
            for (size_t g = g0; g < g1; ++g) {
              overlay_search(cut_cell[g], s);
              for (size_t b = 0; b < n; ++b) buf[b * kBlock + (g - g0)] = to_site(b, s);
            }
            // Loops, not copy_n: a memmove call per site cost more than the copy.
            for (size_t b = 0; b < n; ++b) {
              const uint64_t* from = &buf[b * kBlock];
              uint64_t* to = rows + b * out.cut_stride_ + g0;
              for (size_t line = 0; line < width; line += kLine)
                for (size_t j = 0; j < kLine; ++j) to[line + j] = from[line + j];
            }
            progress.add(overlay * static_cast<double>(g1 - g0));
          } else {
            const size_t o = t - cut_blocks;
            overlay_search(an.open_cells[o], s);
            float* row = &out.open_rows_[o * n];
            for (size_t b = 0; b < n; ++b) row[b] = metres(to_site(b, s), out.resolution_);
            progress.add(overlay);
          }
        },
        [&] { progress.report(); });
    os.clear();
    block.clear();

    // Phase 3: pairs within each region.
    parallel_tasks(
        nregions, workers,
        [&](size_t r, size_t wk) {
          direct_pairs(r, scratch[wk]);
          progress.add(
              static_cast<double>(an.regions[r].sites.size() * an.regions[r].cells.size()));
        },
        [&] { progress.report(); });
  }
};

void SiteDistances::count_bytes(SiteDistancesPlan& p, size_t local, size_t direct) {
  const size_t n = p.sites;
  const size_t stride = (p.cut_cells + kLine - 1) / kLine * kLine;
  p.bytes = sizeof(SiteDistances) + n * sizeof(SiteRef) + p.regions * sizeof(Region) +
            (p.cut_cells > 0 ? huge_page_bytes(n * stride) : 0) + p.open_rows * n * sizeof(float) +
            local * sizeof(uint64_t) + direct * sizeof(float);
}

SiteDistancesPlan SiteDistances::plan(const OccupancyGrid& grid, const std::vector<Point2>& sites,
                                      const std::vector<Aisle>& aisles,
                                      const SiteDistancesOptions& options) {
  Analysis an = analyse(grid, sites, aisles, options);
  count_bytes(an.plan, an.local_entries, an.direct_entries);
  return an.plan;
}

Result<std::unique_ptr<SiteDistances>> SiteDistances::build(const OccupancyGrid& grid,
                                                            const std::vector<Point2>& sites,
                                                            const std::vector<Aisle>& aisles,
                                                            const SiteDistancesOptions& options,
                                                            std::string_view source) {
  Analysis an = analyse(grid, sites, aisles, options);
  count_bytes(an.plan, an.local_entries, an.direct_entries);
  const SiteDistancesPlan& p = an.plan;
  if (p.bytes > options.memory_limit_bytes) {
    return Error{fmt::format(
        "{}: exact distances between {} sites need {} MB ({} aisle-mouth cells x {} sites x 8 B "
        "in {} enclosed aisle segments, {} sites outside them x {} sites x 4 B), over the {} MB "
        "limit",
        source, p.sites, p.bytes >> 20, p.cut_cells, p.sites, p.regions, p.open_rows, p.sites,
        options.memory_limit_bytes >> 20)};
  }

  auto out = std::unique_ptr<SiteDistances>(new SiteDistances());
  const size_t n = sites.size();
  out->resolution_ = grid.resolution();
  out->plan_ = p;
  out->sites_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    SiteRef& s = out->sites_[i];
    s.region = an.site_ref[i];
    s.slot = s.region == kOpen ? an.site_open_row[i] : s.region >= 0 ? an.region_slot[i] : 0;
  }
  size_t cuts = 0, local = 0, direct = 0;
  out->regions_.resize(an.regions.size());
  for (size_t r = 0; r < an.regions.size(); ++r) {
    Region& reg = out->regions_[r];
    const RegionPlan& rp = an.regions[r];
    reg.first_cut = static_cast<uint32_t>(cuts);
    reg.cut_count = static_cast<uint32_t>(rp.cuts.size());
    reg.site_count = static_cast<uint32_t>(rp.sites.size());
    reg.local_begin = local;
    reg.direct_begin = direct;
    cuts += rp.cuts.size();
    local += rp.sites.size() * rp.cuts.size();
    direct += rp.sites.size() * rp.sites.size();
  }
  out->cut_stride_ = (cuts + kLine - 1) / kLine * kLine;
  if (cuts > 0) {
    // Every entry is written by phase 2 (its blocks cover the whole stride).
    out->cut_rows_size_ = n * out->cut_stride_;
    // Rows start on cache lines (the array on 2 MiB), so the blocks that two
    // workers write never share a line.
    out->cut_rows_.reset(huge_page_array(out->cut_rows_size_));
  }
  out->open_rows_.assign(p.open_rows * n, std::numeric_limits<float>::infinity());
  out->local_.assign(local, kInf);
  out->direct_.assign(direct, std::numeric_limits<float>::infinity());

  const double region_work = [&] {
    double sum = 0;
    for (const RegionPlan& r : an.regions)
      sum += static_cast<double>((r.cuts.size() + r.sites.size()) * r.cells.size());
    return sum;
  }();
  Progress progress(options.progress,
                    region_work + static_cast<double>(p.overlay_cells) *
                                      static_cast<double>(p.cut_cells + p.open_rows));
  size_t workers = options.threads > 0 ? static_cast<size_t>(options.threads)
                                       : std::max<size_t>(1, std::thread::hardware_concurrency());
  Builder builder{an, *out, std::max<size_t>(1, workers), progress, {}, {}, {}, {}, {}, {}, {}};
  builder.run();
  progress.finish();
  return out;
}

void SiteDistances::FreeDeleter::operator()(uint64_t* p) const { std::free(p); }

size_t SiteDistances::memory_bytes() const {
  return sizeof(*this) + sites_.capacity() * sizeof(SiteRef) +
         regions_.capacity() * sizeof(Region) + (cut_rows_ ? huge_page_bytes(cut_rows_size_) : 0) +
         open_rows_.capacity() * sizeof(float) + local_.capacity() * sizeof(uint64_t) +
         direct_.capacity() * sizeof(float);
}

float SiteDistances::distance(size_t a, size_t b) const {
  const SiteRef sa = sites_[a], sb = sites_[b];
  if (sa.region == kInvalid || sb.region == kInvalid) return std::numeric_limits<float>::infinity();
  if (a == b) return 0.0f;
  const size_t n = sites_.size();
  // Distances are symmetric, so an open row answers from either end.
  if (sa.region == kOpen) return open_rows_[static_cast<size_t>(sa.slot) * n + b];
  if (sb.region == kOpen) return open_rows_[static_cast<size_t>(sb.slot) * n + a];
  const Region& r = regions_[static_cast<size_t>(sa.region)];
  if (sa.region == sb.region)
    return direct_[r.direct_begin + static_cast<size_t>(sa.slot) * r.site_count + sb.slot];
  // Every path out of a's region passes one of its cut cells.
  if (r.cut_count == 0) return std::numeric_limits<float>::infinity();
  const uint64_t* l = &local_[r.local_begin + static_cast<size_t>(sa.slot) * r.cut_count];
  const uint64_t* t = cut_rows_.get() + b * cut_stride_ + r.first_cut;
  uint64_t best = kInf;
  for (uint32_t i = 0; i < r.cut_count; ++i) best = std::min(best, l[i] + t[i]);
  return metres(best, resolution_);
}

}  // namespace fleetpick
