#include "fleetpick/live/live_site.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <utility>

#include "fleetpick/orders/stream.h"
#include "fleetpick/server/json_io.h"

namespace fleetpick::live {

namespace ctl = fleetpick::controller;
namespace srv = fleetpick::server;
using srv::ErrorKind;
using srv::ServiceError;

namespace {

// The dashboard's sparklines: a point per 5 s of site time over an hour.
constexpr Millis kKpiSampleInterval{5'000};
constexpr Millis kKpiHistorySpan{3'600'000};

// Far enough that a live site never reaches it (about 292 years).
constexpr Millis kEndless{std::numeric_limits<int64_t>::max() / 4};

srv::RobotState to_service(ctl::RobotState s) {
  switch (s) {
    case ctl::RobotState::kParked:
      return srv::RobotState::kIdle;
    case ctl::RobotState::kQueuedForInduction:
    case ctl::RobotState::kInducting:
      return srv::RobotState::kInducting;
    case ctl::RobotState::kDrivingToStop:
    case ctl::RobotState::kDrivingToPacking:
    case ctl::RobotState::kDrivingToInduction:
      return srv::RobotState::kDriving;
    case ctl::RobotState::kDwelling:
      return srv::RobotState::kWaiting;
    case ctl::RobotState::kBeingPicked:
      return srv::RobotState::kPicking;
    case ctl::RobotState::kAtPacking:
      return srv::RobotState::kPacking;
    case ctl::RobotState::kOutOfService:
      return srv::RobotState::kOffline;
  }
  return srv::RobotState::kIdle;
}

srv::PickerState to_service(ctl::PickerState s) {
  switch (s) {
    case ctl::PickerState::kLoggedOut:
      return srv::PickerState::kLoggedOut;
    case ctl::PickerState::kIdle:
      return srv::PickerState::kIdle;
    case ctl::PickerState::kWalking:
    case ctl::PickerState::kFinishingWalk:
      return srv::PickerState::kWalking;
    case ctl::PickerState::kPicking:
      return srv::PickerState::kPicking;
  }
  return srv::PickerState::kIdle;
}

ServiceError from_store(const store::StoreError& e) {
  switch (e.code) {
    case store::StoreErrc::kInvalidArgument:
      return {ErrorKind::kBadInput, "", e.message, e.expected};
    case store::StoreErrc::kNotFound:
      return {ErrorKind::kNotFound, "", e.message, e.expected};
    case store::StoreErrc::kConflict:
      return {ErrorKind::kConflict, e.field, e.message, e.expected};
    case store::StoreErrc::kUnavailable:
      return {ErrorKind::kUnavailable, "", e.message, e.expected};
    case store::StoreErrc::kIo:
      break;
  }
  return {ErrorKind::kUnavailable, "", "the order store failed: " + e.message, ""};
}

// `expected`: the state that would have been accepted, for the problem's
// "expected" (a conflict is about the state of what the path names, so it
// has no pointer into the request unless `field` says so).
ServiceError conflict(std::string message, std::string expected = "", std::string field = "") {
  return {ErrorKind::kConflict, std::move(field), std::move(message), std::move(expected)};
}

ServiceError not_found(std::string message) {
  return {ErrorKind::kNotFound, "", std::move(message), ""};
}

Millis percentile(std::vector<Millis> values, double q) {
  if (values.empty()) return Millis{0};
  std::sort(values.begin(), values.end());
  // Nearest rank: the smallest value with at least q of the values at or below it.
  const auto rank = static_cast<size_t>(std::ceil(q * static_cast<double>(values.size())));
  return values[std::clamp<size_t>(rank, 1, values.size()) - 1];
}

// The newest audit entry of any of these actions, nullopt if none: what a
// restart restores a state from that several actions change.
Result<std::optional<store::AuditRecord>> newest_audit(
    store::OrderStore& store, std::initializer_list<std::string_view> actions) {
  std::optional<store::AuditRecord> newest;
  for (std::string_view action : actions) {
    auto last = store.last_audit(action);
    if (!last) return Error{"order store: " + last.error().message};
    if (last->has_value() && (!newest || (*last)->sequence > newest->sequence)) newest = **last;
  }
  return newest;
}

// The newest time the store holds (ms since the epoch), nullopt if empty:
// the order changed last (revisions rise in commit order, a line's pick or
// short included) with its newest stamp, and the newest audit entry (a
// priority or due change, a cancel, a log-in). Two index lookups.
Result<std::optional<int64_t>> newest_store_time(store::OrderStore& store) {
  std::optional<int64_t> newest;
  const auto take = [&](std::optional<Millis> t) {
    if (t && (!newest || t->count() > *newest)) newest = t->count();
  };
  auto latest = store.latest_revision();
  if (!latest) return Error{"order store: " + latest.error().message};
  if (*latest > 0) {
    store::OrderListQuery query;
    query.changed_after = *latest - 1;
    query.limit = 1;
    auto last = store.list_orders(query);
    if (!last) return Error{"order store: " + last.error().message};
    for (const store::StoredOrder& o : *last) {
      take(o.received_at);
      take(o.assigned_at);
      take(o.finished_at);
      for (const store::StoredLine& l : o.lines) {
        take(l.picked_at);
        take(l.short_at);
      }
    }
  }
  auto audit = store.audit_log(1);
  if (!audit) return Error{"order store: " + audit.error().message};
  for (const store::AuditRecord& a : *audit) take(a.entry.at);
  return newest;
}

}  // namespace

Result<std::unique_ptr<LiveSite>> LiveSite::create(const sim::Scenario& scenario,
                                                   const SiteModel& site,
                                                   std::unique_ptr<store::OrderStore> store,
                                                   LiveOptions options, spdlog::logger& logger) {
  auto newest = newest_store_time(*store);
  if (!newest) return newest.error();
  auto clock = SiteClock::create(options.speed, *newest);
  if (!clock) return clock.error();
  if (*newest && clock->epoch_ms(Millis{0}) == **newest + 1)
    logger.warn(
        "event=site_clock_continues from={} detail=\"the store's newest time is ahead of the wall "
        "clock (a run at --speed above 1): the site clock carries on from it\"",
        **newest + 1);
  if (options.snapshot_interval < Millis{50})
    return Error{"snapshot interval: expected at least 50 ms"};
  if (options.retire_interval < Millis{1000})
    return Error{"retire interval: expected at least 1 s"};
  if (options.adapter && options.adapter->robot_count() != scenario.robots.count)
    return Error{fmt::format(
        "robots.count: the scenario has {} robots, the {} fleet {}: expected the same number",
        scenario.robots.count, options.adapter->name(), options.adapter->robot_count())};
  sim::WorldOptions world_options;
  world_options.pickers = options.pickers;
  world_options.robots = options.adapter ? sim::RobotMode::kExternal : sim::RobotMode::kSimulated;
  world_options.scenario_orders = false;
  world_options.horizon = options.duration.value_or(kEndless);
  std::unique_ptr<LiveSite> live(
      new LiveSite(scenario, site, std::move(store), std::move(options), *clock, logger));
  auto world = sim::World::create(scenario, site, world_options);
  if (!world) return world.error();
  live->world_ = std::move(world).value();
  LiveSite* self = live.get();
  live->world_->set_observer(
      [self](Millis at, const ctl::Event* event, const ctl::Command* command) {
        self->observe(at, event, command);
      });
  if (RobotAdapter* adapter = live->options_.adapter.get()) {
    // Commands go out under mu_ (every world call holds it); wake the site's
    // thread so that it sees the adapter's new next_report_time().
    live->world_->set_robot_sink([self, adapter](Millis at, const ctl::Command& command) {
      adapter->apply(at, command);
      self->wake_.notify_all();
    });
    live->world_->set_robot_locator([adapter](RobotId robot, Millis now) -> std::optional<Point2> {
      return adapter->robot_position(robot, now);
    });
    adapter->set_plan_source([self](RobotId robot) {
      const auto view = self->world_->controller().robot(robot);
      return view ? RoutePlan{view->stops, view->packing} : RoutePlan{};
    });
    adapter->set_notify([self] {
      // Taking mu_ orders this after the site thread's wait began (or before
      // its next poll), so no wake-up is lost.
      { std::lock_guard lock(self->mu_); }
      self->wake_.notify_all();
    });
  }
  return live;
}

LiveSite::LiveSite(const sim::Scenario& scenario, const SiteModel& site,
                   std::unique_ptr<store::OrderStore> store, LiveOptions options, SiteClock clock,
                   spdlog::logger& logger)
    : scenario_(scenario),
      site_(site),
      store_(std::move(store)),
      options_(std::move(options)),
      clock_(clock),
      logger_(logger),
      hub_(options_.hub),
      recorder_(logger, hub_) {
  const int width_r = scenario.robots.count >= 100 ? 3 : 2;
  for (int r = 0; r < scenario.robots.count; ++r)
    robot_labels_.push_back(fmt::format("R{:0{}}", r + 1, width_r));
  const int width_p = scenario.pickers.count >= 100 ? 3 : 2;
  for (int p = 0; p < scenario.pickers.count; ++p)
    picker_labels_.push_back(fmt::format("P{:0{}}", p + 1, width_p));
  people_logged_in_.assign(static_cast<size_t>(scenario.pickers.count), false);
  people_zone_.assign(static_cast<size_t>(scenario.pickers.count), std::nullopt);
  robot_paused_.assign(static_cast<size_t>(scenario.robots.count), false);
  // The bay people read at a fiducial: that of the first bin there.
  site_bay_number_.assign(site.site_count(), 0);
  const Warehouse& w = site.warehouse();
  for (const BinLocation& bin : w.bins.all()) {
    const auto index = w.fiducials.index_of(bin.fiducial);
    if (index && site_bay_number_[*index] == 0) site_bay_number_[*index] = bin.code.bay;
  }
}

LiveSite::~LiveSite() {
  stop();
  if (options_.adapter) {
    // Before mu_ and wake_ go: the adapter's own threads (joined by its
    // destructor) may still call notify until then.
    options_.adapter->set_notify({});
    options_.adapter.reset();
  }
}

// ------------------------------------------------------------- lifecycle ----

namespace {

// The policy with the members a dwell-settings patch sets replaced; the
// rest (gates, adaptive limits, weights) as it was.
DwellPolicyDef with_patch(DwellPolicyDef policy, const srv::DwellSettingsPatch& patch) {
  if (patch.skipping_enabled) policy.skipping_enabled = *patch.skipping_enabled;
  if (patch.max_dwell) policy.max_dwell = *patch.max_dwell;
  if (patch.rule) policy.rule = *patch.rule;
  return policy;
}

}  // namespace

Status LiveSite::restore_dwell_settings() {
  auto last = store_->last_audit(kDwellSettingsAction);
  if (!last) return Error{"order store: " + last.error().message};
  if (!last->has_value()) return {};
  const store::AuditEntry& entry = (*last)->entry;
  const nlohmann::json detail = nlohmann::json::parse(entry.detail, nullptr, false);
  const auto patch = detail.is_object() && detail.contains("after")
                         ? srv::parse_dwell_patch(detail["after"])
                         : srv::Parsed<srv::DwellSettingsPatch>(std::vector<srv::FieldError>{});
  if (!patch.ok() || !detail.is_object()) {
    // An entry this version cannot read (an older server wrote text): the
    // scenario's settings stand, and the log says so.
    logger_.warn("event=dwell_settings_not_restored audit_seq={} detail={}", (*last)->sequence,
                 srv::log_value(entry.detail));
    return {};
  }
  const DwellPolicyDef policy = with_patch(world_->controller().config().policy, patch.value());
  if (Status st = world_->set_dwell_policy(policy); !st)
    return Error{fmt::format("restoring the dwell settings {} changed at {} by {}: {}",
                             detail["after"].dump(), srv::format_timestamp(entry.at), entry.actor,
                             st.error().message)};
  logger_.info("event=dwell_settings_restored by={} at={} settings={}", srv::log_value(entry.actor),
               srv::format_timestamp(entry.at), srv::log_value(detail["after"].dump()));
  return {};
}

std::string LiveSite::picker_sessions_detail(std::optional<ZoneId> zone) const {
  nlohmann::json logged_in = nlohmann::json::array();
  for (size_t p = 0; p < people_logged_in_.size(); ++p)
    if (people_logged_in_[p])
      logged_in.push_back({{"picker", p},
                           {"zone", people_zone_[p] ? nlohmann::json(people_zone_[p]->value)
                                                    : nlohmann::json(nullptr)}});
  // The zone a logged-out person's tablet offers at the next log in is kept
  // too, so a restart does not forget a supervisor's change.
  nlohmann::json offered = nlohmann::json::array();
  for (size_t p = 0; p < people_logged_in_.size(); ++p)
    if (!people_logged_in_[p] && people_zone_[p])
      offered.push_back({{"picker", p}, {"zone", people_zone_[p]->value}});
  return srv::dump_json({{"zone", zone ? nlohmann::json(zone->value) : nlohmann::json(nullptr)},
                         {"logged_in", std::move(logged_in)},
                         {"logged_out_zones", std::move(offered)}});
}

Status LiveSite::restore_picker_sessions() {
  if (options_.pickers != sim::PickerMode::kExternal) return {};
  auto found = newest_audit(*store_, {kLogInAction, kLogOutAction, kPickerZoneAction});
  if (!found) return found.error();
  if (!*found) return {};
  const std::optional<store::AuditRecord>& newest = *found;
  const store::AuditEntry& entry = newest->entry;
  const nlohmann::json detail = nlohmann::json::parse(entry.detail, nullptr, false);
  if (!detail.is_object() || !detail.contains("logged_in") || !detail["logged_in"].is_array()) {
    // Written by a version that did not keep the sessions: nobody is logged in.
    logger_.warn("event=picker_sessions_not_restored audit_seq={} detail={}", newest->sequence,
                 srv::log_value(entry.detail));
    return {};
  }
  const int zones = world_->controller().zones().zones();
  // The picker a session names, if the site has it; else a warning.
  auto picker_of = [&](const nlohmann::json& session) -> std::optional<uint32_t> {
    const nlohmann::json* picker =
        session.is_object() && session.contains("picker") ? &session["picker"] : nullptr;
    if (picker && picker->is_number_unsigned() &&
        picker->get<uint64_t>() < people_logged_in_.size())
      return picker->get<uint32_t>();
    logger_.warn(
        "event=picker_session_not_restored audit_seq={} session={} reason={}", newest->sequence,
        srv::log_value(session.dump()),
        srv::log_value(fmt::format("the site has pickers 0 to {}", people_logged_in_.size() - 1)));
    return std::nullopt;
  };
  // Its zone, if the site has it; null (the whole site) is no zone.
  auto zone_of = [&](const nlohmann::json& session, uint32_t p) -> std::optional<ZoneId> {
    if (!session.contains("zone") || !session["zone"].is_number_unsigned()) return std::nullopt;
    if (session["zone"].get<uint64_t>() < static_cast<uint64_t>(zones))
      return ZoneId{session["zone"].get<uint32_t>()};
    logger_.warn("event=picker_zone_not_restored picker={} zone={} reason={}", picker_labels_[p],
                 session["zone"].dump(),
                 srv::log_value(fmt::format("the site has zones 0 to {}", zones - 1)));
    return std::nullopt;
  };
  std::vector<std::string> restored;
  for (const nlohmann::json& session : detail["logged_in"]) {
    const std::optional<uint32_t> picker = picker_of(session);
    if (!picker) continue;
    const uint32_t p = *picker;
    const std::optional<ZoneId> zone = zone_of(session, p);
    if (people_logged_in_[p]) continue;
    if (Status st = world_->submit(
            ctl::PickerLoggedIn{PickerId{p}, zone.value_or(ZoneId{0}), std::nullopt});
        !st)
      return Error{fmt::format("restoring the session of picker {}: {}", picker_labels_[p],
                               st.error().message)};
    people_logged_in_[p] = true;
    people_zone_[p] = zone;
    restored.push_back(picker_labels_[p]);
  }
  // Written by a version that kept only the sessions: no zone is offered.
  if (detail.contains("logged_out_zones") && detail["logged_out_zones"].is_array())
    for (const nlohmann::json& offer : detail["logged_out_zones"])
      if (const std::optional<uint32_t> p = picker_of(offer); p && !people_logged_in_[*p])
        people_zone_[*p] = zone_of(offer, *p);
  if (!restored.empty())
    logger_.info("event=picker_sessions_restored pickers={} audit_seq={} at={}",
                 srv::log_value(fmt::format("{}", fmt::join(restored, ","))), newest->sequence,
                 srv::format_timestamp(entry.at));
  return {};
}

std::string LiveSite::robot_pauses_detail() const {
  nlohmann::json paused = nlohmann::json::array();
  for (size_t r = 0; r < robot_paused_.size(); ++r)
    if (robot_paused_[r]) paused.push_back(robot_labels_[r]);
  return srv::dump_json({{"paused", std::move(paused)}});
}

Status LiveSite::restore_robot_pauses() {
  auto found = newest_audit(*store_, {kPauseAction, kResumeAction});
  if (!found) return found.error();
  if (!*found) return {};
  const std::optional<store::AuditRecord>& newest = *found;
  const nlohmann::json detail = nlohmann::json::parse(newest->entry.detail, nullptr, false);
  if (!detail.is_object() || !detail.contains("paused") || !detail["paused"].is_array()) {
    // Written by a version that did not keep the set: every robot runs.
    logger_.warn("event=robot_pauses_not_restored audit_seq={} detail={}", newest->sequence,
                 srv::log_value(newest->entry.detail));
    return {};
  }
  std::vector<std::string> restored;
  for (const nlohmann::json& label : detail["paused"]) {
    const auto it = label.is_string() ? std::find(robot_labels_.begin(), robot_labels_.end(),
                                                  label.get<std::string>())
                                      : robot_labels_.end();
    if (it == robot_labels_.end()) {
      logger_.warn("event=robot_pause_not_restored robot={} reason={}",
                   srv::log_value(label.dump()), srv::log_value("the site has no such robot"));
      continue;
    }
    const RobotId id{static_cast<uint32_t>(it - robot_labels_.begin())};
    RobotAdapter* adapter = options_.adapter.get();
    if (Status st = adapter ? adapter->pause(id, true) : world_->set_robot_paused(id, true); !st) {
      logger_.warn("event=robot_pause_not_restored robot={} reason={}", *it,
                   srv::log_value(st.error().message));
      continue;
    }
    robot_paused_[id.value] = true;
    restored.push_back(*it);
  }
  if (!restored.empty())
    logger_.info("event=robot_pauses_restored robots={} audit_seq={} at={}",
                 srv::log_value(fmt::format("{}", fmt::join(restored, ","))), newest->sequence,
                 srv::format_timestamp(newest->entry.at));
  return {};
}

Result<size_t> LiveSite::start() {
  auto unfinished = store_->load_unfinished();
  if (!unfinished) return Error{"order store: " + unfinished.error().message};
  {
    std::lock_guard lock(mu_);
    if (Status st = restore_dwell_settings(); !st) return st.error();
    if (Status st = restore_picker_sessions(); !st) return st.error();
    if (Status st = restore_robot_pauses(); !st) return st.error();
  }
  size_t recovered = 0;
  {
    std::lock_guard lock(mu_);
    // The store is brought up to date first, in one transaction, and only
    // then are orders admitted: the controller assigns an admitted order at
    // once, and that assignment's write must find the order queued.
    const Millis now{clock_.epoch_ms(world_->now())};
    std::vector<store::OrderEvent> corrections;
    // What the corrections change, for the event stream once they commit: a
    // client that resumes across the restart sees its orders move.
    std::vector<srv::OrderStateChanged> announced;
    std::vector<const store::StoredOrder*> admit;
    // The robot each order with units in its totes is bound to.
    std::vector<std::optional<RobotId>> bound;
    // Per robot, the cancelled orders with units in its totes.
    std::map<uint32_t, std::vector<OrderId>> cancelled_aboard;
    for (store::StoredOrder& order : *unfinished) {
      if (order.state == store::OrderState::kCancelled) {
        // Its units are still on its robot (the store drops the robot at
        // their unload): that robot takes them to packing.
        if (order.robot && order.robot->value < robot_labels_.size()) {
          cancelled_aboard[order.robot->value].push_back(order.id);
          cancelled_aboard_ids_[order.id.value] = order.external_id;
        } else {
          // A robot this site does not have: nobody here can unload them.
          // Said once, in the log and the audit log; the store lets go.
          const std::string robot =
              order.robot ? std::to_string(order.robot->value) : std::string("none");
          logger_.warn("event=cancelled_aboard_not_restored order={} robot={} detail={}",
                       srv::log_value(order.external_id), robot,
                       srv::log_value("units of this cancelled order are on a robot this site "
                                      "does not have: unload them by hand"));
          corrections.push_back(store::CancelledUnitsUnloaded{order.id, now});
          corrections.push_back(store::AuditEntry{
              now, "site", "cancelled_units_not_restored", order.external_id,
              fmt::format("robot {} is not on this site: unload the units of the cancelled order "
                          "by hand",
                          robot)});
        }
        continue;
      }
      const bool any_open = std::any_of(
          order.lines.begin(), order.lines.end(),
          [](const store::StoredLine& l) { return l.state == store::LineState::kOpen; });
      const bool holds_units =
          std::any_of(order.lines.begin(), order.lines.end(),
                      [](const store::StoredLine& l) { return l.picked_quantity > 0; });
      std::optional<RobotId> robot;
      if (order.state == store::OrderState::kAssigned && holds_units && order.robot &&
          order.robot->value < robot_labels_.size())
        robot = order.robot;
      if (!any_open && order.state == store::OrderState::kAssigned && !robot) {
        // Every line was picked or short and no robot is known to hold it:
        // packed now (still assigned, as the store's state machine asks).
        corrections.push_back(store::OrderPacked{order.id, now});
        const ShortCount shorts = short_count(order);
        announced.push_back(
            srv::OrderStateChanged{now, order.id, order.external_id, srv::OrderState::kAssigned,
                                   srv::OrderState::kPacked, shorts.lines, shorts.units});
        continue;
      }
      if (robot) {
        // Units of it are in that robot's totes: it stays assigned to it in
        // the store, and the controller queues it for that robot alone,
        // which takes it at its next induction (none open: on to packing),
        // so one order stays in one robot's totes, over any number of
        // restarts.
        assigned_in_store_.insert(order.id.value);
      } else if (order.state == store::OrderState::kAssigned) {
        // Nothing of it on a robot: back to the queue, for any robot.
        corrections.push_back(store::OrderUnassigned{order.id, now});
        announced.push_back(srv::OrderStateChanged{now, order.id, order.external_id,
                                                   srv::OrderState::kAssigned,
                                                   srv::OrderState::kQueued});
        order.state = store::OrderState::kQueued;
      }
      admit.push_back(&order);
      bound.push_back(robot);
    }
    if (!corrections.empty())
      if (auto st = store_->record(std::move(corrections)); !st)
        return Error{"order store: " + st.error().message};
    for (const srv::OrderStateChanged& change : announced) recorder_.record(change);
    // The orders bound to robots first, then what robots hold of cancelled
    // ones, then the queue's: a robot with cancelled units and no order of
    // its own must be parked when it is told of them (one the queue had
    // called to induction would load orders on top of them).
    std::vector<std::string> bound_to;
    for (size_t i = 0; i < admit.size(); ++i) {
      if (!bound[i]) continue;
      if (auto st = hold_or_admit(*admit[i], bound[i]); !st) return st.error();
      bound_to.push_back(fmt::format("{}:{}", admit[i]->id.value, robot_labels_[bound[i]->value]));
      ++recovered;
    }
    if (!bound_to.empty())
      logger_.info("event=recovered_on_robots orders={}",
                   srv::log_value(fmt::format("{}", fmt::join(bound_to, ","))));
    std::vector<std::string> aboard_on;
    for (auto& [robot, orders] : cancelled_aboard) {
      std::vector<std::string> these;
      for (OrderId o : orders)
        these.push_back(fmt::format("{}:{}", cancelled_aboard_ids_[o.value], robot_labels_[robot]));
      // Refused, the site still starts: the store keeps the robot, so the
      // next start tries again.
      if (Status st = world_->submit(ctl::CancelledUnitsAboard{RobotId{robot}, std::move(orders)});
          !st) {
        logger_.error("event=cancelled_aboard_refused robot={} detail={}", robot_labels_[robot],
                      srv::log_value(st.error().message));
        ++refused_events_;
        continue;
      }
      aboard_on.insert(aboard_on.end(), these.begin(), these.end());
    }
    if (!aboard_on.empty())
      logger_.info("event=cancelled_aboard_restored orders={}",
                   srv::log_value(fmt::format("{}", fmt::join(aboard_on, ","))));
    for (size_t i = 0; i < admit.size(); ++i) {
      if (bound[i]) continue;
      if (auto st = hold_or_admit(*admit[i], std::nullopt); !st) return st.error();
      ++recovered;
    }
  }
  if (recovered > 0) logger_.info("event=recovered orders={}", recovered);
  site_thread_ = std::thread([this] { site_thread(); });
  if (options_.demo_orders) demo_thread_ = std::thread([this] { demo_feed_thread(); });
  retire_thread_ = std::thread([this] { retire_thread(); });
  return recovered;
}

void LiveSite::stop() {
  {
    std::lock_guard lock(mu_);
    if (stopping_ && !site_thread_.joinable() && !demo_thread_.joinable() &&
        !retire_thread_.joinable())
      return;
    stopping_ = true;
  }
  wake_.notify_all();
  retire_wake_.notify_all();
  if (demo_thread_.joinable()) demo_thread_.join();
  if (site_thread_.joinable()) site_thread_.join();
  if (retire_thread_.joinable()) retire_thread_.join();
  hub_.close_all();
  if (auto st = store_->flush(); !st)
    logger_.error("event=store_flush_failed detail={}", srv::log_value(st.error().message));
}

bool LiveSite::wait_until_done() {
  std::unique_lock lock(mu_);
  wake_.wait(lock, [this] { return done_ || stopping_; });
  return done_ && !stopping_;
}

Result<sim::SimResult> LiveSite::finish() {
  std::lock_guard lock(mu_);
  if (!stopping_) return Error{"finish: stop the site first"};
  if (finished_) return Error{"finish: the books are already closed"};
  finished_ = true;
  return world_->finish();
}

void LiveSite::catch_up() {
  Millis t = clock_.now();
  if (options_.duration && t > *options_.duration) t = *options_.duration;
  // t == now() too: events a submit() scheduled at now() are due.
  if (t < world_->now() || !world_failure_.ok()) return;
  release_held(t);
  if (!world_failure_.ok()) return;
  if (Status st = world_->advance_to(t); !st) {
    world_failure_ = st;
    logger_.error("event=world_failed detail={}", srv::log_value(st.error().message));
  }
}

Status LiveSite::hold_or_admit(const store::StoredOrder& order, std::optional<RobotId> for_robot) {
  received_at_.make(order.id.value) = order.received_at;
  if (order.release_at) {
    release_at_[order.id.value] = *order.release_at;
    const Millis release = clock_.site_from_epoch(order.release_at->count());
    // An order a robot holds units of was released already: no hold.
    if (release > world_->now() && !for_robot) {
      held_by_time_.emplace(release, order.id);
      held_[order.id.value] = order;
      return {};
    }
  }
  return admit(order, for_robot);
}

const LiveSite::StoreLine* LiveSite::store_line_of(LineId line) const {
  if (!store_line_.held(line.value) || store_line_.released(line.value) ||
      line.value >= store_line_.size())
    return nullptr;
  return &store_line_[line.value];
}

void LiveSite::drop_order_records(OrderId order) {
  received_at_.release(order.value);
  release_at_.erase(order.value);
  due_.erase(order.value);
  controller_lines_.erase(order.value);
  short_before_start_.erase(order.value);
}

void LiveSite::pass_over(OrderId order) {
  drop_order_records(order);
  if (Status st = world_->pass_over_order(order); !st)
    logger_.warn("event=order_not_passed_over order={} detail={}", order.value,
                 srv::log_value(st.error().message));
}

// A thread of its own: retiring waits for the store (a flush, reads), which
// in an outage takes seconds the site's thread must spend on the robots.
void LiveSite::retire_thread() {
  std::unique_lock lock(mu_);
  while (!stopping_) {
    retire_wake_.wait_for(lock, options_.retire_interval, [this] { return stopping_; });
    if (stopping_) break;
    lock.unlock();
    retire_finished();
    lock.lock();
  }
}

size_t LiveSite::retire_finished() {
  std::vector<OrderId> batch;
  {
    std::lock_guard lock(mu_);
    batch.swap(to_forget_);
  }
  if (batch.empty()) return 0;
  // Everything that finished them was queued before this: durable after it,
  // so that their views from the store are the ones the site showed.
  if (auto st = store_->flush(); !st) {
    logger_.warn("event=retire_postponed orders={} detail={}", batch.size(),
                 srv::log_value(st.error().message));
    std::lock_guard lock(mu_);
    to_forget_.insert(to_forget_.begin(), batch.begin(), batch.end());
    return 0;
  }
  // Only what the store has finished is forgotten: a write it lost (a full
  // queue, a refusal, a failure past its retries) would otherwise turn the
  // order's view back to an older state for good. Such an order stays in
  // memory, as every order did before this existed.
  std::vector<OrderId> finished, later;
  for (size_t i = 0; i < batch.size(); ++i) {
    const OrderId o = batch[i];
    auto stored = store_->get(o);
    if (!stored) {
      if (stored.error().code == store::StoreErrc::kNotFound) continue;
      logger_.warn("event=retire_postponed orders={} detail={}", batch.size() - i,
                   srv::log_value(stored.error().message));
      later.insert(later.end(), batch.begin() + static_cast<std::ptrdiff_t>(i), batch.end());
      break;
    }
    if (stored->state == store::OrderState::kPacked) {
      finished.push_back(o);
    } else if (stored->state == store::OrderState::kCancelled) {
      // With a robot: its units are aboard until the unload.
      (stored->robot ? later : finished).push_back(o);
    } else {
      logger_.warn(
          "event=order_kept_in_memory order={} detail=\"finished on the site, {} in the store (a "
          "write the store lost): its view stays the site's\"",
          o.value, store::to_string(stored->state));
    }
  }
  std::lock_guard lock(mu_);
  to_forget_.insert(to_forget_.end(), later.begin(), later.end());
  size_t forgotten = 0;
  for (OrderId o : finished) {
    const auto view = world_->controller().order(o);
    if (!view) continue;  // not the controller's (a restart's handover)
    if (Status st = world_->forget_order(o); !st) {
      // Its units still in a robot's totes: at a later round.
      if (view->state == ctl::OrderState::kCancelled) to_forget_.push_back(o);
      continue;
    }
    for (const ctl::LineView& line : view->lines) store_line_.release(line.id.value);
    drop_order_records(o);
    ++forgotten;
  }
  orders_retired_ += forgotten;
  return forgotten;
}

void LiveSite::release_held(Millis until) {
  while (!held_by_time_.empty() && held_by_time_.begin()->first <= until) {
    const auto [release, id] = *held_by_time_.begin();
    held_by_time_.erase(held_by_time_.begin());
    const auto it = held_.find(id.value);
    if (it == held_.end()) continue;  // cancelled while held
    const store::StoredOrder order = std::move(it->second);
    held_.erase(it);
    // At its release time exactly, as the simulator releases orders.
    if (release > world_->now())
      if (Status st = world_->advance_to(release); !st) {
        world_failure_ = st;
        logger_.error("event=world_failed detail={}", srv::log_value(st.error().message));
        return;
      }
    if (Status st = admit(order); !st) {
      logger_.error("event=admit_failed order={} detail={}", order.id.value,
                    srv::log_value(st.error().message));
      ++refused_events_;
    }
  }
}

void LiveSite::site_thread() {
  auto next_snapshot = SiteClock::Steady::now();
  std::unique_lock lock(mu_);
  while (!stopping_) {
    catch_up();
    if (options_.adapter) pump_adapter();
    if (options_.duration && world_->now() >= *options_.duration && !done_) {
      done_ = true;
      wake_.notify_all();
    }
    const auto wall_now = SiteClock::Steady::now();
    if (wall_now >= next_snapshot) {
      srv::SiteSnapshot snapshot;
      snapshot.at = Millis{clock_.epoch_ms(world_->now())};
      snapshot.kpis = kpis_locked();
      if (world_->now() >= next_kpi_sample_) {
        kpi_history_.push_back(snapshot.kpis);
        next_kpi_sample_ = world_->now() + kKpiSampleInterval;
        while (kpi_history_.front().at < snapshot.kpis.at - kKpiHistorySpan)
          kpi_history_.pop_front();
      }
      for (uint32_t r = 0; r < robot_labels_.size(); ++r)
        snapshot.robots.push_back(robot_view(RobotId{r}));
      for (uint32_t p = 0; p < picker_labels_.size(); ++p)
        snapshot.pickers.push_back(picker_view(PickerId{p}));
      // robot_state: each robot whose state differs from the last snapshot's
      // (a state held for less than the snapshot interval may not show).
      if (snapshot_robot_states_.size() == snapshot.robots.size()) {
        for (size_t i = 0; i < snapshot.robots.size(); ++i) {
          const srv::RobotView& r = snapshot.robots[i];
          if (r.state != snapshot_robot_states_[i])
            recorder_.record(srv::RobotStateChanged{snapshot.at, r.id, r.label,
                                                    snapshot_robot_states_[i], r.state});
        }
      }
      snapshot_robot_states_.clear();
      for (const srv::RobotView& r : snapshot.robots) snapshot_robot_states_.push_back(r.state);
      recorder_.record(snapshot);
      next_snapshot = wall_now + options_.snapshot_interval;
    }
    auto wake_at = next_snapshot;
    if (auto next = world_->next_event_time(); next && !done_)
      wake_at = std::min(wake_at, clock_.wall_time(*next));
    if (!held_by_time_.empty() && !done_)
      wake_at = std::min(wake_at, clock_.wall_time(held_by_time_.begin()->first));
    if (options_.adapter && !done_)
      if (auto next = options_.adapter->next_report_time())
        wake_at = std::min(wake_at, clock_.wall_time(*next));
    if (done_) {
      wake_.wait_until(lock, next_snapshot, [this] { return stopping_; });
    } else {
      wake_.wait_until(lock, wake_at);
    }
  }
}

namespace {

std::optional<RobotId> robot_of(const ctl::Event& event) {
  return std::visit(
      [](const auto& e) -> std::optional<RobotId> {
        if constexpr (requires { e.robot; }) {
          return e.robot;
        } else {
          return std::nullopt;
        }
      },
      event);
}

}  // namespace

void LiveSite::pump_adapter() {
  RobotAdapter& adapter = *options_.adapter;
  if (finished_ || !world_failure_.ok()) return;
  Millis site_now = clock_.now();
  if (options_.duration) site_now = std::min(site_now, *options_.duration);
  site_now = std::max(site_now, world_->now());
  const auto submit = [this](const ctl::Event& event, const char* what) {
    if (Status st = world_->submit(event); !st) {
      // A report that does not fit the robot's state: dropped, counted.
      ++refused_events_;
      const auto robot = robot_of(event);
      logger_.warn("event=robot_report_refused robot={} report={} detail={}",
                   robot && robot->value < robot_labels_.size() ? robot_labels_[robot->value] : "?",
                   what, srv::log_value(st.error().message));
    }
  };
  for (const TimedEvent& report : adapter.poll(site_now)) {
    // Reports are handled at their own time (timers due before them first),
    // never before the site's now.
    const Millis at = std::clamp(report.at, world_->now(), site_now);
    release_held(at);
    if (!world_failure_.ok()) return;
    if (at > world_->now())
      if (Status st = world_->advance_to(at); !st) {
        world_failure_ = st;
        logger_.error("event=world_failed detail={}", srv::log_value(st.error().message));
        return;
      }
    submit(report.event, "report");
    if (const auto* back = std::get_if<ctl::RobotBackInService>(&report.event))
      logger_.info("event=robot_back_in_service robot={}", robot_labels_[back->robot.value]);
  }
  for (RobotId robot : adapter.out_of_service()) {
    if (robot.value >= robot_labels_.size()) continue;
    const auto view = world_->controller().robot(robot);
    if (view && view->state == ctl::RobotState::kOutOfService) continue;
    logger_.warn("event=robot_out_of_service robot={} state={}", robot_labels_[robot.value],
                 view ? ctl::to_string(view->state) : "?");
    submit(ctl::RobotOutOfService{robot}, "out_of_service");
  }
}

void LiveSite::demo_feed_thread() {
  // The scenario's own order stream, one shift at a time, through the same
  // intake as the API (durable first).
  const Millis shift = scenario_.shift;
  for (uint32_t round = 0;; ++round) {
    std::vector<Order> orders;
    if (scenario_.orders.source == sim::OrderSource::kCsv) {
      if (round > 0) return;
      auto read = read_orders_csv(scenario_.orders.csv, site_.warehouse());
      if (!read) {
        logger_.error("event=demo_orders_failed detail={}", srv::log_value(read.error().message));
        return;
      }
      orders = std::move(read).value();
    } else {
      auto generated = generate_orders(scenario_.orders.stream, site_.warehouse(), shift,
                                       scenario_.seed + round);
      if (!generated) {
        logger_.error("event=demo_orders_failed detail={}",
                      srv::log_value(generated.error().message));
        return;
      }
      orders = std::move(generated).value();
    }
    const Millis offset = shift * round;
    for (const Order& order : orders) {
      const Millis release = order.release + offset;
      {
        std::unique_lock lock(mu_);
        wake_.wait_until(lock, clock_.wall_time(release), [this] { return stopping_; });
        if (stopping_) return;
        if (options_.duration && release >= *options_.duration) return;
      }
      srv::SubmitOrders request;
      request.idempotency_key = fmt::format("demo-{}-{}", round, order.external_id);
      srv::NewOrder& o = request.orders.emplace_back();
      o.external_id = fmt::format("demo-{}-{}", round, order.external_id);
      o.priority = order.priority;
      if (order.due > Millis{0}) o.due = Millis{clock_.epoch_ms(order.due + offset)};
      for (const OrderLine& line : order.lines)
        o.lines.push_back(srv::NewOrderLine{line.sku, line.quantity, line.function});
      auto reply = submit_orders(request, srv::Caller{srv::Role::kWms, "demo-feed"});
      if (!reply && reply.error().kind != ErrorKind::kConflict)
        logger_.warn("event=demo_order_refused order={} detail={}", o.external_id,
                     srv::log_value(reply.error().message));
    }
  }
}

// ------------------------------------------------------------------ intake ----

LiveSite::ShortCount LiveSite::short_count(const store::StoredOrder& order) {
  ShortCount count;
  for (const store::StoredLine& l : order.lines) {
    if (l.state != store::LineState::kShort) continue;
    ++count.lines;
    count.units += l.line.quantity - l.picked_quantity;
  }
  return count;
}

LiveSite::ShortCount LiveSite::short_count(const ctl::OrderView& order) {
  ShortCount count;
  for (const ctl::LineView& l : order.lines) {
    if (l.state != ctl::LineState::kShort) continue;
    ++count.lines;
    count.units += l.quantity - l.picked_quantity;
  }
  return count;
}

LiveSite::ShortCount LiveSite::finished_short_count(const ctl::OrderView& order) {
  ShortCount count = short_count(order);
  if (const auto before = short_before_start_.find(order.id.value);
      before != short_before_start_.end()) {
    count.lines += before->second.lines;
    count.units += before->second.units;
    short_before_start_.erase(before);
  }
  return count;
}

Status LiveSite::admit(const store::StoredOrder& stored, std::optional<RobotId> for_robot) {
  Order order;
  order.id = stored.id;
  order.external_id = stored.external_id;
  order.priority = stored.priority;
  if (stored.due) order.due = clock_.site_from_epoch(stored.due->count());
  if (order.due <= Millis{0} && stored.due) order.due = Millis{1};  // due before start: late
  std::vector<std::optional<LineId>> mapping(stored.lines.size());
  std::vector<uint32_t> open;
  for (uint32_t i = 0; i < stored.lines.size(); ++i)
    if (stored.lines[i].state == store::LineState::kOpen) {
      order.lines.push_back(stored.lines[i].line);
      open.push_back(i);
    }
  const ShortCount short_before = short_count(stored);
  if (order.lines.empty() && !for_robot) {
    // Every line was picked or short, but the order was not packed before
    // the restart, and no robot is known to hold it: packed now.
    const Millis epoch{clock_.epoch_ms(world_->now())};
    persist(store::OrderPacked{stored.id, epoch});
    recorder_.record(srv::OrderStateChanged{epoch, stored.id, stored.external_id,
                                            srv::OrderState::kQueued, srv::OrderState::kPacked,
                                            short_before.lines, short_before.units});
    pass_over(stored.id);
    return {};
  }
  if (short_before.lines > 0) short_before_start_[stored.id.value] = short_before;
  if (Status st = world_->submit(ctl::OrderReceived{order, for_robot}); !st)
    return Error{fmt::format("order {} ('{}'): {}", stored.id.value, stored.external_id,
                             st.error().message)};
  if (stored.due) due_[stored.id.value] = *stored.due;
  const auto view = world_->controller().order(stored.id);
  if (!view || view->lines.size() != open.size())
    return Error{fmt::format("order {}: the controller did not take its {} lines", stored.id.value,
                             open.size())};
  for (size_t k = 0; k < open.size(); ++k) {
    const LineId id = view->lines[k].id;
    store_line_.make(id.value) = StoreLine{stored.id, open[k]};
    mapping[open[k]] = id;
  }
  if (open.size() != stored.lines.size()) controller_lines_[stored.id.value] = std::move(mapping);
  return {};
}

srv::ServiceResult<srv::SubmitReply> LiveSite::submit_orders(const srv::SubmitOrders& request,
                                                             const srv::Caller& caller) {
  // Everything is checked before anything is stored (all or nothing).
  const Slotting& slotting = site_.warehouse().slotting;
  std::optional<ServiceError> unknown;  // every unknown SKU, the first leading
  store::Submission submission;
  submission.idempotency_key = request.idempotency_key;
  submission.received_at = Millis{clock_.epoch_ms(clock_.now())};
  for (size_t i = 0; i < request.orders.size(); ++i) {
    const srv::NewOrder& in = request.orders[i];
    store::NewOrder& out = submission.orders.emplace_back();
    out.external_id = in.external_id;
    out.priority = in.priority;
    out.due = in.due;
    out.release_at = in.release_at;
    for (size_t j = 0; j < in.lines.size(); ++j) {
      const srv::NewOrderLine& line = in.lines[j];
      if (!slotting.sku_index(line.sku)) {
        std::string field = fmt::format("/orders/{}/lines/{}/sku", i, j);
        std::string message = fmt::format("order '{}': SKU '{}' is not in the site's slotting",
                                          in.external_id, line.sku);
        if (!unknown)
          unknown = ServiceError{ErrorKind::kUnknownSku, std::move(field), std::move(message),
                                 "a SKU of the site's slotting table"};
        else
          unknown->also.push_back({std::move(field), std::move(message), unknown->expected});
      }
      out.lines.push_back(OrderLine{line.sku, line.quantity, line.function});
    }
  }
  if (unknown) return *std::move(unknown);
  auto result = store_->submit(std::move(submission));
  if (!result) return from_store(result.error());
  srv::SubmitReply reply;
  for (const store::SubmittedOrder& o : result->orders)
    reply.orders.push_back(srv::SubmittedOrder{o.id, o.external_id, o.created});
  if (result->replayed) return reply;
  std::lock_guard lock(mu_);
  catch_up();
  for (size_t i = 0; i < result->orders.size(); ++i) {
    const srv::NewOrder& in = request.orders[i];
    store::StoredOrder stored;
    stored.id = result->orders[i].id;
    stored.external_id = in.external_id;
    stored.priority = in.priority;
    stored.due = in.due;
    stored.release_at = in.release_at;
    stored.received_at = result->received_at;
    for (const srv::NewOrderLine& line : in.lines)
      stored.lines.push_back(store::StoredLine{
          OrderLine{line.sku, line.quantity, line.function}, {}, 0, {}, {}, {}, ""});
    // For the dashboard's order list: a new order is queued -> queued,
    // published before admit(), which may assign it at once.
    recorder_.record(srv::OrderStateChanged{Millis{clock_.epoch_ms(world_->now())}, stored.id,
                                            stored.external_id, srv::OrderState::kQueued,
                                            srv::OrderState::kQueued});
    if (Status st = hold_or_admit(stored); !st) {
      // Durable but not taken: the next start recovers it; say so loudly.
      logger_.error("event=admit_failed order={} detail={}", stored.id.value,
                    srv::log_value(st.error().message));
      ++refused_events_;
    }
  }
  logger_.info("event=orders_received by={} count={} first_id={}", srv::log_value(caller.name),
               result->orders.size(), result->orders.empty() ? 0 : result->orders[0].id.value);
  wake_.notify_all();
  return reply;
}

void LiveSite::persist(store::OrderEvent event) {
  if (auto st = store_->record(std::move(event), store::Ack::kQueued); !st)
    logger_.error("event=store_write_failed detail={}", srv::log_value(st.error().message));
}

// --------------------------------------------------------------- observer ----

void LiveSite::observe(Millis at, const ctl::Event* event, const ctl::Command* command) {
  const ctl::Controller& c = world_->controller();
  const Millis epoch{clock_.epoch_ms(at)};
  if (event) {
    // Events are observed before the controller handles them: the state
    // they change is still there to read.
    if (const auto* e = std::get_if<ctl::LineConfirmed>(event)) {
      if (auto line = c.line(e->line); line && store_line_of(e->line)) {
        const StoreLine& where = *store_line_of(e->line);
        persist(store::LinePicked{where.order, where.index, e->picker, line->quantity, epoch});
      }
    } else if (const auto* e = std::get_if<ctl::StopServed>(event)) {
      if (auto task = c.task(e->picker)) {
        for (const ctl::TaskLine& line : task->lines) {
          if (line.state == ctl::LineState::kPicked || line.state == ctl::LineState::kShort)
            continue;
          if (!store_line_of(line.line)) continue;
          const StoreLine& where = *store_line_of(line.line);
          persist(store::LinePicked{where.order, where.index, e->picker, line.quantity, epoch});
          srv::PickConfirmed pick;
          pick.at = epoch;
          pick.picker = e->picker;
          pick.robot = task->robot;
          pick.line = line.line;
          pick.order = line.order;
          pick.sku = line.sku;
          pick.quantity = line.quantity;
          recorder_.record(pick);
        }
      }
    } else if (const auto* e = std::get_if<ctl::RobotUnloaded>(event)) {
      // Seen before the controller handles it: only an unload it will take
      // (at packing) is recorded.
      if (auto robot = c.robot(e->robot); robot && robot->state == ctl::RobotState::kAtPacking) {
        // Units of cancelled orders come off with the rest: the packing
        // station puts them away (the audit log says which).
        for (OrderId o : robot->cancelled_aboard) {
          std::string external_id = std::to_string(o.value);
          if (const auto view = c.order(o)) {
            external_id = view->external_id;
          } else if (auto it = cancelled_aboard_ids_.find(o.value);
                     it != cancelled_aboard_ids_.end()) {
            external_id = std::move(it->second);
            cancelled_aboard_ids_.erase(it);
          }
          persist(store::CancelledUnitsUnloaded{o, epoch});
          if (c.order(o)) to_forget_.push_back(o);
          persist(store::AuditEntry{epoch, "site", "unload_cancelled", external_id,
                                    fmt::format("robot {} unloaded the units of the cancelled "
                                                "order at packing",
                                                robot_labels_[e->robot.value])});
          logger_.info("event=cancelled_units_unloaded robot={} order={}",
                       robot_labels_[e->robot.value], srv::log_value(external_id));
        }
        for (OrderId o : robot->orders) {
          persist(store::OrderPacked{o, epoch});
          to_forget_.push_back(o);
          if (auto view = c.order(o)) {
            const ShortCount shorts = finished_short_count(*view);
            recorder_.record(srv::OrderStateChanged{epoch, o, view->external_id, view->state,
                                                    srv::OrderState::kPacked, shorts.lines,
                                                    shorts.units});
          }
        }
      }
    }
    return;
  }
  if (!command) return;
  if (const auto* cmd = std::get_if<ctl::LoadOrderSet>(command)) {
    std::vector<store::OrderEvent> events;
    for (OrderId o : cmd->orders)
      if (!assigned_in_store_.erase(o.value))  // else the store has it on this robot
        events.push_back(store::OrderAssigned{o, cmd->robot, epoch});
    if (!events.empty())
      if (auto st = store_->record(std::move(events), store::Ack::kQueued); !st)
        logger_.error("event=store_write_failed detail={}", srv::log_value(st.error().message));
    srv::OrderSetAssigned a;
    a.at = epoch;
    a.robot = cmd->robot;
    a.robot_label = robot_labels_[cmd->robot.value];
    a.orders = cmd->orders;
    // The stops it drives to: the sites of the lines still to pick (an order
    // re-queued within a run keeps its picked and short lines).
    std::vector<uint32_t> sites;
    for (OrderId o : cmd->orders)
      if (auto view = c.order(o))
        for (const ctl::LineView& line : view->lines)
          if (line.state == ctl::LineState::kAssigned) sites.push_back(line.site.value);
    std::sort(sites.begin(), sites.end());
    a.stops = static_cast<int>(std::unique(sites.begin(), sites.end()) - sites.begin());
    recorder_.record(a);
    for (OrderId o : cmd->orders)
      if (auto view = c.order(o))
        recorder_.record(srv::OrderStateChanged{epoch, o, view->external_id,
                                                srv::OrderState::kQueued, view->state});
  } else if (const auto* cmd = std::get_if<ctl::RobotTakenOut>(command)) {
    // Its unfinished orders are queued again (picked and short lines stay
    // so); the next LoadOrderSet assigns them anew.
    std::vector<store::OrderEvent> events;
    for (OrderId o : cmd->requeued) events.push_back(store::OrderUnassigned{o, epoch});
    if (!events.empty())
      if (auto st = store_->record(std::move(events), store::Ack::kQueued); !st)
        logger_.error("event=store_write_failed detail={}", srv::log_value(st.error().message));
    logger_.info("event=robot_taken_out robot={} requeued_orders={}",
                 robot_labels_[cmd->robot.value], cmd->requeued.size());
  } else if (const auto* cmd = std::get_if<ctl::SendPicker>(command)) {
    srv::PickerDispatched d;
    d.at = epoch;
    d.picker = cmd->picker;
    d.picker_label = picker_labels_[cmd->picker.value];
    d.robot = cmd->robot;
    d.robot_label = robot_labels_[cmd->robot.value];
    d.walk_m = world_->picker_distance_to(cmd->picker, cmd->site, at);
    d.reason = c.config().dispatch == ctl::PickerDispatch::kNearest ? "nearest" : "longest_waiting";
    recorder_.record(d);
  } else if (const auto* cmd = std::get_if<ctl::PolicyAsked>(command)) {
    if (!cmd->decision.skipped) return;
    srv::SkipDecision s;
    s.at = epoch;
    s.robot = cmd->robot;
    s.robot_label = robot_labels_[cmd->robot.value];
    s.from = location_of(cmd->site);
    if (cmd->decision.chosen) s.to = location_of(*cmd->decision.chosen);
    if (auto robot = c.robot(cmd->robot)) s.dwell = at - robot->dwell_start;
    s.max_dwell = cmd->decision.max_dwell;
    s.rule = cmd->decision.rule;
    s.reason = cmd->picker_en_route ? "max dwell reached; the picker on the way is too far"
                                    : "max dwell reached with no picker on the way";
    for (const auto& candidate : cmd->decision.candidates)
      s.candidates.push_back(
          srv::CandidateScore{site_.fiducial(candidate.site.value), candidate.score});
    recorder_.record(s);
  }
}

// ------------------------------------------------------------------ views ----

srv::Location LiveSite::location_of(SiteId site) const {
  srv::Location loc;
  loc.fiducial = site_.fiducial(site.value);
  loc.aisle = site_.place(site.value).aisle;
  loc.bay = site_bay_number_[site.value];
  const Warehouse& w = site_.warehouse();
  if (const auto index = w.fiducials.index_of(loc.fiducial)) {
    const Pose& pose = w.fiducials.all()[*index].pose;
    loc.x = pose.x;
    loc.y = pose.y;
    loc.theta = pose.yaw();
  }
  return loc;
}

srv::OrderView LiveSite::order_view(const store::StoredOrder& stored) const {
  srv::OrderView view;
  view.id = stored.id;
  view.external_id = stored.external_id;
  view.priority = stored.priority;
  view.due = stored.due;
  view.received_at = stored.received_at;
  view.release_at = stored.release_at;
  switch (stored.state) {
    case store::OrderState::kQueued:
      view.state = srv::OrderState::kQueued;
      break;
    case store::OrderState::kAssigned:
      view.state = srv::OrderState::kAssigned;
      break;
    case store::OrderState::kPacked:
      view.state = srv::OrderState::kPacked;
      break;
    case store::OrderState::kCancelled:
      view.state = srv::OrderState::kCancelled;
      break;
  }
  view.robot = stored.robot;
  if (stored.state == store::OrderState::kPacked) view.packed_at = stored.finished_at;
  const auto mapping = controller_lines_.find(stored.id.value);
  const ctl::Controller& c = world_->controller();
  for (uint32_t i = 0; i < stored.lines.size(); ++i) {
    const store::StoredLine& in = stored.lines[i];
    srv::OrderLineView& line = view.lines.emplace_back();
    line.sku = in.line.sku;
    line.quantity = in.line.quantity;
    line.function = in.line.function;
    line.picked_quantity = in.picked_quantity;
    line.short_reason = in.short_reason;
    switch (in.state) {
      case store::LineState::kOpen:
        line.state = srv::LineState::kQueued;
        break;
      case store::LineState::kPicked:
        line.state = stored.state == store::OrderState::kPacked ? srv::LineState::kPacked
                                                                : srv::LineState::kPicked;
        break;
      case store::LineState::kShort:
        line.state = srv::LineState::kShort;
        break;
    }
    std::optional<LineId> live;
    if (mapping != controller_lines_.end()) live = mapping->second[i];
    if (live) {
      line.id = *live;
      if (auto l = c.line(*live)) {
        line.state = l->state;
        line.picked_quantity = l->picked_quantity;
      }
    }
  }
  return view;
}

std::optional<srv::OrderView> LiveSite::controller_view(OrderId id) const {
  const ctl::Controller& c = world_->controller();
  auto live = c.order(id);
  if (!live || controller_lines_.find(id.value) != controller_lines_.end()) return std::nullopt;
  srv::OrderView view;
  view.id = live->id;
  view.external_id = live->external_id;
  view.priority = live->priority;
  // As submitted: the controller's site time is clamped to the site's start
  // (a due before it is late from the first instant) and rounded at --speed.
  if (const auto due = due_.find(id.value); due != due_.end())
    view.due = due->second;
  else if (live->due > Millis{0})
    view.due = Millis{clock_.epoch_ms(live->due)};
  view.state = live->state;
  view.robot = live->robot;
  view.received_at = received_at_.held(id.value) && !received_at_.released(id.value) &&
                             received_at_[id.value] > Millis{0}
                         ? received_at_[id.value]
                         : Millis{clock_.epoch_ms(live->received_at)};
  if (const auto it = release_at_.find(id.value); it != release_at_.end())
    view.release_at = it->second;
  if (live->packed_at) view.packed_at = Millis{clock_.epoch_ms(*live->packed_at)};
  for (const ctl::LineView& l : live->lines) {
    srv::OrderLineView& line = view.lines.emplace_back();
    line.id = l.id;
    line.sku = l.sku;
    line.quantity = l.quantity;
    line.function = l.function;
    line.state = l.state;
    line.picked_quantity = l.picked_quantity;
  }
  return view;
}

namespace {

bool any_short(const srv::OrderView& view) {
  return std::any_of(view.lines.begin(), view.lines.end(),
                     [](const srv::OrderLineView& l) { return l.state == srv::LineState::kShort; });
}

// Reasons for short lines live in the store only.
void copy_short_reasons(srv::OrderView& view, const store::StoredOrder& stored) {
  for (size_t i = 0; i < view.lines.size() && i < stored.lines.size(); ++i)
    view.lines[i].short_reason = stored.lines[i].short_reason;
}

// The store states an order can have while its view (LiveSite::order) is in
// `state`; none: every state. The store lags the controller by the queued
// writes (assigned, unassigned, packed) and never leads it, but a cancel is
// durable before the controller hears of it.
std::vector<store::OrderState> store_states_behind(std::optional<srv::OrderState> state) {
  using S = store::OrderState;
  if (!state) return {};
  switch (*state) {
    case srv::OrderState::kQueued:  // also assigned: an unassign not yet written
    case srv::OrderState::kAssigned:
    case srv::OrderState::kPicking:
    case srv::OrderState::kPicked:
      return {S::kQueued, S::kAssigned};
    case srv::OrderState::kPacked:
      return {S::kQueued, S::kAssigned, S::kPacked};
    case srv::OrderState::kCancelled:
      return {S::kCancelled};
  }
  return {};
}

}  // namespace

srv::ServiceResult<srv::OrderView> LiveSite::order(OrderId id) {
  std::unique_lock lock(mu_);
  catch_up();
  if (auto view = controller_view(id)) {
    lock.unlock();
    if (any_short(*view))
      if (auto stored = store_->get(id)) copy_short_reasons(*view, *stored);
    return *std::move(view);
  }
  lock.unlock();
  auto stored = store_->get(id);
  if (!stored) {
    if (stored.error().code == store::StoreErrc::kNotFound)
      return not_found(fmt::format("order {}: no such order", id.value));
    return from_store(stored.error());
  }
  std::lock_guard relock(mu_);
  return order_view(*stored);
}

namespace {
// Revisions the state-filtered change feed reads per store query.
constexpr int64_t kFeedWindow = 4096;
}  // namespace

// The store chooses the candidates by id (in the states that can stand behind
// the asked one), the views are built as order() builds them, and the state
// is checked again on the view, which is what the client sees. A batch whose
// candidates all fail that check is followed by the next, so a page is short
// only at the end. The change feed (changed_after) is the same walk by
// revision; its cursor moves past every row read, listed or not, so that a
// follower never reads a row twice for one change.
srv::ServiceResult<srv::OrderPage> LiveSite::list_orders(const srv::OrderQuery& query) {
  if (query.external_id) {
    // The store holds every acknowledged order (a submit is durable), under
    // its unique external id; the view is order()'s.
    srv::OrderPage page;
    auto stored = store_->find_order(*query.external_id);
    if (!stored) {
      if (stored.error().code == store::StoreErrc::kNotFound) return page;
      return from_store(stored.error());
    }
    if (query.after && stored->id.value <= query.after->value) return page;
    auto view = order(stored->id);
    if (!view) return view.error();
    if (!query.state || view->state == *query.state) page.orders.push_back(std::move(view).value());
    return page;
  }
  store::OrderListQuery scan;
  scan.after = query.after;
  scan.changed_after = query.changed_after;
  scan.states = store_states_behind(query.state);
  srv::OrderPage page;
  page.next_changed_after = query.changed_after;
  // The feed in a state walks the revisions up to the newest in windows,
  // and its cursor passes each window read, so that a follower of a rare
  // state reads each change once, not every change since its last match.
  std::optional<int64_t> newest;
  if (query.changed_after && query.state) {
    auto latest = store_->latest_revision();
    if (!latest) return from_store(latest.error());
    if (*latest <= *query.changed_after) return page;
    newest = *latest;
  }
  while (true) {
    // One more than the page needs tells whether more may follow.
    scan.limit = query.limit - page.orders.size() + 1;
    if (newest) scan.changed_through = std::min(*newest, *scan.changed_after + kFeedWindow);
    // A row read before retire_finished() made an order's end durable is
    // older than the view the controller gave until it forgot the order:
    // if an order was forgotten meanwhile, the rows are read again.
    uint64_t retired_before = 0;
    {
      std::lock_guard lock(mu_);
      retired_before = orders_retired_;
    }
    auto rows = store_->list_orders(scan);
    if (!rows) return from_store(rows.error());
    std::vector<srv::OrderView> views;
    // (index into views, index into rows) of the views the controller built.
    std::vector<std::pair<size_t, size_t>> from_controller;
    size_t used = 0;
    {
      std::lock_guard lock(mu_);
      if (orders_retired_ != retired_before) continue;
      catch_up();
      for (; used < rows->size() && page.orders.size() + views.size() < query.limit; ++used) {
        const store::StoredOrder& row = (*rows)[used];
        if (query.changed_after) page.next_changed_after = row.revision;
        std::optional<srv::OrderView> view = controller_view(row.id);
        if (view) {
          if (query.state && view->state != *query.state) continue;
          from_controller.emplace_back(views.size(), used);
        } else {
          view = order_view(row);
          if (query.state && view->state != *query.state) continue;
        }
        views.push_back(*std::move(view));
      }
    }
    for (const auto& [i, r] : from_controller) {
      srv::OrderView& view = views[i];
      if (!any_short(view)) continue;
      const store::StoredOrder& row = (*rows)[r];
      // A short line is final in the store: the row has its reason unless
      // the short was written after the row was read.
      bool row_has_them = true;
      for (size_t l = 0; l < view.lines.size() && l < row.lines.size(); ++l)
        row_has_them &= view.lines[l].state != srv::LineState::kShort ||
                        row.lines[l].state == store::LineState::kShort;
      if (row_has_them) {
        copy_short_reasons(view, row);
      } else if (auto stored = store_->get(view.id)) {
        copy_short_reasons(view, *stored);
      }
    }
    for (srv::OrderView& view : views) {
      // In the feed, an order that changed again while the page was read
      // comes once, at its last revision, with its newest view.
      if (query.changed_after)
        std::erase_if(page.orders, [&](const srv::OrderView& o) { return o.id == view.id; });
      page.orders.push_back(std::move(view));
    }
    const bool store_has_more = rows->size() == scan.limit;
    if (page.orders.size() == query.limit) {
      if (!query.changed_after && (used < rows->size() || store_has_more))
        page.next_after = page.orders.back().id;
      return page;
    }
    if (newest && !store_has_more) {
      // Nothing else in the window is in the state: the cursor passes it.
      page.next_changed_after = *scan.changed_through;
      if (*scan.changed_through == *newest) return page;
      scan.changed_after = scan.changed_through;
      continue;
    }
    if (!store_has_more) return page;
    if (query.changed_after) {
      scan.changed_after = rows->back().revision;
    } else {
      scan.after = rows->back().id;
    }
  }
}

srv::ServiceResult<srv::OrderView> LiveSite::cancel_order(OrderId id, const srv::Caller& caller) {
  // Only this call's cancel answers 200: an order cancelled before (held or
  // not) is a 409 like a packed one, as the document says.
  bool cancelled = false;
  {
    std::lock_guard lock(mu_);
    catch_up();
    const ctl::Controller& c = world_->controller();
    auto live = c.order(id);
    if (live) {
      // The controller's rule (OrderCancelled): queued and no robot's, or
      // held by a robot out of service, which may never come back.
      const bool on_robot = ctl::on_a_robot(live->state);
      const auto holder = live->robot ? c.robot(*live->robot) : std::nullopt;
      const bool holder_out = holder && holder->state == ctl::RobotState::kOutOfService;
      if (live->state != ctl::OrderState::kQueued && !(on_robot && holder_out))
        return conflict(
            fmt::format("order {} ('{}') is {}{}: only a queued order, or one held by a robot "
                        "out of service, can be cancelled",
                        id.value, live->external_id, ctl::to_string(live->state),
                        holder && on_robot ? fmt::format(" on robot {}, which is in service",
                                                         robot_labels_[live->robot->value])
                                           : ""),
            "a queued order (none of its lines on a robot yet), or one whose robot is out of "
            "service");
      if (live->robot && !holder_out)  // recovered for the robot whose totes hold units of it
        return conflict(
            fmt::format("order {} ('{}') is queued for robot {}, which holds units of it in its "
                        "totes and is in service: it can no longer be cancelled",
                        id.value, live->external_id, robot_labels_[live->robot->value]),
            "a queued order that no robot holds units of, or one whose robot is out of service");
      // Durable first, under the lock, so that no robot takes it meanwhile.
      const Millis epoch{clock_.epoch_ms(world_->now())};
      std::vector<store::OrderEvent> events;
      events.push_back(store::OrderCancelled{id, epoch});
      events.push_back(
          store::AuditEntry{epoch, caller.name, "cancel", fmt::format("order {}", id.value), ""});
      if (auto st = store_->record(std::move(events)); !st) return from_store(st.error());
      if (Status st = world_->submit(ctl::OrderCancelled{id}); !st)
        logger_.error("event=cancel_not_applied order={} detail={}", id.value,
                      srv::log_value(st.error().message));
      logger_.info("event=order_cancelled order={} by={}{}", id.value, srv::log_value(caller.name),
                   holder_out ? fmt::format(" held_by={}", robot_labels_[live->robot->value]) : "");
      const ShortCount shorts = finished_short_count(*live);
      recorder_.record(srv::OrderStateChanged{epoch, id, live->external_id, live->state,
                                              srv::OrderState::kCancelled, shorts.lines,
                                              shorts.units});
      assigned_in_store_.erase(id.value);
      to_forget_.push_back(id);  // once its units, if any, are unloaded
      cancelled = true;
    } else if (const auto held = held_.find(id.value); held != held_.end()) {
      // Held for its release time: the controller never had it.
      const Millis epoch{clock_.epoch_ms(world_->now())};
      std::vector<store::OrderEvent> events;
      events.push_back(store::OrderCancelled{id, epoch});
      events.push_back(
          store::AuditEntry{epoch, caller.name, "cancel", fmt::format("order {}", id.value), ""});
      if (auto st = store_->record(std::move(events)); !st) return from_store(st.error());
      logger_.info("event=order_cancelled order={} by={}", id.value, srv::log_value(caller.name));
      recorder_.record(srv::OrderStateChanged{epoch, id, held->second.external_id,
                                              srv::OrderState::kQueued,
                                              srv::OrderState::kCancelled});
      held_.erase(held);
      pass_over(id);
      cancelled = true;
    }
  }
  auto view = order(id);
  if (!view) return view;
  if (!cancelled || view->state != srv::OrderState::kCancelled)
    return conflict(fmt::format("order {} ('{}') is {}: only a queued order, or one held by a "
                                "robot out of service, can be cancelled",
                                id.value, view->external_id, to_string(view->state)),
                    "a queued order (none of its lines on a robot yet), or one whose robot is "
                    "out of service");
  return view;
}

srv::ServiceResult<srv::OrderView> LiveSite::update_order(OrderId id,
                                                          const srv::OrderUpdate& update,
                                                          const srv::Caller& caller) {
  {
    std::lock_guard lock(mu_);
    catch_up();
    const Millis epoch{clock_.epoch_ms(world_->now())};
    auto live = world_->controller().order(id);
    const auto held = held_.find(id.value);
    if (!live && held == held_.end()) {
      // Not live: finished (before this run, or forgotten since), or unknown.
      auto stored = store_->get(id);
      if (!stored) return not_found(fmt::format("order {}: no such order", id.value));
      return conflict(fmt::format("order {} ('{}') is {}: it can no longer change", id.value,
                                  stored->external_id, store::to_string(stored->state)),
                      "an order not packed or cancelled");
    }
    if (live &&
        (live->state == ctl::OrderState::kPacked || live->state == ctl::OrderState::kCancelled))
      return conflict(fmt::format("order {} ('{}') is {}: it can no longer change", id.value,
                                  live->external_id, ctl::to_string(live->state)),
                      "an order not packed or cancelled");
    // Only what changes is written: a PATCH that repeats the current values
    // leaves the order's revision alone, so a change-feed follower does not
    // see it again for nothing.
    int current_priority = 0;
    std::optional<Millis> current_due;
    if (live) {
      current_priority = live->priority;
      if (const auto it = due_.find(id.value); it != due_.end()) current_due = it->second;
    } else {
      current_priority = held->second.priority;
      current_due = held->second.due;
    }
    const std::optional<Millis> due = update.clear_due ? std::nullopt : update.due;
    const bool new_priority = update.priority && *update.priority != current_priority;
    const bool new_due = (update.due || update.clear_due) && due != current_due;
    if (new_priority || new_due) {
      std::vector<store::OrderEvent> events;
      if (new_priority) events.push_back(store::PriorityChanged{id, *update.priority, epoch});
      if (new_due) events.push_back(store::DueChanged{id, due, epoch});
      events.push_back(
          store::AuditEntry{epoch, caller.name, "update", fmt::format("order {}", id.value), ""});
      if (!live) {
        // Held for its release time: the change is stored, and the held copy
        // carries it to the controller then.
        if (auto st = store_->record(std::move(events)); !st) return from_store(st.error());
        if (new_priority) held->second.priority = *update.priority;
        if (new_due) held->second.due = due;
      } else {
        ctl::OrderChanged change{id, new_priority ? update.priority : std::nullopt, std::nullopt};
        if (new_due)
          change.due = due ? std::max(Millis{1}, clock_.site_from_epoch(due->count())) : Millis{0};
        if (auto st = store_->record(std::move(events)); !st) return from_store(st.error());
        if (new_due) {
          if (due)
            due_[id.value] = *due;
          else
            due_.erase(id.value);
        }
        if (Status st = world_->submit(change); !st)
          logger_.error("event=update_not_applied order={} detail={}", id.value,
                        srv::log_value(st.error().message));
      }
    }
  }
  return order(id);
}

// ---------------------------------------------------------------- pickers ----

srv::ServiceResult<srv::PickerSession> LiveSite::log_in(const srv::LogIn& request,
                                                        const srv::Caller& caller) {
  std::lock_guard lock(mu_);
  catch_up();
  const uint32_t p = request.picker.value;
  if (p >= picker_labels_.size())
    return not_found(
        fmt::format("picker {}: the site has pickers 0 to {}", p, picker_labels_.size() - 1));
  if (auto refused = refuse_other_picker(caller, request.picker)) return *refused;
  if (options_.pickers != sim::PickerMode::kExternal)
    return conflict("pickers are simulated on this site: start it with --pickers people");
  const int zones = world_->controller().zones().zones();
  if (request.zone && request.zone->value >= static_cast<uint32_t>(zones))
    return ServiceError{
        ErrorKind::kBadInput, "/zone",
        fmt::format("zone {}: the site has zones 0 to {}", request.zone->value, zones - 1),
        fmt::format("a zone from 0 to {}", zones - 1)};
  if (people_logged_in_[p])
    return conflict(fmt::format("picker {} is logged in already: log out first", picker_labels_[p]),
                    "a picker who is logged out");
  if (Status st = world_->submit(
          ctl::PickerLoggedIn{request.picker, request.zone.value_or(ZoneId{0}), std::nullopt});
      !st)
    return conflict(st.error().message);
  people_logged_in_[p] = true;
  people_zone_[p] = request.zone;
  persist(store::AuditEntry{Millis{clock_.epoch_ms(world_->now())}, caller.name,
                            std::string(kLogInAction), picker_labels_[p],
                            picker_sessions_detail(request.zone)});
  logger_.info("event=picker_logged_in picker={} zone={} by={}", picker_labels_[p],
               request.zone ? std::to_string(request.zone->value) : "all",
               srv::log_value(caller.name));
  wake_.notify_all();
  return srv::PickerSession{request.picker, picker_labels_[p], request.zone,
                            Millis{clock_.epoch_ms(world_->now())}};
}

srv::ServiceResult<srv::Done> LiveSite::log_out(PickerId picker, const srv::Caller& caller) {
  std::lock_guard lock(mu_);
  catch_up();
  const uint32_t p = picker.value;
  if (p >= picker_labels_.size()) return not_found(fmt::format("picker {}: no such picker", p));
  if (auto refused = refuse_other_picker(caller, picker)) return *refused;
  if (!people_logged_in_[p])
    return conflict(fmt::format("picker {} is not logged in", picker_labels_[p]),
                    "a picker logged in with POST /v1/pickers/{id}/session");
  if (Status st = world_->submit(ctl::PickerLoggedOut{picker}); !st)
    return conflict(st.error().message);
  people_logged_in_[p] = false;
  persist(store::AuditEntry{Millis{clock_.epoch_ms(world_->now())}, caller.name,
                            std::string(kLogOutAction), picker_labels_[p],
                            picker_sessions_detail(people_zone_[p])});
  logger_.info("event=picker_logged_out picker={} by={}", picker_labels_[p],
               srv::log_value(caller.name));
  return srv::Done{};
}

std::optional<srv::PickTask> LiveSite::task_of(PickerId picker) const {
  auto task = world_->controller().task(picker);
  if (!task) return std::nullopt;
  srv::PickTask out;
  out.robot = task->robot;
  out.robot_label = robot_labels_[task->robot.value];
  out.location = location_of(task->site);
  out.walk_m = task->at_robot ? 0.0 : world_->picker_distance_to(picker, task->site, world_->now());
  for (const ctl::TaskLine& line : task->lines) {
    if (line.state == ctl::LineState::kPicked || line.state == ctl::LineState::kShort) continue;
    out.lines.push_back(srv::TaskLine{
        line.line, line.order, line.external_id, line.bin, line.sku,
        std::string(site_.warehouse().slotting.description_of(line.sku)), line.quantity});
  }
  return out;
}

srv::ServiceResult<srv::NextTask> LiveSite::next_task(PickerId picker, const srv::Caller& caller) {
  std::lock_guard lock(mu_);
  catch_up();
  const uint32_t p = picker.value;
  if (p >= picker_labels_.size()) return not_found(fmt::format("picker {}: no such picker", p));
  if (auto refused = refuse_other_picker(caller, picker)) return *refused;
  if (options_.pickers == sim::PickerMode::kExternal && !people_logged_in_[p])
    return conflict(fmt::format("picker {} is not logged in", picker_labels_[p]),
                    "a picker logged in with POST /v1/pickers/{id}/session");
  if (options_.pickers == sim::PickerMode::kExternal)
    if (auto view = world_->controller().picker(picker);
        view && view->state == ctl::PickerState::kFinishingWalk) {
      // The robot this person walked to left (a skip, or out of service):
      // asking for the next task says they have stopped walking, so the
      // controller may send them to another robot now.
      if (Status st = world_->submit(ctl::PickerArrived{picker}); !st)
        logger_.warn("event=picker_arrival_refused picker={} detail={}", picker_labels_[p],
                     srv::log_value(st.error().message));
    }
  if (auto task = task_of(picker); task && !task->lines.empty()) return srv::NextTask{*task};
  srv::NoTask none;
  const ctl::Controller& c = world_->controller();
  for (uint32_t r = 0; r < robot_labels_.size(); ++r) {
    auto robot = c.robot(RobotId{r});
    if (!robot || robot->state != ctl::RobotState::kDwelling) continue;
    none.waiting.push_back(srv::WaitingRobot{RobotId{r}, robot_labels_[r], location_of(robot->site),
                                             Millis{clock_.epoch_ms(robot->dwell_start)}});
  }
  none.reason = none.waiting.empty() ? "no robot is waiting for a picker"
                                     : "every waiting robot has a picker or is outside your zone";
  return srv::NextTask{none};
}

std::optional<srv::ServiceError> LiveSite::refuse_other_picker(const srv::Caller& caller,
                                                               PickerId picker) const {
  const uint32_t p = picker.value;
  if (caller.role != srv::Role::kPicker || caller.picker.empty() || p >= picker_labels_.size() ||
      picker_labels_[p] == caller.picker)
    return std::nullopt;
  return ServiceError{ErrorKind::kForbidden, "",
                      fmt::format("token '{}' is bound to picker {}: it may not act for picker {}",
                                  caller.name, caller.picker, picker_labels_[p]),
                      fmt::format("the id of picker {}", caller.picker)};
}

srv::ServiceResult<ctl::Task> LiveSite::current_task(PickerId picker, LineId line) const {
  const uint32_t p = picker.value;
  if (p >= picker_labels_.size()) return not_found(fmt::format("picker {}: no such picker", p));
  if (options_.pickers != sim::PickerMode::kExternal)
    return conflict("pickers are simulated on this site: start it with --pickers people");
  if (!people_logged_in_[p])
    return conflict(fmt::format("picker {} is not logged in", picker_labels_[p]),
                    "a picker logged in with POST /v1/pickers/{id}/session");
  const ctl::Controller& c = world_->controller();
  auto l = c.line(line);
  if (!l) return not_found(fmt::format("line {}: no such line", line.value));
  if (l->state == ctl::LineState::kPicked || l->state == ctl::LineState::kShort ||
      l->state == ctl::LineState::kPacked)
    return conflict(fmt::format("line {} is {} already", line.value, ctl::to_string(l->state)),
                    "an open line of the picker's task", "/line_id");
  auto task = c.task(picker);
  if (!task)
    return ServiceError{ErrorKind::kForbidden, "/line_id",
                        fmt::format("line {} is not in picker {}'s task: it has none", line.value,
                                    picker_labels_[p]),
                        "a line of GET /v1/pickers/{id}/task, once it has one"};
  const bool mine = std::any_of(task->lines.begin(), task->lines.end(),
                                [&](const ctl::TaskLine& t) { return t.line == line; });
  if (!mine)
    return ServiceError{ErrorKind::kForbidden, "/line_id",
                        fmt::format("line {} is not in picker {}'s task (robot {})", line.value,
                                    picker_labels_[p], robot_labels_[task->robot.value]),
                        "a line of GET /v1/pickers/{id}/task"};
  return *task;
}

srv::ServiceResult<srv::PickReceipt> LiveSite::durable(srv::PickReceipt receipt,
                                                       std::unique_lock<std::mutex>& lock) {
  lock.unlock();
  if (auto st = store_->flush(); !st) {
    logger_.error("event=pick_not_durable line={} detail={}", receipt.line.value,
                  srv::log_value(st.error().message));
    ServiceError e = from_store(st.error());
    e.message =
        fmt::format("line {}: the pick is taken, but the order store could not make it durable: {}",
                    receipt.line.value, e.message);
    return e;
  }
  return receipt;
}

srv::ServiceResult<srv::PickReceipt> LiveSite::confirm_pick(const srv::PickConfirmation& pick,
                                                            const srv::Caller& caller) {
  std::unique_lock lock(mu_);
  catch_up();
  if (auto refused = refuse_other_picker(caller, pick.picker)) return *refused;
  auto task = current_task(pick.picker, pick.line);
  if (!task) return task.error();
  const ctl::TaskLine& line =
      *std::find_if(task->lines.begin(), task->lines.end(),
                    [&](const ctl::TaskLine& t) { return t.line == pick.line; });
  if (pick.bin != line.bin)
    return ServiceError{ErrorKind::kMismatch, "/bin",
                        fmt::format("scanned bin '{}' is not the task's bin for line {}", pick.bin,
                                    pick.line.value),
                        line.bin};
  if (pick.sku != line.sku) {
    if (!site_.warehouse().slotting.sku_index(pick.sku))
      return ServiceError{ErrorKind::kUnknownSku, "/sku",
                          fmt::format("scanned SKU '{}' is not in the site's slotting", pick.sku),
                          line.sku};
    return ServiceError{
        ErrorKind::kMismatch, "/sku",
        fmt::format("scanned SKU '{}' is not line {}'s SKU", pick.sku, pick.line.value), line.sku};
  }
  if (pick.quantity != line.quantity)
    return ServiceError{
        ErrorKind::kMismatch, "/quantity",
        fmt::format("quantity {} is not line {}'s {} (report a short pick for fewer)",
                    pick.quantity, pick.line.value, line.quantity),
        std::to_string(line.quantity)};
  if (!task->at_robot)
    if (Status st = world_->submit(ctl::PickerArrived{pick.picker}); !st)
      return conflict(st.error().message);
  if (Status st = world_->submit(ctl::LineConfirmed{pick.picker, pick.line}); !st)
    return conflict(st.error().message);
  srv::PickConfirmed event;
  event.at = Millis{clock_.epoch_ms(world_->now())};
  event.picker = pick.picker;
  event.robot = task->robot;
  event.line = pick.line;
  event.order = line.order;
  event.sku = line.sku;
  event.quantity = line.quantity;
  recorder_.record(event);
  (void)caller;
  wake_.notify_all();
  return durable(receipt_for(task.value(), pick.line, line.order, srv::LineState::kPicked), lock);
}

srv::PickReceipt LiveSite::receipt_for(const ctl::Task& task, LineId line, OrderId order,
                                       srv::LineState state) const {
  srv::PickReceipt receipt;
  receipt.line = line;
  receipt.line_state = state;
  receipt.order = order;
  if (auto o = world_->controller().order(order)) receipt.order_state = o->state;
  // From the task as it was before this line was done: once the stop is
  // done the picker's task is already its next robot's.
  receipt.lines_left_at_stop = static_cast<int>(
      std::count_if(task.lines.begin(), task.lines.end(), [&](const ctl::TaskLine& l) {
        return l.line != line && l.state != ctl::LineState::kPicked &&
               l.state != ctl::LineState::kShort;
      }));
  return receipt;
}

srv::ServiceResult<srv::PickReceipt> LiveSite::report_short(const srv::ShortReport& report,
                                                            const srv::Caller& caller) {
  std::unique_lock lock(mu_);
  catch_up();
  if (auto refused = refuse_other_picker(caller, report.picker)) return *refused;
  auto task = current_task(report.picker, report.line);
  if (!task) return task.error();
  const ctl::TaskLine& line =
      *std::find_if(task->lines.begin(), task->lines.end(),
                    [&](const ctl::TaskLine& t) { return t.line == report.line; });
  if (report.picked_quantity < 0 || report.picked_quantity >= line.quantity)
    return ServiceError{ErrorKind::kBadInput, "/picked_quantity",
                        fmt::format("picked_quantity {}: a short pick of line {} finds fewer than "
                                    "its {} units",
                                    report.picked_quantity, report.line.value, line.quantity),
                        fmt::format("0 to {}", line.quantity - 1)};
  if (!task->at_robot)
    if (Status st = world_->submit(ctl::PickerArrived{report.picker}); !st)
      return conflict(st.error().message);
  if (Status st =
          world_->submit(ctl::LineShort{report.picker, report.line, report.picked_quantity});
      !st)
    return conflict(st.error().message);
  const Millis epoch{clock_.epoch_ms(world_->now())};
  if (const StoreLine* at = store_line_of(report.line)) {
    const StoreLine& where = *at;
    std::vector<store::OrderEvent> events;
    if (report.picked_quantity > 0)
      events.push_back(store::LinePicked{where.order, where.index, report.picker,
                                         report.picked_quantity, epoch});
    events.push_back(store::LineShort{where.order, where.index, report.picker,
                                      report.reason.empty() ? "short" : report.reason, epoch});
    if (auto st = store_->record(std::move(events), store::Ack::kQueued); !st)
      logger_.error("event=store_write_failed detail={}", srv::log_value(st.error().message));
  }
  srv::ShortReported event;
  event.at = epoch;
  event.picker = report.picker;
  event.robot = task->robot;
  event.line = report.line;
  event.order = line.order;
  event.sku = line.sku;
  event.quantity = line.quantity;
  event.picked_quantity = report.picked_quantity;
  event.reason = report.reason;
  recorder_.record(event);
  (void)caller;
  wake_.notify_all();
  return durable(receipt_for(task.value(), report.line, line.order, srv::LineState::kShort), lock);
}

// --------------------------------------------------------------- everyone ----

namespace {
// VDA 5050's state.paused: "either because of the push of a physical button
// on the AGV or because of an instantAction". Only a vehicle in service and
// heard from says anything.
bool vehicle_says_paused(const std::optional<srv::VehicleLink>& vehicle) {
  return vehicle && vehicle->paused && vehicle->in_service && vehicle->last_heard.has_value();
}
}  // namespace

LiveSite::ShownState LiveSite::shown_state(RobotId id, ctl::RobotState controller_state,
                                           const std::optional<srv::VehicleLink>& vehicle) const {
  ShownState shown{to_service(controller_state), false};
  // The controller has a robot sent to charge as driving back to induction
  // (or, below the critical level, out of service), and a real one charging
  // between order sets as parked: the world and the vehicle know better.
  if (world_->robot_charging(id) ||
      (vehicle && vehicle->charging && controller_state == ctl::RobotState::kParked))
    shown.state = srv::RobotState::kCharging;
  if (robot_paused_[id.value] || vehicle_says_paused(vehicle)) {
    shown.paused = true;
    if (controller_state != ctl::RobotState::kOutOfService) shown.state = srv::RobotState::kPaused;
  }
  return shown;
}

srv::RobotView LiveSite::robot_view(RobotId id) const {
  srv::RobotView view;
  view.id = id;
  view.label = robot_labels_[id.value];
  const ctl::Controller& c = world_->controller();
  const auto robot = c.robot(id);
  if (!robot) return view;
  const Point2 at = world_->robot_position(id, world_->now());
  view.x = at.x;
  view.y = at.y;
  if (auto stop = c.current_stop(id)) view.current_stop = location_of(stop->site);
  if (robot->state == ctl::RobotState::kDwelling || robot->state == ctl::RobotState::kBeingPicked)
    view.dwell_started_at = Millis{clock_.epoch_ms(robot->dwell_start)};
  view.orders = robot->orders;
  view.stops_left = static_cast<int>(robot->stops.size());
  view.cancelled_aboard = robot->cancelled_aboard;
  if (options_.adapter) view.vehicle = options_.adapter->vehicle_link(id);
  // The adapter speaks site time; the view, as every time it shows, the
  // wall clock (it once showed 1970-01-01T00:10:25Z).
  if (view.vehicle && view.vehicle->last_heard)
    view.vehicle->last_heard = Millis{clock_.epoch_ms(*view.vehicle->last_heard)};
  view.pause_requested = robot_paused_[id.value];
  const ShownState shown = shown_state(id, robot->state, view.vehicle);
  view.state = shown.state;
  view.paused = shown.paused;
  return view;
}

srv::PickerView LiveSite::picker_view(PickerId id) const {
  srv::PickerView view;
  view.id = id;
  view.label = picker_labels_[id.value];
  // People: a logged-out picker's zone is the one its next log in is
  // offered (the last it picked in, or a supervisor's change since).
  if (options_.pickers == sim::PickerMode::kExternal) view.zone = people_zone_[id.value];
  const auto picker = world_->controller().picker(id);
  if (!picker) return view;
  view.state = to_service(picker->state);
  if (const auto duty = world_->picker_station_duty(id)) {
    // The controller has it logged out while it serves a station.
    view.state = srv::PickerState::kAtStation;
    view.station = std::string(duty->station);
    const Point2 at = world_->picker_position(id, world_->now());
    view.position = srv::PositionEstimate{at.x, at.y, srv::PositionSource::kExact,
                                          Millis{clock_.epoch_ms(world_->now())}};
    return view;
  }
  if (picker->state == ctl::PickerState::kLoggedOut) return view;
  if (options_.pickers != sim::PickerMode::kExternal) view.zone = picker->zone;
  const Point2 at = world_->picker_position(id, world_->now());
  srv::PositionEstimate estimate;
  estimate.x = at.x;
  estimate.y = at.y;
  estimate.at = Millis{clock_.epoch_ms(world_->now())};
  estimate.source =
      options_.pickers == sim::PickerMode::kExternal
          ? (picker->robot ? srv::PositionSource::kDispatch : srv::PositionSource::kLastPick)
          : srv::PositionSource::kExact;
  view.position = estimate;
  view.heading_to = picker->robot;
  return view;
}

std::vector<srv::RobotView> LiveSite::robots() {
  std::lock_guard lock(mu_);
  catch_up();
  std::vector<srv::RobotView> out;
  for (uint32_t r = 0; r < robot_labels_.size(); ++r) out.push_back(robot_view(RobotId{r}));
  return out;
}

srv::ServiceResult<srv::RobotView> LiveSite::robot(RobotId id) {
  std::lock_guard lock(mu_);
  catch_up();
  if (id.value >= robot_labels_.size())
    return not_found(
        fmt::format("robot {}: the site has robots 0 to {}", id.value, robot_labels_.size() - 1));
  return robot_view(id);
}

std::vector<srv::PickerView> LiveSite::pickers() {
  std::lock_guard lock(mu_);
  catch_up();
  std::vector<srv::PickerView> out;
  for (uint32_t p = 0; p < picker_labels_.size(); ++p) out.push_back(picker_view(PickerId{p}));
  return out;
}

srv::ServiceResult<srv::PickerView> LiveSite::picker(PickerId id) {
  std::lock_guard lock(mu_);
  catch_up();
  if (id.value >= picker_labels_.size())
    return not_found(fmt::format("picker {}: the site has pickers 0 to {}", id.value,
                                 picker_labels_.size() - 1));
  return picker_view(id);
}

srv::ServiceResult<std::vector<srv::VisitView>> LiveSite::visits(const srv::VisitQuery& query) {
  std::lock_guard lock(mu_);
  catch_up();
  if (query.robot && query.robot->value >= robot_labels_.size())
    return not_found(fmt::format("robot {}: the site has robots 0 to {}", query.robot->value,
                                 robot_labels_.size() - 1));
  std::vector<srv::VisitView> out;
  const ctl::Controller& c = world_->controller();
  // Visits in progress first (newest), then completed ones, newest first.
  for (uint32_t r = 0; r < robot_labels_.size() && out.size() < query.limit; ++r) {
    if (query.robot && query.robot->value != r) continue;
    auto robot = c.robot(RobotId{r});
    if (!robot || robot->state != ctl::RobotState::kDwelling) continue;
    srv::VisitView v;
    v.robot = RobotId{r};
    v.robot_label = robot_labels_[r];
    v.location = location_of(robot->site);
    v.arrived_at = Millis{clock_.epoch_ms(robot->dwell_start)};
    v.dwell = world_->now() - robot->dwell_start;
    out.push_back(v);
  }
  const auto& visits = world_->books().visits;
  if (query.robot) {
    if (visits.size() < visits_indexed_) {  // the books were closed (finish())
      visits_of_robot_.clear();
      visits_indexed_ = 0;
    }
    if (visits_of_robot_.size() < robot_labels_.size())
      visits_of_robot_.resize(robot_labels_.size());
    for (; visits_indexed_ < visits.size(); ++visits_indexed_)
      visits_of_robot_[visits[visits_indexed_].robot].push_back(
          static_cast<uint32_t>(visits_indexed_));
  }
  const std::vector<uint32_t>* of_robot =
      query.robot ? &visits_of_robot_[query.robot->value] : nullptr;
  // Newest first: the robot's own, or every visit.
  const size_t total = of_robot ? of_robot->size() : visits.size();
  for (size_t k = total; k-- > 0 && out.size() < query.limit;) {
    const auto it = visits.begin() + (of_robot ? (*of_robot)[k] : k);
    srv::VisitView v;
    v.robot = RobotId{it->robot};
    v.robot_label = robot_labels_[it->robot];
    v.location = location_of(SiteId{it->site});
    v.arrived_at = Millis{clock_.epoch_ms(it->arrival)};
    v.dwell = it->dwell();
    if (it->picker >= 0) v.picker = PickerId{static_cast<uint32_t>(it->picker)};
    // The twin books a served visit as its service starts, with the end it
    // drew: until then the visit is still being picked, and its end is the
    // simulation's future, not something the site has seen.
    if (it->service_end > world_->now()) {
      v.outcome = srv::VisitOutcome::kInProgress;
    } else {
      v.left_at = Millis{clock_.epoch_ms(it->service_end)};
      v.outcome = it->served ? srv::VisitOutcome::kPicked : srv::VisitOutcome::kSkipped;
      v.units = it->served ? it->units : 0;
    }
    out.push_back(v);
  }
  return out;
}

srv::Kpis LiveSite::kpis_locked() const {
  srv::Kpis k;
  const Millis now = world_->now();
  k.at = Millis{clock_.epoch_ms(now)};
  const Millis from = std::max(Millis{0}, now - k.window);
  const double hours = std::max(1.0, static_cast<double>((now - from).count())) / 3.6e6;
  int64_t units = 0, skips = 0;
  std::vector<Millis> dwells;
  const auto& visits = world_->books().visits;
  // Visits are booked as their dwell ends; a served visit's service may end
  // a little later, so look back a little further than the window.
  for (auto it = visits.rbegin(); it != visits.rend(); ++it) {
    if (it->dwell_end < from - Millis{3'600'000}) break;
    if (it->dwell_end >= from && it->dwell_end <= now) {
      dwells.push_back(it->dwell());
      if (!it->served) ++skips;
    }
    if (it->served && it->service_end >= from && it->service_end <= now) units += it->units;
  }
  k.units_per_hour = static_cast<double>(units) / hours;
  int pickers = 0;
  const ctl::Controller& c = world_->controller();
  for (uint32_t p = 0; p < picker_labels_.size(); ++p)
    if (auto v = c.picker(PickerId{p}); v && v->state != ctl::PickerState::kLoggedOut) ++pickers;
  k.units_per_picker_hour = pickers > 0 ? k.units_per_hour / pickers : 0.0;
  if (!dwells.empty()) {
    int64_t sum = 0;
    for (Millis d : dwells) sum += d.count();
    k.dwell_mean = Millis{sum / static_cast<int64_t>(dwells.size())};
    k.dwell_p95 = percentile(dwells, 0.95);
  }
  k.skips_per_hour = static_cast<double>(skips) / hours;
  k.robots_waiting = static_cast<int>(c.waiting_robots());
  // Acknowledged and not on a robot yet: queued, or held for a release time.
  k.backlog_orders = static_cast<int>(c.queued_orders() + held_.size());
  k.late_orders = static_cast<int>(world_->open_orders_past_due(now));
  return k;
}

srv::Kpis LiveSite::kpis() {
  std::lock_guard lock(mu_);
  catch_up();
  return kpis_locked();
}

srv::KpiHistory LiveSite::kpi_history() {
  std::lock_guard lock(mu_);
  return srv::KpiHistory{kKpiSampleInterval, {kpi_history_.begin(), kpi_history_.end()}};
}

srv::ServiceResult<srv::RobotView> LiveSite::set_robot_paused(RobotId id, bool paused,
                                                              const srv::Caller& caller) {
  std::lock_guard lock(mu_);
  if (id.value >= robot_labels_.size())
    return not_found(
        fmt::format("robot {}: the site has robots 0 to {}", id.value, robot_labels_.size() - 1));
  catch_up();
  // Nothing to do when paused as asked already, or running; a vehicle that
  // paused itself (its button) is resumed though the server never paused it.
  const srv::RobotView view = robot_view(id);
  if (paused ? view.pause_requested : !view.paused) return view;
  // A real fleet's adapter carries the pause to the vehicle; the twin's
  // robots stop in the world itself.
  RobotAdapter* adapter = options_.adapter.get();
  if (Status st = adapter ? adapter->pause(id, paused) : world_->set_robot_paused(id, paused); !st)
    return conflict(st.error().message);
  robot_paused_[id.value] = paused;
  const Millis epoch{clock_.epoch_ms(world_->now())};
  persist(store::AuditEntry{epoch, caller.name, std::string(paused ? kPauseAction : kResumeAction),
                            robot_labels_[id.value], robot_pauses_detail()});
  logger_.info("event=robot_{} robot={} by={}", paused ? "paused" : "resumed",
               robot_labels_[id.value], srv::log_value(caller.name));
  wake_.notify_all();
  return robot_view(id);
}

srv::ServiceResult<srv::PickerView> LiveSite::set_picker_zone(PickerId id,
                                                              std::optional<ZoneId> zone,
                                                              const srv::Caller& caller) {
  std::lock_guard lock(mu_);
  catch_up();
  const uint32_t p = id.value;
  if (p >= picker_labels_.size()) return not_found(fmt::format("picker {}: no such picker", p));
  const int zones = world_->controller().zones().zones();
  if (zone && zone->value >= static_cast<uint32_t>(zones))
    return ServiceError{ErrorKind::kBadInput, "/zone",
                        fmt::format("zone {}: the site has zones 0 to {}", zone->value, zones - 1),
                        fmt::format("a zone from 0 to {}", zones - 1)};
  if (options_.pickers != sim::PickerMode::kExternal)
    return conflict("pickers are simulated on this site: their zones are the scenario's");
  if (!people_logged_in_[p]) {
    // Only the picker's view changes: its tablet offers the zone at the
    // next log in. Audited all the same, as every supervisor's change is.
    people_zone_[p] = zone;
    persist(store::AuditEntry{Millis{clock_.epoch_ms(world_->now())}, caller.name,
                              std::string(kPickerZoneAction), picker_labels_[p],
                              picker_sessions_detail(zone)});
    return picker_view(id);
  }
  // A busy picker finishes its task; the zone decides its next one (a picker
  // people drive goes from robot to robot, and is seldom idle at all).
  if (Status st = world_->submit(ctl::PickerZoneChanged{id, zone.value_or(ZoneId{0})}); !st)
    return conflict(st.error().message);
  people_zone_[p] = zone;
  const Millis epoch{clock_.epoch_ms(world_->now())};
  persist(store::AuditEntry{epoch, caller.name, std::string(kPickerZoneAction), picker_labels_[p],
                            picker_sessions_detail(zone)});
  wake_.notify_all();  // an idle picker may have been sent to a robot
  return picker_view(id);
}

srv::DwellSettings LiveSite::dwell_settings() {
  std::lock_guard lock(mu_);
  const DwellPolicyDef& policy = world_->controller().config().policy;
  return srv::DwellSettings{policy.skipping_enabled, policy.max_dwell, policy.rule};
}

srv::ServiceResult<srv::DwellSettings> LiveSite::update_dwell_settings(
    const srv::DwellSettingsPatch& patch, const srv::Caller& caller) {
  std::lock_guard lock(mu_);
  catch_up();
  // The controller's policy with the patch applied; the rest of the policy
  // (gates, adaptive limits, weights) stays as the scenario set it.
  const DwellPolicyDef& current = world_->controller().config().policy;
  const srv::DwellSettings before{current.skipping_enabled, current.max_dwell, current.rule};
  const DwellPolicyDef policy = with_patch(current, patch);
  if (Status st = world_->set_dwell_policy(policy); !st) {
    const std::string& message = st.error().message;
    const std::string field = message.find("max_dwell") != std::string::npos ? "/max_dwell_ms"
                              : message.find("rule") != std::string::npos    ? "/rule"
                                                                             : "";
    return ServiceError{ErrorKind::kBadInput, field, message,
                        "settings the dwell policy accepts (docs/dwell-policy.md)"};
  }
  const srv::DwellSettings after{policy.skipping_enabled, policy.max_dwell, policy.rule};
  const std::string change =
      fmt::format("skipping {}->{} max_dwell_ms {}->{} rule {}->{}", before.skipping_enabled,
                  after.skipping_enabled, before.max_dwell.count(), after.max_dwell.count(),
                  to_string(before.rule), to_string(after.rule));
  // The detail is JSON: a restart reads "after" back (restore_dwell_settings).
  persist(store::AuditEntry{
      Millis{clock_.epoch_ms(world_->now())}, caller.name, std::string(kDwellSettingsAction),
      "policy",
      srv::dump_json({{"before", srv::to_json(before)}, {"after", srv::to_json(after)}})});
  logger_.info("event=dwell_settings_changed by={} {}", srv::log_value(caller.name), change);
  wake_.notify_all();
  return after;
}

srv::ServiceResult<std::unique_ptr<srv::EventSubscription>> LiveSite::subscribe(
    const srv::EventFilter& filter, std::optional<uint64_t> resume_after) {
  auto sub = hub_.subscribe(filter, resume_after);
  if (!sub) return ServiceError{ErrorKind::kUnavailable, "", sub.error().message, ""};
  return std::move(sub).value();
}

srv::SiteInfo LiveSite::site() {
  std::lock_guard lock(mu_);
  catch_up();
  srv::SiteInfo info;
  info.name = site_.warehouse().name;
  info.now = Millis{clock_.epoch_ms(world_->now())};
  info.started_at = Millis{clock_.epoch_ms(Millis{0})};
  info.speed = clock_.speed();
  info.robots = static_cast<int>(robot_labels_.size());
  info.pickers = static_cast<int>(picker_labels_.size());
  for (int z = 0; z < world_->controller().zones().zones(); ++z)
    info.zones.push_back(ZoneId{static_cast<uint32_t>(z)});
  info.robots_mode = options_.adapter ? std::string(options_.adapter->name()) : "sim";
  info.pickers_mode = options_.pickers == sim::PickerMode::kExternal ? "people" : "sim";
  return info;
}

srv::Health LiveSite::health() {
  std::lock_guard lock(mu_);
  if (!world_failure_.ok())
    return srv::Health{false, "the site stopped: " + world_failure_.error().message};
  if (stopping_) return srv::Health{false, "shutting down"};
  return srv::Health{true, ""};
}

std::vector<srv::Gauge> LiveSite::gauges() {
  std::lock_guard lock(mu_);
  catch_up();
  std::vector<srv::Gauge> out;
  const ctl::Controller& c = world_->controller();
  std::vector<int> by_state(srv::kRobotStateCount, 0);
  // As the API shows them (paused, charging), not as the controller has them.
  for (uint32_t r = 0; r < robot_labels_.size(); ++r) {
    const RobotId id{r};
    if (const auto robot = c.robot(id)) {
      const auto vehicle =
          options_.adapter ? options_.adapter->vehicle_link(id) : std::optional<srv::VehicleLink>();
      ++by_state[static_cast<size_t>(shown_state(id, robot->state, vehicle).state)];
    }
  }
  for (size_t s = 0; s < by_state.size(); ++s)
    out.push_back(
        srv::Gauge{"fleetpick_robots",
                   "Robots by state",
                   {{"state", std::string(srv::to_string(static_cast<srv::RobotState>(s)))}},
                   static_cast<double>(by_state[s])});
  out.push_back(srv::Gauge{"fleetpick_orders_queued",
                           "Orders waiting for a robot",
                           {},
                           static_cast<double>(c.queued_orders())});
  out.push_back(srv::Gauge{"fleetpick_orders_held",
                           "Orders held until their release time",
                           {},
                           static_cast<double>(held_.size())});
  out.push_back(srv::Gauge{"fleetpick_robots_waiting",
                           "Robots dwelling without a picker",
                           {},
                           static_cast<double>(c.waiting_robots())});
  out.push_back(srv::Gauge{"fleetpick_policy_decisions_total",
                           "Dwell policy decisions",
                           {},
                           static_cast<double>(c.counters().policy_decisions)});
  out.push_back(srv::Gauge{
      "fleetpick_skips_total", "Stops skipped", {}, static_cast<double>(c.counters().skips)});
  out.push_back(srv::Gauge{
      "fleetpick_site_time_seconds", "Site clock since start", {}, to_seconds(world_->now())});
  out.push_back(srv::Gauge{"fleetpick_orders_retired_total",
                           "Finished orders the site no longer holds in memory (read from the "
                           "store)",
                           {},
                           static_cast<double>(orders_retired_)});
  out.push_back(srv::Gauge{"fleetpick_controller_order_records",
                           "Order records the controller holds (in chunks of ids)",
                           {},
                           static_cast<double>(c.order_records_held())});
  const store::StoreStats stats = store_->stats();
  out.push_back(srv::Gauge{"fleetpick_store_queue_depth",
                           "Store writes queued",
                           {},
                           static_cast<double>(stats.queue_depth)});
  out.push_back(srv::Gauge{"fleetpick_store_transactions_total",
                           "Store group commits",
                           {},
                           static_cast<double>(stats.transactions)});
  out.push_back(srv::Gauge{"fleetpick_store_background_failures_total",
                           "Queued store writes that failed for good (the database is behind "
                           "the site)",
                           {},
                           static_cast<double>(stats.background_failures)});
  out.push_back(srv::Gauge{"fleetpick_store_background_retries_total",
                           "Queued store writes tried again after their group failed",
                           {},
                           static_cast<double>(stats.background_retries)});
  out.push_back(srv::Gauge{"fleetpick_refused_events_total",
                           "Events the site could not apply",
                           {},
                           static_cast<double>(refused_events_)});
  // The event stream (GET /v1/events): who listens, what slow readers lost,
  // and how far back a reconnecting client can resume.
  const srv::EventHub::Window window = hub_.window();
  out.push_back(srv::Gauge{"fleetpick_events_published_total",
                           "Events published on the stream",
                           {},
                           static_cast<double>(hub_.published_total())});
  out.push_back(srv::Gauge{"fleetpick_event_subscribers",
                           "Event stream subscribers",
                           {},
                           static_cast<double>(hub_.subscribers())});
  out.push_back(srv::Gauge{"fleetpick_events_dropped_total",
                           "Events slow subscribers lost (their queue was full)",
                           {},
                           static_cast<double>(hub_.dropped_total())});
  out.push_back(srv::Gauge{"fleetpick_event_replay_events",
                           "Events in the replay window",
                           {},
                           static_cast<double>(window.events)});
  out.push_back(srv::Gauge{"fleetpick_event_replay_bytes",
                           "Bytes of event data in the replay window",
                           {},
                           static_cast<double>(window.bytes)});
  // Events are stamped on the site clock's epoch, which runs `speed` times
  // the wall clock; a client is away for wall time.
  out.push_back(srv::Gauge{
      "fleetpick_event_replay_span_seconds",
      "Wall time the replay window reaches back: a client away longer resumes with a loss",
      {},
      window.first_at
          ? to_seconds(Millis{clock_.epoch_ms(world_->now())} - *window.first_at) / clock_.speed()
          : 0.0});
  if (options_.adapter)
    for (srv::Gauge& g : options_.adapter->metrics()) out.push_back(std::move(g));
  return out;
}

}  // namespace fleetpick::live
