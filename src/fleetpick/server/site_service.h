// The domain interface of `fleetpick serve`: everything the HTTP API exposes,
// as plain values. The HTTP layer (http_server.h) is transport only: it parses
// and validates a request completely, calls one method of SiteService, and
// renders the reply or the ServiceError. It decides nothing. The live runtime
// implements SiteService by joining the controller, a world (simulated or
// live) and the order store.
//
// Contract for implementations:
// - Thread safety: every method may be called concurrently from the HTTP
//   worker threads. Methods should not block for long (the worker pool is
//   small; see HttpLimits::worker_threads), except submit_orders, which
//   waits for the store's group commit.
// - All or nothing: a call that returns an error has changed nothing. A
//   batch with one unknown SKU creates no order; a refused pick confirms no
//   quantity.
// - Durability: submit_orders returns only after the orders are committed.
//   An acknowledged order survives a crash.
// - Errors: ServiceError::field is a JSON pointer into the request as the API
//   documents it ("/orders/2/lines/0/sku"; request structs name their members
//   as the JSON does, vectors by index), or "" when no single field is at
//   fault. message is for a person: it names the entity and what was wrong;
//   expected says what would have been accepted.
// - Time: every Millis named *_at, due or since is milliseconds since the
//   Unix epoch on the site clock, which the runtime owns (with --speed > 1 it
//   runs faster than the wall clock). Durations are plain Millis.
// - Ids are the service's dense ids (core/ids.h). Labels are what people
//   read (a robot's label is the one printed on it).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "fleetpick/controller/views.h"
#include "fleetpick/core/ids.h"
#include "fleetpick/core/time.h"
#include "fleetpick/dwell/policy.h"
#include "fleetpick/orders/order.h"
#include "fleetpick/server/event_hub.h"

namespace fleetpick::server {

// ---------------------------------------------------------------- errors --

// Each kind maps to one HTTP status (problem.h): bad_input 400, forbidden
// 403, not_found 404, conflict 409, unknown_sku 422, mismatch 422,
// unavailable 503, internal 500.
enum class ErrorKind {
  kBadInput,     // well-formed but not acceptable (e.g. a zone the site lacks)
  kForbidden,    // this caller may not do this to this entity
  kNotFound,     // the entity named in the path does not exist
  kConflict,     // the entity's state forbids it (cancel a started order)
  kUnknownSku,   // a SKU the site's slotting does not hold
  kMismatch,     // a scan that does not match the task (bin, SKU, quantity)
  kUnavailable,  // the site cannot serve now (store down, shutting down)
  kInternal,     // a bug; the message is logged, the client sees a summary
};
std::string_view to_string(ErrorKind kind);

struct ServiceError {
  ErrorKind kind = ErrorKind::kInternal;
  std::string field;     // JSON pointer into the request, or ""
  std::string message;   // names the entity and what was wrong
  std::string expected;  // what would have been accepted, or ""
  // Further fields wrong in the same way (each unknown SKU of a batch), so
  // that one answer names them all: a problem's errors after the first.
  struct Also {
    std::string field, message, expected;
  };
  std::vector<Also> also = {};
};

// Either a T or a ServiceError; the shape of core's Result<T>, with the
// error kind the HTTP layer maps to a status.
template <typename T>
class [[nodiscard]] ServiceResult {
 public:
  ServiceResult(T value) : data_(std::move(value)) {}             // NOLINT: implicit by design
  ServiceResult(ServiceError error) : data_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return std::holds_alternative<T>(data_); }
  explicit operator bool() const { return ok(); }
  // REQUIRES: ok().
  T& value() & { return std::get<T>(data_); }
  const T& value() const& { return std::get<T>(data_); }
  T&& value() && { return std::get<T>(std::move(data_)); }
  const T* operator->() const { return &value(); }
  // REQUIRES: !ok().
  const ServiceError& error() const { return std::get<ServiceError>(data_); }

 private:
  std::variant<T, ServiceError> data_;
};

// The value of a call that only succeeds or fails.
struct Done {};

// ----------------------------------------------------------------- callers --

enum class Role : uint8_t { kWms, kPicker, kViewer, kAdmin };
std::string_view to_string(Role role);

