// The controller of a collaborative picking site (WO2020/160219A1): every
// decision, and nothing else. The simulator (sim/) and the live server
// (server/) run this same code, so that a policy tuned in the twin is the one
// that runs live.
//
// It decides:
//   - order intake and the queue: by priority (higher first), then by the
//     time received, then by id; cancellation while queued; a backlog it
//     pulls from (BacklogReceived);
//   - order sets at induction: the first totes_per_robot orders of the queue,
//     given to a robot when an induction lane takes it; parked robots are
//     called to the induction queue while the queue holds more than the
//     robots already called will take;
//   - stops and their sequence: the lines of an order set at one site form
//     one stop (served in one visit), sequenced by config.sequencing from
//     induction to packing;
//   - dwell timing: when to ask the dwell policy (first_check), asking again
//     after a KeepWaiting, the visibility fallback; applying a SkipTo (the
//     robot leaves, the stops are resequenced, a picker walking to it is
//     redirected);
//   - picker dispatch: a robot arriving at a stop gets the nearest eligible
//     idle picker; a picker becoming free goes to the nearest (or the
//     longest-waiting) eligible waiting robot, of robots equally near the
//     one that has waited longest. Eligible: config.awareness.
//   - robots out of service (RobotOutOfService): their orders with no unit
//     picked go back to the queue; those with a unit picked stay on the
//     robot (the goods are in its totes) until RobotBackInService, when it
//     serves their open lines from where it stands. An order such a robot
//     holds may be cancelled meanwhile (OrderCancelled).
//
// It reads no clock and does no I/O. Time comes only from the `now` each
// event is handled at (which must not go back); where robots and pickers are
// comes from a WorldView; distances from the shared SiteModel. Randomness:
// none. Ties break by id. Hence the same events at the same times with the
// same WorldView answers give the same commands, on any machine.
//
// Protocol: protocol.h. Queries: views.h. Errors: handle() refuses an event
// that does not fit the state (an unknown id, a robot that is not where the
// event assumes, an order no longer queued) with an Error naming the entity,
// its state and what was expected, and then has changed nothing and emitted
// nothing.
//
// Thread safety: none; one thread handles events and asks queries (the live
// server serialises them). Cost: an event costs O(pickers + robots) at most
// (a dwell decision looks at every robot and picker; a dispatch at every
// idle picker or waiting robot), plus the sequencing of one order set.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <set>
#include <tuple>
#include <vector>

#include "fleetpick/controller/config.h"
#include "fleetpick/controller/protocol.h"
#include "fleetpick/controller/views.h"
#include "fleetpick/controller/world_view.h"
#include "fleetpick/core/chunked_table.h"
#include "fleetpick/core/result.h"
#include "fleetpick/dwell/policy.h"
#include "fleetpick/site/site_model.h"

namespace fleetpick::controller {

// Pickers' zones: `zones` contiguous blocks of aisle numbers, aisle a in
// 1..max_aisle in zone (a - 1) * zones / max_aisle. A site outside every
// aisle (a station, an open floor) is everyone's. With more zones than
// aisles, some zones hold no aisle (zones_without_aisles).
inline int zone_of_aisle(int aisle, int max_aisle, int zones) {
  return (aisle - 1) * zones / max_aisle;
}
// The zones in 0..zones-1 that hold none of the aisles 1..max_aisle, in order.
std::vector<int> zones_without_aisles(int max_aisle, int zones);

class ZoneMap {
 public:
  ZoneMap(const SiteModel& site, int zones);
  // nullopt: everyone's.
  std::optional<ZoneId> zone_of_site(SiteId site) const;
  int zones() const { return zones_; }

 private:
  const SiteModel* site_;
  int zones_ = 1;
  std::vector<int> aisle_zone_;  // by aisle number
};

struct ControllerCounters {
  uint64_t policy_decisions = 0;
  uint64_t skips = 0;
  uint64_t dispatches = 0;
  uint64_t order_sets = 0;
  uint64_t robots_out_of_service = 0;  // RobotOutOfService taken effect
  uint64_t orders_requeued = 0;        // sent back to the queue by them
};

class Controller {
 public:
  // `site` and `world` must outlive the controller. REQUIRES:
  // validate(config).ok() (create() checks it).
  Controller(const SiteModel& site, ControllerConfig config, const WorldView& world);
  static Result<Controller> create(const SiteModel& site, ControllerConfig config,
                                   const WorldView& world);

  // Handles one event at `now` and appends the resulting commands to `out`
  // (which it never clears). On an Error nothing has changed and nothing was
  // appended.
  Status handle(Millis now, const Event& event, std::vector<Command>& out);
  // The same for an event of a type known at compile time, without building
  // an Event (a world's hot path).
  template <EventType E>
  Status handle(Millis now, const E& event, std::vector<Command>& out);

