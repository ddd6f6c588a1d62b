#include "fleetpick/sim/world.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <type_traits>
#include <unordered_map>
#include <utility>

#include "fleetpick/controller/picker_estimator.h"
#include "fleetpick/core/rng.h"
#include "fleetpick/orders/stream.h"
#include "fleetpick/sim/engine.h"

namespace fleetpick::sim {

namespace ctl = fleetpick::controller;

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
  kPrioPatrol = 7,  // a patrolling picker reaches a look point
  // Traffic: a robot leaving an aisle frees its lane before one reaching a
  // mouth at that instant asks for it (so the latter need not wait).
  kPrioZoneExit = 8,
  kPrioZoneMouth = 9,
  kPrioChargeDone = 10,
  // Work that comes at the tick a parked robot crosses critical goes first.
  kPrioBatteryCheck = 11,
};

enum EventKind : uint32_t {
  kOrderRelease,
  kRobotArrive,
  kStationDone,
  kDwellTimeout,
  kVisibilityFallback,
  kPickerArrive,
  kServiceDone,
  kPatrolStep,
  kZoneExit,   // target: the zone a robot leaves
  kZoneMouth,  // target: the robot at the mouth of its destination's aisle
  kChargeDone,
  kStaffArrive,   // target: a staffed station's picker back at its station
  kBatteryCheck,  // target: a parked robot due below charging.critical
};

constexpr EventId kNoEvent{UINT64_MAX};

struct RobotRec {
  RobotState state = RobotState::kIdle;
  Millis since{0};
  Rng rng{0};
  uint32_t site = 0;  // where it is, or where the current drive started
  // Drive in progress.
  uint32_t drive_to = 0;
  Millis drive_start{0}, drive_end{0};
  ctl::Destination leg = ctl::Destination::kStop;
  std::vector<uint32_t> orders;  // loaded at induction (book indices), unloaded at packing
  Millis dwell_start{0};
  ctl::StopView stop;           // the stop it dwells at, as it arrived (its visit record)
  EventId timeout = kNoEvent;   // the controller's dwell-check timer
  EventId fallback = kNoEvent;  // the controller's visibility-fallback timer
  uint32_t station = 0;         // while at a station: its index in stations_
  // Traffic (zones): the aisle zone it holds (-1: in free space), the zone
  // of its drive's destination it has not yet entered, when it reaches (or
  // reached) that aisle's mouth, where the mouth is, and how long from the
  // mouth to its arrival. `entered`: when it got in after waiting (-1: it
  // did not wait on this drive).
  int32_t zone = -1;
  int32_t want_zone = -1;
  bool blocked = false;
  Millis mouth_at{0}, in_aisle{0}, entered{-1};
  Point2 mouth;
  // charging.enabled: the level (%) as of battery_since; the hourly drain
  // since then is booked at the next touch_battery. Off a charger only.
  // Never below 0: a drain past empty is booked down to 0.
  double battery = 100.0;
  Millis battery_since{0};
  // Parked: its event at the first tick its level is below critical.
  EventId battery_check = kNoEvent;
  // The controller sent it to induction below the threshold: it drives to
  // a charger first (kToCharger), queues and charges (kAtCharger), then
  // drives on to `charge_then`, the induction site it was sent to.
  enum class Charge : uint8_t { kNone, kToCharger, kAtCharger } charge = Charge::kNone;
  uint32_t charge_then = 0;
  bool out_to_charge = false;  // below critical: out of service until charged
  uint32_t charger = 0;        // its index in chargers_
  // Staffed stations: since when it has stood in its station's queue with a
  // lane free but no staff there (-1: not so), and who serves it.
  Millis lane_free_since{-1};
  int32_t served_by = -1;
  // World::set_robot_paused: since when, the arrival its drive had (no
  // traffic), and the drive it was sent on while paused and not driving.
  bool paused = false;
  Millis paused_at{0};
  EventId arrival = kNoEvent;
  struct HeldDrive {
    uint32_t to = 0;
    ctl::Destination leg = ctl::Destination::kStop;
  };
  std::optional<HeldDrive> held_drive;
};

// The robot queues (stations, aisle mouths, chargers) are a vector read from
// `head`, so that a pop is O(1) and the waiting robots stay contiguous (a
// charger rotates the robot it takes to the head). The consumed prefix is
// dropped once it is over 1024 entries and half the vector: amortised O(1).
void drop_consumed(std::vector<uint32_t>& queue, size_t& head) {
  if (head > 1024 && head * 2 > queue.size()) {
    queue.erase(queue.begin(), queue.begin() + static_cast<std::ptrdiff_t>(head));
    head = 0;
  }
}

// A pick aisle under traffic.model: zones. Robots inside hold one of its
// `capacity` places; the rest wait at its mouth in arrival order.
struct ZoneRec {
  int capacity = 1;
  int inside = 0;
  std::vector<uint32_t> queue;  // robots, FIFO
  size_t head = 0;
  bool along_y = true;  // the aisle's axis
  Point2 ends[2];       // its two mouths, on the axis
};

// One charging station: one robot charges at a time, the rest queue (FIFO).
struct ChargerRec {
  uint32_t site = 0;
  int32_t occupant = -1;
  std::vector<uint32_t> queue;
  size_t head = 0;
  size_t waiting() const { return queue.size() - head; }
};

struct ServingLine {
  LineId id;
  uint32_t line = 0;  // in lines_
  bool booked = false;
};

struct PickerRec {
  bool on_shift = false;  // its state times count (external: logged in)
  PickerState state = PickerState::kIdle;
  Millis since{0};
  Rng rng{0};
  uint32_t site = 0;  // idle: where it stands; walking: the lead site
  // Walk in progress: lead-in to `site`, then site -> dest. External
  // pickers: the estimate of it.
  uint32_t dest = 0;
  double lead_m = 0, total_m = 0;
  Millis walk_start{0}, walk_end{0};
  int32_t target = -1;  // robot; -1 walking with nobody to serve
  EventId arrival = kNoEvent;
  Millis busy_until{0};              // end of the service in progress (kPicking)
  std::vector<ServingLine> serving;  // lines of the service in progress
  size_t visit = SIZE_MAX;           // external: its open visit (index in the books)
  // Patrol (pickers.patrol): its beat (-1: none), the look point of the
  // beat's route it last reached or walks to, and which way it goes along
  // the route. While `patrolling` the picker is idle and on a patrol leg
  // from `site` (the last look point) to `dest`, starting at walk_start
  // (after a pause at `site`), with lead_m = 0.
  int32_t beat = -1;
  uint32_t patrol_at = 0;
  int32_t patrol_dir = 1;
  bool patrolling = false;
  // Staffed stations: the station it serves (-1: an ordinary picker), its
  // entry in SimResult::staff, and its duty: kPicker (logged in with the
  // controller, which may send it to robots), kToStation (walking back,
  // logged out), kAtStation (there, logged out; serving `serving_robot` or about
  // to be released).
  int32_t station = -1;
  int32_t staff_book = -1;
  enum class Duty : uint8_t { kPicker, kToStation, kAtStation } duty = Duty::kPicker;
  int32_t serving_robot = -1;
};

struct LineRec {
  uint32_t order = 0;  // book index
  int64_t units = 0;
  bool picked = false;
};

struct StationRec {
  bool induction = true;
  uint32_t site = 0;
  int lanes = 1;
  int busy = 0;
  std::vector<uint32_t> queue;  // robots, FIFO
  size_t head = 0;
  Rng rng{0};
  std::vector<uint32_t> staff;  // its pickers, by id (empty: unstaffed)
};

Millis travel_time(double metres, double speed) {
  return Millis{static_cast<int64_t>(std::ceil(metres / speed * 1000.0 - 1e-9))};
}

}  // namespace

// As the controller's WorldView it answers exactly for robots and simulated
// pickers, and from the walk/service estimates for external pickers.
class World::Impl final : public ctl::WorldView {
 public:
  Impl(const Scenario& s, const SiteModel& site, WorldOptions options, ProgressFn progress)
      : s_(s),
        site_(site),
        options_(options),
        progress_(std::move(progress)),
        horizon_(options.horizon.value_or(s.shift)),
        ctl_(site, controller_config(s), *this),
        estimator_(site, s.pickers.speed_mps, controller_config(s).mean_stop_service),
        estimating_(options.pickers == PickerMode::kExternal ||
                    s.pickers.position_knowledge == PositionKnowledge::kEstimated) {
    if (options.stream_records) stats_.emplace(s.warm_up);
    const uint32_t replication = options.replication;
    seed_ = replication == 0 ? s.seed : splitmix64(s.seed ^ splitmix64(0xC0FFEEULL + replication));
  }

  Status init();
  Status advance_to(Millis t);
  Status submit(const ctl::Event& event);
  Result<SimResult> finish();
  std::optional<Millis> next_event_time() const {
    auto next = q_.next_time();
    if (!next || *next >= horizon_) return std::nullopt;
    return next;
  }

  // WorldView
  Point2 robot_position(RobotId robot, Millis now) const override;
  Point2 picker_position(PickerId picker, Millis now) const override;
  double picker_distance_to(PickerId picker, SiteId site, Millis now) const override;
  Millis picker_time_to_arrival(PickerId picker, Millis now) const override;
  Millis picker_service_remaining(PickerId picker, Millis now) const override;
  double order_rate_per_hour(Millis now) const override;

  const Scenario& s_;
  const SiteModel& site_;
  WorldOptions options_;
  ProgressFn progress_;
  Millis horizon_;
  uint64_t seed_ = 0;
  EventQueue q_;
  SimResult out_;
  // WorldOptions::stream_records: the records not yet passed on, and the
  // figures of those that were.
  ReorderBuffer<VisitRecord> visit_buffer_{[this](size_t, VisitRecord&& v) { emit(v); }};
  ReorderBuffer<OrderRecord> order_buffer_{[this](size_t o, OrderRecord&& rec) { emit(o, rec); }};
  std::optional<RunStats> stats_;
  int64_t streamed_lines_ = 0, streamed_units_ = 0;  // orders.saturation: of the taken
  ctl::Controller ctl_;
  // Fed in every mode (cheap); answers the picker queries when estimating_.
  ctl::PickerEstimator estimator_;
  bool estimating_ = false;
  Observer observer_;
  RobotSink robot_sink_;
  RobotLocator robot_locator_;
  std::vector<uint32_t> decision_nanos_;  // WorldOptions::time_decisions
  bool finished_ = false;
  std::chrono::steady_clock::time_point wall_start_ = std::chrono::steady_clock::now();
  int64_t progress_step_ = 1, next_progress_ = 1;

  Status set_robot_paused(RobotId id, bool paused);
  bool robot_paused(RobotId id) const {
    return id.value < robots_.size() && robots_[id.value].paused;
  }
  bool robot_charging(RobotId id) const {
    return id.value < robots_.size() && robots_[id.value].charge != RobotRec::Charge::kNone;
  }
  std::optional<World::StationDuty> picker_station_duty(PickerId id) const {
    if (id.value >= pickers_.size()) return std::nullopt;
    const PickerRec& picker = pickers_[id.value];
    // After finish() the books, with the station names, have been handed out.
    if (finished_ || picker.duty == PickerRec::Duty::kPicker) return std::nullopt;
    const auto k = static_cast<size_t>(picker.station);
    World::StationDuty duty;
    duty.station = out_.stations[k].name;
    duty.arrived = picker.duty == PickerRec::Duty::kAtStation;
    duty.serving = picker.serving_robot >= 0;
    return duty;
  }
  int64_t open_orders_past_due(Millis at) const {
    return std::distance(open_dues_.begin(), open_dues_.lower_bound({at.count(), 0}));
  }

 private:
  bool external() const { return options_.pickers == PickerMode::kExternal; }
  bool streaming() const { return options_.stream_records != nullptr; }
  // The record of booked order o, which must still be open when streaming.
  OrderRecord& order_rec(uint32_t o) { return streaming() ? order_buffer_.at(o) : out_.orders[o]; }
  size_t orders_booked() const { return streaming() ? order_buffer_.size() : out_.orders.size(); }
  // Order o is final (packed): a streaming world may pass it on.
  void order_done(uint32_t o) {
    if (streaming()) order_buffer_.finish(o);
    forget_due(o);
  }
  // The index of submitted orders' dues (open_orders_past_due): order o
  // (its record's due) joins it, or leaves it.
  void index_due(uint32_t o) {
    if (options_.scenario_orders || out_.orders[o].due <= Millis{0}) return;
    open_dues_.insert({out_.orders[o].due.count(), o});
  }
  void forget_due(uint32_t o) {
    if (options_.scenario_orders || out_.orders[o].due <= Millis{0}) return;
    open_dues_.erase({out_.orders[o].due.count(), o});
  }
  // Books a visit; an open one (an external picker's, until its service
  // ends) is finished by visit_done. Its index in the books.
  size_t book_visit(const VisitRecord& v, bool open) {
    if (streaming()) return visit_buffer_.push(v, !open);
    out_.visits.push_back(v);
    return out_.visits.size() - 1;
  }
  void emit(const VisitRecord& v) {
    stats_->add(v);
    options_.stream_records->visit(v);
  }
  void emit(size_t o, const OrderRecord& rec) {
    // orders.saturation: pool orders never taken did not exist for the site.
    if (s_.orders.saturation && !taken_[o]) return;
    streamed_lines_ += rec.lines;
    streamed_units_ += rec.units;
    stats_->add(rec);
    options_.stream_records->order(rec);
  }
  bool external_robots() const { return options_.robots == RobotMode::kExternal; }
  // External robots: the command goes to the fleet (after it is booked).
  void to_fleet(const ctl::Command& c) {
    if (external_robots() && robot_sink_) robot_sink_(q_.now(), c);
  }
  // Books robot r's unserved visit to its stop, ending now (a skip).
  void book_skip(uint32_t r, std::optional<PickerId> picker_en_route);
  // External robots: books a robot's report the controller accepted.
  template <ctl::EventType E>
  void book_robot_report(const E& e);
  // Reports an event to the controller and carries out its commands, each
  // completely (with the events it causes) before the next. `booked` runs
  // once the controller has accepted the event, before its commands are
  // applied. A refusal is returned (nothing changed).
  template <ctl::EventType E, typename Booked>
  Status deliver(const E& event, Booked&& booked);
  std::vector<uint32_t> packed_scratch_;  // on_station_done, forget_packed_orders
  // An internal event: a refusal is a bug, kept in failure_.
  template <ctl::EventType E>
  void tell(const E& event) {
    if (Status st = deliver(event, [] {}); !st && failure_.ok()) failure_ = st;
  }
  template <ctl::EventType E>
  Status submit_typed(const E& event);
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
  void apply(const ctl::RobotTakenOut& c);