// Who made a request, for the audit log and per-caller rules. Never holds the
// token itself: name is the token's configured name. A picker token bound to
// one picker (`picker`, its label) may act only for that picker; "" acts for
// any (the site's tablets share one token).
struct Caller {
  Caller() = default;
  Caller(Role caller_role, std::string caller_name, std::string bound_picker = "")
      : role(caller_role), name(std::move(caller_name)), picker(std::move(bound_picker)) {}
  Role role = Role::kViewer;
  std::string name;
  std::string picker;
};

// ----------------------------------------------------------- shared views --

// Where something is on the site: the fiducial (the robot's stop) with its
// pose in the site frame (m, radians), and the shelf address people read.
struct Location {
  FiducialId fiducial;
  int aisle = 0;     // as in bin codes (1-based); 0 = not in an aisle
  int bay = 0;       // 0 = not at a bay
  std::string side;  // "left", "right", or "" when the layout does not say
  double x = 0, y = 0, theta = 0;
};

struct SiteInfo {
  std::string name;
  Millis now{0};       // the site clock
  double speed = 1.0;  // site clock rate relative to the wall clock
  int robots = 0, pickers = 0;
  std::vector<ZoneId> zones;
  std::string robots_mode;   // "sim" or "vda5050"
  std::string pickers_mode;  // "sim" or "people"
  Millis started_at{0};      // site time 0 (WMS release times count from it)
};

// ------------------------------------------------------------------- WMS --

struct NewOrderLine {
  std::string sku;
  int64_t quantity = 1;
  LineFunction function = LineFunction::kPick;
};

struct NewOrder {
  std::string external_id;  // the WMS's order number, unique per site
  int priority = 0;         // higher first
  std::optional<Millis> due;
  // Held (queued, but not yet given to the controller) until this site time
  // (ms since the Unix epoch, as `due`); none or past: at once. A WMS that
  // releases waves on a schedule submits them ahead; the order then starts at
  // its release time exactly, however late the request came.
  std::optional<Millis> release_at;
  std::vector<NewOrderLine> lines;  // at least one
};

// One order (the single-order route sends a batch of one, and drops the
// "/orders/0" prefix from error pointers) or a batch, applied all or
// nothing. The idempotency key names the submission: the same key with the
// same orders again returns the original reply, every order marked created
// = false, and creates nothing (as the order store does); the same key with
// other orders, or an external_id already held by another submission, is a
// conflict naming that order.
struct SubmitOrders {
  std::string idempotency_key;
  std::vector<NewOrder> orders;  // "/orders/i/..." in error pointers
};

struct SubmittedOrder {
  OrderId id;
  std::string external_id;
  bool created = false;  // false: it existed before this call
};

struct SubmitReply {
  std::vector<SubmittedOrder> orders;  // in request order
};

// The controller's state machines (controller/views.h), with its names
// (to_string found by argument-dependent lookup). A line's state; an order's
// cancellation does not change its lines. A short line stays short after
// packing; picked lines become packed.
using OrderState = controller::OrderState;
using LineState = controller::LineState;

struct OrderLineView {
  // The line's id on the live site, which the picker API's line_id names;
  // nullopt while the order is not there (held for its release_at, or
  // finished before the server's last start). Not kept across restarts.
  std::optional<LineId> id;
  std::string sku;
  int64_t quantity = 0;
  LineFunction function = LineFunction::kPick;
  LineState state = LineState::kQueued;
  int64_t picked_quantity = 0;
  std::string short_reason;  // "" unless short
};

struct OrderView {
  OrderId id;
  std::string external_id;
  int priority = 0;
  std::optional<Millis> due;
  OrderState state = OrderState::kQueued;
  std::optional<RobotId> robot;  // once assigned
  Millis received_at{0};
  // The release time it was submitted with (held until then), if any.
  std::optional<Millis> release_at;
  std::optional<Millis> packed_at;
  std::vector<OrderLineView> lines;
};

// GET /v1/orders: one page of the orders by ascending id (ids are dense in
// acknowledgement order, so `after` is a cursor that new orders never move).
struct OrderQuery {
  std::optional<OrderId> after;     // only ids above this; none: from the first order
  size_t limit = 100;               // 1..kMaxOrdersPerPage (json_io.h)
  std::optional<OrderState> state;  // only orders whose view is in this state
  // Only the order the WMS submitted under this external_id (at most one:
  // external ids are unique), if it also passes `after` and `state`.
  std::optional<std::string> external_id;
  // The change feed instead of ids: the orders changed after this store
  // revision, by ascending revision (excludes after and external_id).
  std::optional<int64_t> changed_after;
};

