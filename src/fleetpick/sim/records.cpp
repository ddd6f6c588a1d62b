#include "fleetpick/sim/records.h"

#include <fmt/format.h>

#include <algorithm>

#include "fleetpick/core/sort.h"

namespace fleetpick::sim {

void RunStats::add(const VisitRecord& v) {
  const double dwell_s = to_seconds(v.dwell());
  if (v.site >= by_site_.size()) by_site_.resize(v.site + 1);
  SiteStats& site = by_site_[v.site];
  ++site.visits;
  site.dwell_sum_s += dwell_s;
  site.dwell_max_s = std::max(site.dwell_max_s, dwell_s);
  if (!v.served) ++site.skips;

  if (v.dwell_end >= warm_up_) {
    ++visits;
    dwell_total_s += dwell_s;
    if (!v.served) ++skips;
    if (!v.served && v.skips_before == 1) ++skipped_twice;
    if (v.return_visit) {
      ++returns;
      return_dwell_s += dwell_s;
    }
    dwell_code_.push_back(2 * v.dwell().count() + (v.served ? 1 : 0));
  }

  if (violation_) return;
  if (v.dwell_end < v.arrival || v.service_end < v.dwell_end) {
    violation_ = fmt::format("visit of robot {} at fiducial {} goes back in time", v.robot,
                             v.fiducial.value);
    return;
  }
  // Intervals are half-open [start, end): touching ones do not overlap.
  if (v.robot >= robot_free_.size()) robot_free_.resize(v.robot + 1, Millis{0});
  if (v.arrival < robot_free_[v.robot]) {
    violation_ =
        fmt::format("robot {} is at two stops at once (t={} ms)", v.robot, v.arrival.count());
    return;
  }
  robot_free_[v.robot] = v.service_end;
  latest_dwell_end_ = std::max(latest_dwell_end_, v.dwell_end);
  if (!v.served) return;
  if (v.picker < 0) {
    violation_ = fmt::format("a served visit of robot {} has no picker", v.robot);
    return;
  }
  const auto p = static_cast<size_t>(v.picker);
  if (p >= picker_free_.size()) picker_free_.resize(p + 1, Millis{0});
  if (v.dwell_end < picker_free_[p]) {
    violation_ =
        fmt::format("picker {} serves two robots at once (t={} ms)", p, v.dwell_end.count());
    return;
  }
  picker_free_[p] = v.service_end;
  served_lines_ += v.lines;
  serving_.emplace_back(v.service_end, v.lines);
  // A visit booked at t ends no later than the run, so a service ending
  // before the latest dwell end ended within it. About one entry a picker
  // survives each prune.
  if (serving_.size() >= 2 * picker_free_.size() + 64)
    std::erase_if(serving_, [&](const auto& s) { return s.first < latest_dwell_end_; });
}

void RunStats::add(const OrderRecord& o) {
  const bool packed_in_window = o.packed && *o.packed >= warm_up_;
  if (packed_in_window) {
    ++orders_completed;
    cycle_ms_.push_back((*o.packed - o.release).count());
    if (o.due.count() > 0 && *o.packed > o.due) ++orders_late_packed;
  }
  if (o.release >= warm_up_)
    ++orders_released;
  else if (!o.packed || *o.packed >= warm_up_)
    ++orders_open_at_warm_up;
  if (!o.packed) {
    ++orders_open;
    if (o.due.count() > 0) open_dues_.push_back(o.due);
  }

  if (violation_) return;
  if (o.lines_picked > o.lines)
    violation_ =
        fmt::format("order {}: {} of {} lines picked", o.external_id, o.lines_picked, o.lines);
  else if (o.packed && o.lines_picked != o.lines)
    violation_ = fmt::format("order {} packed with {} of {} lines picked", o.external_id,
                             o.lines_picked, o.lines);
  else if (o.inducted && *o.inducted < o.release)
    violation_ = fmt::format("order {} inducted before its release", o.external_id);
  else if (o.packed && (!o.inducted || *o.packed < *o.inducted))
    violation_ = fmt::format("order {} packed before induction", o.external_id);
  order_lines_picked_ += o.lines_picked;
}

std::vector<double> RunStats::dwells_s(bool served_only) const {
  std::vector<int64_t> codes = dwell_code_;
  sort_ascending(codes);
  std::vector<double> out;
  out.reserve(codes.size());
  for (int64_t c : codes)
    if (!served_only || (c & 1) != 0) out.push_back(to_seconds(Millis{c >> 1}));
  return out;
}

std::vector<double> RunStats::cycle_times_s() const {
  std::vector<int64_t> ms = cycle_ms_;
  sort_ascending(ms);
  std::vector<double> out;
  out.reserve(ms.size());
  for (int64_t c : ms) out.push_back(to_seconds(Millis{c}));
  return out;
}

int64_t RunStats::orders_late(Millis horizon) const {
  int64_t late = orders_late_packed;
  for (Millis due : open_dues_) late += horizon > due ? 1 : 0;
  return late;
}

Status RunStats::check(Millis horizon, int64_t lines_picked) const {
  if (violation_) return Error{*violation_};
  if (order_lines_picked_ != lines_picked)
    return Error{"line counts disagree between orders and totals"};
  // Served visits whose service ends after the horizon were started but their
  // lines are not picked within the shift.
  int64_t unfinished = 0;
  for (const auto& [end, lines] : serving_)
    if (end >= horizon) unfinished += lines;
  if (served_lines_ - unfinished != lines_picked)
    return Error{fmt::format("{} lines served in visits but {} picked", served_lines_ - unfinished,
                             lines_picked)};
  return {};
}

}  // namespace fleetpick::sim