  // Orders
  Status load_orders();
  // Books a new order (its record and lines) released now; its book index.
  uint32_t book_order(const Order& order, Millis release);
  // Poisson orders: the next one's release (generator_).
  void release_generated();
  size_t expected_generated_orders() const;
  void release(uint32_t order);
  // orders.saturation: the order exists for the site from when it is taken.
  void enter_saturated(uint32_t order);
  void count_wip(int64_t change);
  // The book index of an order id, or nullopt.
  std::optional<uint32_t> book_of(OrderId id) const;
  // Robots and stations
  void set_robot_state(uint32_t r, RobotState st);
  void set_picker_state(uint32_t p, PickerState st);
  // The station of a kind at `site` (a site of another kind or none: the
  // kind's first station).
  uint32_t station_at(uint32_t site, bool induction) const;
  void station_enqueue(uint32_t k, uint32_t r);
  void station_start_next(uint32_t k);
  void on_station_done(uint32_t r);
  // Staffed stations (docs/model.md "Staffed stations").
  bool staffed(uint32_t k) const { return !stations_[k].staff.empty(); }
  // Staff station k needs (min(lanes, serving + waiting)) less those it has
  // (there or walking back).
  int staff_deficit(uint32_t k) const;
  // Its staff there and free (lowest id), or -1.
  int32_t free_staff_at(uint32_t k) const;
  // Calls free staff back while the station needs more: idle ones (also
  // patrolling or finishing a walk), lowest id first; one walking to or
  // picking at a robot comes when that stop is served.
  void recall_staff(uint32_t k);
  // Logs picker p out with the controller (unless it has `logged_out`
  // already) and walks it back to its station.
  void send_to_station(uint32_t p, bool logged_out = false);
  void on_staff_arrive(uint32_t p);
  // Staff there with nobody they can serve now go back to picking.
  void release_staff(uint32_t k);
  void add_staff_time(uint32_t p, PickerState st, Millis from, Millis to);
  void drive(uint32_t r, uint32_t to, ctl::Destination leg);
  void on_robot_arrive(uint32_t r);
  // Traffic (zones)
  bool traffic() const { return !zones_.empty(); }
  void build_zones();
  // Schedules the events of robot r's drive to `to`, due at drive_end
  // without waiting: the exit from its aisle, the mouth of the next.
  void schedule_zoned_drive(uint32_t r, uint32_t to, Millis lead_in, Millis lead_out);
  void on_zone_mouth(uint32_t r);
  void on_zone_exit(uint32_t z);
  void enter_zone(uint32_t r);
  // Charging (charging.enabled, simulated robots)
  bool charging() const { return s_.charging.enabled && !external_robots(); }
  // Books the hourly drain since the last touch (none on a charger).
  void touch_battery(uint32_t r);
  bool on_charger(uint32_t r) const {
    return robots_[r].charge == RobotRec::Charge::kAtCharger &&
           chargers_[robots_[r].charger].occupant == static_cast<int32_t>(r);
  }
  // The level touch_battery would book at `at` (off a charger).
  double level_at(const RobotRec& robot, Millis at) const;
  void note_level(double level);
  // Parked robot r: schedules its check at the first tick its level is
  // below critical (none if that is at or past the horizon).
  void arm_battery_check(uint32_t r);
  // The check's tick: still parked and below critical, it leaves service
  // and goes to a charger.
  void on_battery_check(uint32_t r);
  // Robot r, just taken out of service, drives to a charger.
  void send_to_charger(uint32_t r, ctl::Destination leg);
  // The charger a robot at `site` goes to: the nearest free one, else the
  // least queued (ties: the nearer, then the first).
  uint32_t choose_charger(uint32_t site) const;
  void charger_start_next(uint32_t k);
  void on_charge_done(uint32_t r);
  // Staffed stations: picker ids 0, 1, ... go to the stations in order
  // (every induction station, then every packing one), `staff` each.
  Status assign_staff();
  // Pickers
  // Starts picker p's walk from where it is now to `site`: from a standstill,
  // or on a walk (back through its lead site or on through its destination,
  // whichever is shorter), booking the metres of an abandoned walk.
  void start_walk(uint32_t p, uint32_t site);
  void arrived(uint32_t p);
  void on_picker_arrive(uint32_t p);
  void on_service_done(uint32_t p);
  // Patrol: builds the beats and places the pickers on them (init).
  void build_beats();
  // An idle picker with a beat walks on: to the next look point of its
  // route, or back to the route's nearest one. `pause`: stand first.
  void patrol_on(uint32_t p, bool pause);
  void on_patrol_step(uint32_t p);
  // The counters at s_.warm_up (SimResult::at_warm_up), once, when every
  // event before it has been handled and none at or after it.
  void take_warm_up_snapshot();
  // A wait at an aisle mouth over [from, to): its part from warm_up on
  // may be the window's longest.
  void note_wait_in_window(Millis from, Millis to);
  // Books a picked line (short: fewer units) at now.
  void book_line(uint32_t l, int64_t units, bool is_short);
  // Books robot r's orders packed at now (its totes are off at packing).
  void book_packed(uint32_t r);
  // External: books the lines the controller now has picked or short, and
  // closes the service when the controller has released the picker.
  void book_external_service(uint32_t p);
  PickerRec& picker_rec(uint32_t p);
  // The record of robot r's visit to its current stop, dwell ending now.
  VisitRecord close_dwell(uint32_t r, bool served) const;
  // Accounting
  size_t bin_of(Millis t);
  void add_segment(std::vector<std::vector<int64_t>>& bins, std::vector<int64_t>& totals, int state,
                   Millis from, Millis to);
  // Inline: called on every event, and the event log is mostly off.
  void log(const char* event, int32_t robot, int32_t picker, int64_t site) {
    if (s_.output.event_log)
      out_.event_log.push_back(EventLogEntry{q_.now(), event, robot, picker, site});
  }
  void handle(const Event& event);

  // One per nesting depth: a command may cause an event (a robot queued at a
  // free lane is at the induction station at once), never more than two deep.
  static constexpr size_t kMaxDepth = 4;
  std::array<std::vector<ctl::Command>, kMaxDepth> outboxes_;
  size_t depth_ = 0;
  Status failure_;  // the first event the controller refused (a bug)

  std::vector<Order> orders_;  // the scenario's CSV or saturation pool, until released
  // Poisson orders are drawn one release at a time: the generator and the
  // order it drew next, booked and handed over at its release.
  std::optional<OrderGenerator> generator_;
  std::optional<Order> next_generated_;
  std::vector<LineRec> lines_;
  // By book index: an order's lines are lines_[first_line_[o]] on, in order.
  std::vector<uint32_t> first_line_;
  size_t next_release_ = 0;
  std::vector<bool> taken_;  // orders.saturation: taken by a robot
  // Submitted orders: OrderId -> book index (scenario orders: the identity).
  std::unordered_map<uint32_t, uint32_t> submitted_;
  // Submitted orders neither packed nor cancelled that have a due: (due,
  // book index), so the late ones are counted without a scan of the books.
  std::set<std::pair<int64_t, uint32_t>> open_dues_;

  std::vector<RobotRec> robots_;
  std::vector<PickerRec> pickers_;
  // Every induction station, then every packing station, in layout order.
  std::vector<StationRec> stations_;
  size_t inductions_ = 1;  // how many of stations_ are induction stations
  int64_t orders_in_system_ = 0;
  Millis wip_since_{0};
  // pickers.patrol: each beat's route, the look points in walking order.
  std::vector<std::vector<uint32_t>> beats_;
  bool warm_up_taken_ = false;
  std::vector<ZoneRec> zones_;         // traffic: by Warehouse::aisles index
  std::vector<int32_t> zone_of_site_;  // traffic: a site's zone, -1 none
  std::vector<ChargerRec> chargers_;   // charging.enabled: the layout's charging stations
};

// -------------------------------------------------------------- the view ----

Point2 World::Impl::robot_position(RobotId id, Millis now) const {
  if (external_robots() && robot_locator_)
    if (const auto reported = robot_locator_(id, now)) return *reported;
  const RobotRec& robot = robots_[id.value];
  if (robot.state == RobotState::kDriving && robot.blocked) return robot.mouth;
  if (robot.state == RobotState::kDriving && robot.entered >= Millis{0}) {
    // In the aisle after waiting at its mouth: from the mouth on.
    if (robot.drive_end <= robot.entered) return site_.point(robot.drive_to);
    const double f = std::clamp(static_cast<double>((now - robot.entered).count()) /
                                    static_cast<double>((robot.drive_end - robot.entered).count()),
                                0.0, 1.0);
    const Point2 b = site_.point(robot.drive_to);
    return Point2{robot.mouth.x + (b.x - robot.mouth.x) * f,
                  robot.mouth.y + (b.y - robot.mouth.y) * f};
  }
  if (robot.state != RobotState::kDriving || robot.drive_end <= robot.drive_start)
    return site_.point(robot.site);
  if (robot.paused) now = std::min(now, robot.paused_at);  // stopped on the way
  const double f =
      std::clamp(static_cast<double>((now - robot.drive_start).count()) /
                     static_cast<double>((robot.drive_end - robot.drive_start).count()),
                 0.0, 1.0);
  const Point2 a = site_.point(robot.site), b = site_.point(robot.drive_to);
  return Point2{a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f};
}

Point2 World::Impl::picker_position(PickerId id, Millis now) const {
  if (estimating_) return estimator_.position(id, now);
  const PickerRec& picker = pickers_[id.value];
  if (picker.state != PickerState::kWalking && !picker.patrolling) return site_.point(picker.site);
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
double World::Impl::picker_distance_to(PickerId id, SiteId to, Millis now) const {
  if (estimating_) return estimator_.distance_to(id, to, now);
  const PickerRec& picker = pickers_[id.value];
  const size_t site = to.value;
  if (picker.state != PickerState::kWalking && !picker.patrolling)
    return site_.distance(picker.site, site);
  // A patrol leg may not have started yet (a pause at its look point).
  const double walked = std::clamp(
      static_cast<double>((now - picker.walk_start).count()) / 1000.0 * s_.pickers.speed_mps, 0.0,
      picker.total_m);
  const double via_lead = std::abs(walked - picker.lead_m) + site_.distance(picker.site, site);
  const double via_dest = (picker.total_m - walked) + site_.distance(picker.dest, site);
  return std::min(via_lead, via_dest);
}

Millis World::Impl::picker_time_to_arrival(PickerId id, Millis now) const {
  if (estimating_) return estimator_.time_to_arrival(id, now);
  const PickerRec& picker = pickers_[id.value];
  return picker.state == PickerState::kWalking ? std::max(Millis{0}, picker.walk_end - now)
                                               : Millis{0};
}

Millis World::Impl::picker_service_remaining(PickerId id, Millis now) const {
  if (estimating_) return estimator_.service_remaining(id, now);
  const PickerRec& picker = pickers_[id.value];
  return picker.state == PickerState::kPicking ? std::max(Millis{0}, picker.busy_until - now)
                                               : Millis{0};
}

double World::Impl::order_rate_per_hour(Millis now) const {
  if (s_.orders.source != OrderSource::kPoisson) return 0.0;
  double factor = 1.0;
  for (const RatePiece& piece : s_.orders.stream.profile)
    if (piece.from <= now) factor = piece.factor;
  return s_.orders.stream.orders_per_hour * factor;
}

// ------------------------------------------------------- the controller ----

template <ctl::EventType E, typename Booked>
Status World::Impl::deliver(const E& event, Booked&& booked) {
  if (depth_ == kMaxDepth) return Error{"the controller's commands nest too deep"};
  const Millis now = q_.now();
  if (observer_) {
    const ctl::Event copy{event};
    observer_(now, &copy, nullptr);
  }
  std::vector<ctl::Command>& out = outboxes_[depth_++];
  out.clear();
  const auto started = options_.time_decisions ? std::chrono::steady_clock::now()
                                               : std::chrono::steady_clock::time_point{};
  const Status handled = ctl_.handle(now, event, out);
  if (options_.time_decisions) {
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                        std::chrono::steady_clock::now() - started)
                        .count();
    decision_nanos_.push_back(static_cast<uint32_t>(std::min<int64_t>(ns, UINT32_MAX)));
  }
  if (!handled) {
    --depth_;
    return handled;
  }
  booked();
  for (const ctl::Command& command : out) {
    if (observer_) observer_(now, nullptr, &command);
    std::visit([&](const auto& c) { apply(c); }, command);
  }
  --depth_;
  return {};
}

