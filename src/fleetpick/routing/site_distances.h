// SiteDistances: exact site-to-site grid distances for a whole site, in
// memory that grows with sites x aisle mouths instead of sites^2.
//
// Contract:
// - distance(a, b) is bit for bit the float that distance_field() gives from
//   site a's cell at site b's cell (8-connected, no corner cutting, integer
//   fixed-point costs): +inf if b cannot be reached, or if either site is
//   outside the grid or in a blocked cell; 0 for a == b on a free cell. It is
//   symmetric. These are the values SiteModel's all-pairs matrix holds.
// - Built once by build(); then immutable: every method is const and reads
//   only, so one instance may be queried from any number of threads at once.
// - A query allocates nothing and costs O(1) reads plus at most
//   max_cut_cells integer additions (12 for a 3 m aisle at 0.5 m).
// - The grid is snapshotted during build() and not referenced afterwards.
//
// Method (docs/routing.md, "Site distances"): each enclosed aisle segment (a
// run of an Aisle corridor whose sides are walled by blocked cells) is a
// region; its cut cells are the region cells with a step out of the region,
// so every path leaving the region passes one. Each cut cell gets one row of
// exact distances to every site, from a search on the grid with the region
// interiors replaced by their in-region cut-to-cut distances. Then
//   d(a, b) = min over cut cells c of region(a): d_region(a, c) + d(c, b),
// composed in the searches' integer units and converted to metres once, so it
// equals the single search exactly. Pairs in one region also get the
// in-region path, precomputed. Sites outside every region (stations, open
// floors, SLAM maps without aisles) get a full float row each: with no
// regions at all this is the all-pairs matrix.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/geometry/geometry.h"
#include "fleetpick/routing/routing.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

struct SiteDistancesOptions {
  // Workers for the build, the calling thread included (<= 0: one per
  // hardware thread). Results never depend on it.
  int threads = 2;
  // build() fails, before allocating, when memory_bytes() would exceed this.
  size_t memory_limit_bytes = size_t{1536} << 20;
  // A region with more cut cells than this is not used (its sites get full
  // rows): it bounds the additions per query.
  size_t max_cut_cells = 32;
  // Called on the calling thread with the fraction done (nondecreasing, 0 to
  // 1, ending with 1), a few hundred times at most.
  std::function<void(double)> progress;
};

// What build() will store for a site, known before any search.
struct SiteDistancesPlan {
  size_t sites = 0;
  size_t regions = 0;        // enclosed aisle segments used
  size_t region_sites = 0;   // sites inside them
  size_t cut_cells = 0;      // their cut cells: one integer row each
  size_t open_rows = 0;      // distinct cells of the other free sites: one float row each
  size_t overlay_cells = 0;  // free cells searched per row (region interiors left out)
  size_t bytes = 0;          // = memory_bytes() of the built structure
};

class SiteDistances {
 public:
  // `aisles` (Warehouse::aisles; may be empty) tell where regions may be.
  // Errors: the structure would exceed options.memory_limit_bytes (the
  // message, prefixed with `source`, gives the counts and sizes).
  static Result<std::unique_ptr<SiteDistances>> build(const OccupancyGrid& grid,
                                                      const std::vector<Point2>& sites,
                                                      const std::vector<Aisle>& aisles,
                                                      const SiteDistancesOptions& options = {},
                                                      std::string_view source = "site");
  // The counts and bytes build() would use, from the region analysis alone
  // (a few grid passes, no searches).
  static SiteDistancesPlan plan(const OccupancyGrid& grid, const std::vector<Point2>& sites,
                                const std::vector<Aisle>& aisles,
                                const SiteDistancesOptions& options = {});

  size_t site_count() const { return sites_.size(); }
  // Metres; see the contract above. REQUIRES a, b < site_count().
  float distance(size_t a, size_t b) const;
  // Bytes held: the object and the capacity of its tables. Build scratch
  // (about 9 bytes per grid cell per worker, freed before build() returns) is
  // not included.
  size_t memory_bytes() const;
  const SiteDistancesPlan& stats() const { return plan_; }

  SiteDistances(const SiteDistances&) = delete;
  SiteDistances& operator=(const SiteDistances&) = delete;

 private:
  SiteDistances() = default;
  struct Builder;
  // Fills plan.bytes from its counts and the local_ / direct_ sizes.
  static void count_bytes(SiteDistancesPlan& plan, size_t local, size_t direct);

  static constexpr int32_t kOpen = -1;
  static constexpr int32_t kInvalid = -2;
  struct SiteRef {
    int32_t region = kInvalid;  // a region index, kOpen or kInvalid
    uint32_t slot = 0;          // open: its row; in a region: its index among the region's sites
  };
  struct Region {
    uint32_t first_cut = 0;  // its cut cells are columns [first_cut, first_cut + cut_count)
    uint32_t cut_count = 0;
    uint32_t site_count = 0;
    size_t local_begin = 0;   // local_[local_begin + slot * cut_count + i]
    size_t direct_begin = 0;  // direct_[direct_begin + slot_a * site_count + slot_b]
  };

  double resolution_ = 0;
  std::vector<SiteRef> sites_;
  std::vector<Region> regions_;
  // By site, then cut cell: exact fixed-point distance from the cut cell to
  // the site (saturated at "unreachable"). Row stride cut_stride_ (a multiple
  // of 8). On 2 MiB boundaries (so rows start on a cache line); left
  // uninitialised until the build writes every entry.
  struct FreeDeleter {
    void operator()(uint64_t* p) const;
  };
  std::unique_ptr<uint64_t[], FreeDeleter> cut_rows_;
  size_t cut_rows_size_ = 0;
  size_t cut_stride_ = 0;
  // By open row, then site: metres.
  std::vector<float> open_rows_;
  // By region site, then the region's cut cell: in-region fixed-point distance.
  std::vector<uint64_t> local_;
  // By region, site pairs within it: metres (the exact distance, not only the
  // in-region one).
  std::vector<float> direct_;
  SiteDistancesPlan plan_;
};

}  // namespace fleetpick
