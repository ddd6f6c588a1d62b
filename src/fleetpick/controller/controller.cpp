#include "fleetpick/controller/controller.h"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <iterator>
#include <limits>
#include <utility>

#include "fleetpick/orders/sequencing.h"

namespace fleetpick::controller {

namespace {

// Ids index the controller's tables (core/ids.h: dense ids); this bounds the
// memory a stray id can claim.
constexpr uint32_t kMaxId = 1u << 26;

constexpr const char* kEventNames[] = {"order_received",
                                       "backlog_received",
                                       "order_cancelled",
                                       "order_changed",
                                       "robot_idle",
                                       "robot_at_induction",
                                       "induction_done",
                                       "robot_arrived",
                                       "robot_unloaded",
                                       "robot_left",
                                       "picker_logged_in",
                                       "picker_logged_out",
                                       "picker_seen",
                                       "picker_arrived",
                                       "stop_served",
                                       "line_confirmed",
                                       "line_short",
                                       "timer_fired",
                                       "robot_out_of_service",
                                       "robot_back_in_service",
                                       "cancelled_units_aboard",
                                       "picker_zone_changed"};
static_assert(std::size(kEventNames) == std::variant_size_v<Event>);

template <typename E, typename Variant>
struct IndexIn;
template <typename E, typename... Ts>
struct IndexIn<E, std::variant<Ts...>> {
  static constexpr size_t value = [] {
    constexpr bool same[] = {std::is_same_v<E, Ts>...};
    size_t i = 0;
    while (!same[i]) ++i;
    return i;
  }();
};

template <typename Id>
std::optional<Id> id_if(int32_t index) {
  if (index < 0) return std::nullopt;
  return Id{static_cast<uint32_t>(index)};
}

}  // namespace

std::string_view to_string(OrderState state) {
  switch (state) {
    case OrderState::kQueued:
      return "queued";
    case OrderState::kAssigned:
      return "assigned";
    case OrderState::kPicking:
      return "picking";
    case OrderState::kPicked:
      return "picked";
    case OrderState::kPacked:
      return "packed";
    case OrderState::kCancelled:
      return "cancelled";
  }
  return "?";
}

std::string_view to_string(LineState state) {
  switch (state) {
    case LineState::kQueued:
      return "queued";
    case LineState::kAssigned:
      return "assigned";
    case LineState::kPicking:
      return "picking";
    case LineState::kPicked:
      return "picked";
    case LineState::kShort:
      return "short";
    case LineState::kPacked:
      return "packed";
  }
  return "?";
}

std::string_view to_string(RobotState state) {
  switch (state) {
    case RobotState::kParked:
      return "parked";
    case RobotState::kQueuedForInduction:
      return "queued_for_induction";
    case RobotState::kInducting:
      return "inducting";
    case RobotState::kDrivingToStop:
      return "driving_to_stop";
    case RobotState::kDwelling:
      return "dwelling";
    case RobotState::kBeingPicked:
      return "being_picked";
    case RobotState::kDrivingToPacking:
      return "driving_to_packing";
    case RobotState::kAtPacking:
      return "at_packing";
    case RobotState::kDrivingToInduction:
      return "driving_to_induction";
    case RobotState::kOutOfService:
      return "out_of_service";
  }
  return "?";
}

std::string_view to_string(PickerState state) {
  switch (state) {
    case PickerState::kLoggedOut:
      return "logged_out";
    case PickerState::kIdle:
      return "idle";
    case PickerState::kWalking:
      return "walking";
    case PickerState::kPicking:
      return "picking";
    case PickerState::kFinishingWalk:
      return "finishing_walk";
  }
  return "?";
}

Status validate(const ControllerConfig& c) {
  if (c.totes_per_robot < 1)
    return Error{fmt::format("totes_per_robot: expected at least 1, got {}", c.totes_per_robot)};
  if (c.zones < 1) return Error{fmt::format("zones: expected at least 1, got {}", c.zones)};
  if (!std::isfinite(c.visibility_radius_m) || c.visibility_radius_m < 0)
    return Error{fmt::format("visibility_radius_m: expected a finite distance >= 0, got {}",
                             c.visibility_radius_m)};
  if (c.visibility_fallback < Millis{0})
    return Error{fmt::format("visibility_fallback: expected >= 0 ms, got {} ms",
                             c.visibility_fallback.count())};
  if (!std::isfinite(c.picker_speed_mps) || c.picker_speed_mps <= 0)
    return Error{
        fmt::format("picker_speed_mps: expected a finite speed > 0, got {}", c.picker_speed_mps)};
  if (!std::isfinite(c.robot_speed_mps) || c.robot_speed_mps <= 0)
    return Error{
        fmt::format("robot_speed_mps: expected a finite speed > 0, got {}", c.robot_speed_mps)};
  if (c.mean_stop_service < Millis{0})
    return Error{
        fmt::format("mean_stop_service: expected >= 0 ms, got {} ms", c.mean_stop_service.count())};
  if (auto st = validate(c.policy); !st) return Error{"policy." + st.error().message};
  return {};
}

// ------------------------------------------------------------------ zones ----

ZoneMap::ZoneMap(const SiteModel& site, int zones) : site_(&site), zones_(std::max(1, zones)) {
  int max_aisle = 0;
  for (size_t i = 0; i < site.site_count(); ++i)
    max_aisle = std::max(max_aisle, site.place(i).aisle);
  aisle_zone_.assign(static_cast<size_t>(max_aisle) + 1, 0);
  for (int a = 1; a <= max_aisle; ++a)
    aisle_zone_[static_cast<size_t>(a)] = zone_of_aisle(a, max_aisle, zones_);
}

std::vector<int> zones_without_aisles(int max_aisle, int zones) {
  std::vector<bool> held(static_cast<size_t>(std::max(zones, 0)), false);
  for (int a = 1; a <= max_aisle; ++a)
    held[static_cast<size_t>(zone_of_aisle(a, max_aisle, zones))] = true;
  std::vector<int> empty;
  for (int z = 0; z < zones; ++z)
    if (!held[static_cast<size_t>(z)]) empty.push_back(z);
  return empty;
}

std::optional<ZoneId> ZoneMap::zone_of_site(SiteId site) const {
  const int aisle = site_->place(site.value).aisle;
  if (aisle <= 0 || aisle >= static_cast<int>(aisle_zone_.size())) return std::nullopt;
  return ZoneId{static_cast<uint32_t>(aisle_zone_[static_cast<size_t>(aisle)])};
}

// ------------------------------------------------------------- controller ----

Controller::Controller(const SiteModel& site, ControllerConfig config, const WorldView& world)
    : site_(&site),
      config_(std::move(config)),
      world_(&world),
      zones_(site, config_.awareness == PickerAwareness::kZone ? config_.zones : 1) {
  region_area_.assign(site.site_count(), -1.0);
  if (site.site_count() > 0) {
    Point2 lo = site.point(0), hi = lo;
    for (size_t i = 1; i < site.site_count(); ++i) {
      const Point2 q = site.point(i);
      lo = Point2{std::min(lo.x, q.x), std::min(lo.y, q.y)};
      hi = Point2{std::max(hi.x, q.x), std::max(hi.y, q.y)};
    }
    bucket_origin_ = lo;
    bucket_columns_ = static_cast<int>((hi.x - lo.x) / kBucketM) + 1;
    bucket_rows_ = static_cast<int>((hi.y - lo.y) / kBucketM) + 1;
  }
  idle_buckets_.resize(static_cast<size_t>(bucket_columns_) * static_cast<size_t>(bucket_rows_));
}

Result<Controller> Controller::create(const SiteModel& site, ControllerConfig config,
                                      const WorldView& world) {
  if (auto st = validate(config); !st) return st.error();
  return Controller(site, std::move(config), world);
}

template <EventType E>
Status Controller::handle(Millis now, const E& event, std::vector<Command>& out) {
  if (now < now_)
    return Error{fmt::format("{} at t={} ms: time went back (the last event was at t={} ms)",
                             kEventNames[IndexIn<E, Event>::value], now.count(), now_.count())};
  const Millis before = now_;
  const size_t mark = out.size();
  now_ = now;
  Status st = on(event, out);
  if (!st) {
    now_ = before;
    out.erase(out.begin() + static_cast<std::ptrdiff_t>(mark), out.end());
  }
  return st;
}

Status Controller::set_policy(const DwellPolicyDef& policy) {
  if (auto st = validate(policy); !st) return Error{"policy." + st.error().message};
  config_.policy = policy;
  return {};
}

Status Controller::handle(Millis now, const Event& event, std::vector<Command>& out) {
  return std::visit([&](const auto& e) { return handle(now, e, out); }, event);
}

// Every event type, for worlds that call handle() with the type itself.
#define FLEETPICK_HANDLE(E) \
  template Status Controller::handle<E>(Millis, const E&, std::vector<Command>&);
FLEETPICK_HANDLE(OrderReceived)
FLEETPICK_HANDLE(BacklogReceived)
FLEETPICK_HANDLE(OrderCancelled)
FLEETPICK_HANDLE(OrderChanged)
FLEETPICK_HANDLE(RobotIdle)
FLEETPICK_HANDLE(RobotAtInduction)
FLEETPICK_HANDLE(InductionDone)
FLEETPICK_HANDLE(RobotArrived)
FLEETPICK_HANDLE(RobotUnloaded)
FLEETPICK_HANDLE(RobotLeft)
FLEETPICK_HANDLE(PickerLoggedIn)
FLEETPICK_HANDLE(PickerLoggedOut)
FLEETPICK_HANDLE(PickerSeen)
FLEETPICK_HANDLE(PickerArrived)
FLEETPICK_HANDLE(StopServed)
FLEETPICK_HANDLE(LineConfirmed)
FLEETPICK_HANDLE(LineShort)
FLEETPICK_HANDLE(TimerFired)
FLEETPICK_HANDLE(RobotOutOfService)
FLEETPICK_HANDLE(RobotBackInService)
FLEETPICK_HANDLE(CancelledUnitsAboard)
FLEETPICK_HANDLE(PickerZoneChanged)
#undef FLEETPICK_HANDLE
static_assert(std::variant_size_v<Event> == 22, "instantiate handle() for every event type");

Error Controller::unknown_robot(RobotId id, const char* event) {
  return Error{fmt::format("{}: robot {} is unknown (expected a robot reported by robot_idle)",
                           event, id.value)};
}

Error Controller::unknown_picker(PickerId id, const char* event) {
  return Error{
      fmt::format("{}: picker {} is unknown (expected a picker that logged in)", event, id.value)};
}

Error Controller::unknown_order(OrderId id, const char* event) const {
  if (orders_.released(id.value))
    return Error{fmt::format(
        "{}: order {} is finished and forgotten (the controller holds only the orders still "
        "open)",
        event, id.value)};
  return Error{fmt::format("{}: order {} is unknown", event, id.value)};
}

// ----------------------------------------------------------------- orders ----

Status Controller::check_new_id(OrderId id) const {
  if (id.value >= kMaxId)
    return Error{fmt::format("order id {}: expected a dense id below {}", id.value, kMaxId)};
  if (orders_.released(id.value))
    return Error{fmt::format("order id {}: already used by an order that is finished", id.value)};
  if (orders_.held(id.value) && orders_[id.value].known)
    return Error{fmt::format("order id {}: already used by order '{}'", id.value,
                             orders_[id.value].external_id)};
  return {};
}

Status Controller::resolve_skus(const Order& order, std::vector<uint32_t>& skus) const {
  for (size_t i = 0; i < order.lines.size(); ++i) {
    const OrderLine& line = order.lines[i];
    const Slotting& slotting = site_->warehouse().slotting;
    // The generator's index saves a hash of the string per line.
    const std::optional<size_t> sku =
        line.sku_index < slotting.skus().size() && slotting.skus()[line.sku_index] == line.sku
            ? std::optional<size_t>{line.sku_index}
            : slotting.sku_index(line.sku);
    if (!sku)
      return Error{fmt::format("order {}: line {}: SKU '{}' not found in the slotting table",
                               order.external_id, i, line.sku)};
    if (line.quantity < 1)
      return Error{fmt::format("order {}: line {}: quantity: expected at least 1, got {}",
                               order.external_id, i, line.quantity)};
    skus.push_back(static_cast<uint32_t>(*sku));
  }
  return {};
}

void Controller::add_order(const Order& order, const uint32_t* skus, bool backlog,
                           std::optional<uint32_t> for_robot) {
  const uint32_t o = order.id.value;
  OrderRec& rec = orders_.make(o);
  rec.known = true;
  rec.state = OrderState::kQueued;
  rec.in_backlog = backlog;
  rec.priority = order.priority;
  rec.due = order.due;
  rec.received = now_;
  rec.external_id = order.external_id;
  rec.first_line = static_cast<uint32_t>(lines_.size());
  rec.line_count = rec.lines_open = static_cast<uint32_t>(order.lines.size());
  for (size_t i = 0; i < order.lines.size(); ++i) {
    const OrderLine& line = order.lines[i];
    lines_.push_back(LineRec{o, static_cast<uint32_t>(i),
                             static_cast<uint32_t>(site_->site_of_sku(skus[i])), skus[i],
                             line.quantity, 0, line.function, LineState::kQueued});
  }
  if (for_robot) {
    rec.units_picked_before = true;
    rec.reserved_for = static_cast<int32_t>(*for_robot);
    rec.robot = rec.reserved_for;
    robots_[*for_robot].reserved.push_back(o);
    ++reserved_orders_;
  } else if (backlog) {
    backlog_.push_back(o);
    ++backlog_live_;
  } else {
    pending_.insert({-rec.priority, now_.count(), o});
  }
}

Status Controller::on(const OrderReceived& e, std::vector<Command>& out) {
  if (auto st = check_new_id(e.order.id); !st) return st;
  sku_scratch_.clear();
  if (auto st = resolve_skus(e.order, sku_scratch_); !st) return st;
  if (e.for_robot && !known(*e.for_robot))
    return unknown_robot(*e.for_robot, "order_received (for_robot)");
  add_order(e.order, sku_scratch_.data(), /*backlog=*/false,
            e.for_robot ? std::optional<uint32_t>(e.for_robot->value) : std::nullopt);
  wake_idle_robots(out);
  return {};
}

Status Controller::on(const BacklogReceived& e, std::vector<Command>& out) {
  // All or nothing: every order is checked before any is added.
  sku_scratch_.clear();
  std::vector<uint32_t> ids;
  ids.reserve(e.orders.size());
  for (const Order& order : e.orders) {
    if (auto st = check_new_id(order.id); !st) return st;
    ids.push_back(order.id.value);
    if (auto st = resolve_skus(order, sku_scratch_); !st) return st;
  }
  std::sort(ids.begin(), ids.end());
  if (std::adjacent_find(ids.begin(), ids.end()) != ids.end())
    return Error{"backlog_received: an order id appears twice in the backlog"};
  size_t first = 0;
  for (const Order& order : e.orders) {
    add_order(order, sku_scratch_.data() + first, /*backlog=*/true);
    first += order.lines.size();
  }
  refill_from_backlog();
  wake_idle_robots(out);
  return {};
}

void Controller::refill_from_backlog() {
  // Enough orders queued for every robot to take a full set.
  const size_t want = robot_count_ * static_cast<size_t>(config_.totes_per_robot);
  while (pending_.size() < want && backlog_head_ < backlog_.size()) {
    const uint32_t o = backlog_[backlog_head_++];
    if (!known(OrderId{o})) continue;  // cancelled and forgotten
    OrderRec& rec = orders_[o];
    if (rec.state == OrderState::kCancelled) continue;
    --backlog_live_;
    rec.in_backlog = false;
    rec.received = now_;
    pending_.insert({-rec.priority, now_.count(), o});
  }
}

Status Controller::forget(OrderId id) {
  if (!known(id)) return unknown_order(id, "forget");
  OrderRec& rec = orders_[id.value];
  if (rec.state != OrderState::kPacked && rec.state != OrderState::kCancelled)
    return Error{fmt::format("forget: order {} ('{}') is {}: expected packed or cancelled",
                             id.value, rec.external_id, to_string(rec.state))};
  if (rec.state == OrderState::kCancelled && rec.robot >= 0) {
    const std::vector<uint32_t>& aboard =
        robots_[static_cast<uint32_t>(rec.robot)].cancelled_aboard;
    if (std::find(aboard.begin(), aboard.end(), id.value) != aboard.end())
      return Error{fmt::format(
          "forget: order {} ('{}') is cancelled with units of it in robot {}'s totes: expected "
          "them unloaded first",
          id.value, rec.external_id, rec.robot)};
  }
  std::string().swap(rec.external_id);  // its heap memory goes now, not with the chunk
  for (uint32_t l = rec.first_line; l < rec.first_line + rec.line_count; ++l) lines_.release(l);
  orders_.release(id.value);
  return {};
}

Status Controller::pass_over(OrderId id) {
  if (id.value >= kMaxId)
    return Error{
        fmt::format("pass_over: order id {}: expected a dense id below {}", id.value, kMaxId)};
  if (orders_.released(id.value))
    return Error{fmt::format("pass_over: order {} is already used for good", id.value)};
  if (known(id))
    return Error{
        fmt::format("pass_over: order {} ('{}') was received: expected an id never "
                    "received",
                    id.value, orders_[id.value].external_id)};
  orders_.release(id.value);
  return {};
}

Status Controller::on(const OrderCancelled& e, std::vector<Command>&) {
  if (!known(e.order)) return unknown_order(e.order, "order_cancelled");
  const uint32_t o = e.order.value;
  OrderRec& rec = orders_[o];
  // An order that a robot out of service holds (on board, or reserved for
  // it by a restart) would wait for that robot for ever if it never came
  // back: cancelling it is the way out. Units of it in the robot's totes
  // stay there: if it comes back, it unloads them at packing.
  const bool on_robot = on_a_robot(rec.state);
  const int32_t holder = on_robot ? rec.robot : rec.reserved_for;
  const bool holder_out =
      holder >= 0 && robots_[static_cast<uint32_t>(holder)].state == RobotState::kOutOfService;
  if (rec.state != OrderState::kQueued && !(on_robot && holder_out))
    return Error{fmt::format(
        "order {} ('{}') is {}{}: only a queued order, or one held by a robot out of service, can "
        "be cancelled",
        e.order.value, rec.external_id, to_string(rec.state),
        rec.robot >= 0 ? fmt::format(" on robot {} ({})", rec.robot,
                                     to_string(robots_[static_cast<uint32_t>(rec.robot)].state))
                       : "")};
  if (rec.reserved_for >= 0 && !holder_out)
    return Error{fmt::format(
        "order {} ('{}') is queued for robot {}, which holds units of it in its totes and is {}: "
        "only a queued order that is no robot's, or one held by a robot out of service, can be "
        "cancelled",
        e.order.value, rec.external_id, rec.reserved_for,
        to_string(robots_[static_cast<uint32_t>(rec.reserved_for)].state))};
  if (holder_out) {
    RobotRec& robot = robots_[static_cast<uint32_t>(holder)];
    std::vector<uint32_t>& held = on_robot ? robot.orders : robot.reserved;
    held.erase(std::find(held.begin(), held.end(), o));
    if (holds_units(rec)) robot.cancelled_aboard.push_back(o);
    // Its open lines are no robot's any more (as those of an order cancelled
    // in the queue); `robot` still names the robot that held it.
    for (uint32_t l = rec.first_line; l < rec.first_line + rec.line_count; ++l)
      if (lines_[l].state == LineState::kAssigned || lines_[l].state == LineState::kPicking)
        lines_[l].state = LineState::kQueued;
    if (rec.state == OrderState::kQueued) {
      --reserved_orders_;
      rec.reserved_for = -1;
    }
    rec.state = OrderState::kCancelled;
    return {};
  }
  if (rec.in_backlog) {
    --backlog_live_;  // skipped when the backlog reaches it
  } else {
    pending_.erase({-rec.priority, rec.received.count(), o});
  }
  rec.state = OrderState::kCancelled;
  return {};
}

Status Controller::on(const OrderChanged& e, std::vector<Command>&) {
  if (!known(e.order)) return unknown_order(e.order, "order_changed");
  const uint32_t o = e.order.value;
  OrderRec& rec = orders_[o];
  if (rec.state == OrderState::kPacked || rec.state == OrderState::kCancelled)
    return Error{fmt::format("order {} ('{}') is {}: expected an order not yet packed or cancelled",
                             e.order.value, rec.external_id, to_string(rec.state))};
  if (e.due && *e.due < Millis{0})
    return Error{fmt::format("order {}: due: expected a time >= 0, got {} ms", e.order.value,
                             e.due->count())};
  if (e.priority && *e.priority != rec.priority) {
    if (rec.state == OrderState::kQueued && !rec.in_backlog && rec.reserved_for < 0) {
      pending_.erase({-rec.priority, rec.received.count(), o});
      pending_.insert({-*e.priority, rec.received.count(), o});
    }
    rec.priority = *e.priority;
  }
  if (e.due) rec.due = *e.due;
  return {};
}

// ------------------------------------------------------------- induction ----

Status Controller::on(const RobotIdle& e, std::vector<Command>& out) {
  if (e.robot.value >= kMaxId)
    return Error{fmt::format("robot_idle: robot id {}: expected a dense id below {}", e.robot.value,
                             kMaxId)};
  if (e.robot.value < robots_.size() && robots_[e.robot.value].known)
    return Error{fmt::format("robot_idle: robot {} is already in the fleet ({})", e.robot.value,
                             to_string(robots_[e.robot.value].state))};
  if (e.site && e.site->value >= site_->site_count())
    return Error{fmt::format("robot_idle: robot {}: site {}: expected a site below {}",
                             e.robot.value, e.site->value, site_->site_count())};
  if (e.robot.value >= robots_.size()) robots_.resize(static_cast<size_t>(e.robot.value) + 1);
  RobotRec& robot = robots_[e.robot.value];
  robot = RobotRec{};
  robot.known = true;
  robot.state = RobotState::kParked;
  robot.site = e.site ? e.site->value : static_cast<uint32_t>(site_->induction_site());
  robot.packing = static_cast<uint32_t>(site_->packing_site());
  ++robot_count_;
  idle_robots_.push_back(e.robot.value);
  refill_from_backlog();
  wake_idle_robots(out);
  return {};
}

void Controller::wake_idle_robots(std::vector<Command>& out) {
  // A parked robot with orders of its own goes for them, whatever the queue.
  // Those of a robot out of service wait for it (or a cancel), and call
  // nobody else.
  size_t reserved_takeable = 0;
  if (reserved_orders_ > 0) {
    // Units of cancelled orders on such a robot fill totes too.
    for (const RobotRec& robot : robots_)
      if (robot.state != RobotState::kOutOfService && !robot.reserved.empty())
        reserved_takeable += robot.reserved.size() + robot.cancelled_aboard.size();
    for (auto it = idle_robots_.begin(); it != idle_robots_.end();) {
      if (robots_[*it].reserved.empty()) {
        ++it;
        continue;
      }
      robots_[*it].state = RobotState::kQueuedForInduction;
      ++induction_queued_;
      out.emplace_back(QueueForInduction{RobotId{*it}});
      it = idle_robots_.erase(it);
    }
  }
  // One parked robot per queued order set's worth of work, oldest parked first.
  // A robot coming for orders of its own has their totes taken: they count
  // with the queue's.
  size_t queued = induction_queued_;
  while (!idle_robots_.empty() && pending_.size() + reserved_takeable >
                                      queued * static_cast<size_t>(config_.totes_per_robot)) {
    const uint32_t r = idle_robots_.front();
    idle_robots_.pop_front();
    robots_[r].state = RobotState::kQueuedForInduction;
    ++induction_queued_;
    out.emplace_back(QueueForInduction{RobotId{r}});
    ++queued;
  }
}

Status Controller::on(const RobotAtInduction& e, std::vector<Command>& out) {
  if (!known(e.robot)) return unknown_robot(e.robot, "robot_at_induction");
  const uint32_t r = e.robot.value;
  RobotRec& robot = robots_[r];
  if (robot.state != RobotState::kQueuedForInduction)
    return Error{fmt::format("robot_at_induction: robot {} is {}: expected queued_for_induction", r,
                             to_string(robot.state))};
  --induction_queued_;
  // Units of cancelled orders fill totes of their own until unloaded.
  const size_t free_totes =
      static_cast<size_t>(config_.totes_per_robot) -
      std::min(robot.cancelled_aboard.size(), static_cast<size_t>(config_.totes_per_robot));
  if (robot.reserved.empty() && (pending_.empty() || free_totes == 0)) {
    if (!robot.cancelled_aboard.empty()) {  // nothing to take: unload them
      tour_from_here(r, out);
      wake_idle_robots(out);  // the queue's orders it was called for
      return {};
    }
    // The work went to a robot ahead in the queue.
    robot.state = RobotState::kParked;
    idle_robots_.push_back(r);
    out.emplace_back(Park{e.robot});
    return {};
  }
  // The order set is assigned as induction starts: its own orders first,
  // then the queue's.
  robot.orders.clear();
  const auto next_order = [&]() -> std::optional<uint32_t> {
    if (!robot.reserved.empty()) {
      const uint32_t o = robot.reserved.front();
      robot.reserved.erase(robot.reserved.begin());
      --reserved_orders_;
      orders_[o].reserved_for = -1;
      return o;
    }
    if (pending_.empty() || robot.orders.size() >= free_totes) return std::nullopt;
    const uint32_t o = std::get<2>(*pending_.begin());
    pending_.erase(pending_.begin());
    refill_from_backlog();
    return o;
  };
  while (const std::optional<uint32_t> next = next_order()) {
    const uint32_t o = *next;
    robot.orders.push_back(o);
    OrderRec& rec = orders_[o];
    rec.state = OrderState::kAssigned;
    rec.robot = static_cast<int32_t>(r);
    rec.assigned_at = now_;
    // Only open lines: an order re-queued from a robot out of service keeps
    // its picked and short lines.
    for (uint32_t l = rec.first_line; l < rec.first_line + rec.line_count; ++l)
      if (lines_[l].state == LineState::kQueued) lines_[l].state = LineState::kAssigned;
  }
  robot.state = RobotState::kInducting;
  ++counters_.order_sets;
  LoadOrderSet load{e.robot, {}};
  load.orders.reserve(robot.orders.size());
  for (uint32_t o : robot.orders) load.orders.push_back(OrderId{o});
  out.emplace_back(std::move(load));
  // Totes filled by cancelled units took fewer orders than it was called
  // for: another robot may be needed for the rest.
  if (!robot.cancelled_aboard.empty() && !pending_.empty()) wake_idle_robots(out);
  return {};
}

bool Controller::holds_units(const OrderRec& rec) const {
  if (rec.units_picked_before) return true;
  for (uint32_t l = rec.first_line; l < rec.first_line + rec.line_count; ++l)
    if (lines_[l].picked > 0) return true;
  return false;
}

void Controller::build_stops(RobotRec& robot, std::optional<uint32_t> from) {
  // Lines at the same fiducial form one stop: the picker serves them together.
  std::vector<Stop>& stops = stop_scratch_;
  stops.clear();
  for (uint32_t o : robot.orders) {
    const OrderRec& rec = orders_[o];
    for (uint32_t l = rec.first_line; l < rec.first_line + rec.line_count; ++l) {
      if (lines_[l].state != LineState::kAssigned) continue;  // picked before a re-queue
      const uint32_t site = lines_[l].site;
      auto it =
          std::find_if(stops.begin(), stops.end(), [&](const Stop& st) { return st.site == site; });
      const int skipped = lines_[l].times_skipped;
      if (it == stops.end()) {
        stops.push_back(Stop{site, {l}, skipped});
      } else {
        it->lines.push_back(l);
        it->times_skipped = std::max(it->times_skipped, skipped);
      }
    }
  }
  robot.stops.clear();
  if (stops.size() <= 1 && site_->packing_sites().size() <= 1) {
    // Nothing to sequence or choose (one stop to the one packing station):
    // what the general path below gives, without its copies.
    robot.packing = static_cast<uint32_t>(site_->packing_site());
    for (Stop& st : stops) robot.stops.push_back(std::move(st));
    return;
  }
  std::vector<size_t> sites;
  sites.reserve(stops.size());
  for (const Stop& st : stops) sites.push_back(st.site);
  // One induction and one packing station (every default layout): the tour
  // runs between them, as it always did.
  const auto& inductions = site_->induction_sites();
  const bool at_induction =
      std::find(inductions.begin(), inductions.end(), robot.site) != inductions.end();
  const size_t start = from                                    ? *from
                       : inductions.size() > 1 && at_induction ? robot.site
                                                               : site_->induction_site();
  auto sequence = [&](size_t end) {
    switch (config_.sequencing) {
      case SequencingMethod::kNearestNeighbor2Opt:
        return sequence_nearest_neighbor_2opt(
            start, sites, end, [this](size_t a, size_t b) { return site_->distance(a, b); });
      case SequencingMethod::kSShape: {
        std::vector<StopPlace> places;
        places.reserve(sites.size());
        for (size_t st : sites) places.push_back(site_->place(st));
        return sequence_s_shape(sites, places);
      }
      case SequencingMethod::kAsGiven:
        break;
    }
    return sites;
  };
  std::vector<size_t> order;
  const auto& packings = site_->packing_sites();
  if (packings.size() <= 1) {
    robot.packing = static_cast<uint32_t>(site_->packing_site());
    order = sequence(robot.packing);
  } else {
    // The tour is sequenced to end at each packing station in turn; the rule
    // picks one of them (its length, or its load).
    std::vector<std::vector<size_t>> orders;
    orders.reserve(packings.size());
    for (size_t end : packings) orders.push_back(sequence(end));
    const uint32_t self = static_cast<uint32_t>(&robot - robots_.data());
    const size_t j = choose_packing(self, orders, packings, start);
    robot.packing = static_cast<uint32_t>(packings[j]);
    order = std::move(orders[j]);
  }
  for (size_t st : order) {
    auto it = std::find_if(stops.begin(), stops.end(), [&](const Stop& x) { return x.site == st; });
    robot.stops.push_back(std::move(*it));
    stops.erase(it);
  }
}

Status Controller::on(const InductionDone& e, std::vector<Command>& out) {
  if (!known(e.robot)) return unknown_robot(e.robot, "induction_done");
  const uint32_t r = e.robot.value;
  if (robots_[r].state != RobotState::kInducting)
    return Error{fmt::format("induction_done: robot {} is {}: expected inducting", r,
                             to_string(robots_[r].state))};
  // Stops are built as it sets off: until then they are no active
  // locations for the policy (the totes are still being loaded).
  build_stops(robots_[r]);
  proceed(r, out);
  return {};
}

size_t Controller::choose_packing(uint32_t r, const std::vector<std::vector<size_t>>& orders,
                                  const std::vector<size_t>& sites, size_t start) const {
  std::vector<StationCandidate> candidates(sites.size());
  for (size_t j = 0; j < sites.size(); ++j) {
    double metres = 0;
    size_t at = start;
    for (size_t st : orders[j]) {
      metres += site_->distance(at, st);
      at = st;
    }
    candidates[j].metres = metres + site_->distance(at, sites[j]);
  }
  if (config_.station_rule == StationRule::kLeastQueued) {
    // Its load: every other robot whose order set ends there and is not yet
    // unloaded (the robots it will meet there are among them).
    for (uint32_t o = 0; o < robots_.size(); ++o) {
      const RobotRec& other = robots_[o];
      if (o == r || !other.known) continue;
      const bool bound =
          other.state == RobotState::kDrivingToStop || other.state == RobotState::kDwelling ||
          other.state == RobotState::kBeingPicked || other.state == RobotState::kDrivingToPacking ||
          other.state == RobotState::kAtPacking;
      if (!bound) continue;
      for (size_t j = 0; j < sites.size(); ++j)
        if (other.packing == sites[j]) ++candidates[j].queued;
    }
  }
  return choose_station(config_.station_rule, candidates);
}

uint32_t Controller::choose_induction(uint32_t r, uint32_t from) const {
  const auto& sites = site_->induction_sites();
  if (sites.size() <= 1) return static_cast<uint32_t>(site_->induction_site());
  std::vector<StationCandidate> candidates(sites.size());
  for (size_t j = 0; j < sites.size(); ++j) candidates[j].metres = site_->distance(from, sites[j]);
  if (config_.station_rule == StationRule::kLeastQueued) {
    // Robots driving to it, queued at it or being loaded there.
    for (uint32_t o = 0; o < robots_.size(); ++o) {
      const RobotRec& other = robots_[o];
      if (o == r || !other.known) continue;
      const bool bound = other.state == RobotState::kDrivingToInduction ||
                         other.state == RobotState::kQueuedForInduction ||
                         other.state == RobotState::kInducting;
      if (!bound) continue;
      for (size_t j = 0; j < sites.size(); ++j)
        if (other.site == sites[j]) ++candidates[j].queued;
    }
  }
  return static_cast<uint32_t>(sites[choose_station(config_.station_rule, candidates)]);
}

void Controller::tour_from_here(uint32_t r, std::vector<Command>& out) {
  build_stops(robots_[r], robots_[r].site);
  proceed(r, out);
}

void Controller::proceed(uint32_t r, std::vector<Command>& out) {
  RobotRec& robot = robots_[r];
  if (robot.stops.empty()) {
    robot.state = RobotState::kDrivingToPacking;
    robot.site = robot.packing;
    out.emplace_back(DriveTo{RobotId{r}, SiteId{robot.site}, Destination::kPacking});
  } else {
    robot.state = RobotState::kDrivingToStop;
    robot.site = robot.stops.front().site;
    out.emplace_back(DriveTo{RobotId{r}, SiteId{robot.site}, Destination::kStop});
  }
}

// ----------------------------------------------------------------- robots ----

Status Controller::on(const RobotArrived& e, std::vector<Command>& out) {
  if (!known(e.robot)) return unknown_robot(e.robot, "robot_arrived");
  const uint32_t r = e.robot.value;
  RobotRec& robot = robots_[r];
  const bool driving = robot.state == RobotState::kDrivingToStop ||
                       robot.state == RobotState::kDrivingToPacking ||
                       robot.state == RobotState::kDrivingToInduction;
  if (!driving)
    return Error{fmt::format("robot_arrived: robot {} is {}: expected it driving", r,
                             to_string(robot.state))};
  if (e.site.value != robot.site)
    return Error{
        fmt::format("robot_arrived: robot {} arrived at site {} (fiducial {}): expected site {} "
                    "(fiducial {}), where it was sent",
                    r, e.site.value,
                    e.site.value < site_->site_count() ? site_->fiducial(e.site.value).value : 0,
                    robot.site, site_->fiducial(robot.site).value)};
  switch (robot.state) {
    case RobotState::kDrivingToInduction:
      if (pending_.empty() && robot.reserved.empty() && !robot.cancelled_aboard.empty()) {
        tour_from_here(r, out);  // nothing to take: unload them first
      } else if (pending_.empty() && robot.reserved.empty()) {
        robot.state = RobotState::kParked;
        idle_robots_.push_back(r);
        out.emplace_back(Park{e.robot});
      } else {
        robot.state = RobotState::kQueuedForInduction;
        ++induction_queued_;
        out.emplace_back(QueueForInduction{e.robot});
      }
      break;
    case RobotState::kDrivingToPacking:
      robot.state = RobotState::kAtPacking;
      break;
    default:
      arrive_at_stop(r, out);
      break;
  }
  return {};
}

void Controller::arrive_at_stop(uint32_t r, std::vector<Command>& out) {
  RobotRec& robot = robots_[r];
  robot.state = RobotState::kDwelling;
  robot.dwell_start = now_;
  robot.visible_to_all = false;
  robot.claimed_by = -1;
  const Stop& stop = robot.stops.front();
  // The policy owns the gates: whether and when to ask it (dwell/policy.h).
  const auto first = first_check(
      config_.policy, ArrivalContext{robot.stops.size(), stop.times_skipped, site_load(r)});
  robot.dwell_timer.reset();
  if (first) {
    robot.dwell_timer = now_ + *first;
    out.emplace_back(SetTimer{TimerKey{TimerKind::kDwellCheck, RobotId{r}}, *robot.dwell_timer});
  }
  if (config_.awareness == PickerAwareness::kVisibility) {
    robot.fallback_timer = now_ + config_.visibility_fallback;
    out.emplace_back(
        SetTimer{TimerKey{TimerKind::kVisibilityFallback, RobotId{r}}, *robot.fallback_timer});
  }
  robot.waiting = true;
  waiting_.push_back(r);
  robot_needs_help(r, out);
}

Status Controller::on(const RobotUnloaded& e, std::vector<Command>& out) {
  if (!known(e.robot)) return unknown_robot(e.robot, "robot_unloaded");
  const uint32_t r = e.robot.value;
  RobotRec& robot = robots_[r];
  if (robot.state != RobotState::kAtPacking)
    return Error{fmt::format("robot_unloaded: robot {} is {}: expected at_packing", r,
                             to_string(robot.state))};
  for (uint32_t o : robot.orders) {
    OrderRec& rec = orders_[o];
    rec.state = OrderState::kPacked;
    rec.packed_at = now_;
    for (uint32_t l = rec.first_line; l < rec.first_line + rec.line_count; ++l)
      if (lines_[l].state == LineState::kPicked) lines_[l].state = LineState::kPacked;
  }
  robot.orders.clear();
  robot.cancelled_aboard.clear();
  robot.state = RobotState::kDrivingToInduction;
  robot.site = choose_induction(r, robot.site);
  out.emplace_back(DriveTo{e.robot, SiteId{robot.site}, Destination::kInduction});
  return {};
}

Status Controller::on(const RobotLeft& e, std::vector<Command>& out) {
  if (!known(e.robot)) return unknown_robot(e.robot, "robot_left");
  const uint32_t r = e.robot.value;
  RobotRec& robot = robots_[r];
  if (robot.state != RobotState::kDwelling)
    return Error{
        fmt::format("robot_left: robot {} is {}: expected dwelling (a robot being picked leaves "
                    "when its stop is served)",
                    r, to_string(robot.state))};
  // The stop it left goes last; the others keep their order.
  std::vector<size_t> sequence;
  for (size_t i = 1; i < robot.stops.size(); ++i) sequence.push_back(i);
  sequence.push_back(0);
  cancel_timers(r, out);
  leave_unserved(r, sequence, /*tell=*/false, out);
  return {};
}

void Controller::cancel_timers(uint32_t r, std::vector<Command>& out) {
  RobotRec& robot = robots_[r];
  if (robot.dwell_timer)
    out.emplace_back(CancelTimer{TimerKey{TimerKind::kDwellCheck, RobotId{r}}});
  if (robot.fallback_timer)
    out.emplace_back(CancelTimer{TimerKey{TimerKind::kVisibilityFallback, RobotId{r}}});
  robot.dwell_timer.reset();
  robot.fallback_timer.reset();
}

Status Controller::on(const TimerFired& e, std::vector<Command>& out) {
  if (!known(e.key.robot)) return unknown_robot(e.key.robot, "timer_fired");
  const uint32_t r = e.key.robot.value;
  RobotRec& robot = robots_[r];
  auto& timer = e.key.kind == TimerKind::kDwellCheck ? robot.dwell_timer : robot.fallback_timer;
  if (!timer) return {};  // replaced or cancelled: stale
  if (now_ < *timer)
    return Error{
        fmt::format("timer_fired: robot {}'s timer fired at t={} ms, before its time t={} ms", r,
                    now_.count(), timer->count())};
  if (e.key.kind == TimerKind::kDwellCheck) {
    if (robot.state != RobotState::kDwelling)
      return Error{
          fmt::format("timer_fired: robot {}'s dwell check fired while it is {}: expected dwelling",
                      r, to_string(robot.state))};
    timer.reset();
    dwell_check(r, out);
    return {};
  }
  timer.reset();
  if (robot.state != RobotState::kDwelling || !robot.waiting) return {};
  robot.visible_to_all = true;
  robot_needs_help(r, out);
  return {};
}

std::optional<SiteLoad> Controller::site_load(uint32_t r) const {
  // Only the adaptive limit reads the load (effective_max_dwell).
  if (!config_.policy.adaptive.enabled) return std::nullopt;
  SiteLoad load;
  load.pickers = static_cast<int>(pickers_on_shift_);
  load.robots_waiting = static_cast<int>(waiting_.size()) - (robots_[r].waiting ? 1 : 0);
  load.orders_per_hour = world_->order_rate_per_hour(now_);
  return load;
}

Millis Controller::picker_time_until_free(uint32_t p) const {
  switch (pickers_[p].state) {
    case PickerState::kPicking:
      return world_->picker_service_remaining(PickerId{p}, now_);
    case PickerState::kWalking:
      // Walking to a robot: it serves that one first.
      return world_->picker_time_to_arrival(PickerId{p}, now_) + config_.mean_stop_service;
    default:
      return Millis{0};
  }
}

// Where a robot or picker is: the controller knows where it stands; the
// world says how far one in motion has got.
Point2 Controller::robot_point(uint32_t r) const {
  const RobotState st = robots_[r].state;
  const bool driving = st == RobotState::kDrivingToStop || st == RobotState::kDrivingToPacking ||
                       st == RobotState::kDrivingToInduction;
  return driving ? world_->robot_position(RobotId{r}, now_) : site_->point(robots_[r].site);
}

bool Controller::picker_moving(uint32_t p) const {
  const PickerState st = pickers_[p].state;
  return st == PickerState::kWalking || st == PickerState::kFinishingWalk;
}

Point2 Controller::picker_point(uint32_t p) const {
  return picker_moving(p) ? world_->picker_position(PickerId{p}, now_)
                          : site_->point(pickers_[p].site);
}

double Controller::picker_distance(uint32_t p, uint32_t site) const {
  return picker_moving(p) ? world_->picker_distance_to(PickerId{p}, SiteId{site}, now_)
                          : site_->distance(pickers_[p].site, site);
}

void Controller::dwell_check(uint32_t r, std::vector<Command>& out) {
  RobotRec& robot = robots_[r];
  const Millis now = now_;
  // Snapshot for the pure policy: this robot's remaining stops, the others.
  const double radius = config_.policy.region_radius_m;
  items_.clear();
  for (size_t i = 0; i < robot.stops.size(); ++i) {
    const uint32_t st = robot.stops[i].site;
    if (region_area_[st] < 0)
      region_area_[st] = site_->grid().free_area_within(site_->point(st), radius);
    // In zones, only the zone's pickers serve a stop (eligible()); the
    // other rules count every picker in the region, as the patent does.
    items_.push_back(PolicyItem{
        static_cast<uint32_t>(i), site_->point(st), region_area_[st], robot.stops[i].times_skipped,
        config_.awareness == PickerAwareness::kZone ? zone_of(st) : kAnyZone});
  }
  other_robots_.clear();
  active_points_.clear();
  for (uint32_t o = 0; o < robots_.size(); ++o) {
    if (o == r || !robots_[o].known) continue;
    other_robots_.push_back(robot_point(o));
    for (const Stop& st : robots_[o].stops) active_points_.push_back(site_->point(st.site));
  }
  picker_points_.clear();
  picker_states_.clear();
  for (uint32_t p = 0; p < pickers_.size(); ++p) {
    if (!pickers_[p].known || pickers_[p].state == PickerState::kLoggedOut) continue;
    const Point2 at = picker_point(p);
    picker_points_.push_back(at);
    picker_states_.push_back(fleetpick::PickerState{
        at, picker_time_until_free(p), config_.picker_speed_mps,
        config_.awareness == PickerAwareness::kZone ? pickers_[p].zone : kAnyZone});
  }
  // Who competes for the pickers near each item (expected_gain's queues).
  waiting_robots_.clear();
  for (const uint32_t o : waiting_) {
    if (o == r) continue;
    const uint32_t at = robots_[o].site;
    waiting_robots_.push_back(
        WaitingRobot{site_->point(at), now - robots_[o].dwell_start,
                     config_.awareness == PickerAwareness::kZone ? zone_of(at) : kAnyZone});
  }
  travel_m_.clear();
  for (const Stop& st : robot.stops)
    travel_m_.push_back(site_->distance(robot.stops.front().site, st.site));
  // The whole tour, so a skip's detour is what it really adds (the skipped
  // stop goes to the end under skipped_last); only expected_gain reads it.
  tour_legs_m_.clear();
  if (config_.policy.rule == NextItemRule::kExpectedGain && config_.policy.skipping_enabled &&
      robot.stops.size() > 1) {
    for (const Stop& from : robot.stops) {
      for (const Stop& to : robot.stops)
        tour_legs_m_.push_back(site_->distance(from.site, to.site));
      tour_legs_m_.push_back(site_->distance(from.site, robot.packing));
    }
  }
  DwellSnapshot snapshot{now - robot.dwell_start, items_, other_robots_, picker_points_,
                         active_points_};
  if (robot.claimed_by >= 0)
    snapshot.picker_eta =
        world_->picker_time_to_arrival(PickerId{static_cast<uint32_t>(robot.claimed_by)}, now);
  snapshot.load = site_load(r);
  snapshot.picker_states = picker_states_;
  snapshot.travel_m = travel_m_;
  snapshot.tour_legs_m = tour_legs_m_;
  snapshot.robot_speed_mps = config_.robot_speed_mps;
  snapshot.mean_service_time = config_.mean_stop_service;
  snapshot.waiting_robots = std::span<const WaitingRobot>(waiting_robots_);
  ++counters_.policy_decisions;
  const DwellDecision decision = decide(config_.policy, snapshot);
  const auto* skip = std::get_if<SkipTo>(&decision);
  PolicyAsked asked{
      RobotId{r}, SiteId{robot.stops.front().site}, id_if<PickerId>(robot.claimed_by), {}};
  asked.decision.max_dwell = effective_max_dwell(config_.policy, snapshot.load);
  asked.decision.rule = config_.policy.rule;
  if (skip) {
    // The scores behind the choice, for the record (the policy is pure, so
    // scoring again gives the numbers it chose by).
    asked.decision.skipped = true;
    asked.decision.chosen = SiteId{robot.stops[skip->chosen].site};
    std::vector<RegionStats> stats;
    for (size_t i = 1; i < items_.size(); ++i)
      stats.push_back(region_stats(items_[i].position, config_.policy.region_radius_m,
                                   items_[i].region_free_area_m2, other_robots_, picker_points_,
                                   active_points_));
    const std::vector<double> scores = decision_scores(config_.policy, snapshot, stats);
    for (size_t i = 0; i < scores.size(); ++i)
      asked.decision.candidates.push_back(
          CandidateScore{SiteId{robot.stops[i + 1].site}, scores[i]});
  }
  out.emplace_back(std::move(asked));
  if (!skip) {
    // Keep waiting; the policy says when to ask again, if ever (¶0064-0065).
    const auto& wait = std::get<KeepWaiting>(decision);
    if (wait.recheck_after) {
      robot.dwell_timer = now + std::max(Millis{1}, *wait.recheck_after);
      out.emplace_back(SetTimer{TimerKey{TimerKind::kDwellCheck, RobotId{r}}, *robot.dwell_timer});
    }
    return;
  }
  cancel_timers(r, out);
  leave_unserved(r, skip->new_sequence, /*tell=*/true, out);
}

void Controller::leave_unserved(uint32_t r, const std::vector<size_t>& new_sequence, bool tell,
                                std::vector<Command>& out) {
  RobotRec& robot = robots_[r];
  const int32_t walker = robot.claimed_by;
  if (tell)
    out.emplace_back(
        LeaveStop{RobotId{r}, SiteId{robot.stops.front().site}, id_if<PickerId>(walker)});
  Stop& left = robot.stops.front();
  ++left.times_skipped;
  for (const uint32_t l : left.lines)
    lines_[l].times_skipped = static_cast<uint16_t>(
        std::min<int>(left.times_skipped, std::numeric_limits<uint16_t>::max()));
  ++counters_.skips;
  std::vector<Stop> reordered;
  reordered.reserve(robot.stops.size());
  for (size_t idx : new_sequence) reordered.push_back(std::move(robot.stops[idx]));
  robot.stops = std::move(reordered);
  remove_waiting(r);
  robot.claimed_by = -1;
  proceed(r, out);
  if (walker >= 0) {
    // The picker walking to it is redirected.
    pickers_[static_cast<size_t>(walker)].robot = -1;
    picker_free(static_cast<uint32_t>(walker), out);
  }
}

// -------------------------------------------------------- out of service ----

Status Controller::on(const RobotOutOfService& e, std::vector<Command>& out) {
  if (!known(e.robot)) return unknown_robot(e.robot, "robot_out_of_service");
  const uint32_t r = e.robot.value;
  RobotRec& robot = robots_[r];
  if (robot.state == RobotState::kOutOfService || robot.out_pending)
    return Error{fmt::format("robot_out_of_service: robot {} is {}: expected a robot in service", r,
                             robot.out_pending ? "already leaving service once its stop is served"
                                               : "already out of service")};
  if (robot.state == RobotState::kBeingPicked) {
    // The picker is at its totes: the stop is finished first.
    robot.out_pending = true;
    return {};
  }
  take_out(r, out);
  return {};
}

void Controller::take_out(uint32_t r, std::vector<Command>& out) {
  RobotRec& robot = robots_[r];
  switch (robot.state) {
    case RobotState::kParked:
      idle_robots_.erase(std::find(idle_robots_.begin(), idle_robots_.end(), r));
      break;
    case RobotState::kQueuedForInduction:
      --induction_queued_;
      break;
    case RobotState::kDwelling:
      cancel_timers(r, out);
      remove_waiting(r);
      break;
    default:
      break;
  }
  const int32_t walker = robot.claimed_by;
  robot.claimed_by = -1;
  robot.out_pending = false;
  robot.visible_to_all = false;
  robot.stops.clear();
  // Orders with open lines and nothing picked go back to the queue under
  // their old key (received time), so ahead of every order of their
  // priority received since. An order with a unit in its totes stays: its
  // open lines wait for it (the robot's stops are rebuilt when it is back).
  RobotTakenOut notice{RobotId{r}, {}};
  std::vector<uint32_t> kept;
  for (uint32_t o : robot.orders) {
    OrderRec& rec = orders_[o];
    if (rec.lines_open == 0 || holds_units(rec)) {
      for (uint32_t l = rec.first_line; l < rec.first_line + rec.line_count; ++l)
        if (lines_[l].state == LineState::kPicking) lines_[l].state = LineState::kAssigned;
      kept.push_back(o);
      continue;
    }
    for (uint32_t l = rec.first_line; l < rec.first_line + rec.line_count; ++l)
      if (lines_[l].state == LineState::kAssigned || lines_[l].state == LineState::kPicking) {
        lines_[l].state = LineState::kQueued;
        lines_[l].times_skipped = 0;  // a new robot, a new tour
      }
    rec.state = OrderState::kQueued;
    rec.robot = -1;
    rec.assigned_at.reset();
    pending_.insert({-rec.priority, rec.received.count(), o});
    notice.requeued.push_back(OrderId{o});
  }
  for (uint32_t o : kept) notice.kept.push_back(OrderId{o});
  robot.orders = std::move(kept);
  robot.state = RobotState::kOutOfService;
  ++counters_.robots_out_of_service;
  counters_.orders_requeued += notice.requeued.size();
  out.emplace_back(std::move(notice));
  if (walker >= 0) {
    // The picker walking to it is redirected, as after a skip.
    pickers_[static_cast<size_t>(walker)].robot = -1;
    picker_free(static_cast<uint32_t>(walker), out);
  }
  wake_idle_robots(out);
}

Status Controller::on(const RobotBackInService& e, std::vector<Command>& out) {
  if (!known(e.robot)) return unknown_robot(e.robot, "robot_back_in_service");
  const uint32_t r = e.robot.value;
  RobotRec& robot = robots_[r];
  if (robot.out_pending) {
    // Back before its stop was served: it never left service.
    robot.out_pending = false;
    return {};
  }
  if (robot.state != RobotState::kOutOfService)
    return Error{fmt::format("robot_back_in_service: robot {} is {}: expected out_of_service", r,
                             to_string(robot.state))};
  if (e.site && e.site->value >= site_->site_count())
    return Error{fmt::format("robot_back_in_service: robot {}: site {}: expected a site below {}",
                             r, e.site->value, site_->site_count())};
  if (e.site) robot.site = e.site->value;
  // Units of orders cancelled meanwhile go to packing first unless it has
  // orders still to take at induction (reserved for it by a restart, their
  // units in its totes too): their tour ends at packing anyway.
  if (!robot.orders.empty() || (!robot.cancelled_aboard.empty() && robot.reserved.empty())) {
    tour_from_here(r, out);  // the open lines of the orders it kept
  } else {
    robot.state = RobotState::kDrivingToInduction;
    robot.site = choose_induction(r, robot.site);
    out.emplace_back(DriveTo{e.robot, SiteId{robot.site}, Destination::kInduction});
  }
  return {};
}

Status Controller::on(const CancelledUnitsAboard& e, std::vector<Command>& out) {
  if (!known(e.robot)) return unknown_robot(e.robot, "cancelled_units_aboard");
  const uint32_t r = e.robot.value;
  RobotRec& robot = robots_[r];
  if (e.orders.empty())
    return Error{fmt::format("cancelled_units_aboard: robot {}: expected at least one order", r)};
  // Not once its totes are loaded: they may all be full.
  const bool before_loading = robot.state == RobotState::kParked ||
                              robot.state == RobotState::kOutOfService ||
                              robot.state == RobotState::kQueuedForInduction ||
                              robot.state == RobotState::kDrivingToInduction;
  if (!before_loading || (robot.state == RobotState::kOutOfService && !robot.orders.empty()))
    return Error{fmt::format(
        "cancelled_units_aboard: robot {} is {}{}: expected it parked, out of service with no "
        "order set, queued for induction or driving there (its totes not yet loaded)",
        r, to_string(robot.state), robot.orders.empty() ? "" : " with an order set")};
  for (size_t i = 0; i < e.orders.size(); ++i) {
    const OrderId o = e.orders[i];
    const bool twice =
        std::find(e.orders.begin(), e.orders.begin() + static_cast<std::ptrdiff_t>(i), o) !=
            e.orders.begin() + static_cast<std::ptrdiff_t>(i) ||
        std::find(robot.cancelled_aboard.begin(), robot.cancelled_aboard.end(), o.value) !=
            robot.cancelled_aboard.end();
    if (twice)
      return Error{
          fmt::format("cancelled_units_aboard: robot {}: order {} is named twice", r, o.value)};
    if (known(o) && orders_[o.value].state != OrderState::kCancelled)
      return Error{fmt::format(
          "cancelled_units_aboard: robot {}: order {} ('{}') is {}: expected a cancelled order", r,
          o.value, orders_[o.value].external_id, to_string(orders_[o.value].state))};
  }
  for (OrderId o : e.orders) robot.cancelled_aboard.push_back(o.value);
  // Called to induction, or on its way there: its totes take fewer orders
  // (RobotAtInduction), and the tour ends at packing; out of service, it
  // goes there once back.
  if (robot.state != RobotState::kParked || !robot.reserved.empty()) return {};
  // Parked with nothing to take: to packing now, from where it stands (the
  // nearest station, or by the station rule), and no order set before.
  idle_robots_.erase(std::find(idle_robots_.begin(), idle_robots_.end(), r));
  tour_from_here(r, out);
  return {};
}

// ---------------------------------------------------------------- pickers ----

int Controller::zone_of(uint32_t site) const {
  const auto zone = zones_.zone_of_site(SiteId{site});
  return zone ? static_cast<int>(zone->value) : -1;
}

bool Controller::eligible(const PickerRec& picker, Point2 picker_pos, uint32_t r) const {
  const RobotRec& robot = robots_[r];
  switch (config_.awareness) {
    case PickerAwareness::kAll:
      return true;
    case PickerAwareness::kZone: {
      const int zone = zone_of(robot.site);
      return zone < 0 || zone == picker.zone;
    }
    case PickerAwareness::kVisibility:
      return robot.visible_to_all ||
             distance(picker_pos, site_->point(robot.site)) <= config_.visibility_radius_m;
  }
  return true;
}

void Controller::set_picker_site(uint32_t p, uint32_t site) {
  pickers_[p].site = site;
  pickers_[p].point = site_->point(site);
  index_picker(p);
}

std::pair<int, int> Controller::bucket_cell(Point2 point) const {
  const int cx = static_cast<int>((point.x - bucket_origin_.x) / kBucketM);
  const int cy = static_cast<int>((point.y - bucket_origin_.y) / kBucketM);
  return {std::clamp(cx, 0, bucket_columns_ - 1), std::clamp(cy, 0, bucket_rows_ - 1)};
}

void Controller::index_picker(uint32_t p) {
  PickerRec& picker = pickers_[p];
  int32_t want = -1;
  if (picker.known && picker.state == PickerState::kIdle) {
    const auto [cx, cy] = bucket_cell(picker.point);
    want = cy * bucket_columns_ + cx;
  }
  if (want == picker.bucket) return;
  if (picker.bucket >= 0) {
    std::vector<uint32_t>& from = idle_buckets_[static_cast<size_t>(picker.bucket)];
    const uint32_t last = from.back();
    from[picker.slot] = last;
    pickers_[last].slot = picker.slot;
    from.pop_back();
    if (want < 0) {
      const uint32_t last_idle = idle_list_.back();
      idle_list_[picker.list_slot] = last_idle;
      pickers_[last_idle].list_slot = picker.list_slot;
      idle_list_.pop_back();
    }
  } else {
    picker.list_slot = static_cast<uint32_t>(idle_list_.size());
    idle_list_.push_back(p);
  }
  if (want >= 0) {
    std::vector<uint32_t>& to = idle_buckets_[static_cast<size_t>(want)];
    picker.slot = static_cast<uint32_t>(to.size());
    to.push_back(p);
  }
  picker.bucket = want;
}

void Controller::robot_needs_help(uint32_t r, std::vector<Command>& out) {
  // Nearest eligible idle picker by exact distance; ties by id; none if every
  // one is unreachable. The straight line between the two sites' points, less
  // the diagonal of a grid cell (each point lies in its cell, whose centre the
  // search starts from), is at most the grid distance: a grid step costs at
  // least its Euclidean length (kDiagonal rounds sqrt 2 up); the factor
  // covers rounding. So only a picker whose bound is at most the best exact
  // distance found so far can still be nearest, and the idle buckets are
  // searched in rings around the robot's bucket: ring k is at least
  // (k - 1) * kBucketM away, and the search ends at the first ring whose
  // bound exceeds the best distance. Every picker that could win is read, so
  // the answer is the scan of every idle picker's, whatever the order.
  const bool visibility = config_.awareness == PickerAwareness::kVisibility;
  const SiteId site{robots_[r].site};
  const Point2 at = site_->point(site.value);
  const double slack = site_->grid().resolution() * std::sqrt(2.0);
  auto bound = [&](double metres) { return std::max(0.0, (metres - slack) * (1.0 - 1e-6)); };
  int32_t best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  auto consider = [&](uint32_t p) {
    const PickerRec& picker = pickers_[p];
    // Idle: it stands where it was last sent (or logged in, or was seen).
    if (!eligible(picker, visibility ? picker.point : Point2{}, r)) return;
    // sqrt, not hypot (several times slower): it only prunes, and the
    // bound's factor covers any last-place difference.
    const double dx = picker.point.x - at.x, dy = picker.point.y - at.y;
    if (bound(std::sqrt(dx * dx + dy * dy)) > best_d) return;
    const double d = site_->distance(picker.site, site.value);
    if (d < best_d || (best >= 0 && d == best_d && static_cast<int32_t>(p) < best)) {
      best_d = d;
      best = static_cast<int32_t>(p);
    }
  };
  // Few idle pickers (a small site, a busy shift): reading them all is
  // cheaper than visiting empty buckets.
  if (idle_list_.size() * 8 < idle_buckets_.size()) {
    for (uint32_t p : idle_list_) consider(p);
    if (best >= 0) send_picker(static_cast<uint32_t>(best), r, out);
    return;
  }
  auto consider_bucket = [&](int cx, int cy) {
    for (uint32_t p : idle_buckets_[static_cast<size_t>(cy * bucket_columns_ + cx)]) consider(p);
  };
  const auto [rx, ry] = bucket_cell(at);
  const int rings = std::max({rx, ry, bucket_columns_ - 1 - rx, bucket_rows_ - 1 - ry});
  for (int k = 0; k <= rings; ++k) {
    if (bound((k - 1) * kBucketM) > best_d) break;
    const int x0 = rx - k, x1 = rx + k, y0 = ry - k, y1 = ry + k;
    for (int cx = std::max(x0, 0); cx <= std::min(x1, bucket_columns_ - 1); ++cx) {
      if (y0 >= 0) consider_bucket(cx, y0);
      if (k > 0 && y1 < bucket_rows_) consider_bucket(cx, y1);
    }
    for (int cy = std::max(y0 + 1, 0); cy <= std::min(y1 - 1, bucket_rows_ - 1); ++cy) {
      if (x0 >= 0) consider_bucket(x0, cy);
      if (k > 0 && x1 < bucket_columns_) consider_bucket(x1, cy);
    }
  }
  if (best >= 0) send_picker(static_cast<uint32_t>(best), r, out);
}

void Controller::remove_waiting(uint32_t r) {
  RobotRec& robot = robots_[r];
  if (!robot.waiting) return;
  robot.waiting = false;
  // waiting_ is in dwell-start order (ties in any order): search, then scan
  // the robots that started dwelling at the same instant.
  auto it = std::lower_bound(waiting_.begin(), waiting_.end(), robot.dwell_start,
                             [this](uint32_t a, Millis t) { return robots_[a].dwell_start < t; });
  while (it != waiting_.end() && *it != r && robots_[*it].dwell_start == robot.dwell_start) ++it;
  if (it == waiting_.end() || *it != r) it = std::find(waiting_.begin(), waiting_.end(), r);
  assert(it != waiting_.end());
  waiting_.erase(it);
}

void Controller::add_waiting(uint32_t r) {
  RobotRec& robot = robots_[r];
  if (robot.waiting) return;
  robot.waiting = true;
  // Kept in dwell-start order (then id), as arrivals append it.
  auto at = std::upper_bound(waiting_.begin(), waiting_.end(), r, [this](uint32_t a, uint32_t b) {
    return std::pair(robots_[a].dwell_start, a) < std::pair(robots_[b].dwell_start, b);
  });
  waiting_.insert(at, r);
}

void Controller::send_picker(uint32_t p, uint32_t r, std::vector<Command>& out) {
  PickerRec& picker = pickers_[p];
  picker.state = PickerState::kWalking;
  index_picker(p);
  picker.robot = static_cast<int32_t>(r);
  set_picker_site(p, robots_[r].site);  // where it will stand
  robots_[r].claimed_by = static_cast<int32_t>(p);
  remove_waiting(r);
  ++counters_.dispatches;
  out.emplace_back(SendPicker{PickerId{p}, RobotId{r}, SiteId{robots_[r].site}});
}

void Controller::picker_free(uint32_t p, std::vector<Command>& out) {
  PickerRec& picker = pickers_[p];
  const bool visibility = config_.awareness == PickerAwareness::kVisibility;
  const Point2 pos = visibility ? picker_point(p) : Point2{};
  int32_t best = -1;
  double best_key = std::numeric_limits<double>::infinity();
  for (uint32_t r : waiting_) {
    if (!eligible(picker, pos, r)) continue;
    const double key = config_.dispatch == PickerDispatch::kNearest
                           ? picker_distance(p, robots_[r].site)
                           : static_cast<double>(robots_[r].dwell_start.count());
    // waiting_ is in dwell-start order (equal starts in the order the robots
    // began to wait), so strict < settles a tie of distances for the robot
    // that has waited longest: by id instead, the
    // pickers of a busy face kept serving the low ids while a high id waited
    // for hours (M/M/10 at rho 0.9: a longest wait of 6,971 s where FIFO gives
    // about 700 s, and p99 680 s against 252 s).
    if (key < best_key) {
      best_key = key;
      best = static_cast<int32_t>(r);
    }
  }
  if (best >= 0) {
    send_picker(p, static_cast<uint32_t>(best), out);
    return;
  }
  if (picker.state == PickerState::kWalking) {
    // Nobody to serve: walk on to where the robot was, then stand there.
    picker.state = PickerState::kFinishingWalk;
    index_picker(p);
    picker.robot = -1;
    out.emplace_back(StandBy{PickerId{p}});
  }
}

Status Controller::on(const PickerLoggedIn& e, std::vector<Command>& out) {
  if (e.picker.value >= kMaxId)
    return Error{fmt::format("picker_logged_in: picker id {}: expected a dense id below {}",
                             e.picker.value, kMaxId)};
  if (e.picker.value < pickers_.size() && pickers_[e.picker.value].known &&
      pickers_[e.picker.value].state != PickerState::kLoggedOut)
    return Error{fmt::format("picker_logged_in: picker {} is already logged in (zone {})",
                             e.picker.value, pickers_[e.picker.value].zone)};
  if (static_cast<int>(e.zone.value) >= zones_.zones())
    return Error{fmt::format("picker_logged_in: picker {}: zone {}: expected a zone in 0..{}",
                             e.picker.value, e.zone.value, zones_.zones() - 1)};
  const uint32_t site = e.site ? e.site->value : static_cast<uint32_t>(site_->induction_site());
  if (site >= site_->site_count())
    return Error{fmt::format("picker_logged_in: picker {}: site {}: expected a site below {}",
                             e.picker.value, site, site_->site_count())};
  if (e.picker.value >= pickers_.size()) pickers_.resize(static_cast<size_t>(e.picker.value) + 1);
  PickerRec& picker = pickers_[e.picker.value];
  picker.known = true;
  picker.state = PickerState::kIdle;
  index_picker(e.picker.value);
  picker.zone = static_cast<int>(e.zone.value);
  picker.robot = -1;
  set_picker_site(e.picker.value, site);
  ++pickers_on_shift_;
  picker_free(e.picker.value, out);
  return {};
}

Status Controller::on(const PickerLoggedOut& e, std::vector<Command>& out) {
  if (!known(e.picker)) return unknown_picker(e.picker, "picker_logged_out");
  const uint32_t p = e.picker.value;
  PickerRec& picker = pickers_[p];
  if (picker.state == PickerState::kLoggedOut)
    return Error{fmt::format("picker_logged_out: picker {} is not logged in", p)};
  if (picker.state == PickerState::kPicking)
    return Error{
        fmt::format("picker_logged_out: picker {} is picking at robot {}: confirm or report its "
                    "lines short first",
                    p, picker.robot)};
  const int32_t abandoned = picker.state == PickerState::kWalking ? picker.robot : -1;
  picker.state = PickerState::kLoggedOut;
  index_picker(p);
  picker.robot = -1;
  --pickers_on_shift_;
  if (abandoned >= 0) {
    // The robot it walked to waits for someone else.
    const auto r = static_cast<uint32_t>(abandoned);
    robots_[r].claimed_by = -1;
    add_waiting(r);
    robot_needs_help(r, out);
  }
  return {};
}

Status Controller::on(const PickerZoneChanged& e, std::vector<Command>& out) {
  if (!known(e.picker)) return unknown_picker(e.picker, "picker_zone_changed");
  const uint32_t p = e.picker.value;
  PickerRec& picker = pickers_[p];
  if (picker.state == PickerState::kLoggedOut)
    return Error{fmt::format("picker_zone_changed: picker {} is not logged in", p)};
  if (static_cast<int>(e.zone.value) >= zones_.zones())
    return Error{fmt::format("picker_zone_changed: picker {}: zone {}: expected a zone in 0..{}", p,
                             e.zone.value, zones_.zones() - 1)};
  picker.zone = static_cast<int>(e.zone.value);
  // Idle, it may see a robot of its new zone that waits now; busy, the zone
  // is asked at its next dispatch (picker_free after the task).
  if (picker.state == PickerState::kIdle) picker_free(p, out);
  return {};
}

Status Controller::on(const PickerSeen& e, std::vector<Command>& out) {
  if (!known(e.picker)) return unknown_picker(e.picker, "picker_seen");
  const uint32_t p = e.picker.value;
  PickerRec& picker = pickers_[p];
  if (picker.state != PickerState::kIdle)
    return Error{
        fmt::format("picker_seen: picker {} is {}: expected idle (the world tracks a picker "
                    "in motion; a picking one is at its robot)",
                    p, to_string(picker.state))};
  if (e.site.value >= site_->site_count())
    return Error{fmt::format("picker_seen: picker {}: site {}: expected a site below {}", p,
                             e.site.value, site_->site_count())};
  set_picker_site(p, e.site.value);
  // From where it stands now it may see a robot it did not see before
  // (awareness: visibility; elsewhere an idle picker knows of no waiting robot).
  picker_free(p, out);
  return {};
}

Status Controller::on(const PickerArrived& e, std::vector<Command>& out) {
  if (!known(e.picker)) return unknown_picker(e.picker, "picker_arrived");
  const uint32_t p = e.picker.value;
  PickerRec& picker = pickers_[p];
  if (picker.state == PickerState::kFinishingWalk) {
    picker.state = PickerState::kIdle;
    index_picker(p);
    picker_free(p, out);
    return {};
  }
  if (picker.state != PickerState::kWalking)
    return Error{fmt::format("picker_arrived: picker {} is {}: expected walking", p,
                             to_string(picker.state))};
  const auto r = static_cast<uint32_t>(picker.robot);
  RobotRec& robot = robots_[r];
  if (robot.state != RobotState::kDwelling || robot.claimed_by != static_cast<int32_t>(p))
    return Error{
        fmt::format("picker_arrived: picker {} was sent to robot {}, which is {}: expected it "
                    "dwelling for this picker",
                    p, r, to_string(robot.state))};
  // Dwell ends: service of every line at this stop.
  cancel_timers(r, out);
  robot.state = RobotState::kBeingPicked;
  picker.state = PickerState::kPicking;
  index_picker(p);
  for (uint32_t l : robot.stops.front().lines) {
    lines_[l].state = LineState::kPicking;
    OrderRec& rec = orders_[lines_[l].order];
    if (rec.state == OrderState::kAssigned) rec.state = OrderState::kPicking;
  }
  out.emplace_back(StartPicking{e.picker, RobotId{r}});
  return {};
}

Status Controller::check_line_at_stop(uint32_t p, LineId line, const char* event) const {
  const PickerRec& picker = pickers_[p];
  if (picker.state != PickerState::kPicking)
    return Error{
        fmt::format("{}: picker {} is {}: expected picking", event, p, to_string(picker.state))};
  if (line.value >= lines_.size() || !lines_.held(line.value))
    return Error{fmt::format("{}: line {} is unknown", event, line.value)};
  const Stop& stop = robots_[static_cast<size_t>(picker.robot)].stops.front();
  if (std::find(stop.lines.begin(), stop.lines.end(), line.value) == stop.lines.end())
    return Error{
        fmt::format("{}: line {} is not at the stop the picker serves (robot {}, fiducial {})",
                    event, line.value, picker.robot, site_->fiducial(stop.site).value)};
  if (lines_[line.value].state != LineState::kPicking)
    return Error{fmt::format("{}: line {} is {}: expected picking", event, line.value,
                             to_string(lines_[line.value].state))};
  return {};
}

void Controller::finish_line(LineRec& line, LineState state, int64_t picked) {
  line.state = state;
  line.picked = picked;
  OrderRec& rec = orders_[line.order];
  if (--rec.lines_open == 0) rec.state = OrderState::kPicked;
}

Status Controller::on(const StopServed& e, std::vector<Command>& out) {
  if (!known(e.picker)) return unknown_picker(e.picker, "stop_served");
  const uint32_t p = e.picker.value;
  PickerRec& picker = pickers_[p];
  if (picker.state != PickerState::kPicking)
    return Error{
        fmt::format("stop_served: picker {} is {}: expected picking", p, to_string(picker.state))};
  for (uint32_t l : robots_[static_cast<size_t>(picker.robot)].stops.front().lines)
    if (lines_[l].state == LineState::kPicking)
      finish_line(lines_[l], LineState::kPicked, lines_[l].quantity);
  complete_stop(p, out, e.then_logs_out);
  return {};
}

Status Controller::on(const LineConfirmed& e, std::vector<Command>& out) {
  if (!known(e.picker)) return unknown_picker(e.picker, "line_confirmed");
  const uint32_t p = e.picker.value;
  if (auto st = check_line_at_stop(p, e.line, "line_confirmed"); !st) return st;
  LineRec& line = lines_[e.line.value];
  finish_line(line, LineState::kPicked, line.quantity);
  const Stop& stop = robots_[static_cast<size_t>(pickers_[p].robot)].stops.front();
  if (std::none_of(stop.lines.begin(), stop.lines.end(),
                   [this](uint32_t l) { return lines_[l].state == LineState::kPicking; }))
    complete_stop(p, out);
  return {};
}

Status Controller::on(const LineShort& e, std::vector<Command>& out) {
  if (!known(e.picker)) return unknown_picker(e.picker, "line_short");
  const uint32_t p = e.picker.value;
  if (auto st = check_line_at_stop(p, e.line, "line_short"); !st) return st;
  LineRec& line = lines_[e.line.value];
  if (e.picked_quantity < 0 || e.picked_quantity >= line.quantity)
    return Error{fmt::format(
        "line_short: line {}: picked_quantity: expected 0..{} (fewer than the {} ordered), "
        "got {}",
        e.line.value, line.quantity - 1, line.quantity, e.picked_quantity)};
  finish_line(line, LineState::kShort, e.picked_quantity);
  const Stop& stop = robots_[static_cast<size_t>(pickers_[p].robot)].stops.front();
  if (std::none_of(stop.lines.begin(), stop.lines.end(),
                   [this](uint32_t l) { return lines_[l].state == LineState::kPicking; }))
    complete_stop(p, out);
  return {};
}

void Controller::complete_stop(uint32_t p, std::vector<Command>& out, bool then_logs_out) {
  PickerRec& picker = pickers_[p];
  const auto r = static_cast<uint32_t>(picker.robot);
  RobotRec& robot = robots_[r];
  robot.claimed_by = -1;
  robot.stops.erase(robot.stops.begin());
  if (robot.out_pending) {
    take_out(r, out);
  } else {
    proceed(r, out);
  }
  picker.robot = -1;
  if (then_logs_out) {
    picker.state = PickerState::kLoggedOut;
    index_picker(p);
    --pickers_on_shift_;
    return;
  }
  picker.state = PickerState::kIdle;
  index_picker(p);
  picker_free(p, out);
}

// ---------------------------------------------------------------- queries ----

std::optional<LineView> Controller::line(LineId id) const {
  if (id.value >= lines_.size() || !lines_.held(id.value)) return std::nullopt;
  const LineRec& l = lines_[id.value];
  if (!known(OrderId{l.order})) return std::nullopt;
  return LineView{id,         l.index,    site_->warehouse().slotting.skus()[l.sku],
                  l.quantity, l.function, SiteId{l.site},
                  l.state,    l.picked};
}

std::optional<OrderView> Controller::order(OrderId id) const {
  if (!known(id)) return std::nullopt;
  const OrderRec& rec = orders_[id.value];
  OrderView view;
  view.id = id;
  view.external_id = rec.external_id;
  view.priority = rec.priority;
  view.due = rec.due;
  view.received_at = rec.received;
  view.state = rec.state;
  view.robot = id_if<RobotId>(rec.robot);
  view.assigned_at = rec.assigned_at;
  view.packed_at = rec.packed_at;
  for (uint32_t l = rec.first_line; l < rec.first_line + rec.line_count; ++l)
    view.lines.push_back(*line(LineId{l}));
  return view;
}

std::optional<RobotView> Controller::robot(RobotId id) const {
  if (id.value >= robots_.size() || !robots_[id.value].known) return std::nullopt;
  const RobotRec& rec = robots_[id.value];
  RobotView view;
  view.id = id;
  view.state = rec.state;
  view.site = SiteId{rec.site};
  for (uint32_t o : rec.orders) view.orders.push_back(OrderId{o});
  for (const Stop& st : rec.stops) view.stops.push_back(SiteId{st.site});
  view.packing = SiteId{rec.packing};
  view.picker = id_if<PickerId>(rec.claimed_by);
  view.dwell_start = rec.dwell_start;
  for (uint32_t o : rec.cancelled_aboard) view.cancelled_aboard.push_back(OrderId{o});
  return view;
}

std::optional<PickerView> Controller::picker(PickerId id) const {
  if (id.value >= pickers_.size() || !pickers_[id.value].known) return std::nullopt;
  const PickerRec& rec = pickers_[id.value];
  PickerView view;
  view.id = id;
  view.state = rec.state;
  view.zone = ZoneId{static_cast<uint32_t>(rec.zone)};
  view.robot = id_if<RobotId>(rec.robot);
  if (rec.robot >= 0) view.heading_to = SiteId{robots_[static_cast<size_t>(rec.robot)].site};
  return view;
}

std::optional<StopView> Controller::current_stop(RobotId id) const {
  if (!known(id) || robots_[id.value].stops.empty()) return std::nullopt;
  const Stop& stop = robots_[id.value].stops.front();
  StopView view;
  view.site = SiteId{stop.site};
  view.fiducial = site_->fiducial(stop.site);
  view.times_skipped = stop.times_skipped;
  view.lines = static_cast<int>(stop.lines.size());
  for (uint32_t l : stop.lines) view.units += lines_[l].quantity;
  return view;
}

std::optional<StopLine> Controller::stop_line(RobotId id, size_t index) const {
  if (!known(id) || robots_[id.value].stops.empty()) return std::nullopt;
  const Stop& stop = robots_[id.value].stops.front();
  if (index >= stop.lines.size()) return std::nullopt;
  const uint32_t l = stop.lines[index];
  const LineRec& line = lines_[l];
  return StopLine{LineId{l},     OrderId{line.order}, line.index,
                  line.quantity, line.function,       line.state};
}

std::optional<Task> Controller::task(PickerId id) const {
  if (id.value >= pickers_.size() || !pickers_[id.value].known || pickers_[id.value].robot < 0)
    return std::nullopt;
  const PickerRec& picker = pickers_[id.value];
  const auto r = static_cast<uint32_t>(picker.robot);
  const Stop& stop = robots_[r].stops.front();
  const Warehouse& w = site_->warehouse();
  Task task;
  task.robot = RobotId{r};
  task.at_robot = picker.state == PickerState::kPicking;
  task.site = SiteId{stop.site};
  task.fiducial = site_->fiducial(stop.site);
  task.pose = w.fiducials.all()[stop.site].pose;
  task.aisle = site_->place(stop.site).aisle;
  for (uint32_t l : stop.lines) {
    const LineRec& line = lines_[l];
    const std::string& sku = w.slotting.skus()[line.sku];
    auto bins = w.slotting.bins_of(sku);
    task.lines.push_back(TaskLine{LineId{l}, OrderId{line.order}, orders_[line.order].external_id,
                                  sku, bins && !bins->empty() ? bins->front()->bin : std::string{},
                                  line.quantity, line.function, line.state});
  }
  return task;
}

}  // namespace fleetpick::controller