void World::Impl::apply(const ctl::DriveTo& c) {
  const uint32_t r = c.robot.value;
  if (charging() && c.destination == ctl::Destination::kInduction) {
    // Between order sets: below the threshold it charges on the way (the
    // controller sees a longer drive to induction).
    touch_battery(r);
    RobotRec& robot = robots_[r];
    if (robot.battery < s_.charging.threshold) {
      robot.charge = RobotRec::Charge::kToCharger;
      robot.charge_then = c.site.value;
      robot.charger = choose_charger(robot.site);
      chargers_[robot.charger].queue.push_back(r);  // bound for it: counts as queued
      drive(r, chargers_[robot.charger].site, c.destination);
      log("to_charger", static_cast<int32_t>(r), -1, chargers_[robot.charger].site);
      return;
    }
  }
  drive(r, c.site.value, c.destination);
  to_fleet(c);
}

void World::Impl::book_skip(uint32_t r, std::optional<PickerId> picker_en_route) {
  // A skip: the visit ends unserved.
  VisitRecord visit = close_dwell(r, /*served=*/false);
  visit.service_end = q_.now();
  book_visit(visit, /*open=*/false);
  ++out_.series.skips[bin_of(q_.now())];
  log("skip", static_cast<int32_t>(r),
      picker_en_route ? static_cast<int32_t>(picker_en_route->value) : -1, visit.site);
}

void World::Impl::apply(const ctl::LeaveStop& c) {
  book_skip(c.robot.value, c.picker_en_route);
  to_fleet(c);
}

void World::Impl::apply(const ctl::QueueForInduction& c) {
  if (external_robots()) {
    // The fleet queues it; its lane is its own business.
    set_robot_state(c.robot.value, RobotState::kStation);
    robots_[c.robot.value].station = station_at(robots_[c.robot.value].site, true);
    to_fleet(c);
    return;
  }
  station_enqueue(station_at(robots_[c.robot.value].site, true), c.robot.value);
}

void World::Impl::apply(const ctl::Park& c) {
  set_robot_state(c.robot.value, RobotState::kIdle);
  if (charging()) arm_battery_check(c.robot.value);
  to_fleet(c);
}

void World::Impl::apply(const ctl::RobotTakenOut& c) {
  // Re-queued orders leave its totes; its time books as out of service
  // until it is back (a simulated robot leaving for a charger drives on at
  // once, so it books none).
  RobotRec& robot = robots_[c.robot.value];
  for (OrderId id : c.requeued)
    if (const auto o = book_of(id)) std::erase(robot.orders, *o);
  set_robot_state(c.robot.value, RobotState::kOutOfService);
  log("out_of_service", static_cast<int32_t>(c.robot.value), -1, robot.site);
  to_fleet(c);
}

void World::Impl::apply(const ctl::LoadOrderSet& c) {
  const uint32_t r = c.robot.value;
  RobotRec& robot = robots_[r];
  robot.orders.clear();
  for (OrderId id : c.orders) {
    const uint32_t o = *book_of(id);
    if (s_.orders.saturation && options_.scenario_orders) enter_saturated(o);
    robot.orders.push_back(o);
    OrderRecord& rec = order_rec(o);
    rec.inducted = q_.now();
    rec.robot = static_cast<int32_t>(r);
  }
  if (external_robots()) {
    log("induction_start", static_cast<int32_t>(r), -1, robot.site);
    to_fleet(c);
    return;
  }
  StationRec& st = stations_[robot.station];
  ++st.busy;
  q_.schedule(q_.now() + sample_duration(s_.induction.time_s, st.rng), kPrioStationDone,
              kStationDone, r);
  int32_t by = -1;
  if (staffed(robot.station)) {
    // It was told RobotAtInduction only with one of the staff free there.
    by = free_staff_at(robot.station);
    assert(by >= 0);
    pickers_[static_cast<uint32_t>(by)].serving_robot = static_cast<int32_t>(r);
    robot.served_by = by;
  }
  log("induction_start", static_cast<int32_t>(r), by, robot.site);
}

void World::Impl::apply(const ctl::SendPicker& c) {
  const uint32_t p = c.picker.value;
  PickerRec& picker = pickers_[p];
  const Millis now = q_.now();
  const uint32_t target_site = c.site.value;
  start_walk(p, target_site);
  picker.target = static_cast<int32_t>(c.robot.value);
  estimator_.sent(c.picker, c.site, now);
  // External: the person walks; the world only estimates the walk.
  picker.arrival =
      external() ? kNoEvent : q_.schedule(picker.walk_end, kPrioPickerArrive, kPickerArrive, p);
  log("picker_dispatch", static_cast<int32_t>(c.robot.value), static_cast<int32_t>(p), target_site);
}

void World::Impl::start_walk(uint32_t p, uint32_t target_site) {
  PickerRec& picker = pickers_[p];
  const Millis now = q_.now();
  // From a standstill: lead-in 0 from its site. While walking: whichever of
  // "back through the lead site" and "on through the destination" is shorter.
  // A patrolling picker is on a leg from its last look point too.
  uint32_t lead_site = picker.site;
  double lead_m = 0;
  if (picker.state == PickerState::kWalking || picker.patrolling) {
    const double walked = std::clamp(
        static_cast<double>((now - picker.walk_start).count()) / 1000.0 * s_.pickers.speed_mps, 0.0,
        picker.total_m);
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
    picker.patrolling = false;
  }
  set_picker_state(p, PickerState::kWalking);
  picker.site = lead_site;
  picker.dest = target_site;
  picker.lead_m = lead_m;
  picker.total_m = lead_m + site_.distance(lead_site, target_site);
  picker.walk_start = now;
  picker.walk_end = now + travel_time(picker.total_m, s_.pickers.speed_mps);
}

void World::Impl::apply(const ctl::StandBy& c) {
  // Walk on to where the robot was, then stand there; staff whose station
  // waits for them go back to it instead.
  const uint32_t p = c.picker.value;
  pickers_[p].target = -1;
  if (const int32_t k = pickers_[p].station; k >= 0 && staff_deficit(static_cast<uint32_t>(k)) > 0)
    send_to_station(p);
}

void World::Impl::apply(const ctl::StartPicking& c) {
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
    const uint32_t o = *book_of(line.order);
    picker.serving.push_back(ServingLine{line.line, first_line_[o] + line.index, false});
    if (external()) continue;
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
  if (external()) {
    // The service ends when the person confirms its last line (until then
    // the estimator answers for it).
    visit.service_end = q_.now();
    picker.busy_until = q_.now();
    picker.visit = book_visit(visit, /*open=*/true);
  } else {
    visit.service_end = q_.now() + service;
    picker.busy_until = visit.service_end;
    book_visit(visit, /*open=*/false);
  }
  estimator_.picking_started(c.picker, stop.lines, q_.now());
  set_robot_state(r, RobotState::kServed);
  set_picker_state(p, PickerState::kPicking);
  if (!external()) q_.schedule(visit.service_end, kPrioServiceDone, kServiceDone, p);
  picker.target = static_cast<int32_t>(r);
  log("service_start", static_cast<int32_t>(r), static_cast<int32_t>(p), stop.site.value);
}

void World::Impl::apply(const ctl::SetTimer& c) {
  RobotRec& robot = robots_[c.key.robot.value];
  if (c.key.kind == ctl::TimerKind::kDwellCheck) {
    robot.timeout = q_.schedule(c.at, kPrioDwellTimeout, kDwellTimeout, c.key.robot.value);
  } else {
    robot.fallback = q_.schedule(c.at, kPrioFallback, kVisibilityFallback, c.key.robot.value);
  }
}

void World::Impl::apply(const ctl::CancelTimer& c) {
  RobotRec& robot = robots_[c.key.robot.value];
  q_.cancel(c.key.kind == ctl::TimerKind::kDwellCheck ? robot.timeout : robot.fallback);
}

void World::Impl::apply(const ctl::PolicyAsked& c) {
  ++out_.policy_decisions;
  log("policy_ask", static_cast<int32_t>(c.robot.value),
      c.picker_en_route ? static_cast<int32_t>(c.picker_en_route->value) : -1, c.site.value);
}

// ----------------------------------------------------------------- orders ----

Status World::Impl::load_orders() {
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
    if (!s_.orders.saturation) {
      auto generator = OrderGenerator::create(stream, w, s_.shift, seed_);
      if (!generator) return generator.error();
      generator_ = std::move(generator).value();
      next_generated_ = generator_->next();
      // Room for the orders the shift should bring: reserved, not touched.
      const size_t expected = expected_generated_orders();
      first_line_.reserve(expected);
      if (!streaming()) out_.orders.reserve(expected);
      return {};
    }
    auto orders = generate_orders(stream, w, s_.shift, seed_);
    if (!orders) return orders.error();
    orders_ = std::move(orders).value();
  }
  first_line_.reserve(orders_.size());
  if (!streaming()) out_.orders.reserve(orders_.size());
  for (size_t o = 0; o < orders_.size(); ++o) {
    orders_[o].id = OrderId{static_cast<uint32_t>(o)};  // the controller's id: the index here
    // Every SKU is in the slotting: generate_orders draws from it and
    // read_orders_csv checks it; the controller checks it again.
    book_order(orders_[o], orders_[o].release);
  }
  return {};
}

size_t World::Impl::expected_generated_orders() const {
  const OrderStreamDef& stream = s_.orders.stream;
  double hours = 0;
  if (stream.profile.empty()) {
    hours = to_seconds(s_.shift) / 3600.0;
  } else {
    for (size_t p = 0; p < stream.profile.size(); ++p) {
      const Millis end = p + 1 < stream.profile.size() ? stream.profile[p + 1].from : s_.shift;
      const Millis begin = std::min(stream.profile[p].from, s_.shift);
      hours += stream.profile[p].factor * to_seconds(std::min(end, s_.shift) - begin) / 3600.0;
    }
  }
  const double expected = stream.orders_per_hour * std::max(0.0, hours);
  // Mean plus a few standard deviations of the Poisson count, capped: a
  // reservation only bounds reallocations, it is never a limit.
  return static_cast<size_t>(std::min(expected + 4 * std::sqrt(expected) + 16, 5e7));
}

uint32_t World::Impl::book_order(const Order& order, Millis release) {
  const auto o = static_cast<uint32_t>(orders_booked());
  OrderRecord rec;
  rec.external_id = order.external_id;
  rec.release = release;
  rec.due = order.due;
  first_line_.push_back(static_cast<uint32_t>(lines_.size()));
  for (const OrderLine& line : order.lines) {
    lines_.push_back(LineRec{o, line.quantity, false});
    ++rec.lines;
    rec.units += line.quantity;
    out_.units_total += line.quantity;
  }
  out_.lines_total += rec.lines;
  if (streaming()) {
    order_buffer_.push(std::move(rec), /*finished=*/false);
  } else {
    out_.orders.push_back(std::move(rec));
  }
  return o;
}

std::optional<uint32_t> World::Impl::book_of(OrderId id) const {
  if (options_.scenario_orders) {
    if (id.value < orders_booked()) return id.value;
    return std::nullopt;
  }
  const auto it = submitted_.find(id.value);
  if (it == submitted_.end()) return std::nullopt;
  return it->second;
}

void World::Impl::count_wip(int64_t change) {
  out_.order_wip_area +=
      static_cast<double>(orders_in_system_) * static_cast<double>((q_.now() - wip_since_).count());
  wip_since_ = q_.now();
  orders_in_system_ += change;
}

void World::Impl::release(uint32_t o) {
  count_wip(+1);
  log("order_release", -1, -1, -1);
  // The world keeps only what it accounts for (out_.orders, lines_).
  tell(ctl::OrderReceived{std::move(orders_[o])});
}

void World::Impl::release_generated() {
  Order order = std::move(*next_generated_);
  next_generated_ = generator_->next();
  if (next_generated_) q_.schedule(next_generated_->release, kPrioOrderRelease, kOrderRelease, 0);
  // Books are dense in release order, as the generator's ids.
  book_order(order, order.release);
  count_wip(+1);
  log("order_release", -1, -1, -1);
  tell(ctl::OrderReceived{std::move(order)});
}

void World::Impl::enter_saturated(uint32_t o) {
  OrderRecord& rec = order_rec(o);
  rec.release = q_.now();
  if (s_.orders.stream.due_after.count() > 0) rec.due = q_.now() + s_.orders.stream.due_after;
  taken_[o] = true;
  count_wip(+1);
}

// ------------------------------------------------------ robots, stations ----

size_t World::Impl::bin_of(Millis t) {
  const auto bin = static_cast<size_t>(t.count() / out_.series.interval.count());
  TimeSeries& ts = out_.series;
  if (bin >= ts.units.size()) {
    // A long live run: the series grow as time passes (simulate()'s are
    // sized for the shift up front and never grow).
    const size_t bins = bin + 1 + ts.units.size() / 2;
    for (auto* v : {&ts.units, &ts.lines, &ts.orders, &ts.visits, &ts.skips}) v->resize(bins, 0);
    for (auto& row : ts.robot_state_ms) row.resize(bins, 0);
    for (auto& row : ts.picker_state_ms) row.resize(bins, 0);
  }
  return bin;
}