// Each order as order(id) gives it at the moment the page was built. Pages
// are disjoint id ranges, but not a snapshot: with a state filter, an order
// that entered the state after its page was built is on no page.
// With changed_after, the orders are by ascending revision instead (each
// order's view may be newer than its revision: the store's revisions lag
// the controller's live state, never lead it).
struct OrderPage {
  std::vector<OrderView> orders;      // ascending id
  std::optional<OrderId> next_after;  // the last order's id when more may follow (the next
                                      // page may still be empty); none: the end
  // With changed_after, always: the revision to ask from next, the last one
  // this page read (orders that fail `state` included), or the asked one
  // when nothing changed since.
  std::optional<int64_t> next_changed_after;
};

// At least one member set. clear_due removes the due time; it excludes due.
struct OrderUpdate {
  std::optional<int> priority;
  std::optional<Millis> due;
  bool clear_due = false;
};

// ---------------------------------------------------------------- pickers --

struct LogIn {
  PickerId picker;
  std::optional<ZoneId> zone;  // nullopt: the whole site
};

struct PickerSession {
  PickerId picker;
  std::string label;
  std::optional<ZoneId> zone;
  Millis since{0};
};

struct TaskLine {
  LineId line;
  OrderId order;
  std::string external_order_id;
  std::string bin;  // bin location code, e.g. L01001A
  std::string sku;
  std::string description;  // "" if the site has none
  int64_t quantity = 0;     // still to pick
};

// Go to this robot at this place and pick these lines into it. A stop groups
// every line of the robot's orders at one fiducial, so lines may be several.
struct PickTask {
  RobotId robot;
  std::string robot_label;
  Location location;
  double walk_m = 0;  // from the picker's position estimate
  std::vector<TaskLine> lines;
};

struct WaitingRobot {
  RobotId robot;
  std::string robot_label;
  Location location;
  Millis waiting_since{0};
};

// No task for this picker now; reason says why ("no robot waits in zone 2"),
// waiting where robots wait elsewhere (possibly none).
struct NoTask {
  std::string reason;
  std::vector<WaitingRobot> waiting;
};

using NextTask = std::variant<PickTask, NoTask>;

// The scan of one line. Each of bin, sku and quantity must match the line's
// task (quantity: all that is still to pick; less is a short report), else
// kMismatch with field "/bin", "/sku" or "/quantity" and expected set. A SKU
// the site does not hold is kUnknownSku.
struct PickConfirmation {
  PickerId picker;
  LineId line;
  std::string bin;
  std::string sku;
  int64_t quantity = 0;
};

// The line is marked short (picked_quantity < its quantity) and the order
// goes on without the rest.
struct ShortReport {
  PickerId picker;
  LineId line;
  int64_t picked_quantity = 0;
  std::string reason;
};

struct PickReceipt {
  LineId line;
  LineState line_state = LineState::kPicked;
  OrderId order;
  OrderState order_state = OrderState::kPicking;
  int lines_left_at_stop = 0;  // for this picker at this robot
};

// --------------------------------------------------------------- everyone --

enum class RobotState {
  kIdle,
  kInducting,
  kDriving,
  kWaiting,  // dwelling at a stop, no picker there yet
  kPicking,  // a picker is serving it
  kPacking,
  kPaused,
  kOffline,   // a live robot that stopped reporting
  kCharging,  // bound for a charger, queued at one or charging (new states go last:
              // the fleet event's codes are their positions)
};
inline constexpr int kRobotStateCount = static_cast<int>(RobotState::kCharging) + 1;
std::string_view to_string(RobotState state);

// What a real fleet's vehicle reports of itself (robots_mode vda5050; absent
// for simulated robots): its link, battery and errors, as the master control
// last heard them.
struct VehicleLink {
  std::string serial;      // e.g. "amr-007"
  std::string connection;  // online, offline, connection_broken, not_seen
  bool in_service = true;
  std::string out_reason;  // why it is out of service ("" when in)
  std::optional<double> battery_percent;
  bool charging = false;
  bool driving = false;
  bool paused = false;
  std::vector<std::string> warnings;  // errors of level WARNING: "type: description"
  std::vector<std::string> fatal;     // errors of level FATAL
  // Its last state: site time from the adapter, ms since the epoch in a
  // RobotView (as every time the API shows).
  std::optional<Millis> last_heard;
};

