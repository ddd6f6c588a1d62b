#include "fleetpick/sim/simulator.h"

#include <fmt/format.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include "fleetpick/controller/controller.h"
#include "fleetpick/core/rng.h"
#include "fleetpick/orders/stream.h"
#include "fleetpick/sim/engine.h"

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
  // One pick line with its mean units.
  c.mean_stop_service = from_seconds(mean_of(s.pickers.pick_time_per_line_s) +
                                     mean_of(s.orders.stream.units_per_line) *
                                         mean_of(s.pickers.pick_time_per_unit_s));
  return c;
}

namespace {

// Same-instant order: a robot leaving at max dwell goes before a picker
// arriving at that instant (the picker then finds it gone, and does not pick).
enum Priority : uint8_t {
  kPrioDwellTimeout = 0,
  kPrioPickerArrive = 1,
  kPrioServiceDone = 2,
  kPrioRobotArrive = 3,
  kPrioStationDone = 4,
  kPrioFallback = 5,
  kPrioOrderRelease = 6,
};

enum EventKind : uint32_t {
  kOrderRelease,
  kRobotArrive,
  kStationDone,
  kDwellTimeout,
  kVisibilityFallback,
  kPickerArrive,
  kServiceDone,
};

constexpr EventId kNoEvent{UINT64_MAX};

enum class StationKindIdx : uint8_t { kInduction = 0, kPacking = 1 };

struct RobotRec {
  RobotState state = RobotState::kIdle;
  Millis since{0};
  Rng rng{0};
  uint32_t site = 0;  // where it is, or where the current drive started
  // Drive in progress.
  uint32_t drive_to = 0;
  Millis drive_start{0}, drive_end{0};
  ctl::Destination leg = ctl::Destination::kStop;
  std::vector<uint32_t> orders;  // loaded at induction, unloaded at packing
  Millis dwell_start{0};
  ctl::StopView stop;           // the stop it dwells at, as it arrived (its visit record)
  EventId timeout = kNoEvent;   // the controller's dwell-check timer
  EventId fallback = kNoEvent;  // the controller's visibility-fallback timer
  StationKindIdx station = StationKindIdx::kInduction;  // while at a station
};

struct PickerRec {
  PickerState state = PickerState::kIdle;
  Millis since{0};
  Rng rng{0};
  uint32_t site = 0;  // idle: where it stands; walking: the lead site
  // Walk in progress: lead-in to `site`, then site -> dest.
  uint32_t dest = 0;
  double lead_m = 0, total_m = 0;
  Millis walk_start{0}, walk_end{0};
  int32_t target = -1;  // robot; -1 walking with nobody to serve
  EventId arrival = kNoEvent;
  Millis busy_until{0};           // end of the service in progress (kPicking)
  std::vector<uint32_t> serving;  // lines of the service in progress
};

struct LineRec {
  uint32_t order = 0;
  int64_t units = 0;
  bool picked = false;
};

struct StationRec {
  int lanes = 1;
  int busy = 0;
  std::vector<uint32_t> queue;  // robots, FIFO
  size_t head = 0;
  Rng rng{0};
};

Millis travel_time(double metres, double speed) {
  return Millis{static_cast<int64_t>(std::ceil(metres / speed * 1000.0 - 1e-9))};
}

// The simulated world: it moves robots and pickers on the event clock, draws
// service times, runs the stations and keeps the books; it reports what
// happens to the controller and carries out the controller's commands. It
// decides nothing. As the controller's WorldView it answers exactly.
class Model final : public ctl::WorldView {
 public:
  Model(const Scenario& s, const SiteModel& site, uint32_t replication, const ProgressFn& progress)
      : s_(s), site_(site), progress_(progress), ctl_(site, controller_config(s), *this) {
    seed_ = replication == 0 ? s.seed : splitmix64(s.seed ^ splitmix64(0xC0FFEEULL + replication));
  }

  Result<SimResult> run();

  // WorldView
  Point2 robot_position(RobotId robot, Millis now) const override;
  Point2 picker_position(PickerId picker, Millis now) const override;
  double picker_distance_to(PickerId picker, SiteId site, Millis now) const override;
  Millis picker_time_to_arrival(PickerId picker, Millis now) const override;
  Millis picker_service_remaining(PickerId picker, Millis now) const override;
  double order_rate_per_hour(Millis now) const override;