void World::Impl::add_segment(std::vector<std::vector<int64_t>>& bins, std::vector<int64_t>& totals,
                              int state, Millis from, Millis to) {
  to = std::min(to, horizon_);
  if (to <= from) return;
  totals[static_cast<size_t>(state)] += (to - from).count();
  const int64_t w = s_.output.time_series_interval.count();
  bin_of(to - Millis{1});
  auto& row = bins[static_cast<size_t>(state)];
  int64_t t = from.count();
  while (t < to.count()) {
    const int64_t bin = t / w;
    const int64_t bin_end = std::min((bin + 1) * w, to.count());
    row[static_cast<size_t>(bin)] += bin_end - t;
    t = bin_end;
  }
}

void World::Impl::set_robot_state(uint32_t r, RobotState st) {
  RobotRec& robot = robots_[r];
  if (robot.battery_check != kNoEvent && st != RobotState::kIdle) {
    // Woken for work before it crossed critical: checked at its stops.
    q_.cancel(robot.battery_check);
    robot.battery_check = kNoEvent;
  }
  add_segment(out_.series.robot_state_ms, out_.robot_state_ms, static_cast<int>(robot.state),
              robot.since, q_.now());
  robot.state = st;
  robot.since = q_.now();
}

void World::Impl::set_picker_state(uint32_t p, PickerState st) {
  PickerRec& picker = pickers_[p];
  if (picker.on_shift)
    add_segment(out_.series.picker_state_ms, out_.picker_state_ms, static_cast<int>(picker.state),
                picker.since, q_.now());
  if (picker.on_shift && picker.staff_book >= 0)
    add_staff_time(p, picker.state, picker.since, q_.now());
  picker.state = st;
  picker.since = q_.now();
}

uint32_t World::Impl::station_at(uint32_t site, bool induction) const {
  const size_t first = induction ? 0 : inductions_;
  const size_t last = induction ? inductions_ : stations_.size();
  for (size_t k = first; k < last; ++k)
    if (stations_[k].site == site) return static_cast<uint32_t>(k);
  return static_cast<uint32_t>(first);
}

void World::Impl::station_enqueue(uint32_t k, uint32_t r) {
  set_robot_state(r, RobotState::kStation);
  robots_[r].station = k;
  robots_[r].lane_free_since = Millis{-1};
  stations_[k].queue.push_back(r);
  station_start_next(k);
}

void World::Impl::station_start_next(uint32_t k) {
  StationRec& st = stations_[k];
  const bool with_staff = staffed(k);
  while (st.busy < st.lanes && st.head < st.queue.size()) {
    int32_t by = -1;
    if (with_staff) {
      by = free_staff_at(k);
      if (by < 0) {
        // The robots a free lane waits for wait for staff from now.
        const size_t lanes_free = static_cast<size_t>(st.lanes - st.busy);
        for (size_t i = st.head; i < std::min(st.queue.size(), st.head + lanes_free); ++i)
          if (RobotRec& waiting = robots_[st.queue[i]]; waiting.lane_free_since < Millis{0})
            waiting.lane_free_since = q_.now();
        break;
      }
    }
    const uint32_t r = st.queue[st.head++];
    drop_consumed(st.queue, st.head);
    out_.stations[k].wait_ms += (q_.now() - robots_[r].since).count();
    if (with_staff) {
      StaffStats& books =
          out_.staff[static_cast<size_t>(pickers_[static_cast<uint32_t>(by)].staff_book)];
      ++books.taken;
      if (robots_[r].lane_free_since >= Millis{0})
        books.staff_wait_ms += (q_.now() - robots_[r].lane_free_since).count();
      robots_[r].lane_free_since = Millis{-1};
    }
    if (st.induction) {
      // The controller loads an order set (taking the lane and the staff
      // member) or parks it.
      tell(ctl::RobotAtInduction{RobotId{r}});
    } else {
      ++st.busy;
      q_.schedule(q_.now() + sample_duration(s_.packing.time_s, st.rng), kPrioStationDone,
                  kStationDone, r);
      if (with_staff) {
        pickers_[static_cast<uint32_t>(by)].serving_robot = static_cast<int32_t>(r);
        robots_[r].served_by = by;
      }
      log("unload_start", static_cast<int32_t>(r), by, robots_[r].site);
    }
  }
  if (with_staff) {
    recall_staff(k);
    release_staff(k);
  }
}

int World::Impl::staff_deficit(uint32_t k) const {
  const StationRec& st = stations_[k];
  const auto waiting = static_cast<int>(st.queue.size() - st.head);
  int have = 0;
  for (uint32_t p : st.staff) have += pickers_[p].duty != PickerRec::Duty::kPicker ? 1 : 0;
  return std::min(st.lanes, st.busy + waiting) - have;
}

int32_t World::Impl::free_staff_at(uint32_t k) const {
  for (uint32_t p : stations_[k].staff)
    if (pickers_[p].duty == PickerRec::Duty::kAtStation && pickers_[p].serving_robot < 0)
      return static_cast<int32_t>(p);
  return -1;
}

void World::Impl::recall_staff(uint32_t k) {
  const std::vector<uint32_t>& staff = stations_[k].staff;
  for (size_t i = 0; i < staff.size() && staff_deficit(k) > 0; ++i) {
    const PickerRec& picker = pickers_[staff[i]];
    const bool free = picker.duty == PickerRec::Duty::kPicker &&
                      (picker.state == PickerState::kIdle ||
                       (picker.state == PickerState::kWalking && picker.target < 0));
    if (free) send_to_station(staff[i]);
  }
}

void World::Impl::send_to_station(uint32_t p, bool logged_out) {
  PickerRec& picker = pickers_[p];
  assert(picker.duty == PickerRec::Duty::kPicker && picker.state != PickerState::kPicking);
  const auto k = static_cast<uint32_t>(picker.station);
  // Logged out, the controller sends it nowhere.
  if (!logged_out) tell(ctl::PickerLoggedOut{PickerId{p}});
  log("staff_recall", -1, static_cast<int32_t>(p), picker.site);
  picker.duty = PickerRec::Duty::kToStation;
  picker.target = -1;
  ++out_.staff[static_cast<size_t>(picker.staff_book)].recalls;
  start_walk(p, stations_[k].site);
  picker.arrival = q_.schedule(picker.walk_end, kPrioPickerArrive, kStaffArrive, p);
}

void World::Impl::on_staff_arrive(uint32_t p) {
  PickerRec& picker = pickers_[p];
  out_.picker_distance_m += picker.total_m;
  out_.staff[static_cast<size_t>(picker.staff_book)].to_station_ms +=
      (std::min(q_.now(), horizon_) - std::min(picker.walk_start, horizon_)).count();
  picker.site = picker.dest;
  picker.lead_m = picker.total_m = 0;
  picker.duty = PickerRec::Duty::kAtStation;
  set_picker_state(p, PickerState::kStation);
  log("staff_arrive", -1, static_cast<int32_t>(p), picker.site);
  station_start_next(static_cast<uint32_t>(picker.station));
}

void World::Impl::release_staff(uint32_t k) {
  const StationRec& st = stations_[k];
  const ctl::ZoneMap& zone_map = ctl_.zones();
  for (uint32_t p : st.staff) {
    PickerRec& picker = pickers_[p];
    if (picker.duty != PickerRec::Duty::kAtStation || picker.serving_robot >= 0) continue;
    if (st.head < st.queue.size() && st.busy < st.lanes) continue;  // it serves next
    picker.duty = PickerRec::Duty::kPicker;
    set_picker_state(p, PickerState::kIdle);
    log("staff_release", -1, static_cast<int32_t>(p), picker.site);
    estimator_.logged_in(PickerId{p}, SiteId{picker.site});
    tell(ctl::PickerLoggedIn{PickerId{p}, ZoneId{p % static_cast<uint32_t>(zone_map.zones())},
                             SiteId{picker.site}});
    if (pickers_[p].state == PickerState::kIdle) patrol_on(p, /*pause=*/false);
  }
}

void World::Impl::add_staff_time(uint32_t p, PickerState state, Millis from, Millis to) {
  to = std::min(to, horizon_);
  if (to <= from) return;
  StaffStats& books = out_.staff[static_cast<size_t>(pickers_[p].staff_book)];
  books.state_ms[static_cast<size_t>(state)] += (to - from).count();
}

void World::Impl::on_station_done(uint32_t r) {
  RobotRec& robot = robots_[r];
  const uint32_t k = robot.station;
  if (robot.served_by >= 0) {
    pickers_[static_cast<uint32_t>(robot.served_by)].serving_robot = -1;
    robot.served_by = -1;
  }
  --stations_[k].busy;
  ++out_.stations[k].served;
  if (stations_[k].induction) {
    station_start_next(k);
    tell(ctl::InductionDone{RobotId{r}});
    return;
  }
  // Unloaded at packing: the orders are complete.
  const bool forget = options_.forget_packed_orders && options_.scenario_orders;
  if (forget) packed_scratch_.assign(robot.orders.begin(), robot.orders.end());
  book_packed(r);
  station_start_next(k);
  tell(ctl::RobotUnloaded{RobotId{r}});
  // An order the controller did not pack (it refused the unload, which
  // fails the run) is not forgotten: forget() refuses it.
  if (forget)
    for (uint32_t o : packed_scratch_) (void)ctl_.forget(OrderId{o});
}

void World::Impl::drive(uint32_t r, uint32_t to, ctl::Destination leg) {
  RobotRec& robot = robots_[r];
  if (robot.paused) {
    // It stays where it is, in the state it is in, until resumed.
    robot.held_drive = RobotRec::HeldDrive{to, leg};
    return;
  }
  const double metres = site_.distance(robot.site, to);
  // Accelerating away from a pick stop, docking at the next one.
  const bool from_stop = robot.state == RobotState::kDwelling || robot.state == RobotState::kServed;
  const Millis lead_in = from_stop ? s_.robots.departure_time : Millis{0};
  const Millis lead_out = leg == ctl::Destination::kStop ? s_.robots.dock_time : Millis{0};
  set_robot_state(r, RobotState::kDriving);
  robot.drive_to = to;
  robot.leg = leg;
  robot.drive_start = q_.now();
  robot.drive_end = q_.now() + lead_in + travel_time(metres, s_.robots.speed_mps) + lead_out;
  out_.robot_distance_m += metres;
  if (charging()) {
    touch_battery(r);
    const double level = std::max(0.0, robot.battery - metres / 1000.0 * s_.charging.drain_per_km);
    out_.charging->drained += robot.battery - level;
    out_.charging->drained_by_distance += robot.battery - level;
    robot.battery = level;
    note_level(robot.battery);
  }
  // External: the fleet reports the arrival; drive_end is only the estimate.
  if (external_robots()) return;
  if (traffic()) {
    schedule_zoned_drive(r, to, lead_in, lead_out);
    return;
  }
  robot.arrival = q_.schedule(robot.drive_end, kPrioRobotArrive, kRobotArrive, r);
}

Status World::Impl::set_robot_paused(RobotId id, bool paused) {
  if (external_robots())
    return Error{
        fmt::format("robot {}: the fleet's robots are paused through their fleet", id.value)};
  if (id.value >= robots_.size())
    return Error{
        fmt::format("robot {}: the site has robots 0 to {}", id.value, robots_.size() - 1)};
  RobotRec& robot = robots_[id.value];
  if (robot.paused == paused) return {};
  const bool driving = robot.state == RobotState::kDriving;
  if (driving && traffic())
    return Error{fmt::format(
        "robot {} is driving under traffic.model: zones and cannot be paused on the way; "
        "pause it when it stops",
        id.value)};
  const Millis now = q_.now();
  robot.paused = paused;
  if (paused) {
    robot.paused_at = now;
    if (driving) {
      q_.cancel(robot.arrival);
      robot.arrival = kNoEvent;
    }
    log("robot_paused", static_cast<int32_t>(id.value), -1, robot.site);
    return {};
  }
  log("robot_resumed", static_cast<int32_t>(id.value), -1, robot.site);
  if (driving) {
    // The rest of the drive, from where it stopped.
    const Millis held = now - robot.paused_at;
    robot.drive_start += held;
    robot.drive_end += held;
    robot.arrival = q_.schedule(robot.drive_end, kPrioRobotArrive, kRobotArrive, id.value);
  } else if (const auto held = std::exchange(robot.held_drive, std::nullopt)) {
    drive(id.value, held->to, held->leg);
  }
  return {};
}

// Zones are the pick aisles of Warehouse::aisles; a face site is in the zone
// of its aisle number. lanes = max(1, floor(corridor width / lane width)).
void World::Impl::build_zones() {
  const Warehouse& w = site_.warehouse();
  if (w.aisles.empty()) return;  // e.g. an imported map: no zones, no traffic
  std::unordered_map<int, int32_t> by_number;
  TrafficBooks& t = out_.traffic;
  for (const Aisle& aisle : w.aisles) {
    const Rect& c = aisle.corridor;
    ZoneRec z;
    z.along_y = c.height() >= c.width();
    const double width = z.along_y ? c.width() : c.height();
    const double length = z.along_y ? c.height() : c.width();
    const int lanes =
        std::max(1, static_cast<int>(std::floor(width / s_.traffic.lane_width_m + 1e-9)));
    // One lane: a dweller blocks it, so one robot at a time. More: robots
    // dwell in the face lanes, one robot length apart, and pass in the last.
    const int slots =
        std::max(1, static_cast<int>(std::floor(length / s_.traffic.robot_spacing_m + 1e-9)));
    z.capacity = lanes == 1 ? 1 : (lanes - 1) * slots;
    const double cx = (c.min_x + c.max_x) / 2, cy = (c.min_y + c.max_y) / 2;
    z.ends[0] = z.along_y ? Point2{cx, c.min_y} : Point2{c.min_x, cy};
    z.ends[1] = z.along_y ? Point2{cx, c.max_y} : Point2{c.max_x, cy};
    by_number.emplace(aisle.number, static_cast<int32_t>(zones_.size()));
    zones_.push_back(z);
    t.aisle_number.push_back(aisle.number);
    t.aisle_lanes.push_back(lanes);
    t.aisle_capacity.push_back(z.capacity);
  }
  t.aisle_blocked_ms.assign(zones_.size(), 0);
  t.aisle_blocks.assign(zones_.size(), 0);
  t.aisle_entries.assign(zones_.size(), 0);
  t.robot_blocked_ms.assign(robots_.size(), 0);
  zone_of_site_.assign(site_.site_count(), -1);
  for (size_t i = 0; i < site_.site_count(); ++i)
    if (const auto it = by_number.find(site_.place(i).aisle); it != by_number.end())
      zone_of_site_[i] = it->second;
}