struct RobotView {
  RobotId id;
  std::string label;
  RobotState state = RobotState::kIdle;
  double x = 0, y = 0, theta = 0;
  std::optional<Location> current_stop;    // where it is or drives to
  std::optional<Millis> dwell_started_at;  // while at a stop
  std::vector<OrderId> orders;             // its order set
  int stops_left = 0;
  // Cancelled orders whose units are still in its totes (controller's
  // RobotView::cancelled_aboard).
  std::vector<OrderId> cancelled_aboard;
  // Paused: the server asked for it (pause_requested), or the vehicle says
  // it is (vehicle.paused: e.g. its own pause button, VDA 5050 state.paused).
  bool paused = false;
  bool pause_requested = false;
  std::optional<VehicleLink> vehicle;
};

// kAtStation: a staffed station's picker on station duty (walking there or
// at it; `station` names it). Append new states at the end: the fleet
// event's columns index them.
enum class PickerState { kLoggedOut, kIdle, kWalking, kPicking, kAtStation };
std::string_view to_string(PickerState state);

// How a picker's position is known (docs/server.md): exactly in the twin,
// from a site's position feed, or estimated from the last confirmed pick or
// along the walk to the robot it was sent to.
enum class PositionSource { kExact, kFeed, kLastPick, kDispatch };
std::string_view to_string(PositionSource source);

struct PositionEstimate {
  double x = 0, y = 0;
  PositionSource source = PositionSource::kLastPick;
  Millis at{0};  // when the estimate's basis was observed
};

struct PickerView {
  PickerId id;
  std::string label;
  PickerState state = PickerState::kLoggedOut;
  std::optional<ZoneId> zone;
  std::optional<PositionEstimate> position;
  std::optional<RobotId> heading_to;
  std::optional<std::string> station;  // kAtStation: the station's name
};

enum class VisitOutcome { kInProgress, kPicked, kSkipped };
std::string_view to_string(VisitOutcome outcome);

// One robot stop: arrival to departure.
struct VisitView {
  RobotId robot;
  std::string robot_label;
  Location location;
  Millis arrived_at{0};
  std::optional<Millis> left_at;
  Millis dwell{0};  // until served (or skipped, or now if in progress)
  std::optional<PickerId> picker;
  VisitOutcome outcome = VisitOutcome::kInProgress;
  int64_t units = 0;
};

struct VisitQuery {
  size_t limit = 100;  // newest first, 1..1000
  std::optional<RobotId> robot;
};

// Rates over the trailing window (15 min) ending at `at`.
struct Kpis {
  Millis at{0};
  Millis window{900'000};
  double units_per_hour = 0;
  double units_per_picker_hour = 0;
  Millis dwell_mean{0};
  Millis dwell_p95{0};
  double skips_per_hour = 0;
  int robots_waiting = 0;
  int backlog_orders = 0;  // acknowledged, not yet on a robot
  int late_orders = 0;     // past due, neither packed nor cancelled
};

// The KPIs of the last hour of site time, one sample per `interval` of site
// time (taken with the snapshots), oldest first: what a dashboard opened now
// draws its sparklines from. It starts empty with the server.
struct KpiHistory {
  Millis interval{5'000};
  std::vector<Kpis> points;
};

// ------------------------------------------------------------------ admin --

struct DwellSettings {
  bool skipping_enabled = true;
  Millis max_dwell{90'000};
  NextItemRule rule = NextItemRule::kPickerRobotRatio;
};

// At least one member set; validated like DwellPolicyDef (max_dwell 1 s..1 h).
struct DwellSettingsPatch {
  std::optional<bool> skipping_enabled;
  std::optional<Millis> max_dwell;
  std::optional<NextItemRule> rule;
};

// ---------------------------------------------------------- observability --

struct Health {
  bool ok = true;
  std::string detail;  // why not, for /healthz
};

// A value the service exports on /metrics. name matches
// [a-zA-Z_:][a-zA-Z0-9_:]*; label names match [a-zA-Z_][a-zA-Z0-9_]*.
struct Gauge {
  std::string name;
  std::string help;
  std::vector<std::pair<std::string, std::string>> labels;
  double value = 0;
};

// ---------------------------------------------------------------- service --

// The error kinds each method may return are listed with it; any method
// returning a ServiceResult may also return unavailable and internal. The
// HTTP layer documents exactly those per route (HttpServer::routes()) and
// answers any other kind with a 500, logged as a contract breach.
class SiteService {
 public:
  virtual ~SiteService() = default;

