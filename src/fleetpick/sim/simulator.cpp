#include "fleetpick/sim/simulator.h"

#include <fmt/format.h>
#ifdef __GLIBC__
#include <malloc.h>
#include <sys/mman.h>
#endif

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <utility>

#include "fleetpick/controller/controller.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/world.h"

namespace fleetpick::sim {

namespace ctl = fleetpick::controller;

controller::ControllerConfig controller_config(const Scenario& s) {
  ctl::ControllerConfig c;
  c.totes_per_robot = s.order_server.totes_per_robot;
  c.sequencing = s.order_server.sequencing;
  c.policy = s.policy;
  c.dispatch = s.pickers.dispatch;
  c.awareness = s.pickers.awareness;
  c.zones = s.pickers.zones;
  c.visibility_radius_m = s.pickers.visibility_radius_m;
  c.visibility_fallback = s.pickers.visibility_fallback;
  c.picker_speed_mps = s.pickers.speed_mps;
  c.robot_speed_mps = s.robots.speed_mps;
  c.station_rule = s.stations.rule;
  // One pick line with its mean units.
  c.mean_stop_service = from_seconds(mean_of(s.pickers.pick_time_per_line_s) +
                                     mean_of(s.orders.stream.units_per_line) *
                                         mean_of(s.pickers.pick_time_per_unit_s));
  return c;
}

// Replications (compare, sweep, sizing, benchmarks) allocate and free the
// same few MB per run. glibc's default thresholds return that memory to the
// OS after a run (trimming the heap top, or unmapping large blocks) and the
// next run faults every page back in: measured on 40 default-site runs, 4x
// the page faults and +50 % wall time, depending on which block happens to
// end up at the top of the heap. Fixed thresholds keep freed memory for the
// next run (up to 128 MB of it) whatever the allocation order.
//
// The same kept memory is also backed by transparent huge pages where the
// kernel gives them on request (THP "madvise", Debian's default): a run's
// books, orders and queues are written once, page by page, and each 4 KiB
// page faulted in costs about 5 us here (a third of an M/M/c run's wall
// time: 15 000 faults for 70 MB). The first call grows the heap by
// four blocks of 28 MB, advises them MADV_HUGEPAGE (what glibc's own
// glibc.malloc.hugetlb=1 tunable does for each heap extension) and frees them;
// the trim threshold keeps it at the heap top for the allocations that
// follow: 2 MiB per fault. Nothing is touched, so nothing is resident until
// used. Placement only; results do not depend on it.
static void keep_freed_memory_for_the_next_run() {
#ifdef __GLIBC__
  static const bool once = [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // the largest glibc accepts
    mallopt(M_TRIM_THRESHOLD, 128 << 20);
#ifdef MADV_HUGEPAGE
    // Blocks below the mmap threshold come from the heap; together below
    // the trim threshold, so freeing them keeps them.
    constexpr size_t kBlock = size_t{28} << 20, kHuge = size_t{2} << 20;
    std::array<void*, 4> blocks{};
    for (void*& block : blocks) {
      block = std::malloc(kBlock);
      if (!block) continue;
      const auto begin = (reinterpret_cast<uintptr_t>(block) + kHuge - 1) & ~(kHuge - 1);
      const auto end = (reinterpret_cast<uintptr_t>(block) + kBlock) & ~(kHuge - 1);
      if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
    }
    for (void* block : blocks) std::free(block);
#endif
    return true;
  }();
  (void)once;
#endif
}

Result<SimResult> simulate(const Scenario& scenario, const SiteModel& site, uint32_t replication,
                           const ProgressFn& progress, RecordSink* records) {
  keep_freed_memory_for_the_next_run();
  WorldOptions options;
  options.replication = replication;
  options.stream_records = records;
  options.forget_packed_orders = true;
  auto world = World::create(scenario, site, options, progress ? progress : ProgressFn{});
  if (!world) return world.error();
  if (Status st = (*world)->advance_to(scenario.shift); !st) return st.error();
  return (*world)->finish();
}

namespace {
Status check_records(const SimResult& result) {
  // Lines: picked at most once is asserted in the model; here the totals.
  int64_t picked_lines = 0;
  for (const auto& o : result.orders) {
    if (o.lines_picked > o.lines)
      return Error{
          fmt::format("order {}: {} of {} lines picked", o.external_id, o.lines_picked, o.lines)};
    if (o.packed && o.lines_picked != o.lines)
      return Error{fmt::format("order {} packed with {} of {} lines picked", o.external_id,
                               o.lines_picked, o.lines)};
    if (o.inducted && *o.inducted < o.release)
      return Error{fmt::format("order {} inducted before its release", o.external_id)};
    if (o.packed && (!o.inducted || *o.packed < *o.inducted))
      return Error{fmt::format("order {} packed before induction", o.external_id)};
    picked_lines += o.lines_picked;
  }
  if (picked_lines != result.lines_picked)
    return Error{"line counts disagree between orders and totals"};
  int64_t served_lines = 0;
  // Per robot and per picker, visits must not overlap and must move forward.
  std::vector<std::vector<const VisitRecord*>> by_robot(static_cast<size_t>(result.robots));
  std::vector<std::vector<const VisitRecord*>> by_picker(static_cast<size_t>(result.pickers));
  for (const auto& v : result.visits) {
    if (v.dwell_end < v.arrival || v.service_end < v.dwell_end)
      return Error{fmt::format("visit of robot {} at fiducial {} goes back in time", v.robot,
                               v.fiducial.value)};
    by_robot[v.robot].push_back(&v);
    if (v.served) {
      served_lines += v.lines;
      by_picker[static_cast<size_t>(v.picker)].push_back(&v);
    }
  }
  // Served visits whose service ends after the horizon were started but their
  // lines are not picked within the shift.
  int64_t unfinished = 0;
  for (const auto& v : result.visits)
    if (v.served && v.service_end >= result.horizon) unfinished += v.lines;
  if (served_lines - unfinished != result.lines_picked)
    return Error{fmt::format("{} lines served in visits but {} picked", served_lines - unfinished,
                             result.lines_picked)};
  for (size_t r = 0; r < by_robot.size(); ++r) {
    auto& list = by_robot[r];
    // By start, then end: a zero-length visit sharing its start with the next
    // one must come first, or the longer one would seem to overlap it.
    std::sort(list.begin(), list.end(), [](auto* a, auto* b) {
      return std::pair(a->arrival, a->service_end) < std::pair(b->arrival, b->service_end);
    });
    // Intervals are half-open [start, end): touching ones do not overlap.
    for (size_t i = 1; i < list.size(); ++i)
      if (list[i]->arrival < list[i - 1]->service_end)
        return Error{
            fmt::format("robot {} is at two stops at once (t={} ms)", r, list[i]->arrival.count())};
  }
  for (size_t p = 0; p < by_picker.size(); ++p) {
    auto& list = by_picker[p];
    // Service is [dwell_end, service_end); ordered as for robots above, since a
    // pick time that rounds to 0 ms gives a zero-length service.
    std::sort(list.begin(), list.end(), [](auto* a, auto* b) {
      return std::pair(a->dwell_end, a->service_end) < std::pair(b->dwell_end, b->service_end);
    });
    for (size_t i = 1; i < list.size(); ++i)
      if (list[i]->dwell_end < list[i - 1]->service_end)
        return Error{fmt::format("picker {} serves two robots at once (t={} ms)", p,
                                 list[i]->dwell_end.count())};
  }
  return {};
}
}  // namespace

Status check_invariants(const SimResult& result) {
  if (Status st = result.stats ? result.stats->check(result.horizon, result.lines_picked)
                               : check_records(result);
      !st)
    return st;
  if (result.lines_picked > result.lines_total || result.units_picked > result.units_total)
    return Error{"more picked than ordered"};
  // Traffic: a robot waits at an aisle mouth only during a drive, so its
  // blocked time is part of its driving time; aisle and robot totals agree.
  const TrafficBooks& t = result.traffic;
  if (t.on()) {
    int64_t by_robots = 0, by_aisles = 0;
    for (int64_t ms : t.robot_blocked_ms) {
      if (ms < 0) return Error{"traffic: negative blocked time"};
      by_robots += ms;
    }
    for (int64_t ms : t.aisle_blocked_ms) by_aisles += ms;
    if (by_robots != by_aisles)
      return Error{fmt::format("traffic: {} ms blocked by robots but {} ms by aisles", by_robots,
                               by_aisles)};
    const int64_t driving = result.robot_state_ms.empty() ? 0 : result.robot_state_ms[0];
    if (by_robots > driving)
      return Error{fmt::format("traffic: {} ms blocked exceeds {} ms driving", by_robots, driving)};
    // The same over the window: the snapshot cuts waits where it cuts the
    // driving time.
    const TrafficBooks w = window_traffic(result);
    const WindowTimes times = window_times(result);
    const int64_t window_blocked = blocked_ms(w);
    const int64_t window_driving = times.robot_state_ms.empty() ? 0 : times.robot_state_ms[0];
    const auto negative = [](const std::vector<int64_t>& v) {
      return std::any_of(v.begin(), v.end(), [](int64_t x) { return x < 0; });
    };
    if (negative(w.robot_blocked_ms) || negative(w.aisle_blocked_ms) || negative(w.aisle_blocks) ||
        negative(w.aisle_entries))
      return Error{"traffic: a negative figure in the window"};
    if (window_blocked > window_driving || w.blocks < 0 || w.max_wait_ms > t.max_wait_ms)
      return Error{fmt::format(
          "traffic: in the window, {} ms blocked against {} ms driving, {} blocks, longest wait "
          "{} ms (run: {} ms)",
          window_blocked, window_driving, w.blocks, w.max_wait_ms, t.max_wait_ms)};
  }
  return {};
}

}  // namespace fleetpick::sim
