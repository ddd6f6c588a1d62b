// TEST DOUBLE — not the fleetpick runtime. A SiteService over a tiny
// in-memory site (robots R1 and R2, pickers P1 and P2, zones 0 and 1, SKUs
// SKU-1..SKU-3 in bins L01001A..L01003A) that records every call, so that
// the HTTP layer can be tested alone: that it validates before calling,
// calls the right method with the right values, and renders replies and
// errors as documented. Its site logic is only as deep as those tests need;
// the real behaviour is tested against the `fleetpick serve` process
// (serve_process.h).
#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/server/event_hub.h"
#include "fleetpick/server/site_service.h"

namespace fleetpick::server::testing {

class RecordingSiteService : public SiteService {
 public:
  static constexpr Millis kNow{1'748'764'800'000};  // 2025-06-01T08:00:00Z

  // A small replay window, so that tests can outrun it.
  RecordingSiteService() : hub_(EventHubLimits{16, 4, 16, size_t{1} << 20}) {}

  // Every call so far, as "method arg...".
  std::vector<std::string> calls() const {
    std::lock_guard lock(mu_);
    return calls_;
  }
  void clear_calls() {
    std::lock_guard lock(mu_);
    calls_.clear();
  }
  // The next call that can fail returns this error instead.
  void fail_next(ServiceError error) {
    std::lock_guard lock(mu_);
    fail_next_ = std::move(error);
  }
  void set_health(Health health) {
    std::lock_guard lock(mu_);
    health_ = std::move(health);
  }
  void set_extra_gauges(std::vector<Gauge> gauges) {
    std::lock_guard lock(mu_);
    extra_gauges_ = std::move(gauges);
  }
  // As if the controller had put the order on robot R1.
  void mark_assigned(OrderId id) {
    std::lock_guard lock(mu_);
    Stored& o = orders_.at(id.value);
    o.view.state = OrderState::kAssigned;
    o.view.robot = RobotId{0};
    for (auto& line : o.view.lines) line.state = LineState::kAssigned;
  }
  EventHub& hub() { return hub_; }

  SiteInfo site() override {
    record("site");
    return SiteInfo{"test-double", kNow, 1.0, 2, 2, {ZoneId{0}, ZoneId{1}}, "sim", "people"};
  }
  Health health() override {
    record("health");
    std::lock_guard lock(mu_);
    return health_;
  }

