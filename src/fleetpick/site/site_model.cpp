#include "fleetpick/site/site_model.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <utility>

#include "fleetpick/routing/site_distances.h"

namespace fleetpick {

Result<std::unique_ptr<SiteModel>> SiteModel::build(const LayoutSection& layout, int threads,
                                                    const std::function<void(double)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  auto site = std::unique_ptr<SiteModel>(new SiteModel());
  auto warehouse = load_site_warehouse(layout);
  if (!warehouse) return warehouse.error();
  site->warehouse_ = std::move(warehouse).value();
  const Warehouse& w = site->warehouse_;
  if (auto st = check_grid_size(w.bounds, layout.routing_resolution_m,
                                w.name + " (layout.routing_resolution)");
      !st)
    return st.error();
  site->grid_ = std::make_unique<OccupancyGrid>(
      OccupancyGrid::from_warehouse(w, layout.routing_resolution_m));
  if (auto st = validate_reachability(w, *site->grid_, w.name); !st) return st.error();

  const auto& fiducials = w.fiducials.all();
  const size_t n = fiducials.size();
  site->points_.reserve(n);
  for (const auto& f : fiducials) site->points_.push_back(f.pose.position2d());
  site->places_.assign(n, StopPlace{});
  for (const auto& bin : w.bins.all()) {
    const auto idx = w.fiducials.index_of(bin.fiducial);
    if (!idx) continue;
    site->places_[*idx].aisle = bin.code.aisle;
    site->places_[*idx].along = fiducials[*idx].pose.y;
  }
  auto inductions = w.stations_of(StationKind::kInduction);
  auto packings = w.stations_of(StationKind::kPacking);
  if (inductions.empty())
    return Error{fmt::format("{}: the layout has no induction station", w.name)};
  if (packings.empty()) return Error{fmt::format("{}: the layout has no packing station", w.name)};
  site->induction_site_ = *w.fiducials.index_of(inductions.front()->fiducial);
  site->packing_site_ = *w.fiducials.index_of(packings.front()->fiducial);
  for (const Station* st : inductions) {
    site->induction_sites_.push_back(*w.fiducials.index_of(st->fiducial));
    site->induction_names_.push_back(st->name);
  }
  for (const Station* st : packings) {
    site->packing_sites_.push_back(*w.fiducials.index_of(st->fiducial));
    site->packing_names_.push_back(st->name);
  }

  const auto& skus = w.slotting.skus();
  site->sku_sites_.resize(skus.size());
  for (size_t i = 0; i < skus.size(); ++i) {
    auto fid = w.fiducial_of_sku(skus[i]);
    if (!fid) return fid.error();
    site->sku_sites_[i] = *w.fiducials.index_of(*fid);
  }

  // Exact distances without all pairs (routing/site_distances.h): rows from
  // the aisle mouths plus in-aisle distances, composed in integers.
  SiteDistancesOptions options;
  options.threads = std::max(1, threads);
  if (progress) options.progress = progress;
  auto distances = SiteDistances::build(*site->grid_, site->points_, w.aisles, options, w.name);
  if (!distances) return distances.error();
  site->distances_ = std::move(distances).value();
  site->build_seconds_ =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return site;
}

std::optional<size_t> SiteModel::site_of_sku(std::string_view sku) const {
  const auto idx = warehouse_.slotting.sku_index(sku);
  if (!idx) return std::nullopt;
  return sku_sites_[*idx];
}

}  // namespace fleetpick