  virtual SiteInfo site() = 0;
  virtual Health health() = 0;

  // WMS. submit: bad_input, unknown_sku, conflict, unavailable.
  virtual ServiceResult<SubmitReply> submit_orders(const SubmitOrders& request,
                                                   const Caller& caller) = 0;
  // not_found.
  virtual ServiceResult<OrderView> order(OrderId id) = 0;
  // Never not_found: past the last order the page is empty.
  virtual ServiceResult<OrderPage> list_orders(const OrderQuery& query) = 0;
  // not_found; conflict once any line is assigned to a robot, or when packed
  // or cancelled already.
  virtual ServiceResult<OrderView> cancel_order(OrderId id, const Caller& caller) = 0;
  // not_found; conflict when packed or cancelled.
  virtual ServiceResult<OrderView> update_order(OrderId id, const OrderUpdate& update,
                                                const Caller& caller) = 0;

  // Pickers. Each of these but log_in: not_found (unknown picker), conflict
  // (not logged in). log_in: not_found, bad_input (unknown zone), conflict
  // (already logged in; log out first).
  virtual ServiceResult<PickerSession> log_in(const LogIn& request, const Caller& caller) = 0;
  virtual ServiceResult<Done> log_out(PickerId picker, const Caller& caller) = 0;
  virtual ServiceResult<NextTask> next_task(PickerId picker, const Caller& caller) = 0;
  // Also: not_found (unknown line), forbidden (a line not in this picker's
  // task), mismatch, unknown_sku, conflict (line already picked or short).
  virtual ServiceResult<PickReceipt> confirm_pick(const PickConfirmation& pick,
                                                  const Caller& caller) = 0;
  // Also: not_found (unknown line), forbidden (not this picker's task),
  // bad_input (picked_quantity not below the line's quantity), conflict.
  virtual ServiceResult<PickReceipt> report_short(const ShortReport& report,
                                                  const Caller& caller) = 0;

  // Everyone. robot/picker: not_found.
  virtual std::vector<RobotView> robots() = 0;
  virtual ServiceResult<RobotView> robot(RobotId id) = 0;
  virtual std::vector<PickerView> pickers() = 0;
  virtual ServiceResult<PickerView> picker(PickerId id) = 0;
  // not_found for an unknown robot filter.
  virtual ServiceResult<std::vector<VisitView>> visits(const VisitQuery& query) = 0;
  virtual Kpis kpis() = 0;
  virtual KpiHistory kpi_history() = 0;

  // Admin. set_robot_paused: not_found, conflict (the robot cannot be
  // paused now, or its fleet cannot pause; pausing a paused robot is not an
  // error). set_picker_zone: not_found, bad_input (unknown zone).
  // update_dwell_settings: bad_input (the field named).
  virtual ServiceResult<RobotView> set_robot_paused(RobotId id, bool paused,
                                                    const Caller& caller) = 0;
  virtual ServiceResult<PickerView> set_picker_zone(PickerId id, std::optional<ZoneId> zone,
                                                    const Caller& caller) = 0;
  virtual DwellSettings dwell_settings() = 0;
  virtual ServiceResult<DwellSettings> update_dwell_settings(const DwellSettingsPatch& patch,
                                                             const Caller& caller) = 0;

  // A new subscription to the event stream (event_hub.h), or unavailable
  // when the site takes no more subscribers. Never blocks the site: each
  // subscriber has a bounded queue that drops its oldest events when full.
  // resume_after: the id of the last event the subscriber received; the
  // subscription starts with the retained events after it
  // (EventHub::subscribe).
  virtual ServiceResult<std::unique_ptr<EventSubscription>> subscribe(
      const EventFilter& filter, std::optional<uint64_t> resume_after) = 0;

  // Values for /metrics beyond the HTTP layer's own.
  virtual std::vector<Gauge> gauges() = 0;
};

}  // namespace fleetpick::server