 private:
  // Reports an event to the controller and carries out its commands, each
  // completely (with the events it causes) before the next.
  template <ctl::EventType E>
  void tell(const E& event);
  void apply(const ctl::DriveTo& c);
  void apply(const ctl::LeaveStop& c);
  void apply(const ctl::QueueForInduction& c);
  void apply(const ctl::Park& c);
  void apply(const ctl::LoadOrderSet& c);
  void apply(const ctl::SendPicker& c);
  void apply(const ctl::StandBy& c);
  void apply(const ctl::StartPicking& c);
  void apply(const ctl::SetTimer& c);
  void apply(const ctl::CancelTimer& c);
  void apply(const ctl::PolicyAsked& c);

  // Orders
  Status load_orders();
  void release(uint32_t order);
  // orders.saturation: the order exists for the site from when it is taken.
  void enter_saturated(uint32_t order);
  void count_wip(int64_t change);
  // Robots and stations
  void set_robot_state(uint32_t r, RobotState st);
  void set_picker_state(uint32_t p, PickerState st);
  void station_enqueue(StationKindIdx k, uint32_t r);
  void station_start_next(StationKindIdx k);
  void on_station_done(uint32_t r);
  void drive(uint32_t r, uint32_t to, ctl::Destination leg);
  void on_robot_arrive(uint32_t r);
  // Pickers
  void on_picker_arrive(uint32_t p);
  void on_service_done(uint32_t p);
  // The record of robot r's visit to its current stop, dwell ending now.
  VisitRecord close_dwell(uint32_t r, bool served) const;
  // Accounting
  void add_segment(std::vector<std::vector<int64_t>>& bins, std::vector<int64_t>& totals, int state,
                   Millis from, Millis to);
  void log(const char* event, int32_t robot, int32_t picker, int64_t site);

  const Scenario& s_;
  const SiteModel& site_;
  const ProgressFn& progress_;
  uint64_t seed_ = 0;
  EventQueue q_;
  SimResult out_;
  ctl::Controller ctl_;
  // One per nesting depth: a command may cause an event (a robot queued at a
  // free lane is at the induction station at once), never more than two deep.
  static constexpr size_t kMaxDepth = 4;
  std::array<std::vector<ctl::Command>, kMaxDepth> outboxes_;
  size_t depth_ = 0;
  Status failure_;  // the first event the controller refused (a bug)

  std::vector<Order> orders_;
  std::vector<LineRec> lines_;
  std::vector<std::vector<uint32_t>> order_lines_;
  size_t next_release_ = 0;
  std::vector<bool> taken_;  // orders.saturation: taken by a robot