  // Forgets a finished order: packed, or cancelled with no units of it left
  // in a robot's totes. Afterwards order() and line() know nothing of it,
  // an event naming it is refused as one naming an unknown order, and its
  // id stays used (OrderReceived refuses it). Its records are freed with
  // those of the ids next to theirs, so the controller's memory follows the
  // orders it still holds, not every order it ever had: what a server that
  // runs for months needs. An Error, with nothing changed, for an order that
  // is unknown, already forgotten, or not finished.
  Status forget(OrderId order);
  // An id this controller will never receive (an order cancelled before it
  // was released to the site): used for good, as forget() leaves an id, so
  // that the records of the ids next to it can be freed. An Error, with
  // nothing changed, for an id received or already passed over.
  Status pass_over(OrderId order);
  // Order and line records allocated now (in chunks of ids), for the
  // metrics of a long run.
  size_t order_records_held() const { return orders_.chunks_held() * decltype(orders_)::kChunk; }
  size_t line_records_held() const { return lines_.chunks_held() * decltype(lines_)::kChunk; }

  // ------------------------------------------------------------ queries --
  std::optional<OrderView> order(OrderId order) const;
  std::optional<RobotView> robot(RobotId robot) const;
  std::optional<PickerView> picker(PickerId picker) const;
  // The stop a robot dwells at, is served at, or drives to next.
  std::optional<StopView> current_stop(RobotId robot) const;
  // Line `index` (0..lines-1, in order-set order) of that stop.
  std::optional<StopLine> stop_line(RobotId robot, size_t index) const;
  // What picker P is to do: the robot it walks to or picks at, and the lines
  // there; nullopt when it has no robot.
  std::optional<Task> task(PickerId picker) const;
  std::optional<LineView> line(LineId line) const;

  size_t queued_orders() const { return pending_.size() + reserved_orders_; }
  size_t backlog_orders() const { return backlog_live_; }
  size_t waiting_robots() const { return waiting_.size(); }
  const ControllerCounters& counters() const { return counters_; }
  const ControllerConfig& config() const { return config_; }
  // Replaces the dwell policy while the site runs (the supervisor's change,
  // PATCH /v1/settings/dwell): every later policy decision uses it; a timer
  // already set fires when it was set for, and is then decided by the new
  // policy. An Error naming the field ("policy.max_dwell: ...") if
  // validate(policy) fails; then nothing has changed.
  Status set_policy(const DwellPolicyDef& policy);
  const ZoneMap& zones() const { return zones_; }
  // The last `now` handled.
  Millis now() const { return now_; }

 private:
  struct OrderRec {
    bool known = false;
    OrderState state = OrderState::kQueued;
    bool in_backlog = false;
    int priority = 0;
    int32_t robot = -1;
    uint32_t first_line = 0, line_count = 0, lines_open = 0;
    Millis due{0}, received{0};
    std::optional<Millis> assigned_at, packed_at;
    std::string external_id;
    int32_t reserved_for = -1;  // queued for this robot alone (OrderReceived::for_robot)
    // Units of it were picked before this controller had it (a restart hands
    // it over with its open lines only): it holds units whatever its lines say.
    bool units_picked_before = false;
  };
  struct LineRec {
    uint32_t order = 0;
    uint32_t index = 0;
    uint32_t site = 0;
    uint32_t sku = 0;  // slotting index
    int64_t quantity = 0;
    int64_t picked = 0;
    LineFunction function = LineFunction::kPick;
    LineState state = LineState::kQueued;
    // Skips of the stop it was on, kept here so that a rebuilt tour (a robot
    // back in service) still knows them; reset when the order is requeued
    // to another robot.
    uint16_t times_skipped = 0;
  };
  struct Stop {
    uint32_t site = 0;
    std::vector<uint32_t> lines;
    int times_skipped = 0;  // the most of its lines'
  };
  struct RobotRec {
    bool known = false;
    RobotState state = RobotState::kParked;
    uint32_t site = 0;  // where it is, or drives to
    std::vector<uint32_t> orders;
    std::vector<Stop> stops;  // stops[0]: the current or next stop
    Millis dwell_start{0};
    std::optional<Millis> dwell_timer, fallback_timer;  // pending, at
    int32_t claimed_by = -1;                            // the picker walking to it or picking at it
    bool visible_to_all = false;                        // the visibility fallback was reached
    bool waiting = false;                               // dwelling, in waiting_
    bool out_pending = false;        // taken out of service once its stop is served
    uint32_t packing = 0;            // the packing station its order set ends at
    std::vector<uint32_t> reserved;  // orders only it takes, at its next induction
    // Orders cancelled while it was out of service and held units of them
    // (or handed over by a restart): their totes still hold those units
    // until it unloads at packing, and take no other order meanwhile.
    std::vector<uint32_t> cancelled_aboard;
  };
  struct PickerRec {
    bool known = false;
    PickerState state = PickerState::kLoggedOut;
    int zone = 0;
    int32_t robot = -1;  // walking to (kWalking) or picking at (kPicking)
    // Where it stands (idle, picking) or its walk ends (walking).
    uint32_t site = 0;
    Point2 point{};  // site_->point(site), kept with it (set_picker_site)
    // Its place in idle_buckets_ and idle_list_ while idle (index_picker),
    // else bucket -1.
    int32_t bucket = -1;
    uint32_t slot = 0, list_slot = 0;
  };
  // (-priority, queued at, order): begin() is the next order to assign.
  using QueueKey = std::tuple<int, int64_t, uint32_t>;

