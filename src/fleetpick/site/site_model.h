// The immutable part of a site: the warehouse, its occupancy grid and the
// walking/driving distances between all sites (exact, without an all-pairs
// matrix: routing/site_distances.h) (fiducials, in FiducialTable
// order). Built once from a scenario's layout section and then shared
// read-only by concurrent runs (compare, replications), by the controller and
// by the world that moves robots and pickers over it.
//
// A site is a dense index 0..site_count()-1 of the fiducial table (SiteId);
// the printed marker number is fiducial(site).
//
// Thread safety: after build() every method is const and may be called from
// any number of threads at once.
#pragma once

#include <concepts>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/ids.h"
#include "fleetpick/orders/sequencing.h"
#include "fleetpick/routing/routing.h"
#include "fleetpick/routing/site_distances.h"
#include "fleetpick/site/layout.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

// A SiteModel site: the dense index of a fiducial (not its printed number).
using SiteId = TypedId<struct SiteTag>;

class SiteModel {
 public:
  // `progress`, if given, is called on this thread with the fraction of the
  // distances done (0 to 1), a few hundred times at most, ending at 1.
  static Result<std::unique_ptr<SiteModel>> build(
      const LayoutSection& layout, int threads = 2,
      const std::function<void(double)>& progress = nullptr);
  // For callers holding a whole scenario (sim::Scenario): only its layout
  // section is read.
  template <typename Scenario>
  requires requires(const Scenario& s) {
    { s.layout } -> std::convertible_to<const LayoutSection&>;
  }
  static Result<std::unique_ptr<SiteModel>> build(
      const Scenario& scenario, int threads = 2,
      const std::function<void(double)>& progress = nullptr) {
    return build(static_cast<const LayoutSection&>(scenario.layout), threads, progress);
  }

  const Warehouse& warehouse() const { return warehouse_; }
  const OccupancyGrid& grid() const { return *grid_; }
  size_t site_count() const { return points_.size(); }
  Point2 point(size_t site) const { return points_[site]; }
  FiducialId fiducial(size_t site) const { return warehouse_.fiducials.all()[site].id; }
  const StopPlace& place(size_t site) const { return places_[site]; }
  // Metres between two sites. REQUIRES: both reachable (validated at build).
  double distance(size_t a, size_t b) const { return distances_->distance(a, b); }
  // The layout's first station of each kind (the only one on a default
  // layout).
  size_t induction_site() const { return induction_site_; }
  size_t packing_site() const { return packing_site_; }
  // Every station of each kind, in layout order (front() is the site above);
  // never empty. Station j of a kind is index j here.
  const std::vector<size_t>& induction_sites() const { return induction_sites_; }
  const std::vector<size_t>& packing_sites() const { return packing_sites_; }
  const std::vector<std::string>& induction_names() const { return induction_names_; }
  const std::vector<std::string>& packing_names() const { return packing_names_; }
  // Site of each SKU index of the slotting (first bin holding it).
  size_t site_of_sku(size_t sku_index) const { return sku_sites_[sku_index]; }
  std::optional<size_t> site_of_sku(std::string_view sku) const;
  double build_seconds() const { return build_seconds_; }

 private:
  Warehouse warehouse_;
  std::unique_ptr<OccupancyGrid> grid_;
  std::vector<Point2> points_;
  std::vector<StopPlace> places_;
  std::unique_ptr<SiteDistances> distances_;
  std::vector<size_t> sku_sites_;
  size_t induction_site_ = 0;
  size_t packing_site_ = 0;
  std::vector<size_t> induction_sites_, packing_sites_;
  std::vector<std::string> induction_names_, packing_names_;
  double build_seconds_ = 0;
};

}  // namespace fleetpick