void World::Impl::schedule_zoned_drive(uint32_t r, uint32_t to, Millis lead_in, Millis lead_out) {
  RobotRec& robot = robots_[r];
  robot.entered = Millis{-1};
  const int32_t from_zone = robot.zone, to_zone = zone_of_site_[to];
  if (to_zone >= 0 && to_zone == from_zone) {
    // Along its own aisle: it keeps its lane.
    q_.schedule(robot.drive_end, kPrioRobotArrive, kRobotArrive, r);
    return;
  }
  // The route leaves (enters) an aisle by one of its mouths: the pair of
  // mouths that makes the shortest straight-line path is taken as the route's.
  const Point2 a = site_.point(robot.site), b = site_.point(to);
  auto along = [](const ZoneRec& z, Point2 p, Point2 end) {
    return z.along_y ? std::abs(p.y - end.y) : std::abs(p.x - end.x);
  };
  double d_exit = 0, d_in = 0, best = std::numeric_limits<double>::infinity();
  Point2 mouth = b;
  for (int i = 0; i < (from_zone >= 0 ? 2 : 1); ++i) {
    const Point2 ea = from_zone >= 0 ? zones_[static_cast<size_t>(from_zone)].ends[i] : a;
    const double out = from_zone >= 0 ? along(zones_[static_cast<size_t>(from_zone)], a, ea) : 0;
    for (int j = 0; j < (to_zone >= 0 ? 2 : 1); ++j) {
      const Point2 eb = to_zone >= 0 ? zones_[static_cast<size_t>(to_zone)].ends[j] : b;
      const double in = to_zone >= 0 ? along(zones_[static_cast<size_t>(to_zone)], b, eb) : 0;
      const double total = out + std::hypot(eb.x - ea.x, eb.y - ea.y) + in;
      if (total < best - 1e-9) {
        best = total;
        d_exit = out;
        d_in = in;
        mouth = eb;
      }
    }
  }
  // The in-aisle legs are part of the route's length (scaled down if the
  // straight-line estimate exceeds it).
  const double metres = site_.distance(robot.site, to);
  if (d_exit + d_in > metres && d_exit + d_in > 0) {
    const double f = metres / (d_exit + d_in);
    d_exit *= f;
    d_in *= f;
  }
  const Millis now = q_.now();
  Millis exit_at = now;
  if (from_zone >= 0) {
    exit_at = std::min(now + lead_in + travel_time(d_exit, s_.robots.speed_mps), robot.drive_end);
    robot.zone = -1;
    q_.schedule(exit_at, kPrioZoneExit, kZoneExit, static_cast<uint32_t>(from_zone));
  }
  if (to_zone < 0) {
    q_.schedule(robot.drive_end, kPrioRobotArrive, kRobotArrive, r);
    return;
  }
  robot.want_zone = to_zone;
  robot.mouth = mouth;
  robot.in_aisle =
      std::min(travel_time(d_in, s_.robots.speed_mps) + lead_out, robot.drive_end - exit_at);
  robot.mouth_at = robot.drive_end - robot.in_aisle;
  q_.schedule(robot.mouth_at, kPrioZoneMouth, kZoneMouth, r);
}

void World::Impl::on_zone_mouth(uint32_t r) {
  RobotRec& robot = robots_[r];
  ZoneRec& z = zones_[static_cast<size_t>(robot.want_zone)];
  if (z.inside < z.capacity && z.head == z.queue.size()) {
    enter_zone(r);
    return;
  }
  robot.blocked = true;
  z.queue.push_back(r);
  log("traffic_wait", static_cast<int32_t>(r), -1, robot.want_zone);
}

void World::Impl::on_zone_exit(uint32_t zi) {
  ZoneRec& z = zones_[zi];
  --z.inside;
  while (z.inside < z.capacity && z.head < z.queue.size()) {
    const uint32_t r = z.queue[z.head++];
    drop_consumed(z.queue, z.head);
    enter_zone(r);
  }
}

void World::Impl::enter_zone(uint32_t r) {
  RobotRec& robot = robots_[r];
  const auto zi = static_cast<size_t>(robot.want_zone);
  ZoneRec& z = zones_[zi];
  ++z.inside;
  TrafficBooks& t = out_.traffic;
  ++t.aisle_entries[zi];
  robot.zone = robot.want_zone;
  robot.want_zone = -1;
  const Millis now = q_.now();
  if (robot.blocked) {
    // Booked in the horizon's window, as the state times are.
    const int64_t wait = (std::min(now, horizon_) - std::min(robot.mouth_at, horizon_)).count();
    t.robot_blocked_ms[r] += wait;
    t.aisle_blocked_ms[zi] += wait;
    ++t.aisle_blocks[zi];
    ++t.blocks;
    t.max_wait_ms = std::max(t.max_wait_ms, (now - robot.mouth_at).count());
    note_wait_in_window(robot.mouth_at, now);
    robot.blocked = false;
    robot.entered = now;
    robot.drive_end = now + robot.in_aisle;
    log("traffic_enter", static_cast<int32_t>(r), -1, static_cast<int64_t>(zi));
  }
  q_.schedule(robot.drive_end, kPrioRobotArrive, kRobotArrive, r);
}

void World::Impl::on_robot_arrive(uint32_t r) {
  RobotRec& robot = robots_[r];
  robot.site = robot.drive_to;
  if (robot.charge == RobotRec::Charge::kToCharger) {
    // At its charger: the controller still sees the drive to induction.
    robot.charge = RobotRec::Charge::kAtCharger;
    set_robot_state(r, RobotState::kCharging);
    log("charger_arrive", static_cast<int32_t>(r), -1, robot.site);
    charger_start_next(robot.charger);
    return;
  }
  const ctl::RobotArrived arrived{RobotId{r}, SiteId{robot.site}};
  switch (robot.leg) {
    case ctl::Destination::kInduction:  // parked, or queued for induction
      tell(arrived);
      return;
    case ctl::Destination::kPacking:
      tell(arrived);
      station_enqueue(station_at(robot.site, false), r);
      return;
    case ctl::Destination::kStop:
      break;
  }
  if (charging()) {
    touch_battery(r);
    if (robot.battery < s_.charging.critical) {
      // Critical: it leaves service before it dwells (the controller
      // requeues its orders with nothing picked and keeps the others on
      // it), charges, and comes back in service.
      tell(ctl::RobotOutOfService{RobotId{r}});
      send_to_charger(r, ctl::Destination::kStop);
      return;
    }
  }
  set_robot_state(r, RobotState::kDwelling);
  robot.dwell_start = q_.now();
  log("arrive_stop", static_cast<int32_t>(r), -1, robot.site);
  robot.stop = *ctl_.current_stop(RobotId{r});
  tell(arrived);
}

void World::Impl::send_to_charger(uint32_t r, ctl::Destination leg) {
  RobotRec& robot = robots_[r];
  robot.out_to_charge = true;
  robot.charge = RobotRec::Charge::kToCharger;
  robot.charger = choose_charger(robot.site);
  chargers_[robot.charger].queue.push_back(r);
  drive(r, chargers_[robot.charger].site, leg);
  log("to_charger", static_cast<int32_t>(r), -1, chargers_[robot.charger].site);
}

void World::Impl::touch_battery(uint32_t r) {
  RobotRec& robot = robots_[r];
  if (!on_charger(r)) {
    const double level = level_at(robot, q_.now());
    out_.charging->drained += robot.battery - level;
    robot.battery = level;
    note_level(robot.battery);
  }
  robot.battery_since = q_.now();
}

double World::Impl::level_at(const RobotRec& robot, Millis at) const {
  return std::max(0.0, robot.battery - s_.charging.drain_per_hour *
                                           static_cast<double>((at - robot.battery_since).count()) /
                                           3'600'000.0);
}

void World::Impl::arm_battery_check(uint32_t r) {
  RobotRec& robot = robots_[r];
  if (robot.battery_check != kNoEvent) q_.cancel(robot.battery_check);
  robot.battery_check = kNoEvent;
  const double critical = s_.charging.critical;
  const Millis now = q_.now();
  Millis at = now;
  if (level_at(robot, now) >= critical) {
    // The level falls linearly (and stops at 0): none below a critical of 0.
    if (s_.charging.drain_per_hour <= 0 || critical <= 0) return;
    const double ms = (robot.battery - critical) / s_.charging.drain_per_hour * 3'600'000.0 +
                      static_cast<double>(robot.battery_since.count());
    if (ms >= static_cast<double>(horizon_.count())) return;
    // Near the computed instant, the first tick the booked level is below
    // critical (so the check agrees with touch_battery to the last bit).
    at = std::max(now, Millis{static_cast<int64_t>(std::floor(ms))});
    while (level_at(robot, at) >= critical) at += Millis{1};
    while (at > now && level_at(robot, at - Millis{1}) < critical) at -= Millis{1};
    if (at >= horizon_) return;
  }
  robot.battery_check = q_.schedule(at, kPrioBatteryCheck, kBatteryCheck, r);
}

void World::Impl::on_battery_check(uint32_t r) {
  RobotRec& robot = robots_[r];
  robot.battery_check = kNoEvent;
  if (robot.state != RobotState::kIdle || robot.charge != RobotRec::Charge::kNone ||
      robot.out_to_charge)
    return;
  touch_battery(r);
  if (robot.battery >= s_.charging.critical) {
    arm_battery_check(r);
    return;
  }
  // Parked, with no orders: the controller only takes it off its idle list.
  tell(ctl::RobotOutOfService{RobotId{r}});
  send_to_charger(r, ctl::Destination::kInduction);
}

void World::Impl::note_level(double level) {
  if (q_.now() >= horizon_) return;
  ChargingStats& books = *out_.charging;
  books.lowest_level = std::min(books.lowest_level, level);
  if (q_.now() >= s_.warm_up)
    books.lowest_level_in_window = std::min(books.lowest_level_in_window, level);
}

uint32_t World::Impl::choose_charger(uint32_t site) const {
  uint32_t best = 0;
  for (uint32_t k = 1; k < chargers_.size(); ++k) {
    const ChargerRec &a = chargers_[k], &b = chargers_[best];
    const size_t load_a = a.waiting() + (a.occupant >= 0 ? 1 : 0);
    const size_t load_b = b.waiting() + (b.occupant >= 0 ? 1 : 0);
    // Free first; among busy ones the least queued; then the nearer.
    const auto key_a = std::pair(load_a, site_.distance(site, a.site));
    const auto key_b = std::pair(load_b, site_.distance(site, b.site));
    const bool free_a = load_a == 0, free_b = load_b == 0;
    if (free_a != free_b ? free_a : key_a < key_b) best = k;
  }
  return best;
}

void World::Impl::charger_start_next(uint32_t k) {
  ChargerRec& ch = chargers_[k];
  if (ch.occupant >= 0) return;
  // The queue holds robots bound for the charger too; the first one there
  // in queue order charges (a robot still driving keeps its place).
  for (size_t i = ch.head; i < ch.queue.size(); ++i) {
    const uint32_t r = ch.queue[i];
    RobotRec& robot = robots_[r];
    if (robot.charge != RobotRec::Charge::kAtCharger) continue;
    // To the front, the others keeping their order.
    std::rotate(ch.queue.begin() + static_cast<std::ptrdiff_t>(ch.head),
                ch.queue.begin() + static_cast<std::ptrdiff_t>(i),
                ch.queue.begin() + static_cast<std::ptrdiff_t>(i) + 1);
    ++ch.head;
    touch_battery(r);  // the drain while it queued
    out_.charging->queue_ms += (q_.now() - robot.since).count();
    ch.occupant = static_cast<int32_t>(r);
    ++out_.charging->charges;
    const double need = std::max(0.0, s_.charging.leave_at - robot.battery);
    const Millis duration{
        static_cast<int64_t>(std::ceil(need / s_.charging.rate_per_hour * 3'600'000.0 - 1e-9))};
    q_.schedule(q_.now() + duration, kPrioChargeDone, kChargeDone, r);
    log("charge_start", static_cast<int32_t>(r), -1, ch.site);
    return;
  }
}

void World::Impl::on_charge_done(uint32_t r) {
  RobotRec& robot = robots_[r];
  ChargerRec& ch = chargers_[robot.charger];
  robot.battery = std::max(robot.battery, s_.charging.leave_at);
  robot.battery_since = q_.now();
  ch.occupant = -1;
  robot.charge = RobotRec::Charge::kNone;
  log("charge_done", static_cast<int32_t>(r), -1, ch.site);
  drop_consumed(ch.queue, ch.head);
  charger_start_next(robot.charger);
  if (robot.out_to_charge) {
    // Back in service at the charger: the controller sends it on.
    robot.out_to_charge = false;
    set_robot_state(r, RobotState::kIdle);
    tell(ctl::RobotBackInService{RobotId{r}, SiteId{robot.site}});
    return;
  }
  // On to the induction site the controller sent it to.
  drive(r, robot.charge_then, ctl::Destination::kInduction);
}

