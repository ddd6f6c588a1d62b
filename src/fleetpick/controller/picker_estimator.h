// Picker position estimates from what a controller knows, for sites without
// a position feed (issue 7): where a picker logged in or was last seen, the
// site it was sent to and when, when it arrived, when it started picking and
// how many lines. Pure: no clock, no I/O; answers are functions of the facts
// fed in and the `now` asked about. The live world answers the WorldView's
// picker queries with it, and the twin can (pickers.position_knowledge:
// estimated) to show what the estimates cost.
//
// Assumptions (docs/server.md, "What the picker-position estimate assumes"):
//   - a sent picker walks from the last site it was known at straight
//     towards the target at `speed_mps`, starting when it was sent, and
//     stops there (a picker sent again mid-walk is taken to set off afresh
//     from that same last known site);
//   - a picker that arrived, or stands idle, is at that site;
//   - a service takes `mean_line_service` per line from when picking
//     started; the remainder is floored at 0.
// Distances are SiteModel grid distances between sites; positions are
// interpolated on the straight line between the two sites' points.
//
// Unknown pickers are answered as standing at the induction station with
// nothing to do. Cost: O(1) per fact and query.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "fleetpick/core/ids.h"
#include "fleetpick/core/time.h"
#include "fleetpick/geometry/geometry.h"
#include "fleetpick/site/site_model.h"

namespace fleetpick::controller {

class PickerEstimator {
 public:
  // `site` must outlive the estimator. REQUIRES speed_mps > 0.
  PickerEstimator(const SiteModel& site, double speed_mps, Millis mean_line_service);

  // Facts. `at`: unknown = the induction station.
  void logged_in(PickerId picker, std::optional<SiteId> at);
  void seen(PickerId picker, SiteId at);
  void sent(PickerId picker, SiteId target, Millis now);
  void arrived(PickerId picker);
  void picking_started(PickerId picker, int lines, Millis now);
  void stop_served(PickerId picker);

  // Answers (the WorldView's picker queries).
  Point2 position(PickerId picker, Millis now) const;
  double distance_to(PickerId picker, SiteId site, Millis now) const;
  Millis time_to_arrival(PickerId picker, Millis now) const;
  Millis service_remaining(PickerId picker, Millis now) const;

 private:
  struct Rec {
    uint32_t from = 0;  // last known site
    std::optional<uint32_t> target;
    Millis sent_at{0};
    std::optional<Millis> picking_since;
    int lines = 0;
  };
  Rec& rec(PickerId picker);
  const Rec* find(PickerId picker) const;
  // Metres walked towards the target by `now`, clamped to the walk.
  double walked(const Rec& r, Millis now) const;

  const SiteModel* site_;
  double speed_mps_;
  Millis mean_line_service_;
  std::vector<Rec> pickers_;
};

}  // namespace fleetpick::controller