  Status on(const OrderReceived& e, std::vector<Command>& out);
  Status on(const BacklogReceived& e, std::vector<Command>& out);
  Status on(const OrderCancelled& e, std::vector<Command>& out);
  Status on(const OrderChanged& e, std::vector<Command>& out);
  Status on(const RobotIdle& e, std::vector<Command>& out);
  Status on(const RobotAtInduction& e, std::vector<Command>& out);
  Status on(const InductionDone& e, std::vector<Command>& out);
  Status on(const RobotArrived& e, std::vector<Command>& out);
  Status on(const RobotUnloaded& e, std::vector<Command>& out);
  Status on(const RobotLeft& e, std::vector<Command>& out);
  Status on(const PickerLoggedIn& e, std::vector<Command>& out);
  Status on(const PickerLoggedOut& e, std::vector<Command>& out);
  Status on(const PickerZoneChanged& e, std::vector<Command>& out);
  Status on(const PickerSeen& e, std::vector<Command>& out);
  Status on(const PickerArrived& e, std::vector<Command>& out);
  Status on(const StopServed& e, std::vector<Command>& out);
  Status on(const LineConfirmed& e, std::vector<Command>& out);
  Status on(const LineShort& e, std::vector<Command>& out);
  Status on(const TimerFired& e, std::vector<Command>& out);
  Status on(const RobotOutOfService& e, std::vector<Command>& out);
  Status on(const RobotBackInService& e, std::vector<Command>& out);
  Status on(const CancelledUnitsAboard& e, std::vector<Command>& out);

  // Orders
  // Appends the slotting index of each line's SKU to `skus`, or returns an
  // Error naming the line.
  Status resolve_skus(const Order& order, std::vector<uint32_t>& skus) const;
  Status check_new_id(OrderId id) const;
  // REQUIRES: skus[i] is line i's slotting index (resolve_skus).
  // `for_robot`: into that robot's reserved orders instead of the queue.
  void add_order(const Order& order, const uint32_t* skus, bool backlog,
                 std::optional<uint32_t> for_robot = std::nullopt);
  void refill_from_backlog();
  void wake_idle_robots(std::vector<Command>& out);
  // The stops of the robot's assigned lines, sequenced from induction (or
  // from `from`, a robot resuming its tour where it stands).
  void build_stops(RobotRec& robot, std::optional<uint32_t> from = std::nullopt);
  // Whether a unit of the order is picked (in its robot's totes).
  bool holds_units(const OrderRec& rec) const;
  // Several stations of a kind (station_choice.h): the packing site robot r's
  // tour should end at, given the candidate orders of its stops per packing
  // station; the induction site it returns to from `from`.
  size_t choose_packing(uint32_t r, const std::vector<std::vector<size_t>>& orders,
                        const std::vector<size_t>& sites, size_t start) const;
  uint32_t choose_induction(uint32_t r, uint32_t from) const;
  void finish_line(LineRec& line, LineState state, int64_t picked);
  // The stop's lines are all picked or short: the robot and picker move on
  // (the picker logged out instead, with `then_logs_out`).
  void complete_stop(uint32_t p, std::vector<Command>& out, bool then_logs_out = false);
  Status check_line_at_stop(uint32_t p, LineId line, const char* event) const;
  // Robots
  void proceed(uint32_t r, std::vector<Command>& out);
  // A tour sequenced from where it stands through the open lines of its
  // orders to packing (no orders: straight there), and on to its first leg.
  void tour_from_here(uint32_t r, std::vector<Command>& out);
  void arrive_at_stop(uint32_t r, std::vector<Command>& out);
  void dwell_check(uint32_t r, std::vector<Command>& out);
  // Skip: the robot leaves its current stop unserved for `new_sequence`
  // (indices into its stops); `tell` emits LeaveStop (false: it already left).
  void leave_unserved(uint32_t r, const std::vector<size_t>& new_sequence, bool tell,
                      std::vector<Command>& out);
  void cancel_timers(uint32_t r, std::vector<Command>& out);
  // RobotOutOfService takes effect: its unfinished orders go back to the
  // queue, a picker walking to it goes elsewhere.
  void take_out(uint32_t r, std::vector<Command>& out);
  // What the adaptive dwell limit may know of the site's load (nullopt when
  // the limit is fixed).
  std::optional<SiteLoad> site_load(uint32_t r) const;
  // Pickers
  bool eligible(const PickerRec& picker, Point2 picker_pos, uint32_t r) const;
  void robot_needs_help(uint32_t r, std::vector<Command>& out);
  void set_picker_site(uint32_t p, uint32_t site);
  // After any change of a picker's state or site: moves it into, out of or
  // between idle_buckets_.
  void index_picker(uint32_t p);
  std::pair<int, int> bucket_cell(Point2 point) const;
  void picker_free(uint32_t p, std::vector<Command>& out);
  void send_picker(uint32_t p, uint32_t r, std::vector<Command>& out);
  void remove_waiting(uint32_t r);
  void add_waiting(uint32_t r);
  Millis picker_time_until_free(uint32_t p) const;
  Point2 robot_point(uint32_t r) const;
  bool picker_moving(uint32_t p) const;
  Point2 picker_point(uint32_t p) const;
  double picker_distance(uint32_t p, uint32_t site) const;
  int zone_of(uint32_t site) const;