VisitRecord World::Impl::close_dwell(uint32_t r, bool served) const {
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

PickerRec& World::Impl::picker_rec(uint32_t p) {
  if (p >= pickers_.size()) {
    pickers_.resize(p + 1);
    out_.pickers = static_cast<int>(pickers_.size());
  }
  return pickers_[p];
}

void World::Impl::arrived(uint32_t p) {
  PickerRec& picker = pickers_[p];
  out_.picker_distance_m += picker.total_m;
  picker.site = picker.dest;
  picker.lead_m = picker.total_m = 0;
  estimator_.arrived(PickerId{p});
  const int32_t target = picker.target;
  picker.target = -1;
  // With a robot to serve, picking starts (StartPicking); else it stands here.
  if (target < 0) set_picker_state(p, PickerState::kIdle);
}

void World::Impl::on_picker_arrive(uint32_t p) {
  arrived(p);
  tell(ctl::PickerArrived{PickerId{p}});
  // Stood down with nobody to serve: back to its beat.
  if (pickers_[p].state == PickerState::kIdle) patrol_on(p, /*pause=*/false);
}

void World::Impl::book_packed(uint32_t r) {
  RobotRec& robot = robots_[r];
  for (uint32_t o : robot.orders) {
    order_rec(o).packed = q_.now();
    const size_t bin = bin_of(q_.now());
    if (q_.now() < horizon_) ++out_.series.orders[bin];
    count_wip(-1);
    order_done(o);
  }
  log("unload_done", static_cast<int32_t>(r), -1, robot.site);
  robot.orders.clear();
}

void World::Impl::book_line(uint32_t l, int64_t units, bool is_short) {
  LineRec& line = lines_[l];
  assert(!line.picked && "a unit is picked exactly once");
  line.picked = true;
  ++out_.lines_picked;
  if (is_short) ++out_.lines_short;
  out_.units_picked += units;
  ++order_rec(line.order).lines_picked;
  if (q_.now() < horizon_) {
    const size_t bin = bin_of(q_.now());
    ++out_.series.lines[bin];
    out_.series.units[bin] += units;
  }
}

void World::Impl::on_service_done(uint32_t p) {
  PickerRec& picker = pickers_[p];
  const uint32_t r = static_cast<uint32_t>(picker.target);
  picker.target = -1;
  for (const ServingLine& s : picker.serving) book_line(s.line, lines_[s.line].units, false);
  picker.serving.clear();
  if (q_.now() < horizon_) ++out_.series.visits[bin_of(q_.now())];
  log("service_done", static_cast<int32_t>(r), static_cast<int32_t>(p), robots_[r].stop.site.value);
  set_picker_state(p, PickerState::kIdle);
  estimator_.stop_served(PickerId{p});
  // Staff whose station waits for them go back to it now: they log out with
  // the stop, so the controller sends them to no other robot.
  const int32_t k = picker.station;
  const bool recalled = k >= 0 && picker.duty == PickerRec::Duty::kPicker &&
                        staff_deficit(static_cast<uint32_t>(k)) > 0;
  tell(ctl::StopServed{PickerId{p}, recalled});
  if (recalled) {
    send_to_station(p, /*logged_out=*/true);
    return;
  }
  // Nobody it knows of waits: back to its beat.
  if (pickers_[p].state == PickerState::kIdle) patrol_on(p, /*pause=*/false);
}

// A beat is a block of contiguous aisles (aisle a of A in beat
// (a - 1) * beats / A, as zones are cut): one per picker, at most one per
// aisle, or the pickers' zones under `awareness: zone`. Its route visits the
// look points of its aisles, one per position along the aisle (the faces of
// both sides at one position are one look point), aisle after aisle, the
// direction alternating (serpentine); a picker walks it to the end and back
// (so no leg crosses the site unseen).
void World::Impl::build_beats() {
  int max_aisle = 0;
  for (uint32_t i = 0; i < site_.site_count(); ++i)
    max_aisle = std::max(max_aisle, site_.place(i).aisle);
  if (max_aisle <= 0 || pickers_.empty()) return;
  const bool zoned = s_.pickers.awareness == PickerAwareness::kZone;
  const int beats =
      zoned ? ctl_.zones().zones() : std::min(max_aisle, static_cast<int>(pickers_.size()));
  // Look points by aisle, along the aisle (ties by site).
  std::vector<std::vector<uint32_t>> by_aisle(static_cast<size_t>(max_aisle) + 1);
  for (uint32_t i = 0; i < site_.site_count(); ++i)
    if (site_.place(i).aisle > 0) by_aisle[static_cast<size_t>(site_.place(i).aisle)].push_back(i);
  beats_.assign(static_cast<size_t>(beats), {});
  std::vector<int> aisles_in_beat(static_cast<size_t>(beats), 0);
  for (int a = 1; a <= max_aisle; ++a) {
    std::vector<uint32_t>& sites = by_aisle[static_cast<size_t>(a)];
    if (sites.empty()) continue;
    std::sort(sites.begin(), sites.end(), [&](uint32_t x, uint32_t y) {
      return std::pair(site_.place(x).along, x) < std::pair(site_.place(y).along, y);
    });
    std::vector<uint32_t> looks;
    for (uint32_t site : sites)
      if (looks.empty() || site_.place(site).along - site_.place(looks.back()).along > 1e-6)
        looks.push_back(site);
    const auto b = static_cast<size_t>((a - 1) * beats / max_aisle);
    if (aisles_in_beat[b]++ % 2 == 1) std::reverse(looks.begin(), looks.end());
    beats_[b].insert(beats_[b].end(), looks.begin(), looks.end());
  }
  // Picker p walks beat p mod beats; the k-th of n on a beat starts at
  // (k + 1/2) / n of its route.
  for (uint32_t p = 0; p < pickers_.size(); ++p) {
    PickerRec& picker = pickers_[p];
    const auto b = static_cast<uint32_t>(p % static_cast<uint32_t>(beats));
    const std::vector<uint32_t>& route = beats_[b];
    if (route.size() < 2) continue;
    const uint32_t k = p / static_cast<uint32_t>(beats);
    const uint32_t n =
        (static_cast<uint32_t>(pickers_.size()) - b + static_cast<uint32_t>(beats) - 1) /
        static_cast<uint32_t>(beats);
    picker.beat = static_cast<int32_t>(b);
    picker.patrol_at = static_cast<uint32_t>((2 * static_cast<size_t>(k) + 1) * route.size() /
                                             (2 * static_cast<size_t>(n)));
    picker.patrol_dir = 1;
    if (picker.site != route[picker.patrol_at]) {
      // It starts its shift at its place on the beat (the controller is told).
      picker.site = route[picker.patrol_at];
      estimator_.seen(PickerId{p}, SiteId{picker.site});
      tell(ctl::PickerSeen{PickerId{p}, SiteId{picker.site}});
    }
  }
}

void World::Impl::patrol_on(uint32_t p, bool pause) {
  PickerRec& picker = pickers_[p];
  if (picker.beat < 0 || picker.state != PickerState::kIdle || picker.patrolling) return;
  const std::vector<uint32_t>& route = beats_[static_cast<size_t>(picker.beat)];
  uint32_t next = picker.patrol_at;
  if (route[next] == picker.site) {
    // At its look point: on along the route, turning at either end.
    const int64_t ahead = static_cast<int64_t>(next) + picker.patrol_dir;
    if (ahead < 0 || ahead >= static_cast<int64_t>(route.size()))
      picker.patrol_dir = -picker.patrol_dir;
    next = static_cast<uint32_t>(static_cast<int64_t>(next) + picker.patrol_dir);
  } else {
    // Off its route (it served a robot): to the nearest look point (ties:
    // earlier on the route), then on in the direction it was going.
    double best = std::numeric_limits<double>::infinity();
    for (uint32_t i = 0; i < route.size(); ++i) {
      const double d = site_.distance(picker.site, route[i]);
      if (d < best) {
        best = d;
        next = i;
      }
    }
  }
  const Millis now = q_.now();
  picker.patrolling = true;
  picker.patrol_at = next;
  picker.dest = route[next];
  picker.lead_m = 0;
  picker.total_m = site_.distance(picker.site, picker.dest);
  picker.walk_start = now + (pause ? s_.pickers.patrol_pause : Millis{0});
  picker.walk_end = picker.walk_start + travel_time(picker.total_m, s_.pickers.speed_mps);
  picker.arrival = q_.schedule(picker.walk_end, kPrioPatrol, kPatrolStep, p);
}

void World::Impl::on_patrol_step(uint32_t p) {
  PickerRec& picker = pickers_[p];
  out_.picker_distance_m += picker.total_m;
  picker.patrolling = false;
  picker.site = picker.dest;
  picker.lead_m = picker.total_m = 0;
  log("patrol_look", -1, static_cast<int32_t>(p), picker.site);
  // It looks around: the controller directs it to a robot it now sees.
  estimator_.seen(PickerId{p}, SiteId{picker.site});
  tell(ctl::PickerSeen{PickerId{p}, SiteId{picker.site}});
  patrol_on(p, /*pause=*/true);
}

void World::Impl::note_wait_in_window(Millis from, Millis to) {
  if (to < s_.warm_up) return;
  TrafficBooks& t = out_.traffic;
  t.max_wait_ms_in_window =
      std::max(t.max_wait_ms_in_window, (to - std::max(from, s_.warm_up)).count());
}

void World::Impl::take_warm_up_snapshot() {
  if (warm_up_taken_) return;
  warm_up_taken_ = true;  // with no warm-up too: the snapshot stays zero
  if (s_.warm_up <= Millis{0}) return;
  // Every event before warm_up is handled and none after: the state each
  // robot and picker is in lasts until warm_up at least.
  const Millis at = std::min(s_.warm_up, horizon_);
  CounterSnapshot& snap = out_.at_warm_up;
  snap.lines_picked = out_.lines_picked;
  snap.units_picked = out_.units_picked;
  snap.picker_distance_m = out_.picker_distance_m;
  snap.robot_distance_m = out_.robot_distance_m;
  snap.order_wip_area = out_.order_wip_area + static_cast<double>(orders_in_system_) *
                                                  static_cast<double>((at - wip_since_).count());
  snap.robot_state_ms = out_.robot_state_ms;
  snap.picker_state_ms = out_.picker_state_ms;
  for (const RobotRec& robot : robots_)
    if (robot.since < at)
      snap.robot_state_ms[static_cast<size_t>(robot.state)] += (at - robot.since).count();
  for (const PickerRec& picker : pickers_)
    if (picker.on_shift && picker.since < at)
      snap.picker_state_ms[static_cast<size_t>(picker.state)] += (at - picker.since).count();
  snap.stations = out_.stations;
  snap.traffic = out_.traffic;
  // A robot still waiting at a mouth has waited (at - mouth_at) before
  // the window, booked when it enters.
  for (size_t r = 0; r < robots_.size() && snap.traffic.on(); ++r) {
    const RobotRec& robot = robots_[r];
    if (!robot.blocked || robot.mouth_at >= at) continue;
    const int64_t before = (at - robot.mouth_at).count();
    snap.traffic.robot_blocked_ms[r] += before;
    snap.traffic.aisle_blocked_ms[static_cast<size_t>(robot.want_zone)] += before;
  }
  snap.staff = out_.staff;
  for (const PickerRec& picker : pickers_) {
    if (!picker.on_shift || picker.staff_book < 0) continue;
    StaffStats& books = snap.staff[static_cast<size_t>(picker.staff_book)];
    if (picker.since < at)
      books.state_ms[static_cast<size_t>(picker.state)] += (at - picker.since).count();
    if (picker.duty == PickerRec::Duty::kToStation && picker.walk_start < at)
      books.to_station_ms += (at - picker.walk_start).count();
  }
  if (charging()) {
    snap.charging = out_.charging;
    // The window's lowest level starts from every robot's level at its
    // start (one on a charger: what it has gained so far).
    ChargingStats& books = *out_.charging;
    for (uint32_t r = 0; r < robots_.size(); ++r) {
      const RobotRec& robot = robots_[r];
      if (robot.battery_since > at) continue;
      double level = level_at(robot, at);
      // The drain before warm_up that its next booking will count.
      if (!on_charger(r)) snap.charging->drained += robot.battery - level;
      if (on_charger(r))
        level =
            std::min(std::max(robot.battery, s_.charging.leave_at),
                     robot.battery + s_.charging.rate_per_hour *
                                         static_cast<double>((at - robot.battery_since).count()) /
                                         3'600'000.0);
      books.lowest_level_in_window = std::min(books.lowest_level_in_window, level);
    }
  }
}

void World::Impl::book_external_service(uint32_t p) {
  PickerRec& picker = pickers_[p];
  if (picker.state != PickerState::kPicking) return;
  for (ServingLine& s : picker.serving) {
    if (s.booked) continue;
    const auto line = ctl_.line(s.id);
    if (!line || (line->state != ctl::LineState::kPicked && line->state != ctl::LineState::kShort &&
                  line->state != ctl::LineState::kPacked))
      continue;
    s.booked = true;
    book_line(s.line, line->picked_quantity, line->state == ctl::LineState::kShort);
  }
  const auto view = ctl_.picker(PickerId{p});
  const bool still_there = view && view->state == ctl::PickerState::kPicking && view->robot &&
                           static_cast<int32_t>(view->robot->value) == picker.target;
  if (still_there) return;
  // The stop is done: the visit's service ends now.
  const uint32_t r = static_cast<uint32_t>(picker.target);
  if (streaming()) {
    if (visit_buffer_.holds(picker.visit)) {
      visit_buffer_.at(picker.visit).service_end = q_.now();
      visit_buffer_.finish(picker.visit);
    }
  } else if (picker.visit < out_.visits.size()) {
    out_.visits[picker.visit].service_end = q_.now();
  }
  picker.visit = SIZE_MAX;
  picker.target = -1;
  picker.serving.clear();
  if (q_.now() < horizon_) ++out_.series.visits[bin_of(q_.now())];
  log("service_done", static_cast<int32_t>(r), static_cast<int32_t>(p), robots_[r].stop.site.value);
  set_picker_state(p, PickerState::kIdle);
  estimator_.stop_served(PickerId{p});
}

// ----------------------------------------------------------------- the run ----

Status World::Impl::assign_staff() {
  if (s_.induction.staff == 0 && s_.packing.staff == 0) return {};
  if (external() || external_robots())
    return Error{
        "scenario: induction.staff, packing.staff: staffed stations need simulated pickers and "
        "robots (the world walks the staff and serves the stations): expected 0 here"};
  const size_t inductions = inductions_, packings = stations_.size() - inductions_;
  const size_t needed = static_cast<size_t>(s_.induction.staff) * inductions +
                        static_cast<size_t>(s_.packing.staff) * packings;
  if (needed > pickers_.size())
    return Error{fmt::format(
        "scenario: induction.staff, packing.staff: {} per induction station x {} + {} per packing "
        "station x {} = {} staff are drawn from pickers.count ({}): expected at most that many",
        s_.induction.staff, inductions, s_.packing.staff, packings, needed, pickers_.size())};
  uint32_t next = 0;
  for (uint32_t k = 0; k < stations_.size(); ++k) {
    StationRec& st = stations_[k];
    const int staff = st.induction ? s_.induction.staff : s_.packing.staff;
    if (staff == 0) continue;
    // One books entry per kind, in the order induction, packing.
    size_t book = 0;
    while (book < out_.staff.size() && out_.staff[book].induction != st.induction) ++book;
    if (book == out_.staff.size()) {
      StaffStats& books = out_.staff.emplace_back();
      books.induction = st.induction;
      books.state_ms.assign(kPickerStates, 0);
    }
    for (int i = 0; i < staff; ++i, ++next) {
      st.staff.push_back(next);
      pickers_[next].station = static_cast<int32_t>(k);
      pickers_[next].staff_book = static_cast<int32_t>(book);
      ++out_.staff[book].staff;
    }
  }
  return {};
}

Status World::Impl::init() {
  if (auto st = ctl::validate(controller_config(s_)); !st)
    return Error{"scenario: " + st.error().message};
  if (options_.horizon && *options_.horizon < Millis{0})
    return Error{"world: horizon: expected >= 0 ms"};
  if (streaming() && (!options_.scenario_orders || external_robots()))
    return Error{
        "world: streaming records needs the scenario's orders and simulated robots (a live "
        "site keeps its records)"};
  if (options_.scenario_orders)
    if (auto st = load_orders(); !st) return st.error();
  out_.horizon = horizon_;
  out_.warm_up = s_.warm_up;
  out_.robots = s_.robots.count;
  out_.pickers = s_.pickers.count;
  const int64_t interval = s_.output.time_series_interval.count();
  const Millis sized = std::min(horizon_, s_.shift);
  const size_t bins = static_cast<size_t>((sized.count() + interval - 1) / interval);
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

  // Station j of a kind draws from stream 2j (induction) or 2j + 1
  // (packing): the first two are the streams of the one-station layout.
  const auto& induction_sites = site_.induction_sites();
  const auto& packing_sites = site_.packing_sites();
  inductions_ = induction_sites.size();
  for (size_t j = 0; j < induction_sites.size(); ++j) {
    StationRec& st = stations_.emplace_back();
    st.induction = true;
    st.site = static_cast<uint32_t>(induction_sites[j]);
    st.lanes = s_.induction.lanes;
    st.rng = Rng(seed_, StreamKind::kStation, 2 * j);
    out_.stations.push_back(
        StationStats{site_.induction_names()[j], true, site_.fiducial(st.site).value});
  }
  for (size_t j = 0; j < packing_sites.size(); ++j) {
    StationRec& st = stations_.emplace_back();
    st.induction = false;
    st.site = static_cast<uint32_t>(packing_sites[j]);
    st.lanes = s_.packing.lanes;
    st.rng = Rng(seed_, StreamKind::kStation, 2 * j + 1);
    out_.stations.push_back(
        StationStats{site_.packing_names()[j], false, site_.fiducial(st.site).value});
  }

  // Robots start parked at induction: simulated ones dealt round the
  // induction stations, a real fleet's at the first (where live/ and
  // master/ place them).
  if (charging()) {
    if (s_.charging.leave_at <= s_.charging.threshold)
      return Error{"scenario: charging.leave_at: expected more than charging.threshold"};
    if (s_.charging.critical > s_.charging.threshold)
      return Error{"scenario: charging.critical: expected at most charging.threshold"};
    const Warehouse& w = site_.warehouse();
    for (const Station* st : w.stations_of(StationKind::kCharging))
      if (const auto site = w.fiducials.index_of(st->fiducial))
        chargers_.push_back(ChargerRec{static_cast<uint32_t>(*site), -1, {}, 0});
    if (chargers_.empty())
      return Error{"scenario: charging.enabled: the layout has no charging stations"};
    out_.charging = ChargingStats{};
    out_.charging->chargers = static_cast<int>(chargers_.size());
    out_.charging->rate_per_hour = s_.charging.rate_per_hour;
    out_.charging->drain_per_hour = s_.charging.drain_per_hour;
  }
  robots_.resize(static_cast<size_t>(s_.robots.count));
  if (s_.traffic.model == TrafficModel::kZones && !external_robots()) build_zones();
  if (charging()) {
    const double spread =
        s_.robots.count > 1 ? s_.charging.initial_spread / static_cast<double>(s_.robots.count - 1)
                            : 0.0;
    for (uint32_t r = 0; r < robots_.size(); ++r) {
      robots_[r].battery = std::max(0.0, s_.charging.initial - spread * r);
      note_level(robots_[r].battery);
    }
  }
  const size_t homes = external_robots() ? 1 : induction_sites.size();
  for (uint32_t r = 0; r < robots_.size(); ++r) {
    robots_[r].rng = Rng(seed_, StreamKind::kRobot, r);
    robots_[r].site = static_cast<uint32_t>(induction_sites[r % homes]);
    if (homes > 1) {
      tell(ctl::RobotIdle{RobotId{r}, SiteId{robots_[r].site}});
    } else {
      tell(ctl::RobotIdle{RobotId{r}});
    }
    if (charging() && robots_[r].state == RobotState::kIdle) arm_battery_check(r);
  }
  pickers_.resize(static_cast<size_t>(s_.pickers.count));
  for (uint32_t p = 0; p < pickers_.size(); ++p)
    pickers_[p].rng = Rng(seed_, StreamKind::kPicker, p);
  if (Status st = assign_staff(); !st) return st;
  if (!external()) {
    // Pickers start spread over the pick faces (every k-th site in aisle
    // order), inside their own zone when there are zones.
    const ctl::ZoneMap& zone_map = ctl_.zones();
    const int zones = zone_map.zones();
    std::vector<uint32_t> face_sites;
    for (uint32_t i = 0; i < site_.site_count(); ++i)
      if (site_.place(i).aisle > 0) face_sites.push_back(i);
    for (uint32_t p = 0; p < pickers_.size(); ++p) {
      PickerRec& picker = pickers_[p];
      picker.on_shift = true;
      const ZoneId zone{p % static_cast<uint32_t>(zones)};
      if (picker.station >= 0) {
        // Staff start their shift at their station (picking until it needs them).
        picker.site = stations_[static_cast<size_t>(picker.station)].site;
      } else if (face_sites.empty()) {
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
      estimator_.logged_in(PickerId{p}, SiteId{picker.site});
      tell(ctl::PickerLoggedIn{PickerId{p}, zone, SiteId{picker.site}});
    }
    if (pickers_patrol(s_.pickers)) {
      build_beats();
      for (uint32_t p = 0; p < pickers_.size(); ++p)
        if (pickers_[p].state == PickerState::kIdle) patrol_on(p, /*pause=*/false);
    }
  }

  if (options_.scenario_orders && s_.orders.saturation) {
    // The whole pool is the WMS's backlog: the controller takes orders from
    // it as it assigns them.
    taken_.assign(orders_.size(), false);
    tell(ctl::BacklogReceived{std::move(orders_)});
  } else if (next_generated_) {
    q_.schedule(next_generated_->release, kPrioOrderRelease, kOrderRelease, 0);
  } else if (!orders_.empty()) {
    q_.schedule(orders_[0].release, kPrioOrderRelease, kOrderRelease, 0);
  }
  progress_step_ = std::max<int64_t>(1, s_.shift.count() / 200);
  next_progress_ = progress_step_;
  if (!failure_.ok())
    return Error{"simulator: the controller refused an event: " + failure_.error().message};
  return {};
}

void World::Impl::handle(const Event& event) {
  switch (event.kind) {
    case kOrderRelease: {
      if (generator_) {
        release_generated();
        break;
      }
      // Releases are chained one at a time, in release order.
      const auto o = static_cast<uint32_t>(next_release_++);
      if (next_release_ < orders_.size())
        q_.schedule(orders_[next_release_].release, kPrioOrderRelease, kOrderRelease, 0);
      release(o);
      break;
    }
    case kRobotArrive:
      on_robot_arrive(event.target);
      break;
    case kStationDone:
      on_station_done(event.target);
      break;
    case kDwellTimeout:
      tell(ctl::TimerFired{ctl::TimerKey{ctl::TimerKind::kDwellCheck, RobotId{event.target}}});
      break;
    case kVisibilityFallback:
      tell(ctl::TimerFired{
          ctl::TimerKey{ctl::TimerKind::kVisibilityFallback, RobotId{event.target}}});
      break;
    case kPickerArrive:
      on_picker_arrive(event.target);
      break;
    case kServiceDone:
      on_service_done(event.target);
      break;
    case kPatrolStep:
      on_patrol_step(event.target);
      break;
    case kZoneExit:
      on_zone_exit(event.target);
      break;
    case kZoneMouth:
      on_zone_mouth(event.target);
      break;
    case kChargeDone:
      on_charge_done(event.target);
      break;
    case kStaffArrive:
      on_staff_arrive(event.target);
      break;
    case kBatteryCheck:
      on_battery_check(event.target);
      break;
  }
}

Status World::Impl::advance_to(Millis t) {
  if (finished_) return Error{"world: advance_to after finish"};
  if (t < q_.now())
    return Error{fmt::format("world: advance_to({} ms): expected a time >= now ({} ms)", t.count(),
                             q_.now().count())};
  while (failure_.ok()) {
    const auto next = q_.next_time();
    if (!next || *next > t || *next >= horizon_) break;
    if (!warm_up_taken_ && *next >= s_.warm_up) take_warm_up_snapshot();
    const auto event = q_.pop();
    handle(*event);
    if (progress_ && event->at.count() >= next_progress_) {
      progress_(static_cast<double>(event->at.count()) / static_cast<double>(s_.shift.count()));
      next_progress_ = event->at.count() + progress_step_;
    }
  }
  if (!failure_.ok())
    return Error{"simulator: the controller refused an event: " + failure_.error().message};
  if (t >= s_.warm_up) take_warm_up_snapshot();
  q_.advance(t);
  return {};
}

template <ctl::EventType E>
Status World::Impl::submit_typed(const E& e) {
  using ctl::PickerLoggedIn, ctl::PickerLoggedOut, ctl::PickerSeen, ctl::PickerArrived,
      ctl::LineConfirmed, ctl::LineShort, ctl::StopServed;
  if constexpr (std::is_same_v<E, ctl::OrderReceived>) {
    if (options_.scenario_orders)
      return Error{"world: order_received: this world runs the scenario's orders"};
    return deliver(e, [&] {
      const uint32_t o = book_order(e.order, q_.now());
      submitted_[e.order.id.value] = o;
      index_due(o);
      count_wip(+1);
      log("order_release", -1, -1, -1);
    });
  } else if constexpr (std::is_same_v<E, ctl::OrderCancelled>) {
    // A streaming world may have passed the record on already.
    if (streaming()) return Error{"world: a world streaming its records takes no order changes"};
    return deliver(e, [&] {
      if (const auto o = book_of(e.order)) {
        OrderRecord& rec = out_.orders[*o];
        rec.cancelled = true;
        forget_due(*o);
        // What was picked (an order a robot out of service held) stays
        // ordered and picked; only the rest is no longer asked for.
        for (uint32_t l = first_line_[*o]; l < first_line_[*o] + static_cast<uint32_t>(rec.lines);
             ++l) {
          if (lines_[l].picked) continue;
          --out_.lines_total;
          out_.units_total -= lines_[l].units;
        }
        // It leaves its robot, which will not pack it.
        if (rec.robot >= 0) {
          std::vector<uint32_t>& aboard = robots_[static_cast<uint32_t>(rec.robot)].orders;
          aboard.erase(std::remove(aboard.begin(), aboard.end(), *o), aboard.end());
        }
        if (!options_.scenario_orders || !s_.orders.saturation || taken_[*o]) count_wip(-1);
      }
    });
  } else if constexpr (std::is_same_v<E, ctl::OrderChanged>) {
    if (streaming()) return Error{"world: a world streaming its records takes no order changes"};
    return deliver(e, [&] {
      if (const auto o = book_of(e.order); o && e.due) {
        forget_due(*o);
        out_.orders[*o].due = *e.due;
        index_due(*o);
      }
    });
  } else if constexpr (std::is_same_v<E, ctl::CancelledUnitsAboard>) {
    // Units of orders cancelled before a restart: not in these books, which
    // began with it; the robot's trip to packing is booked as it drives.
    return deliver(e, [] {});
  } else if constexpr (std::is_same_v<E, PickerLoggedIn> || std::is_same_v<E, PickerLoggedOut> ||
                       std::is_same_v<E, PickerSeen> || std::is_same_v<E, PickerArrived> ||
                       std::is_same_v<E, LineConfirmed> || std::is_same_v<E, LineShort> ||
                       std::is_same_v<E, StopServed> || std::is_same_v<E, ctl::PickerZoneChanged>) {
    if (!external())
      return Error{
          "world: picker events come from the simulated pickers on this site (start it "
          "with external pickers)"};
    const uint32_t p = e.picker.value;
    if (p > EventQueue::kMaxTarget)
      return Error{
          fmt::format("world: picker {}: expected an id <= {}", p, EventQueue::kMaxTarget)};
    if constexpr (std::is_same_v<E, PickerLoggedIn>) {
      return deliver(e, [&] {
        PickerRec& picker = picker_rec(p);
        picker.state = PickerState::kIdle;
        picker.site = e.site ? e.site->value : static_cast<uint32_t>(site_.induction_site());
        picker.target = -1;
        picker.since = q_.now();
        picker.on_shift = true;
        estimator_.logged_in(e.picker, e.site);
      });
    } else if constexpr (std::is_same_v<E, PickerLoggedOut>) {
      return deliver(e, [&] {
        PickerRec& picker = picker_rec(p);
        set_picker_state(p, PickerState::kIdle);
        picker.on_shift = false;
        picker.target = -1;
      });
    } else if constexpr (std::is_same_v<E, PickerSeen>) {
      return deliver(e, [&] {
        picker_rec(p).site = e.site.value;
        estimator_.seen(e.picker, e.site);
      });
    } else if constexpr (std::is_same_v<E, PickerArrived>) {
      return deliver(e, [&] {
        if (picker_rec(p).state == PickerState::kWalking) arrived(p);
      });
    } else if constexpr (std::is_same_v<E, ctl::PickerZoneChanged>) {
      return deliver(e, [] {});  // the zone is the controller's alone
    } else {
      return deliver(e, [&] { book_external_service(p); });
    }
  } else if constexpr (std::is_same_v<E, ctl::RobotAtInduction> ||
                       std::is_same_v<E, ctl::InductionDone> ||
                       std::is_same_v<E, ctl::RobotArrived> ||
                       std::is_same_v<E, ctl::RobotUnloaded> || std::is_same_v<E, ctl::RobotLeft> ||
                       std::is_same_v<E, ctl::RobotOutOfService> ||
                       std::is_same_v<E, ctl::RobotBackInService>) {
    if (!external_robots())
      return Error{
          "world: robot reports come from the simulated robots on this site (start it with "
          "an external fleet)"};
    if (e.robot.value >= robots_.size())
      return Error{fmt::format("world: robot {}: the site has robots 0 to {}", e.robot.value,
                               robots_.size() - 1)};
    return deliver(e, [&] { book_robot_report(e); });
  } else {
    return Error{"world: this event comes from the simulated robots, not from outside"};
  }
}

template <ctl::EventType E>
void World::Impl::book_robot_report(const E& e) {
  // What the simulated robots book as they act (on_robot_arrive,
  // on_station_done), booked from the report; the commands that follow
  // (applied after this) book the rest.
  const uint32_t r = e.robot.value;
  RobotRec& robot = robots_[r];
  if constexpr (std::is_same_v<E, ctl::RobotArrived>) {
    robot.site = robot.drive_to;
    switch (robot.leg) {
      case ctl::Destination::kInduction:  // Park or QueueForInduction follows
        return;
      case ctl::Destination::kPacking:
        set_robot_state(r, RobotState::kStation);
        robot.station = station_at(robot.site, false);
        log("unload_start", static_cast<int32_t>(r), -1, robot.site);
        return;
      case ctl::Destination::kStop:
        break;
    }
    set_robot_state(r, RobotState::kDwelling);
    robot.dwell_start = q_.now();
    log("arrive_stop", static_cast<int32_t>(r), -1, robot.site);
    robot.stop = *ctl_.current_stop(e.robot);
  } else if constexpr (std::is_same_v<E, ctl::RobotUnloaded>) {
    book_packed(r);
  } else if constexpr (std::is_same_v<E, ctl::RobotLeft>) {
    book_skip(r, std::nullopt);
  } else if constexpr (std::is_same_v<E, ctl::RobotBackInService>) {
    if (e.site) robot.site = e.site->value;
    // In service with no work until a command says otherwise.
    set_robot_state(r, RobotState::kIdle);
  }
}

Status World::Impl::submit(const ctl::Event& event) {
  if (finished_) return Error{"world: submit after finish"};
  if (!failure_.ok())
    return Error{"simulator: the controller refused an event: " + failure_.error().message};
  return std::visit([this](const auto& e) { return submit_typed(e); }, event);
}

Result<SimResult> World::Impl::finish() {
  if (finished_) return Error{"world: finish called twice"};
  if (!failure_.ok())
    return Error{"simulator: the controller refused an event: " + failure_.error().message};
  finished_ = true;
  // Close the books at the horizon, or now if that is earlier.
  const Millis end = std::min(q_.now(), horizon_);
  if (end >= s_.warm_up) take_warm_up_snapshot();
  TimeSeries& ts = out_.series;
  const int64_t interval = ts.interval.count();
  const auto bins = static_cast<size_t>((end.count() + interval - 1) / interval);
  for (auto* v : {&ts.units, &ts.lines, &ts.orders, &ts.visits, &ts.skips}) v->resize(bins, 0);
  for (auto& row : ts.robot_state_ms) row.resize(bins, 0);
  for (auto& row : ts.picker_state_ms) row.resize(bins, 0);
  const Millis saved = horizon_;
  horizon_ = end;
  // Under saturation the pool is the WMS's backlog, and an order is
  // released only when a robot takes it: none waits released.
  out_.orders_waiting_at_end =
      options_.scenario_orders && s_.orders.saturation
          ? 0
          : static_cast<int64_t>(ctl_.queued_orders() + ctl_.backlog_orders());
  out_.fleet_order_capacity =
      static_cast<int64_t>(robots_.size()) * s_.order_server.totes_per_robot;
  out_.saturation = s_.orders.saturation;
  for (uint32_t r = 0; r < robots_.size(); ++r) {
    add_segment(ts.robot_state_ms, out_.robot_state_ms, static_cast<int>(robots_[r].state),
                robots_[r].since, end);
    if (robots_[r].state == RobotState::kDwelling) ++out_.visits_open_at_end;
    if (robots_[r].blocked && robots_[r].mouth_at < end) {
      // Still waiting at a mouth: its wait so far.
      const int64_t wait = (end - robots_[r].mouth_at).count();
      out_.traffic.robot_blocked_ms[r] += wait;
      out_.traffic.aisle_blocked_ms[static_cast<size_t>(robots_[r].want_zone)] += wait;
      out_.traffic.max_wait_ms = std::max(out_.traffic.max_wait_ms, wait);
      note_wait_in_window(robots_[r].mouth_at, end);
    }
  }
  for (size_t k = 0; k < stations_.size(); ++k) {
    const StationRec& st = stations_[k];
    for (size_t i = st.head; i < st.queue.size(); ++i) {
      ++out_.stations[k].queued_at_end;
      out_.stations[k].queued_at_end_wait_ms += (end - robots_[st.queue[i]].since).count();
    }
  }
  if (charging())
    for (const ChargerRec& ch : chargers_)
      for (size_t i = ch.head; i < ch.queue.size(); ++i) {
        const RobotRec& robot = robots_[ch.queue[i]];
        if (robot.charge != RobotRec::Charge::kAtCharger) continue;  // still driving there
        ++out_.charging->queued_at_end;
        out_.charging->queued_at_end_wait_ms += (end - robot.since).count();
      }
  for (uint32_t p = 0; p < pickers_.size(); ++p) {
    const PickerRec& picker = pickers_[p];
    if (!picker.on_shift) continue;
    add_segment(ts.picker_state_ms, out_.picker_state_ms, static_cast<int>(picker.state),
                picker.since, end);
    if (picker.staff_book < 0) continue;
    add_staff_time(p, picker.state, picker.since, end);
    if (picker.duty == PickerRec::Duty::kToStation && picker.walk_start < end)
      out_.staff[static_cast<size_t>(picker.staff_book)].to_station_ms +=
          (end - picker.walk_start).count();
  }
  if (charging()) {
    // The drain since each robot's last booking, to the end: so the lowest
    // level is the lowest reached (levels only fall between charges).
    for (uint32_t r = 0; r < robots_.size(); ++r) {
      const RobotRec& robot = robots_[r];
      if (!on_charger(r) && robot.battery_since <= end) {
        const double level = level_at(robot, end);
        out_.charging->drained += robot.battery - level;
        out_.charging->lowest_level = std::min(out_.charging->lowest_level, level);
        if (end >= s_.warm_up)
          out_.charging->lowest_level_in_window =
              std::min(out_.charging->lowest_level_in_window, level);
      }
    }
  }
  horizon_ = saved;
  out_.horizon = end;
  out_.pickers = static_cast<int>(pickers_.size());
  out_.order_wip_area +=
      static_cast<double>(orders_in_system_) * static_cast<double>((end - wip_since_).count());
  if (streaming()) {
    // The records still open go as they stand (orders not packed, visits of
    // external pickers still picking), in file order.
    visit_buffer_.flush();
    order_buffer_.flush();
    if (s_.orders.saturation) {
      out_.lines_total = streamed_lines_;
      out_.units_total = streamed_units_;
    }
    out_.records_buffered_peak = visit_buffer_.peak_buffered() + order_buffer_.peak_buffered();
    out_.stats = std::move(stats_);
  } else if (options_.scenario_orders && s_.orders.saturation) {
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
  // The event count includes the first event at or after the end, which the
  // run looked at to know it was over (as simulate() always counted it).
  out_.events = q_.events_processed() + (q_.next_time() ? 1 : 0);
  out_.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start_).count();
  if (progress_) progress_(1.0);
  return std::move(out_);
}

// ------------------------------------------------------------------ World ----

World::World(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
World::~World() = default;

Result<std::unique_ptr<World>> World::create(const Scenario& scenario, const SiteModel& site,
                                             WorldOptions options, ProgressFn progress) {
  auto impl = std::make_unique<Impl>(scenario, site, options, std::move(progress));
  if (Status st = impl->init(); !st) return st.error();
  return std::unique_ptr<World>(new World(std::move(impl)));
}

Millis World::now() const { return impl_->q_.now(); }
Millis World::horizon() const { return impl_->horizon_; }
int64_t World::open_orders_past_due(Millis at) const { return impl_->open_orders_past_due(at); }
std::optional<Millis> World::next_event_time() const { return impl_->next_event_time(); }
Status World::advance_to(Millis t) { return impl_->advance_to(t); }
Status World::submit(const controller::Event& event) { return impl_->submit(event); }
const controller::Controller& World::controller() const { return impl_->ctl_; }
Status World::forget_order(OrderId order) { return impl_->ctl_.forget(order); }
Status World::pass_over_order(OrderId order) { return impl_->ctl_.pass_over(order); }
Status World::set_dwell_policy(const DwellPolicyDef& policy) {
  return impl_->ctl_.set_policy(policy);
}
void World::set_observer(Observer observer) { impl_->observer_ = std::move(observer); }
void World::set_robot_sink(RobotSink sink) { impl_->robot_sink_ = std::move(sink); }
void World::set_robot_locator(RobotLocator locator) { impl_->robot_locator_ = std::move(locator); }
const SimResult& World::books() const { return impl_->out_; }
const std::vector<uint32_t>& World::decision_nanos() const { return impl_->decision_nanos_; }
Result<SimResult> World::finish() { return impl_->finish(); }

Status World::set_robot_paused(RobotId robot, bool paused) {
  return impl_->set_robot_paused(robot, paused);
}
bool World::robot_paused(RobotId robot) const { return impl_->robot_paused(robot); }
std::optional<World::StationDuty> World::picker_station_duty(PickerId picker) const {
  return impl_->picker_station_duty(picker);
}
bool World::robot_charging(RobotId robot) const { return impl_->robot_charging(robot); }
Point2 World::robot_position(RobotId robot, Millis now) const {
  return impl_->robot_position(robot, now);
}
Point2 World::picker_position(PickerId picker, Millis now) const {
  return impl_->picker_position(picker, now);
}
double World::picker_distance_to(PickerId picker, SiteId site, Millis now) const {
  return impl_->picker_distance_to(picker, site, now);
}
Millis World::picker_time_to_arrival(PickerId picker, Millis now) const {
  return impl_->picker_time_to_arrival(picker, now);
}
Millis World::picker_service_remaining(PickerId picker, Millis now) const {
  return impl_->picker_service_remaining(picker, now);
}
double World::order_rate_per_hour(Millis now) const { return impl_->order_rate_per_hour(now); }

}  // namespace fleetpick::sim