  std::vector<RobotRec> robots_;
  std::vector<PickerRec> pickers_;
  std::vector<StationRec> stations_;  // induction, packing
  int64_t orders_in_system_ = 0;
  Millis wip_since_{0};
};

// -------------------------------------------------------------- the view ----

Point2 Model::robot_position(RobotId id, Millis now) const {
  const RobotRec& robot = robots_[id.value];
  if (robot.state != RobotState::kDriving || robot.drive_end <= robot.drive_start)
    return site_.point(robot.site);
  const double f =
      std::clamp(static_cast<double>((now - robot.drive_start).count()) /
                     static_cast<double>((robot.drive_end - robot.drive_start).count()),
                 0.0, 1.0);
  const Point2 a = site_.point(robot.site), b = site_.point(robot.drive_to);
  return Point2{a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f};
}

Point2 Model::picker_position(PickerId id, Millis now) const {
  const PickerRec& picker = pickers_[id.value];
  if (picker.state != PickerState::kWalking) return site_.point(picker.site);
  const double walked =
      static_cast<double>((now - picker.walk_start).count()) / 1000.0 * s_.pickers.speed_mps;
  const double along = walked - picker.lead_m;
  const double leg = picker.total_m - picker.lead_m;
  if (along <= 0 || leg <= 0) return site_.point(picker.site);
  const double f = std::min(1.0, along / leg);
  const Point2 a = site_.point(picker.site), b = site_.point(picker.dest);
  return Point2{a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f};
}

// A feasible walking distance from where the picker is now to `site`: back
// along its path through its lead site, or on through its destination.
double Model::picker_distance_to(PickerId id, SiteId to, Millis now) const {
  const PickerRec& picker = pickers_[id.value];
  const size_t site = to.value;
  if (picker.state != PickerState::kWalking) return site_.distance(picker.site, site);
  const double walked =
      std::min(picker.total_m, static_cast<double>((now - picker.walk_start).count()) / 1000.0 *
                                   s_.pickers.speed_mps);
  const double via_lead = std::abs(walked - picker.lead_m) + site_.distance(picker.site, site);
  const double via_dest = (picker.total_m - walked) + site_.distance(picker.dest, site);
  return std::min(via_lead, via_dest);
}

Millis Model::picker_time_to_arrival(PickerId id, Millis now) const {
  const PickerRec& picker = pickers_[id.value];
  return picker.state == PickerState::kWalking ? std::max(Millis{0}, picker.walk_end - now)
                                               : Millis{0};
}

Millis Model::picker_service_remaining(PickerId id, Millis now) const {
  const PickerRec& picker = pickers_[id.value];
  return picker.state == PickerState::kPicking ? std::max(Millis{0}, picker.busy_until - now)
                                               : Millis{0};
}

double Model::order_rate_per_hour(Millis now) const {
  if (s_.orders.source != OrderSource::kPoisson) return 0.0;
  double factor = 1.0;
  for (const RatePiece& piece : s_.orders.stream.profile)
    if (piece.from <= now) factor = piece.factor;
  return s_.orders.stream.orders_per_hour * factor;
}

// ------------------------------------------------------- the controller ----

template <ctl::EventType E>
void Model::tell(const E& event) {
  if (depth_ == kMaxDepth) {
    if (failure_.ok()) failure_ = Error{"the controller's commands nest too deep"};
    return;
  }
  std::vector<ctl::Command>& out = outboxes_[depth_++];
  out.clear();
  if (Status st = ctl_.handle(q_.now(), event, out); !st && failure_.ok()) failure_ = st;
  for (const ctl::Command& command : out) std::visit([this](const auto& c) { apply(c); }, command);
  --depth_;
}

void Model::apply(const ctl::DriveTo& c) { drive(c.robot.value, c.site.value, c.destination); }

void Model::apply(const ctl::LeaveStop& c) {
  // A skip: the visit ends unserved.
  const uint32_t r = c.robot.value;
  VisitRecord visit = close_dwell(r, /*served=*/false);
  visit.service_end = q_.now();
  out_.visits.push_back(visit);
  const int64_t bin = q_.now().count() / s_.output.time_series_interval.count();
  ++out_.series.skips[static_cast<size_t>(bin)];
  log("skip", static_cast<int32_t>(r),
      c.picker_en_route ? static_cast<int32_t>(c.picker_en_route->value) : -1, c.site.value);
}

void Model::apply(const ctl::QueueForInduction& c) {
  station_enqueue(StationKindIdx::kInduction, c.robot.value);
}

void Model::apply(const ctl::Park& c) { set_robot_state(c.robot.value, RobotState::kIdle); }

void Model::apply(const ctl::LoadOrderSet& c) {
  const uint32_t r = c.robot.value;
  RobotRec& robot = robots_[r];
  robot.orders.clear();
  for (OrderId id : c.orders) {
    const uint32_t o = id.value;
    if (s_.orders.saturation) enter_saturated(o);
    robot.orders.push_back(o);
    out_.orders[o].inducted = q_.now();
    out_.orders[o].robot = static_cast<int32_t>(r);
  }
  StationRec& st = stations_[static_cast<size_t>(StationKindIdx::kInduction)];
  ++st.busy;
  q_.schedule(q_.now() + sample_duration(s_.induction.time_s, st.rng), kPrioStationDone,
              kStationDone, r);
  log("induction_start", static_cast<int32_t>(r), -1, robot.site);
}

void Model::apply(const ctl::SendPicker& c) {
  const uint32_t p = c.picker.value;
  PickerRec& picker = pickers_[p];
  const Millis now = q_.now();
  const uint32_t target_site = c.site.value;
  // From a standstill: lead-in 0 from its site. While walking: whichever of
  // "back through the lead site" and "on through the destination" is shorter.
  uint32_t lead_site = picker.site;
  double lead_m = 0;
  if (picker.state == PickerState::kWalking) {
    const double walked =
        std::min(picker.total_m, static_cast<double>((now - picker.walk_start).count()) / 1000.0 *
                                     s_.pickers.speed_mps);
    const double via_lead =
        std::abs(walked - picker.lead_m) + site_.distance(picker.site, target_site);
    const double via_dest = (picker.total_m - walked) + site_.distance(picker.dest, target_site);
    if (via_dest < via_lead) {
      lead_site = picker.dest;
      lead_m = picker.total_m - walked;
    } else {
      lead_m = std::abs(walked - picker.lead_m);
    }
    // Account the distance actually walked on the abandoned walk.
    out_.picker_distance_m += walked;
    q_.cancel(picker.arrival);
  }
  set_picker_state(p, PickerState::kWalking);
  picker.site = lead_site;
  picker.dest = target_site;
  picker.lead_m = lead_m;
  picker.total_m = lead_m + site_.distance(lead_site, target_site);
  picker.walk_start = now;
  picker.walk_end = now + travel_time(picker.total_m, s_.pickers.speed_mps);
  picker.target = static_cast<int32_t>(c.robot.value);
  picker.arrival = q_.schedule(picker.walk_end, kPrioPickerArrive, kPickerArrive, p);
  log("picker_dispatch", static_cast<int32_t>(c.robot.value), static_cast<int32_t>(p), target_site);
}

void Model::apply(const ctl::StandBy& c) {
  // Walk on to where the robot was, then stand there.
  pickers_[c.picker.value].target = -1;
}

void Model::apply(const ctl::StartPicking& c) {
  // Dwell ends: service of every line at this stop.
  const uint32_t p = c.picker.value, r = c.robot.value;
  PickerRec& picker = pickers_[p];
  const ctl::StopView& stop = robots_[r].stop;
  VisitRecord visit = close_dwell(r, /*served=*/true);
  visit.picker = static_cast<int32_t>(p);
  Millis service{0};
  picker.serving.clear();
  for (int i = 0; i < stop.lines; ++i) {
    const ctl::StopLine line = *ctl_.stop_line(c.robot, static_cast<size_t>(i));
    picker.serving.push_back(order_lines_[line.order.value][line.index]);
    switch (line.function) {
      case LineFunction::kPick:
        service += sample_duration(s_.pickers.pick_time_per_line_s, picker.rng);
        for (int64_t u = 0; u < line.quantity; ++u)
          service += sample_duration(s_.pickers.pick_time_per_unit_s, picker.rng);
        break;
      case LineFunction::kPlace:
        service += sample_duration(s_.pickers.place_time_per_line_s, picker.rng);
        break;
      case LineFunction::kMaintenance:
        service += sample_duration(s_.pickers.maintenance_time_per_line_s, picker.rng);
        break;
    }
  }
  visit.service_end = q_.now() + service;
  picker.busy_until = visit.service_end;
  out_.visits.push_back(visit);
  set_robot_state(r, RobotState::kServed);
  set_picker_state(p, PickerState::kPicking);
  q_.schedule(visit.service_end, kPrioServiceDone, kServiceDone, p);
  picker.target = static_cast<int32_t>(r);
  log("service_start", static_cast<int32_t>(r), static_cast<int32_t>(p), stop.site.value);
}

void Model::apply(const ctl::SetTimer& c) {
  RobotRec& robot = robots_[c.key.robot.value];
  if (c.key.kind == ctl::TimerKind::kDwellCheck) {
    robot.timeout = q_.schedule(c.at, kPrioDwellTimeout, kDwellTimeout, c.key.robot.value);
  } else {
    robot.fallback = q_.schedule(c.at, kPrioFallback, kVisibilityFallback, c.key.robot.value);
  }
}

void Model::apply(const ctl::CancelTimer& c) {
  RobotRec& robot = robots_[c.key.robot.value];
  q_.cancel(c.key.kind == ctl::TimerKind::kDwellCheck ? robot.timeout : robot.fallback);
}

void Model::apply(const ctl::PolicyAsked& c) {
  ++out_.policy_decisions;
  log("policy_ask", static_cast<int32_t>(c.robot.value),
      c.picker_en_route ? static_cast<int32_t>(c.picker_en_route->value) : -1, c.site.value);
}

// ----------------------------------------------------------------- orders ----

Status Model::load_orders() {
  const Warehouse& w = site_.warehouse();
  if (s_.orders.source == OrderSource::kCsv) {
    auto orders = read_orders_csv(s_.orders.csv, w);
    if (!orders) return orders.error();
    orders_ = std::move(orders).value();
    // Only orders released within the shift take part.
    std::erase_if(orders_, [&](const Order& o) { return o.release >= s_.shift; });
  } else {
    OrderStreamDef stream = s_.orders.stream;
    if (s_.orders.saturation) {
      // A pool larger than the shift can use, at a flat rate; each order is
      // released when taken (enter_saturated), so its release time is moot.
      stream.profile.clear();
      stream.orders_per_hour =
          static_cast<double>(saturation_order_count(s_)) / (to_seconds(s_.shift) / 3600.0);
    }
    auto orders = generate_orders(stream, w, s_.shift, seed_);
    if (!orders) return orders.error();
    orders_ = std::move(orders).value();
  }
  order_lines_.resize(orders_.size());
  out_.orders.resize(orders_.size());
  for (size_t o = 0; o < orders_.size(); ++o) {
    orders_[o].id = OrderId{static_cast<uint32_t>(o)};  // the controller's id: the index here
    OrderRecord& rec = out_.orders[o];
    rec.external_id = orders_[o].external_id;
    rec.release = orders_[o].release;
    rec.due = orders_[o].due;
    // Every SKU is in the slotting: generate_orders draws from it and
    // read_orders_csv checks it; the controller checks it again.
    for (const OrderLine& line : orders_[o].lines) {
      order_lines_[o].push_back(static_cast<uint32_t>(lines_.size()));
      lines_.push_back(LineRec{static_cast<uint32_t>(o), line.quantity, false});
      ++rec.lines;
      rec.units += line.quantity;
      out_.units_total += line.quantity;
    }
  }
  out_.lines_total = static_cast<int64_t>(lines_.size());
  ctl_.reserve(orders_.size(), lines_.size());
  return {};
}

void Model::count_wip(int64_t change) {
  out_.order_wip_area +=
      static_cast<double>(orders_in_system_) * static_cast<double>((q_.now() - wip_since_).count());
  wip_since_ = q_.now();
  orders_in_system_ += change;
}

void Model::release(uint32_t o) {
  count_wip(+1);
  log("order_release", -1, -1, -1);
  // The world keeps only what it accounts for (out_.orders, lines_).
  tell(ctl::OrderReceived{std::move(orders_[o])});
}

void Model::enter_saturated(uint32_t o) {
  OrderRecord& rec = out_.orders[o];
  rec.release = q_.now();
  if (s_.orders.stream.due_after.count() > 0) rec.due = q_.now() + s_.orders.stream.due_after;
  taken_[o] = true;
  count_wip(+1);
}

// ------------------------------------------------------ robots, stations ----

void Model::log(const char* event, int32_t robot, int32_t picker, int64_t site) {
  if (!s_.output.event_log) return;
  out_.event_log.push_back(EventLogEntry{q_.now(), event, robot, picker, site});
}

void Model::add_segment(std::vector<std::vector<int64_t>>& bins, std::vector<int64_t>& totals,
                        int state, Millis from, Millis to) {
  to = std::min(to, s_.shift);
  if (to <= from) return;
  totals[static_cast<size_t>(state)] += (to - from).count();
  const int64_t w = s_.output.time_series_interval.count();
  auto& row = bins[static_cast<size_t>(state)];
  int64_t t = from.count();
  while (t < to.count()) {
    const int64_t bin = t / w;
    const int64_t bin_end = std::min((bin + 1) * w, to.count());
    row[static_cast<size_t>(bin)] += bin_end - t;
    t = bin_end;
  }
}

void Model::set_robot_state(uint32_t r, RobotState st) {
  RobotRec& robot = robots_[r];
  add_segment(out_.series.robot_state_ms, out_.robot_state_ms, static_cast<int>(robot.state),
              robot.since, q_.now());
  robot.state = st;
  robot.since = q_.now();
}

void Model::set_picker_state(uint32_t p, PickerState st) {
  PickerRec& picker = pickers_[p];
  add_segment(out_.series.picker_state_ms, out_.picker_state_ms, static_cast<int>(picker.state),
              picker.since, q_.now());
  picker.state = st;
  picker.since = q_.now();
}

void Model::station_enqueue(StationKindIdx k, uint32_t r) {
  set_robot_state(r, RobotState::kStation);
  robots_[r].station = k;
  stations_[static_cast<size_t>(k)].queue.push_back(r);
  station_start_next(k);
}

void Model::station_start_next(StationKindIdx k) {
  StationRec& st = stations_[static_cast<size_t>(k)];
  while (st.busy < st.lanes && st.head < st.queue.size()) {
    const uint32_t r = st.queue[st.head++];
    if (st.head > 1024 && st.head * 2 > st.queue.size()) {
      st.queue.erase(st.queue.begin(), st.queue.begin() + static_cast<std::ptrdiff_t>(st.head));
      st.head = 0;
    }
    if (k == StationKindIdx::kInduction) {
      // The controller loads an order set (taking the lane) or parks it.
      tell(ctl::RobotAtInduction{RobotId{r}});
    } else {
      ++st.busy;
      q_.schedule(q_.now() + sample_duration(s_.packing.time_s, st.rng), kPrioStationDone,
                  kStationDone, r);
      log("unload_start", static_cast<int32_t>(r), -1, robots_[r].site);
    }
  }
}

void Model::on_station_done(uint32_t r) {
  RobotRec& robot = robots_[r];
  if (robot.station == StationKindIdx::kInduction) {
    --stations_[0].busy;
    station_start_next(StationKindIdx::kInduction);
    tell(ctl::InductionDone{RobotId{r}});
    return;
  }
  // Unloaded at packing: the orders are complete.
  --stations_[1].busy;
  for (uint32_t o : robot.orders) {
    out_.orders[o].packed = q_.now();
    const int64_t bin = q_.now().count() / s_.output.time_series_interval.count();
    if (q_.now() < s_.shift) ++out_.series.orders[static_cast<size_t>(bin)];
    count_wip(-1);
  }
  log("unload_done", static_cast<int32_t>(r), -1, robot.site);
  robot.orders.clear();
  station_start_next(StationKindIdx::kPacking);
  tell(ctl::RobotUnloaded{RobotId{r}});
}

void Model::drive(uint32_t r, uint32_t to, ctl::Destination leg) {
  RobotRec& robot = robots_[r];
  const double metres = site_.distance(robot.site, to);
  set_robot_state(r, RobotState::kDriving);
  robot.drive_to = to;
  robot.leg = leg;
  robot.drive_start = q_.now();
  robot.drive_end = q_.now() + travel_time(metres, s_.robots.speed_mps);
  out_.robot_distance_m += metres;
  q_.schedule(robot.drive_end, kPrioRobotArrive, kRobotArrive, r);
}

void Model::on_robot_arrive(uint32_t r) {
  RobotRec& robot = robots_[r];
  robot.site = robot.drive_to;
  const ctl::RobotArrived arrived{RobotId{r}, SiteId{robot.site}};
  switch (robot.leg) {
    case ctl::Destination::kInduction:  // parked, or queued for induction
      tell(arrived);
      return;
    case ctl::Destination::kPacking:
      tell(arrived);
      station_enqueue(StationKindIdx::kPacking, r);
      return;
    case ctl::Destination::kStop:
      break;
  }
  set_robot_state(r, RobotState::kDwelling);
  robot.dwell_start = q_.now();
  log("arrive_stop", static_cast<int32_t>(r), -1, robot.site);
  robot.stop = *ctl_.current_stop(RobotId{r});
  tell(arrived);
}

VisitRecord Model::close_dwell(uint32_t r, bool served) const {
  const RobotRec& robot = robots_[r];
  const ctl::StopView& stop = robot.stop;
  VisitRecord visit;
  visit.robot = r;
  visit.site = stop.site.value;
  visit.fiducial = stop.fiducial;
  visit.arrival = robot.dwell_start;
  visit.dwell_end = q_.now();
  visit.served = served;
  visit.return_visit = stop.times_skipped > 0;
  visit.skips_before = stop.times_skipped;
  visit.lines = stop.lines;
  visit.units = stop.units;
  return visit;
}

// ---------------------------------------------------------------- pickers ----

void Model::on_picker_arrive(uint32_t p) {
  PickerRec& picker = pickers_[p];
  out_.picker_distance_m += picker.total_m;
  picker.site = picker.dest;
  picker.lead_m = picker.total_m = 0;
  const int32_t target = picker.target;
  picker.target = -1;
  // With a robot to serve, picking starts (StartPicking); else it stands here.
  if (target < 0) set_picker_state(p, PickerState::kIdle);
  tell(ctl::PickerArrived{PickerId{p}});
}

void Model::on_service_done(uint32_t p) {
  PickerRec& picker = pickers_[p];
  const uint32_t r = static_cast<uint32_t>(picker.target);
  picker.target = -1;
  const int64_t bin = q_.now().count() / s_.output.time_series_interval.count();
  const bool in_shift = q_.now() < s_.shift;
  for (uint32_t l : picker.serving) {
    LineRec& line = lines_[l];
    assert(!line.picked && "a unit is picked exactly once");
    line.picked = true;
    ++out_.lines_picked;
    out_.units_picked += line.units;
    ++out_.orders[line.order].lines_picked;
    if (in_shift) {
      ++out_.series.lines[static_cast<size_t>(bin)];
      out_.series.units[static_cast<size_t>(bin)] += line.units;
    }
  }
  picker.serving.clear();
  if (in_shift) ++out_.series.visits[static_cast<size_t>(bin)];
  log("service_done", static_cast<int32_t>(r), static_cast<int32_t>(p), robots_[r].stop.site.value);
  set_picker_state(p, PickerState::kIdle);
  tell(ctl::StopServed{PickerId{p}});
}

// ----------------------------------------------------------------- the run ----

Result<SimResult> Model::run() {
  const auto wall_start = std::chrono::steady_clock::now();
  if (auto st = ctl::validate(controller_config(s_)); !st)
    return Error{"scenario: " + st.error().message};
  if (auto st = load_orders(); !st) return st.error();
  out_.horizon = s_.shift;
  out_.robots = s_.robots.count;
  out_.pickers = s_.pickers.count;
  const int64_t interval = s_.output.time_series_interval.count();
  const size_t bins = static_cast<size_t>((s_.shift.count() + interval - 1) / interval);
  TimeSeries& ts = out_.series;
  ts.interval = s_.output.time_series_interval;
  ts.units.assign(bins, 0);
  ts.lines.assign(bins, 0);
  ts.orders.assign(bins, 0);
  ts.visits.assign(bins, 0);
  ts.skips.assign(bins, 0);
  ts.robot_state_ms.assign(kRobotStates, std::vector<int64_t>(bins, 0));
  ts.picker_state_ms.assign(kPickerStates, std::vector<int64_t>(bins, 0));
  out_.robot_state_ms.assign(kRobotStates, 0);
  out_.picker_state_ms.assign(kPickerStates, 0);

  stations_.resize(2);
  stations_[0].lanes = s_.induction.lanes;
  stations_[0].rng = Rng(seed_, StreamKind::kStation, 0);
  stations_[1].lanes = s_.packing.lanes;
  stations_[1].rng = Rng(seed_, StreamKind::kStation, 1);

  // Robots start parked at induction.
  robots_.resize(static_cast<size_t>(s_.robots.count));
  for (uint32_t r = 0; r < robots_.size(); ++r) {
    robots_[r].rng = Rng(seed_, StreamKind::kRobot, r);
    robots_[r].site = static_cast<uint32_t>(site_.induction_site());
    tell(ctl::RobotIdle{RobotId{r}});
  }
  // Pickers start spread over the pick faces (every k-th site in aisle
  // order), inside their own zone when there are zones.
  const ctl::ZoneMap& zone_map = ctl_.zones();
  const int zones = zone_map.zones();
  std::vector<uint32_t> face_sites;
  for (uint32_t i = 0; i < site_.site_count(); ++i)
    if (site_.place(i).aisle > 0) face_sites.push_back(i);
  pickers_.resize(static_cast<size_t>(s_.pickers.count));
  for (uint32_t p = 0; p < pickers_.size(); ++p) {
    PickerRec& picker = pickers_[p];
    picker.rng = Rng(seed_, StreamKind::kPicker, p);
    const ZoneId zone{p % static_cast<uint32_t>(zones)};
    if (face_sites.empty()) {
      picker.site = static_cast<uint32_t>(site_.packing_site());
    } else if (zones > 1) {
      std::vector<uint32_t> own;
      for (uint32_t f : face_sites)
        if (zone_map.zone_of_site(SiteId{f}) == zone) own.push_back(f);
      const auto& pool = own.empty() ? face_sites : own;
      const uint32_t k = p / static_cast<uint32_t>(zones);
      const uint32_t per_zone =
          (static_cast<uint32_t>(pickers_.size()) + static_cast<uint32_t>(zones) - 1) /
          static_cast<uint32_t>(zones);
      picker.site =
          pool[(static_cast<size_t>(k) * pool.size() + pool.size() / 2) / per_zone % pool.size()];
    } else {
      picker.site =
          face_sites[(static_cast<size_t>(p) * face_sites.size() + face_sites.size() / 2) /
                     pickers_.size()];
    }
    tell(ctl::PickerLoggedIn{PickerId{p}, zone, SiteId{picker.site}});
  }

  if (s_.orders.saturation) {
    // The whole pool is the WMS's backlog: the controller takes orders from
    // it as it assigns them.
    taken_.assign(orders_.size(), false);
    tell(ctl::BacklogReceived{std::move(orders_)});
  } else if (!orders_.empty()) {
    q_.schedule(orders_[0].release, kPrioOrderRelease, kOrderRelease, 0);
  }
  const int64_t progress_step = std::max<int64_t>(1, s_.shift.count() / 200);
  int64_t next_progress = progress_step;
  Millis last{0};
  while (auto event = q_.pop()) {
    if (event->at >= s_.shift || !failure_.ok()) break;
    assert(event->at >= last && "time never goes back");
    last = event->at;
    switch (event->kind) {
      case kOrderRelease: {
        // Releases are chained one at a time, in release order.
        const auto o = static_cast<uint32_t>(next_release_++);
        if (next_release_ < orders_.size())
          q_.schedule(orders_[next_release_].release, kPrioOrderRelease, kOrderRelease, 0);
        release(o);
        break;
      }
      case kRobotArrive:
        on_robot_arrive(event->target);
        break;
      case kStationDone:
        on_station_done(event->target);
        break;
      case kDwellTimeout:
        tell(ctl::TimerFired{ctl::TimerKey{ctl::TimerKind::kDwellCheck, RobotId{event->target}}});
        break;
      case kVisibilityFallback:
        tell(ctl::TimerFired{
            ctl::TimerKey{ctl::TimerKind::kVisibilityFallback, RobotId{event->target}}});
        break;
      case kPickerArrive:
        on_picker_arrive(event->target);
        break;
      case kServiceDone:
        on_service_done(event->target);
        break;
    }
    if (progress_ && event->at.count() >= next_progress) {
      progress_(static_cast<double>(event->at.count()) / static_cast<double>(s_.shift.count()));
      next_progress = event->at.count() + progress_step;
    }
  }
  if (!failure_.ok())
    return Error{"simulator: the controller refused an event: " + failure_.error().message};
  // Close the books at the end of the shift.
  const Millis end = s_.shift;
  for (uint32_t r = 0; r < robots_.size(); ++r) {
    add_segment(ts.robot_state_ms, out_.robot_state_ms, static_cast<int>(robots_[r].state),
                robots_[r].since, end);
    if (robots_[r].state == RobotState::kDwelling) ++out_.visits_open_at_end;
  }
  for (uint32_t p = 0; p < pickers_.size(); ++p)
    add_segment(ts.picker_state_ms, out_.picker_state_ms, static_cast<int>(pickers_[p].state),
                pickers_[p].since, end);
  out_.order_wip_area +=
      static_cast<double>(orders_in_system_) * static_cast<double>((end - wip_since_).count());
  if (s_.orders.saturation) {
    // Only the orders taken existed for the site; the rest of the pool did not.
    std::vector<OrderRecord> taken;
    out_.lines_total = out_.units_total = 0;
    for (size_t o = 0; o < out_.orders.size(); ++o) {
      if (!taken_[o]) continue;
      out_.lines_total += out_.orders[o].lines;
      out_.units_total += out_.orders[o].units;
      taken.push_back(std::move(out_.orders[o]));
    }
    out_.orders = std::move(taken);
  }
  out_.events = q_.events_processed();
  out_.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (progress_) progress_(1.0);
  return std::move(out_);
}

}  // namespace

// Replications (compare, sweep, sizing, benchmarks) allocate and free the
// same few MB per run. glibc's default thresholds return that memory to the
// OS after a run (trimming the heap top, or unmapping large blocks) and the
// next run faults every page back in: measured on 40 default-site runs, 4x
// the page faults and +50 % wall time, depending on which block happens to
// end up at the top of the heap. Fixed thresholds keep freed memory for the
// next run (up to 64 MB of it) whatever the allocation order.
static void keep_freed_memory_for_the_next_run() {
#ifdef __GLIBC__
  static const bool once = [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // the largest glibc accepts
    mallopt(M_TRIM_THRESHOLD, 64 << 20);
    return true;
  }();
  (void)once;
#endif
}

Result<SimResult> simulate(const Scenario& scenario, const SiteModel& site, uint32_t replication,
                           const ProgressFn& progress) {
  keep_freed_memory_for_the_next_run();
  Model model(scenario, site, replication, progress);
  return model.run();
}

Status check_invariants(const SimResult& result) {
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
  if (result.lines_picked > result.lines_total || result.units_picked > result.units_total)
    return Error{"more picked than ordered"};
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

}  // namespace fleetpick::sim