  bool known(RobotId id) const { return id.value < robots_.size() && robots_[id.value].known; }
  bool known(PickerId id) const { return id.value < pickers_.size() && pickers_[id.value].known; }
  bool known(OrderId id) const {
    return orders_.held(id.value) && !orders_.released(id.value) && orders_[id.value].known;
  }
  // The refusal of an event naming an unknown id.
  [[gnu::cold]] static Error unknown_robot(RobotId id, const char* event);
  [[gnu::cold]] static Error unknown_picker(PickerId id, const char* event);
  // (Or forgotten: the refusal says so.)
  [[gnu::cold]] Error unknown_order(OrderId id, const char* event) const;

  const SiteModel* site_;
  ControllerConfig config_;
  const WorldView* world_;
  ZoneMap zones_;
  Millis now_{0};

  ChunkedTable<OrderRec, 9> orders_;  // by OrderId
  ChunkedTable<LineRec, 10> lines_;   // by LineId
  std::set<QueueKey> pending_;
  size_t reserved_orders_ = 0;     // in RobotRec::reserved, not in pending_
  std::vector<uint32_t> backlog_;  // FIFO from backlog_head_
  size_t backlog_head_ = 0;
  size_t backlog_live_ = 0;  // not cancelled

  std::vector<RobotRec> robots_;    // by RobotId
  std::vector<PickerRec> pickers_;  // by PickerId
  size_t robot_count_ = 0, pickers_on_shift_ = 0;
  std::deque<uint32_t> idle_robots_;  // parked at induction, FIFO
  size_t induction_queued_ = 0;       // told to queue, not yet at a lane
  std::vector<uint32_t> waiting_;     // dwelling without a picker, by dwell start
  std::vector<double> region_area_;   // per site, lazily (-1 = not computed)
  ControllerCounters counters_;

  // Scratch for policy snapshots.
  std::vector<PolicyItem> items_;
  std::vector<Point2> other_robots_, picker_points_, active_points_;
  std::vector<fleetpick::PickerState> picker_states_;
  std::vector<WaitingRobot> waiting_robots_;
  std::vector<double> travel_m_;
  std::vector<double> tour_legs_m_;  // expected_gain only: DwellSnapshot::tour_legs_m
  std::vector<uint32_t> sku_scratch_;
  std::vector<Stop> stop_scratch_;  // build_stops: the stops before sequencing
  // Idle pickers by where they stand, on a square grid of kBucketM over the
  // sites' bounding box (robot_needs_help searches it ring by ring). Order
  // within a bucket is arbitrary: the search's answer does not depend on it.
  static constexpr double kBucketM = 4.0;
  Point2 bucket_origin_{};
  int bucket_columns_ = 1, bucket_rows_ = 1;
  std::vector<std::vector<uint32_t>> idle_buckets_;
  // The same pickers in one list, arbitrary order: with few idle pickers,
  // reading them is cheaper than visiting mostly empty buckets.
  std::vector<uint32_t> idle_list_;
};

}  // namespace fleetpick::controller