  ServiceResult<SubmitReply> submit_orders(const SubmitOrders& request,
                                           const Caller& caller) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("submit_orders key={} orders={} caller={}",
                                 request.idempotency_key, request.orders.size(), caller.name));
    if (auto e = take_failure()) return *e;
    if (const auto it = replies_.find(request.idempotency_key); it != replies_.end()) {
      bool same = it->second.orders.size() == request.orders.size();
      for (size_t i = 0; same && i < request.orders.size(); ++i) {
        same = it->second.orders[i].external_id == request.orders[i].external_id;
      }
      if (!same) {
        return ServiceError{
            ErrorKind::kConflict, "",
            fmt::format("idempotency key '{}' was used for other orders", request.idempotency_key),
            "a new key for a new submission"};
      }
      SubmitReply again = it->second;
      for (auto& o : again.orders) o.created = false;
      return again;
    }
    for (size_t i = 0; i < request.orders.size(); ++i) {
      const NewOrder& order = request.orders[i];
      for (const auto& [id, stored] : orders_) {
        if (stored.view.external_id == order.external_id) {
          return ServiceError{ErrorKind::kConflict, fmt::format("/orders/{}/external_id", i),
                              fmt::format("order '{}' exists already (order {}) under another "
                                          "idempotency key",
                                          order.external_id, id),
                              "a new external_id, or the original key"};
        }
      }
      for (size_t j = 0; j < order.lines.size(); ++j) {
        if (!bin_of(order.lines[j].sku)) {
          return ServiceError{ErrorKind::kUnknownSku, fmt::format("/orders/{}/lines/{}/sku", i, j),
                              fmt::format("unknown SKU '{}'", order.lines[j].sku),
                              "a SKU in the site's slotting (SKU-1, SKU-2, SKU-3)"};
        }
      }
    }
    SubmitReply reply;
    for (const NewOrder& order : request.orders) {
      Stored s;
      s.view.id = OrderId{static_cast<uint32_t>(orders_.size())};
      s.view.external_id = order.external_id;
      s.view.priority = order.priority;
      s.view.due = order.due;
      s.view.received_at = kNow;
      for (const auto& line : order.lines) {
        s.view.lines.push_back(OrderLineView{LineId{next_line_++}, line.sku, line.quantity,
                                             line.function, LineState::kQueued, 0, ""});
      }
      reply.orders.push_back({s.view.id, order.external_id, true});
      orders_.emplace(s.view.id.value, std::move(s));
    }
    replies_.emplace(request.idempotency_key, reply);
    return reply;
  }

  ServiceResult<OrderView> order(OrderId id) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("order {}", id.value));
    if (auto e = take_failure()) return *e;
    const auto it = orders_.find(id.value);
    if (it == orders_.end()) return not_found("order", id.value);
    return it->second.view;
  }

  // The orders map is by id, as the real store lists them.
  ServiceResult<OrderPage> list_orders(const OrderQuery& query) override {
    std::lock_guard lock(mu_);
    calls_.push_back(
        fmt::format("list_orders after={} limit={} state={} external_id={} changed_after={}",
                    query.after ? std::to_string(query.after->value) : "-", query.limit,
                    query.state ? to_string(*query.state) : "-", query.external_id.value_or("-"),
                    query.changed_after ? std::to_string(*query.changed_after) : "-"));
    if (auto e = take_failure()) return *e;
    OrderPage page;
    // The fake keeps no revisions: its feed is every order, by id, and the
    // cursor the number of orders.
    if (query.changed_after) page.next_changed_after = static_cast<int64_t>(orders_.size());
    auto it = query.after ? orders_.upper_bound(query.after->value) : orders_.begin();
    for (; it != orders_.end(); ++it) {
      if (query.state && it->second.view.state != *query.state) continue;
      if (query.external_id && it->second.view.external_id != *query.external_id) continue;
      if (page.orders.size() == query.limit) {
        page.next_after = page.orders.back().id;
        break;
      }
      page.orders.push_back(it->second.view);
    }
    return page;
  }

  ServiceResult<OrderView> cancel_order(OrderId id, const Caller&) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("cancel_order {}", id.value));
    if (auto e = take_failure()) return *e;
    const auto it = orders_.find(id.value);
    if (it == orders_.end()) return not_found("order", id.value);
    OrderView& view = it->second.view;
    if (view.state != OrderState::kQueued) {
      return ServiceError{ErrorKind::kConflict, "",
                          fmt::format("order {} is {}; only a queued order can be cancelled",
                                      id.value, to_string(view.state)),
                          "an order in state queued"};
    }
    view.state = OrderState::kCancelled;
    return view;
  }

  ServiceResult<OrderView> update_order(OrderId id, const OrderUpdate& update,
                                        const Caller&) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("update_order {} priority={} due={} clear_due={}", id.value,
                                 update.priority ? std::to_string(*update.priority) : "-",
                                 update.due ? std::to_string(update.due->count()) : "-",
                                 update.clear_due));
    if (auto e = take_failure()) return *e;
    const auto it = orders_.find(id.value);
    if (it == orders_.end()) return not_found("order", id.value);
    OrderView& view = it->second.view;
    if (view.state == OrderState::kPacked || view.state == OrderState::kCancelled) {
      return ServiceError{ErrorKind::kConflict, "",
                          fmt::format("order {} is {}", id.value, to_string(view.state)),
                          "an order not packed or cancelled"};
    }
    if (update.priority) view.priority = *update.priority;
    if (update.due) view.due = update.due;
    if (update.clear_due) view.due.reset();
    return view;
  }

  ServiceResult<PickerSession> log_in(const LogIn& request, const Caller&) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("log_in {} zone={}", request.picker.value,
                                 request.zone ? std::to_string(request.zone->value) : "-"));
    if (auto e = take_failure()) return *e;
    if (request.picker.value >= 2) return not_found("picker", request.picker.value);
    if (request.zone && request.zone->value >= 2) {
      return ServiceError{ErrorKind::kBadInput, "/zone",
                          fmt::format("the site has no zone {}", request.zone->value),
                          "one of the zones of GET /v1/site (0, 1)"};
    }
    auto& session = sessions_[request.picker.value];
    if (session) {
      return ServiceError{ErrorKind::kConflict, "",
                          fmt::format("picker {} is logged in already", request.picker.value),
                          "log out first"};
    }
    session = PickerSession{request.picker, label("P", request.picker.value), request.zone, kNow};
    return *session;
  }

  ServiceResult<Done> log_out(PickerId picker, const Caller&) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("log_out {}", picker.value));
    if (auto e = take_failure()) return *e;
    if (auto e = check_session(picker)) return *e;
    sessions_[picker.value].reset();
    return Done{};
  }

  ServiceResult<NextTask> next_task(PickerId picker, const Caller&) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("next_task {}", picker.value));
    if (auto e = take_failure()) return *e;
    if (auto e = check_session(picker)) return *e;
    for (auto& [id, stored] : orders_) {
      if (stored.view.state == OrderState::kCancelled) continue;
      for (const auto& line : stored.view.lines) {
        if (line.state == LineState::kPicked || line.state == LineState::kShort ||
            line.state == LineState::kPacked) {
          continue;
        }
        PickTask task{RobotId{0}, "R1", stop(), 12.5, {}};
        task.lines.push_back(TaskLine{*line.id, stored.view.id, stored.view.external_id,
                                      *bin_of(line.sku), line.sku, "test item",
                                      line.quantity - line.picked_quantity});
        return NextTask{task};
      }
    }
    return NextTask{
        NoTask{"no robot waits for a picker", {WaitingRobot{RobotId{1}, "R2", stop(), kNow}}}};
  }

  ServiceResult<PickReceipt> confirm_pick(const PickConfirmation& pick, const Caller&) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("confirm_pick picker={} line={} bin={} sku={} quantity={}",
                                 pick.picker.value, pick.line.value, pick.bin, pick.sku,
                                 pick.quantity));
    if (auto e = take_failure()) return *e;
    if (auto e = check_session(pick.picker)) return *e;
    auto found = find_line(pick.line);
    if (!found) return not_found("line", pick.line.value);
    auto& [order, line] = *found;
    if (auto e = check_open(*line)) return *e;
    const std::string bin = *bin_of(line->sku);
    if (pick.bin != bin) {
      return ServiceError{
          ErrorKind::kMismatch, "/bin",
          fmt::format("scanned bin {}, but line {} is in bin {}", pick.bin, line->id->value, bin),
          bin};
    }
    if (!bin_of(pick.sku)) {
      return ServiceError{ErrorKind::kUnknownSku, "/sku",
                          fmt::format("scanned SKU {} is not one the site holds", pick.sku),
                          line->sku};
    }
    if (pick.sku != line->sku) {
      return ServiceError{ErrorKind::kMismatch, "/sku",
                          fmt::format("scanned SKU {}, but line {} is SKU {}", pick.sku,
                                      line->id->value, line->sku),
                          line->sku};
    }
    const int64_t left = line->quantity - line->picked_quantity;
    if (pick.quantity != left) {
      return ServiceError{ErrorKind::kMismatch, "/quantity",
                          fmt::format("confirmed {} units, but line {} has {} to pick (report "
                                      "fewer as a short pick)",
                                      pick.quantity, line->id->value, left),
                          std::to_string(left)};
    }
    line->picked_quantity = line->quantity;
    line->state = LineState::kPicked;
    return receipt(*order, *line);
  }

  ServiceResult<PickReceipt> report_short(const ShortReport& report, const Caller&) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("report_short picker={} line={} picked={} reason={}",
                                 report.picker.value, report.line.value, report.picked_quantity,
                                 report.reason));
    if (auto e = take_failure()) return *e;
    if (auto e = check_session(report.picker)) return *e;
    auto found = find_line(report.line);
    if (!found) return not_found("line", report.line.value);
    auto& [order, line] = *found;
    if (auto e = check_open(*line)) return *e;
    if (report.picked_quantity >= line->quantity) {
      return ServiceError{ErrorKind::kBadInput, "/picked_quantity",
                          fmt::format("picked_quantity {} is not short of the line's {}",
                                      report.picked_quantity, line->quantity),
                          fmt::format("0..{}", line->quantity - 1)};
    }
    line->picked_quantity = report.picked_quantity;
    line->state = LineState::kShort;
    line->short_reason = report.reason;
    return receipt(*order, *line);
  }

  std::vector<RobotView> robots() override {
    record("robots");
    std::lock_guard lock(mu_);
    return {robot_view(0), robot_view(1)};
  }
  ServiceResult<RobotView> robot(RobotId id) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("robot {}", id.value));
    if (auto e = take_failure()) return *e;
    if (id.value >= 2) return not_found("robot", id.value);
    return robot_view(id.value);
  }
  std::vector<PickerView> pickers() override {
    record("pickers");
    std::lock_guard lock(mu_);
    return {picker_view(0), picker_view(1)};
  }
  ServiceResult<PickerView> picker(PickerId id) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("picker {}", id.value));
    if (auto e = take_failure()) return *e;
    if (id.value >= 2) return not_found("picker", id.value);
    return picker_view(id.value);
  }
  ServiceResult<std::vector<VisitView>> visits(const VisitQuery& query) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("visits limit={} robot={}", query.limit,
                                 query.robot ? std::to_string(query.robot->value) : "-"));
    if (auto e = take_failure()) return *e;
    if (query.robot && query.robot->value >= 2) return not_found("robot", query.robot->value);
    std::vector<VisitView> out;
    for (size_t i = 0; i < std::min<size_t>(query.limit, 3); ++i) {
      out.push_back(VisitView{RobotId{0}, "R1", stop(), kNow - Millis{60'000 * int64_t(i + 1)},
                              kNow - Millis{30'000 * int64_t(i + 1)}, Millis{12'000}, PickerId{0},
                              VisitOutcome::kPicked, 3});
    }
    return out;
  }
  Kpis kpis() override {
    record("kpis");
    return Kpis{kNow, Millis{900'000}, 420.5, 210.25, Millis{15'500}, Millis{61'000}, 2.0, 1, 7, 0};
  }
  KpiHistory kpi_history() override {
    record("kpi_history");
    Kpis earlier{kNow - Millis{5'000},
                 Millis{900'000},
                 400,
                 200,
                 Millis{15'000},
                 Millis{60'000},
                 2.0,
                 1,
                 6,
                 0};
    return KpiHistory{Millis{5'000}, {earlier, kpis()}};
  }

  ServiceResult<RobotView> set_robot_paused(RobotId id, bool paused,
                                            const Caller& caller) override {
    std::lock_guard lock(mu_);
    calls_.push_back(
        fmt::format("set_robot_paused {} {} caller={}", id.value, paused, caller.name));
    if (auto e = take_failure()) return *e;
    if (id.value >= 2) return not_found("robot", id.value);
    paused_[id.value] = paused;
    return robot_view(id.value);
  }
  ServiceResult<PickerView> set_picker_zone(PickerId id, std::optional<ZoneId> zone,
                                            const Caller&) override {
    std::lock_guard lock(mu_);
    calls_.push_back(
        fmt::format("set_picker_zone {} {}", id.value, zone ? std::to_string(zone->value) : "-"));
    if (auto e = take_failure()) return *e;
    if (id.value >= 2) return not_found("picker", id.value);
    if (zone && zone->value >= 2) {
      return ServiceError{ErrorKind::kBadInput, "/zone",
                          fmt::format("the site has no zone {}", zone->value), "0 or 1, or null"};
    }
    zones_[id.value] = zone;
    return picker_view(id.value);
  }
  DwellSettings dwell_settings() override {
    record("dwell_settings");
    std::lock_guard lock(mu_);
    return settings_;
  }
  ServiceResult<DwellSettings> update_dwell_settings(const DwellSettingsPatch& patch,
                                                     const Caller&) override {
    std::lock_guard lock(mu_);
    calls_.push_back(fmt::format("update_dwell_settings max_dwell={}",
                                 patch.max_dwell ? std::to_string(patch.max_dwell->count()) : "-"));
    if (auto e = take_failure()) return *e;
    if (patch.skipping_enabled) settings_.skipping_enabled = *patch.skipping_enabled;
    if (patch.max_dwell) settings_.max_dwell = *patch.max_dwell;
    if (patch.rule) settings_.rule = *patch.rule;
    return settings_;
  }

  ServiceResult<std::unique_ptr<EventSubscription>> subscribe(
      const EventFilter& filter, std::optional<uint64_t> resume_after) override {
    {
      std::lock_guard lock(mu_);
      calls_.push_back(fmt::format("subscribe kinds={} resume_after={}", filter.kinds,
                                   resume_after ? std::to_string(*resume_after) : "-"));
      if (auto e = take_failure()) return *e;
    }
    auto subscription = hub_.subscribe(filter, resume_after);
    if (!subscription.ok()) {
      return ServiceError{ErrorKind::kUnavailable, "", subscription.error().message, ""};
    }
    return std::move(subscription.value());
  }

  std::vector<Gauge> gauges() override {
    std::lock_guard lock(mu_);
    calls_.push_back("gauges");
    std::vector<Gauge> out = {
        {"fleetpick_site_orders",
         "Orders the site holds.",
         {},
         static_cast<double>(orders_.size())},
        {"fleetpick_site_robots", "Robots by state.", {{"state", "waiting"}}, 1},
        {"fleetpick_site_robots", "Robots by state.", {{"state", "driving"}}, 1},
    };
    out.insert(out.end(), extra_gauges_.begin(), extra_gauges_.end());
    return out;
  }

 private:
  struct Stored {
    OrderView view;
  };

  void record(std::string call) {
    std::lock_guard lock(mu_);
    calls_.push_back(std::move(call));
  }
  std::optional<ServiceError> take_failure() {
    auto e = std::move(fail_next_);
    fail_next_.reset();
    return e;
  }
  static ServiceError not_found(std::string_view what, uint32_t id) {
    return ServiceError{ErrorKind::kNotFound, "", fmt::format("no {} {}", what, id), ""};
  }
  static std::string label(std::string_view prefix, uint32_t index) {
    return fmt::format("{}{}", prefix, index + 1);
  }
  static std::optional<std::string> bin_of(std::string_view sku) {
    if (sku == "SKU-1") return "L01001A";
    if (sku == "SKU-2") return "L01002A";
    if (sku == "SKU-3") return "L01003A";
    return std::nullopt;
  }
  static Location stop() { return Location{FiducialId{1001}, 1, 1, "left", 2.5, 4.0, 1.5708}; }
  std::optional<ServiceError> check_session(PickerId picker) {
    if (picker.value >= 2) return not_found("picker", picker.value);
    if (!sessions_[picker.value]) {
      return ServiceError{ErrorKind::kConflict, "",
                          fmt::format("picker {} is not logged in", picker.value),
                          "POST /v1/pickers/{picker_id}/session first"};
    }
    return std::nullopt;
  }
  static std::optional<ServiceError> check_open(const OrderLineView& line) {
    if (line.state == LineState::kPicked || line.state == LineState::kShort ||
        line.state == LineState::kPacked) {
      return ServiceError{
          ErrorKind::kConflict, "/line_id",
          fmt::format("line {} is {} already", line.id->value, to_string(line.state)),
          "a line still to pick"};
    }
    return std::nullopt;
  }
  std::optional<std::pair<OrderView*, OrderLineView*>> find_line(LineId id) {
    for (auto& [key, stored] : orders_) {
      for (auto& line : stored.view.lines) {
        if (line.id == id) return std::pair{&stored.view, &line};
      }
    }
    return std::nullopt;
  }
  static PickReceipt receipt(OrderView& order, const OrderLineView& line) {
    const bool done = std::all_of(order.lines.begin(), order.lines.end(), [](const auto& l) {
      return l.state == LineState::kPicked || l.state == LineState::kShort;
    });
    order.state = done ? OrderState::kPicked : OrderState::kPicking;
    return PickReceipt{*line.id, line.state, order.id, order.state, 0};
  }
  RobotView robot_view(uint32_t i) const {
    RobotView r;
    r.id = RobotId{i};
    r.label = label("R", i);
    r.paused = paused_[i];
    r.state =
        r.paused ? RobotState::kPaused : (i == 0 ? RobotState::kWaiting : RobotState::kDriving);
    r.x = 2.5 + i;
    r.y = 4.0;
    r.current_stop = stop();
    if (i == 0) r.dwell_started_at = kNow - Millis{12'000};
    r.stops_left = 3;
    return r;
  }
  PickerView picker_view(uint32_t i) const {
    PickerView p;
    p.id = PickerId{i};
    p.label = label("P", i);
    p.state = sessions_[i] ? PickerState::kIdle : PickerState::kLoggedOut;
    p.zone = zones_[i];
    p.position = PositionEstimate{1.0, 2.0, PositionSource::kLastPick, kNow};
    if (i == 0) p.heading_to = RobotId{0};
    return p;
  }

  EventHub hub_;
  mutable std::mutex mu_;
  std::vector<std::string> calls_;
  std::optional<ServiceError> fail_next_;
  Health health_;
  std::vector<Gauge> extra_gauges_;
  std::map<uint32_t, Stored> orders_;
  std::map<std::string, SubmitReply> replies_;
  uint32_t next_line_ = 0;
  std::optional<PickerSession> sessions_[2];
  std::optional<ZoneId> zones_[2];
  bool paused_[2] = {false, false};
  DwellSettings settings_;
};

}  // namespace fleetpick::server::testing
