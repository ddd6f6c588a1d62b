// A LiveSite whose robots are a real second fleet (live::ScriptedFleet behind
// the RobotAdapter seam), not the world's simulated robots: orders complete
// end to end; a robot taken out of service mid-order has its open lines
// completed by another robot, each line picked once; pausing is forwarded.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fleetpick/live/live_site.h"
#include "fleetpick/live/scripted_fleet.h"
#include "fleetpick/server/json_io.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/store/sqlite_store.h"
#include "fleetpick/warehouse/layout_io.h"

namespace fleetpick::live {
namespace {

namespace srv = fleetpick::server;
using std::chrono::steady_clock;

const srv::Caller kWms{srv::Role::kWms, "test-wms"};
const srv::Caller kPicker{srv::Role::kPicker, "test-picker"};
const srv::Caller kAdmin{srv::Role::kAdmin, "test-admin"};

// A fresh folder per test and `purpose`, removed with it.
class TempDir {
 public:
  explicit TempDir(const std::string& purpose = "live") {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("fleetpick-" + purpose + "-" + info->name() + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

sim::Scenario small_scenario(int robots, int pickers) {
  sim::Scenario s = sim::default_scenario();
  s.name = "live-adapter";
  s.layout.generate.aisles = 4;
  s.layout.generate.bays_per_side = 6;
  s.robots.count = robots;
  s.pickers.count = pickers;
  s.order_server.totes_per_robot = 1;
  s.policy.skipping_enabled = false;  // the tests decide when a robot leaves
  return s;
}

// A running site with a scripted fleet, and a stream to wait on.
struct Site {
  TempDir dir;
  sim::Scenario scenario;
  std::unique_ptr<SiteModel> model;
  spdlog::logger logger{"live-adapter-test", std::make_shared<spdlog::sinks::null_sink_mt>()};
  ScriptedFleet* fleet = nullptr;  // owned by live
  std::unique_ptr<LiveSite> live;
  std::unique_ptr<srv::EventSubscription> events;

  Site(int robots, int pickers, sim::PickerMode mode)
      : Site(small_scenario(robots, pickers), mode) {}
  Site(sim::Scenario site_scenario, sim::PickerMode mode) : scenario(std::move(site_scenario)) {
    auto built = SiteModel::build(scenario, 1);
    EXPECT_TRUE(built.ok()) << (built.ok() ? "" : built.error().message);
    model = std::move(built).value();
    start(mode);
  }
  ~Site() {
    events.reset();
    if (live) live->stop();
  }

  // Stops the site and starts a new one on the same store, with a new fleet
  // (every robot in service at induction), as a restarted server would.
  void restart(sim::PickerMode mode) {
    events.reset();
    live->stop();
    live.reset();
    start(mode);
  }

  void start(sim::PickerMode mode) {
    const int robots = scenario.robots.count;
    ScriptedFleetOptions fleet_options;
    fleet_options.speed_mps = 1.5;
    fleet_options.induction_time = Millis{5'000};
    fleet_options.unload_time = Millis{5'000};
    auto made = ScriptedFleet::create(*model, robots, fleet_options);
    EXPECT_TRUE(made.ok());
    fleet = made->get();
    auto store = store::open_sqlite_store(dir.file("orders.db"));
    EXPECT_TRUE(store.ok()) << (store.ok() ? "" : store.error().message);
    LiveOptions options;
    options.speed = 100;
    options.pickers = mode;
    options.demo_orders = false;
    options.snapshot_interval = Millis{50};
    // Finished orders are retired when a test says so (retire_finished()),
    // never by the site's own thread in the middle of one on a slow machine.
    options.retire_interval = Millis{3'600'000};
    options.adapter = std::move(made).value();
    auto created =
        LiveSite::create(scenario, *model, std::move(store).value(), std::move(options), logger);
    EXPECT_TRUE(created.ok()) << (created.ok() ? "" : created.error().message);
    live = std::move(created).value();
    auto sub = live->subscribe(srv::EventFilter{}, std::nullopt);
    EXPECT_TRUE(sub.ok());
    events = std::move(sub).value();
    auto started = live->start();
    EXPECT_TRUE(started.ok()) << (started.ok() ? "" : started.error().message);
  }

  // Waits on the site's event stream (snapshots every 50 ms) until `done`
  // holds, for at most `limit` of wall time.
  template <typename Done>
  bool wait_for(Done done, std::chrono::seconds limit = std::chrono::seconds{30}) {
    const auto deadline = steady_clock::now() + limit;
    while (!done()) {
      if (steady_clock::now() > deadline) return false;
      events->next(Millis{100});
    }
    return true;
  }

  OrderId submit(const std::string& external_id, const std::vector<std::string>& skus) {
    srv::SubmitOrders request;
    request.idempotency_key = "key-" + external_id;
    srv::NewOrder& order = request.orders.emplace_back();
    order.external_id = external_id;
    for (const std::string& sku : skus) order.lines.push_back(srv::NewOrderLine{sku, 2, {}});
    auto reply = live->submit_orders(request, kWms);
    EXPECT_TRUE(reply.ok()) << (reply.ok() ? "" : reply.error().message);
    return reply.ok() ? reply->orders.at(0).id : OrderId{0};
  }

  bool packed(OrderId id) {
    auto view = live->order(id);
    return view.ok() && view->state == srv::OrderState::kPacked;
  }

  double gauge(const std::string& name) { return gauges()[name]; }
  // Every gauge of one gauges() call, by name (-1 for a name absent): one
  // instant of a site that keeps running. Labelled gauges keep their last.
  std::map<std::string, double> gauges() {
    std::map<std::string, double> out;
    for (const srv::Gauge& g : live->gauges()) out[g.name] = g.value;
    return out;
  }

  // SKUs at `n` distinct sites, in different aisles where possible.
  std::vector<std::string> skus_at_distinct_sites(size_t n) const {
    const auto& skus = model->warehouse().slotting.skus();
    std::vector<std::string> chosen;
    std::vector<size_t> sites;
    for (int pass = 0; pass < 2 && chosen.size() < n; ++pass)
      for (size_t i = 0; i < skus.size() && chosen.size() < n; ++i) {
        const size_t s = model->site_of_sku(i);
        const int aisle = model->place(s).aisle;
        const bool aisle_used = std::any_of(
            sites.begin(), sites.end(), [&](size_t t) { return model->place(t).aisle == aisle; });
        if (std::find(sites.begin(), sites.end(), s) != sites.end() || (pass == 0 && aisle_used))
          continue;
        chosen.push_back(skus[i]);
        sites.push_back(s);
      }
    EXPECT_EQ(chosen.size(), n);
    return chosen;
  }
};

std::optional<srv::PickTask> task_of(LiveSite& live, PickerId picker) {
  auto next = live.next_task(picker, kPicker);
  if (!next.ok()) return std::nullopt;
  if (const auto* task = std::get_if<srv::PickTask>(&next.value())) return *task;
  return std::nullopt;
}

srv::PickConfirmation confirmation(PickerId picker, const srv::TaskLine& line) {
  return srv::PickConfirmation{picker, line.line, line.bin, line.sku, line.quantity};
}

// A site that runs for months holds only its open orders: once what
// finished them is durable, finished orders are forgotten (the controller's
// records and the site's own) and answered from the store, with the same
// views but for their line ids. An order cancelled while held for its
// release never reached the controller: its id is passed over at once.
TEST(LiveSiteAdapter, FinishedOrdersAreForgottenAndAnsweredFromTheStore) {
  Site s(2, 2, sim::PickerMode::kSimulated);
  const auto skus = s.skus_at_distinct_sites(2);
  std::vector<OrderId> packed;
  for (int i = 0; i < 4; ++i)
    packed.push_back(s.submit("RET-" + std::to_string(i), {skus[i % 2], skus[(i + 1) % 2]}));
  // Two robots with a tote each are busy: the fifth order is queued.
  const OrderId queued = s.submit("RET-QUEUED", {skus[0]});
  ASSERT_TRUE(s.live->cancel_order(queued, kWms).ok());
  srv::SubmitOrders later;
  later.idempotency_key = "key-RET-HELD";
  srv::NewOrder& held = later.orders.emplace_back();
  held.external_id = "RET-HELD";
  held.lines.push_back(srv::NewOrderLine{skus[1], 1, {}});
  held.release_at = Millis{s.live->clock().epoch_ms(Millis{0}) + 24 * 3600 * 1000};
  auto reply = s.live->submit_orders(later, kWms);
  ASSERT_TRUE(reply.ok()) << reply.error().message;
  const OrderId held_id = reply->orders.at(0).id;
  ASSERT_TRUE(s.live->cancel_order(held_id, kWms).ok());
  ASSERT_TRUE(s.wait_for([&] {
    return std::all_of(packed.begin(), packed.end(), [&](OrderId o) { return s.packed(o); });
  })) << "orders not packed in time";

  std::vector<OrderId> finished = packed;
  finished.push_back(queued);
  finished.push_back(held_id);
  const auto view_without_line_ids = [&](OrderId o) {
    auto view = s.live->order(o);
    EXPECT_TRUE(view.ok());
    nlohmann::json j = view.ok() ? srv::to_json(view.value()) : nlohmann::json{};
    for (auto& line : j["lines"]) line["line_id"] = nullptr;
    return j;
  };
  std::map<uint32_t, nlohmann::json> before;
  for (OrderId o : finished) before[o.value] = view_without_line_ids(o);
  EXPECT_EQ(s.gauge("fleetpick_orders_retired_total"), 0.0);
  EXPECT_EQ(s.live->retire_finished(), 5u) << "4 packed, 1 cancelled";
  EXPECT_EQ(s.gauge("fleetpick_orders_retired_total"), 5.0);
  EXPECT_EQ(s.live->retire_finished(), 0u);
  for (OrderId o : finished) {
    SCOPED_TRACE(o.value);
    auto view = s.live->order(o);
    ASSERT_TRUE(view.ok());
    for (const srv::OrderLineView& line : view->lines) EXPECT_FALSE(line.id) << "from the store";
    EXPECT_EQ(view_without_line_ids(o), before[o.value]);
  }
  // A forgotten order is finished as before: no cancel, no change.
  auto cancel = s.live->cancel_order(packed[0], kWms);
  ASSERT_FALSE(cancel.ok());
  EXPECT_EQ(cancel.error().kind, srv::ErrorKind::kConflict);
  srv::OrderUpdate update;
  update.priority = 5;
  auto changed = s.live->update_order(packed[1], update, kWms);
  ASSERT_FALSE(changed.ok());
  EXPECT_EQ(changed.error().kind, srv::ErrorKind::kConflict);
  // The site goes on.
  const OrderId next = s.submit("RET-NEXT", {skus[0], skus[1]});
  ASSERT_TRUE(s.wait_for([&] { return s.packed(next); }));
  EXPECT_EQ(s.gauge("fleetpick_refused_events_total"), 0);
}

TEST(LiveSiteAdapter, OrdersCompleteEndToEndThroughTheAdapter) {
  Site s(3, 2, sim::PickerMode::kSimulated);
  EXPECT_EQ(s.live->site().robots_mode, "scripted");
  const auto skus = s.skus_at_distinct_sites(4);
  std::vector<OrderId> orders;
  for (int i = 0; i < 6; ++i)
    orders.push_back(s.submit("E2E-" + std::to_string(i), {skus[i % 4], skus[(i + 1) % 4]}));
  ASSERT_TRUE(s.wait_for([&] {
    return std::all_of(orders.begin(), orders.end(), [&](OrderId o) { return s.packed(o); });
  })) << "orders not packed in time";
  for (OrderId o : orders) {
    const auto view = s.live->order(o);
    ASSERT_TRUE(view.ok());
    for (const auto& line : view->lines) EXPECT_EQ(line.state, srv::LineState::kPacked);
  }
  EXPECT_EQ(s.gauge("fleetpick_refused_events_total"), 0);
  // A robot's visits are the site's that are its own, newest first, however
  // many came since the robot was last asked about.
  const auto same_visits = [&](RobotId robot, size_t limit) {
    auto all = s.live->visits(srv::VisitQuery{1000, std::nullopt});
    auto mine = s.live->visits(srv::VisitQuery{limit, robot});
    if (!all.ok() || !mine.ok()) return ::testing::AssertionFailure() << "visits refused";
    std::vector<std::pair<int64_t, uint32_t>> expected, seen;
    for (const srv::VisitView& v : all.value())
      if (v.robot == robot && expected.size() < limit)
        expected.emplace_back(v.arrived_at.count(), v.location.fiducial.value);
    for (const srv::VisitView& v : mine.value()) {
      if (v.robot != robot) return ::testing::AssertionFailure() << "another robot's visit";
      seen.emplace_back(v.arrived_at.count(), v.location.fiducial.value);
    }
    if (seen != expected)
      return ::testing::AssertionFailure()
             << seen.size() << " visits, expected " << expected.size();
    return ::testing::AssertionSuccess() << seen.size();
  };
  size_t robots_with_visits = 0;
  for (uint32_t r = 0; r < 3; ++r) {
    EXPECT_TRUE(same_visits(RobotId{r}, 1000)) << "robot " << r;
    EXPECT_TRUE(same_visits(RobotId{r}, 1)) << "robot " << r;
    robots_with_visits += !s.live->visits(srv::VisitQuery{1, RobotId{r}}).value().empty();
  }
  EXPECT_GE(robots_with_visits, 2u) << "6 orders of 2 lines on 3 robots";
  const OrderId later = s.submit("E2E-LATER", {skus[0], skus[1], skus[2]});
  ASSERT_TRUE(s.wait_for([&] { return s.packed(later); }));
  for (uint32_t r = 0; r < 3; ++r) EXPECT_TRUE(same_visits(RobotId{r}, 1000)) << "robot " << r;
  // The event stream's gauges: every event published is in the replay
  // window (the run is far below its 4,096), which reaches back from now to
  // the first, within the site's time.
  // One call, so every figure is of one instant: the site keeps publishing.
  const uint64_t dropped_before = s.events->dropped_total();
  std::map<std::string, double> g = s.gauges();
  const uint64_t dropped_after = s.events->dropped_total();
  const double published = g["fleetpick_events_published_total"];
  EXPECT_GT(published, 0);
  EXPECT_LT(published, 4096);
  EXPECT_EQ(g["fleetpick_event_replay_events"], published);
  EXPECT_GT(g["fleetpick_event_replay_bytes"], published);
  EXPECT_EQ(g["fleetpick_event_subscribers"], 1);  // the fixture's
  // The fixture's subscription is the only one, and what it lost only grows.
  EXPECT_GE(g["fleetpick_events_dropped_total"], static_cast<double>(dropped_before));
  EXPECT_LE(g["fleetpick_events_dropped_total"], static_cast<double>(dropped_after));
  // Wall seconds, of a site clock at speed 100: at most a hundredth of the
  // site time since the start.
  const double span = g["fleetpick_event_replay_span_seconds"];
  EXPECT_GT(span, 0);
  EXPECT_LE(span * 100, g["fleetpick_site_time_seconds"] + 1e-6);
  size_t commands = 0;
  for (uint32_t r = 0; r < 3; ++r) commands += s.fleet->commands_applied(RobotId{r});
  EXPECT_GE(commands, 6u * 4u);  // queue, load, drive to stops and packing, home
  s.live->stop();
  auto books = s.live->finish();
  ASSERT_TRUE(books.ok()) << books.error().message;
  EXPECT_EQ(books->lines_picked, 12 + 3);
  EXPECT_EQ(books->units_picked, 24 + 6);
  EXPECT_GE(books->visits.size(), 6u);
  EXPECT_TRUE(std::all_of(books->visits.begin(), books->visits.end(),
                          [](const sim::VisitRecord& v) { return v.served; }));
  EXPECT_GT(books->robot_distance_m, 0);
}

// A receipt's lines_left_at_stop counts what is still open at the stop the
// line was picked at: 2, 1, then 0 for the last one (whatever the person's
// next task is), and a short line counts as done.
// The picker's task names the item as the site's slotting.csv describes
// it: a layout folder whose SKUs have descriptions, one without.
TEST(LiveSiteAdapter, ATaskLineCarriesTheItemDescriptionOfTheSlotting) {
  TempDir layout("layout");
  sim::Scenario scenario = small_scenario(2, 1);
  {
    auto generated = SiteModel::build(scenario, 1);
    ASSERT_TRUE(generated.ok()) << generated.error().message;
    Warehouse w = (*generated)->warehouse();
    const std::vector<std::string> skus = w.slotting.skus();
    for (size_t i = 0; i + 1 < skus.size(); ++i)  // the last SKU has none
      ASSERT_TRUE(w.slotting.set_description(skus[i], "Widget " + skus[i] + ", blue").ok());
    ASSERT_TRUE(save_layout(w, layout.file("site")).ok());
  }
  scenario.layout.source = LayoutSource::kFolder;
  scenario.layout.path = layout.file("site");
  Site s(scenario, sim::PickerMode::kExternal);
  const auto& skus = s.model->warehouse().slotting.skus();
  ASSERT_TRUE(s.model->warehouse().slotting.has_descriptions());
  const PickerId picker{0};
  ASSERT_TRUE(s.live->log_in(srv::LogIn{picker, std::nullopt}, kPicker).ok());
  s.submit("DESC-1", {skus.front()});
  std::optional<srv::PickTask> task;
  ASSERT_TRUE(s.wait_for([&] { return (task = task_of(*s.live, picker)).has_value(); }));
  ASSERT_EQ(task->lines.size(), 1u);
  EXPECT_EQ(task->lines[0].sku, skus.front());
  EXPECT_EQ(task->lines[0].description, "Widget " + skus.front() + ", blue");
  ASSERT_TRUE(s.live->confirm_pick(confirmation(picker, task->lines[0]), kPicker).ok());
  s.submit("DESC-2", {skus.back()});
  ASSERT_TRUE(s.wait_for([&] {
    task = task_of(*s.live, picker);
    return task && task->lines.size() == 1 && task->lines[0].sku == skus.back();
  }));
  EXPECT_EQ(task->lines[0].description, "");
}

// A picker token bound to one picker acts for it, and gets 403 for any
// other: log in, task, pick, short and log out; an unbound picker token and
// an admin act for anyone.
TEST(LiveSiteAdapter, ATokenBoundToAPickerActsOnlyForIt) {
  Site s(2, 2, sim::PickerMode::kExternal);
  const PickerId mine{0}, theirs{1};
  const std::string my_label = s.live->pickers().at(0).label;
  const srv::Caller bound{srv::Role::kPicker, "tablet-1", my_label};
  const auto refused = [&](const auto& result) {
    EXPECT_FALSE(result.ok());
    if (result.ok()) return;
    EXPECT_EQ(result.error().kind, srv::ErrorKind::kForbidden) << result.error().message;
    EXPECT_EQ(result.error().message,
              fmt::format("token 'tablet-1' is bound to picker {}: it may not act for picker {}",
                          my_label, s.live->pickers().at(1).label));
  };
  refused(s.live->log_in(srv::LogIn{theirs, std::nullopt}, bound));
  ASSERT_TRUE(s.live->log_in(srv::LogIn{theirs, std::nullopt}, kPicker).ok());
  refused(s.live->next_task(theirs, bound));
  refused(
      s.live->confirm_pick(srv::PickConfirmation{theirs, LineId{0}, "L01001A", "SKU", 1}, bound));
  refused(s.live->report_short(srv::ShortReport{theirs, LineId{0}, 0, "Damaged"}, bound));
  refused(s.live->log_out(theirs, bound));
  ASSERT_TRUE(s.live->log_out(theirs, kAdmin).ok());

  ASSERT_TRUE(s.live->log_in(srv::LogIn{mine, std::nullopt}, bound).ok());
  const auto skus = s.skus_at_distinct_sites(1);
  s.submit("BOUND-1", skus);
  std::optional<srv::PickTask> task;
  ASSERT_TRUE(s.wait_for([&] {
    auto next = s.live->next_task(mine, bound);
    if (!next.ok()) return false;
    if (const auto* t = std::get_if<srv::PickTask>(&next.value())) task = *t;
    return task.has_value();
  }));
  ASSERT_TRUE(s.live->confirm_pick(confirmation(mine, task->lines.at(0)), bound).ok());
  ASSERT_TRUE(s.live->log_out(mine, bound).ok());
}

// The first order_state event of `order` to state `to` on the site's event
// stream, within 30 s; nullopt if none came.
std::optional<nlohmann::json> order_state_event(Site& s, OrderId order, const std::string& to) {
  const auto deadline = steady_clock::now() + std::chrono::seconds{30};
  while (steady_clock::now() < deadline) {
    const auto got = s.events->next(Millis{100});
    if (got.status != srv::EventSubscription::Status::kEvent ||
        got.delivery.event.kind != srv::EventKind::kOrderState)
      continue;
    auto data = nlohmann::json::parse(got.delivery.event.data);
    if (data["order_id"] == order.value && data["to"] == to) return data;
  }
  return std::nullopt;
}

TEST(LiveSiteAdapter, APickReceiptCountsTheLinesLeftAtItsStop) {
  Site s(2, 2, sim::PickerMode::kExternal);
  const PickerId picker{0};
  ASSERT_TRUE(s.live->log_in(srv::LogIn{picker, std::nullopt}, kPicker).ok());
  // Three SKUs at one site: one stop with three lines.
  const auto& skus = s.model->warehouse().slotting.skus();
  std::vector<std::string> same_site, elsewhere;
  for (size_t i = 0; i < skus.size(); ++i) {
    if (s.model->site_of_sku(i) != s.model->site_of_sku(0)) {
      if (elsewhere.empty()) elsewhere.push_back(skus[i]);
    } else if (same_site.size() < 3) {
      same_site.push_back(skus[i]);
    }
  }
  ASSERT_EQ(same_site.size(), 3u) << "the layout has no site with three SKUs";
  const OrderId three = s.submit("LEFT-3", same_site);
  std::optional<srv::PickTask> task;
  ASSERT_TRUE(s.wait_for([&] { return (task = task_of(*s.live, picker)).has_value(); }));
  ASSERT_EQ(task->lines.size(), 3u);
  // A second robot waiting elsewhere: the person's next task once the stop
  // is done, with a line of its own.
  const OrderId other = s.submit("LEFT-1", elsewhere);
  ASSERT_TRUE(s.wait_for([&] {
    const auto view = s.live->order(other);
    if (!view.ok() || !view->robot) return false;
    const auto robot = s.live->robot(*view->robot);
    return robot.ok() && robot->state == srv::RobotState::kWaiting;
  }));
  auto first = s.live->confirm_pick(confirmation(picker, task->lines[0]), kPicker);
  ASSERT_TRUE(first.ok()) << first.error().message;
  EXPECT_EQ(first->lines_left_at_stop, 2);
  // Another person may not report it: 403 at the body's line_id.
  const PickerId other_person{1};
  ASSERT_TRUE(s.live->log_in(srv::LogIn{other_person, std::nullopt}, kPicker).ok());
  auto theirs = s.live->report_short(
      srv::ShortReport{other_person, task->lines[1].line, 1, "Damaged"}, kPicker);
  ASSERT_FALSE(theirs.ok());
  EXPECT_EQ(theirs.error().kind, srv::ErrorKind::kForbidden);
  EXPECT_EQ(theirs.error().field, "/line_id") << theirs.error().message;
  EXPECT_NE(theirs.error().expected, "");
  ASSERT_TRUE(s.live->log_out(other_person, kPicker).ok());
  srv::ShortReport short_report{picker, task->lines[1].line, 1, "Damaged"};
  auto second = s.live->report_short(short_report, kPicker);
  ASSERT_TRUE(second.ok()) << second.error().message;
  EXPECT_EQ(second->lines_left_at_stop, 1);
  auto last = s.live->confirm_pick(confirmation(picker, task->lines[2]), kPicker);
  ASSERT_TRUE(last.ok()) << last.error().message;
  EXPECT_EQ(last->lines_left_at_stop, 0);
  EXPECT_EQ(last->order, three);
  // The person has been sent on already: the count is not that task's.
  const auto next = task_of(*s.live, picker);
  ASSERT_TRUE(next);
  EXPECT_NE(next->robot, task->robot);

  // Packed short: one line of 2 units, 1 of them found. The event and the
  // order both say so.
  const std::optional<nlohmann::json> packed = order_state_event(s, three, "packed");
  ASSERT_TRUE(packed) << "order " << three.value << " was not packed";
  EXPECT_EQ((*packed)["lines_short"], 1) << packed->dump();
  EXPECT_EQ((*packed)["units_short"], 1) << packed->dump();
  const auto order = s.live->order(three);
  ASSERT_TRUE(order.ok());
  const nlohmann::json view = srv::to_json(order.value());
  EXPECT_EQ(view["lines_short"], 1) << view.dump();
  EXPECT_EQ(view["units_short"], 1) << view.dump();
}

// Closes the site and reads `order` back from its store file.
std::optional<store::StoredOrder> stored_after_closing(Site& s, OrderId order) {
  s.events.reset();
  s.live.reset();
  auto reopened = store::open_sqlite_store(s.dir.file("orders.db"));
  if (!reopened.ok()) {
    ADD_FAILURE() << reopened.error().message;
    return std::nullopt;
  }
  auto stored = (*reopened)->get(order);
  if (!stored.ok()) {
    ADD_FAILURE() << stored.error().message;
    return std::nullopt;
  }
  return std::move(stored).value();
}

// An order of two lines at two sites whose first line `picker` (logged in
// here) has picked: the robot holding it now has a unit in its totes.
struct FirstLinePicked {
  OrderId order;
  srv::PickTask task;  // the first stop's
};
std::optional<FirstLinePicked> order_with_its_first_line_picked(Site& s, PickerId picker,
                                                                const std::string& external_id) {
  if (!s.live->log_in(srv::LogIn{picker, std::nullopt}, kPicker).ok()) {
    ADD_FAILURE() << "picker " << picker.value << " could not log in";
    return std::nullopt;
  }
  const OrderId order = s.submit(external_id, s.skus_at_distinct_sites(2));
  std::optional<srv::PickTask> first;
  if (!s.wait_for([&] { return (first = task_of(*s.live, picker)).has_value(); })) {
    ADD_FAILURE() << "no task for picker " << picker.value;
    return std::nullopt;
  }
  if (first->lines.size() != 1u) {
    ADD_FAILURE() << "the first stop has " << first->lines.size() << " lines, expected 1";
    return std::nullopt;
  }
  if (!s.live->confirm_pick(confirmation(picker, first->lines[0]), kPicker).ok()) {
    ADD_FAILURE() << "the first line could not be confirmed";
    return std::nullopt;
  }
  return FirstLinePicked{order, *first};
}

// A robot whose link drops with a unit of its order in its totes keeps the
// order: another robot would fill another tote for it. Its open line waits
// for it, and once it is back it brings that line, then packs the order.
TEST(LiveSiteAdapter, ARobotOutOfServiceMidOrderKeepsItAndBringsItsOpenLineWhenBack) {
  Site s(2, 1, sim::PickerMode::kExternal);
  const PickerId picker{0};
  // The first stop: picked by the person.
  const auto held = order_with_its_first_line_picked(s, picker, "OOS-1");
  ASSERT_TRUE(held);
  const OrderId order = held->order;
  const std::optional<srv::PickTask> first = held->task;
  const RobotId gone = first->robot;
  const LineId first_line = first->lines[0].line;
  // On its way to the second stop (or, on a slow machine, there already).
  const auto after_pick = s.live->robot(gone)->state;
  EXPECT_TRUE(after_pick == srv::RobotState::kDriving || after_pick == srv::RobotState::kWaiting)
      << srv::to_string(after_pick);

  // Now its link drops.
  ASSERT_TRUE(s.fleet->take_out(gone).ok());
  ASSERT_TRUE(s.wait_for([&] { return s.live->robot(gone)->state == srv::RobotState::kOffline; }));
  {
    const auto view = s.live->order(order);
    ASSERT_TRUE(view.ok());
    EXPECT_EQ(view->robot, gone) << "the order stays with the goods";
    for (const auto& line : view->lines)
      EXPECT_EQ(line.state, line.sku == first->lines[0].sku ? srv::LineState::kPicked
                                                            : srv::LineState::kAssigned);
  }
  EXPECT_FALSE(task_of(*s.live, picker).has_value()) << "no other robot brings the open line";

  // It comes back and brings the open line only.
  ASSERT_TRUE(s.fleet->bring_back(gone).ok());
  std::optional<srv::PickTask> second;
  ASSERT_TRUE(s.wait_for([&] { return (second = task_of(*s.live, picker)).has_value(); }));
  EXPECT_EQ(second->robot, gone);
  ASSERT_EQ(second->lines.size(), 1u);
  EXPECT_NE(second->lines[0].sku, first->lines[0].sku);
  EXPECT_NE(second->lines[0].line, first_line);
  ASSERT_TRUE(s.live->confirm_pick(confirmation(picker, second->lines[0]), kPicker).ok());
  ASSERT_TRUE(s.wait_for([&] { return s.packed(order); }));
  {
    const auto view = s.live->order(order);
    ASSERT_TRUE(view.ok());
    ASSERT_EQ(view->lines.size(), 2u);
    for (const auto& line : view->lines) {
      EXPECT_EQ(line.state, srv::LineState::kPacked);
      EXPECT_EQ(line.picked_quantity, 2);
    }
  }
  // Picked once: a second confirmation of the first line is refused.
  EXPECT_FALSE(s.live->confirm_pick(confirmation(picker, first->lines[0]), kPicker).ok());
  EXPECT_EQ(s.gauge("fleetpick_refused_events_total"), 0);

  s.live->stop();
  auto books = s.live->finish();
  ASSERT_TRUE(books.ok()) << books.error().message;
  EXPECT_EQ(books->lines_picked, 2);
  EXPECT_EQ(books->units_picked, 4);
  // Its time out of service is booked as such, not as idle: the state times
  // still add up, the outputs list the state, and utilisation is over the
  // robots' time in service.
  const auto state_ms = [&](sim::RobotState st) {
    return books->robot_state_ms.at(static_cast<size_t>(st));
  };
  const int64_t out_ms = state_ms(sim::RobotState::kOutOfService);
  EXPECT_GT(out_ms, 0);
  int64_t all_ms = 0;
  for (int64_t ms : books->robot_state_ms) all_ms += ms;
  EXPECT_EQ(all_ms, books->robots * books->horizon.count());
  const sim::Kpis kpis = sim::compute_kpis(*books);
  const auto summary = sim::summary_json(s.scenario, *books, kpis);
  ASSERT_TRUE(summary["robot_time"].contains("out_of_service")) << summary["robot_time"].dump();
  EXPECT_DOUBLE_EQ(summary["robot_time"]["out_of_service"].get<double>(),
                   static_cast<double>(out_ms) / static_cast<double>(all_ms));
  EXPECT_DOUBLE_EQ(kpis.get("robot_utilisation"),
                   1.0 - static_cast<double>(state_ms(sim::RobotState::kIdle)) /
                             static_cast<double>(all_ms - out_ms));
  EXPECT_THAT(sim::timeseries_csv(*books), ::testing::HasSubstr(",robot_out_of_service,"));
  // The store agrees: packed with both lines.
  const auto stored = stored_after_closing(s, order);
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->state, store::OrderState::kPacked);
  for (const auto& line : stored->lines) {
    EXPECT_EQ(line.state, store::LineState::kPicked);
    EXPECT_EQ(line.picked_quantity, 2);
  }
  EXPECT_TRUE(!stored->robot || *stored->robot == gone) << "packed by the robot that held it";
}

// A robot that never comes back must not hold its order for ever: while it
// is in service the order on it cannot be cancelled (409); once its link is
// down, the WMS may cancel it. The event says what was short, the store
// keeps the unit picked and the robot, and the robot, back, parks with
// nothing to bring.
TEST(LiveSiteAdapter, AnOrderHeldByARobotOutOfServiceMayBeCancelled) {
  Site s(2, 1, sim::PickerMode::kExternal);
  const PickerId picker{0};
  const auto held = order_with_its_first_line_picked(s, picker, "OOS-CANCEL");
  ASSERT_TRUE(held);
  const OrderId order = held->order;
  const RobotId gone = held->task.robot;
  auto in_service = s.live->cancel_order(order, kWms);
  ASSERT_FALSE(in_service.ok());
  EXPECT_EQ(in_service.error().kind, srv::ErrorKind::kConflict);
  EXPECT_THAT(in_service.error().message, ::testing::HasSubstr("which is in service"));

  ASSERT_TRUE(s.fleet->take_out(gone).ok());
  ASSERT_TRUE(s.wait_for([&] { return s.live->robot(gone)->state == srv::RobotState::kOffline; }));
  // Past its due it is late, until it is cancelled.
  srv::OrderUpdate overdue;
  overdue.due = Millis{1'000};  // epoch ms: long past
  auto changed = s.live->update_order(order, overdue, kWms);
  ASSERT_TRUE(changed.ok()) << changed.error().message;
  EXPECT_EQ(s.live->kpis().late_orders, 1);
  auto cancelled = s.live->cancel_order(order, kWms);
  ASSERT_TRUE(cancelled.ok()) << cancelled.error().message;
  EXPECT_EQ(s.live->kpis().late_orders, 0) << "a cancelled order is not late";
  EXPECT_EQ(cancelled->state, srv::OrderState::kCancelled);
  for (const auto& line : cancelled->lines)
    EXPECT_NE(line.state, srv::LineState::kAssigned) << "no line of it is on a robot any more";
  const std::optional<nlohmann::json> event = order_state_event(s, order, "cancelled");
  ASSERT_TRUE(event) << "no cancelled event for order " << order.value;
  EXPECT_EQ((*event)["from"], "picking") << event->dump();
  EXPECT_EQ((*event)["lines_short"], 0) << event->dump();
  EXPECT_FALSE(s.live->cancel_order(order, kWms).ok()) << "cancelled once";
  // The picked unit is still in its tote: back in service, the robot takes
  // it to packing, where it is unloaded (the audit log says so).
  EXPECT_THAT(s.live->robot(gone)->cancelled_aboard, ::testing::ElementsAre(order));

  ASSERT_TRUE(s.fleet->bring_back(gone).ok());
  ASSERT_TRUE(s.wait_for([&] { return s.live->robot(gone)->state == srv::RobotState::kIdle; }));
  EXPECT_THAT(s.live->robot(gone)->cancelled_aboard, ::testing::IsEmpty());
  EXPECT_FALSE(task_of(*s.live, picker).has_value()) << "nothing is left to pick";
  EXPECT_EQ(s.gauge("fleetpick_refused_events_total"), 0);
  s.live->stop();
  auto books = s.live->finish();
  ASSERT_TRUE(books.ok()) << books.error().message;
  EXPECT_EQ(books->lines_picked, 1);
  EXPECT_EQ(books->lines_total, 1) << "the picked line stays ordered, the open one does not";
  const auto stored = stored_after_closing(s, order);
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->state, store::OrderState::kCancelled);
  EXPECT_FALSE(stored->robot.has_value()) << "unloaded: no robot holds units of it";
  auto reopened = store::open_sqlite_store(s.dir.file("orders.db"));
  ASSERT_TRUE(reopened.ok()) << reopened.error().message;
  const auto audit = (*reopened)->audit_log(100);
  ASSERT_TRUE(audit.ok());
  EXPECT_TRUE(std::any_of(audit->begin(), audit->end(), [](const store::AuditRecord& r) {
    return r.entry.action == "unload_cancelled" && r.entry.target == "OOS-CANCEL";
  })) << "no unload_cancelled audit entry";
  ASSERT_EQ(stored->lines.size(), 2u);
  EXPECT_EQ(stored->lines[0].picked_quantity + stored->lines[1].picked_quantity, 2);
}

// The units of that cancelled order are still in the robot's totes when the
// server restarts, and an order waits in the queue: the restarted site
// sends the robot to packing before it loads anything (the other robot
// takes the order), the unload is audited, and the store no longer names
// the robot, so a further restart finds nothing aboard.
TEST(LiveSiteAdapter, CancelledUnitsOnARobotAreUnloadedAfterARestart) {
  Site s(2, 1, sim::PickerMode::kExternal);
  const PickerId picker{0};
  const auto held = order_with_its_first_line_picked(s, picker, "RESTART-CANCEL");
  ASSERT_TRUE(held);
  const OrderId order = held->order;
  const RobotId gone = held->task.robot;
  ASSERT_TRUE(s.fleet->take_out(gone).ok());
  ASSERT_TRUE(s.wait_for([&] { return s.live->robot(gone)->state == srv::RobotState::kOffline; }));
  ASSERT_TRUE(s.live->cancel_order(order, kWms).ok());
  ASSERT_THAT(s.live->robot(gone)->cancelled_aboard, ::testing::ElementsAre(order));
  const OrderId next = s.submit("BEFORE-RESTART", s.skus_at_distinct_sites(1));

  s.restart(sim::PickerMode::kExternal);
  EXPECT_THAT(s.live->robot(gone)->cancelled_aboard, ::testing::ElementsAre(order))
      << "the restart knows what the totes hold";
  // Until the unload, it carries no order (its views sampled as it goes).
  bool loaded_before_unload = false;
  ASSERT_TRUE(s.wait_for([&] {
    const auto robot = s.live->robot(gone);
    if (!robot->cancelled_aboard.empty() && !robot->orders.empty()) loaded_before_unload = true;
    return robot->cancelled_aboard.empty();
  }));
  EXPECT_FALSE(loaded_before_unload);
  const auto view = s.live->order(order);
  ASSERT_TRUE(view.ok()) << view.error().message;
  EXPECT_EQ(view->state, srv::OrderState::kCancelled);
  EXPECT_EQ(view->lines.size(), 2u) << "its view is the store's, with both lines";
  std::optional<srv::PickTask> task;  // the picker's session was restored
  ASSERT_TRUE(s.wait_for([&] { return (task = task_of(*s.live, picker)).has_value(); }));
  ASSERT_TRUE(s.live->confirm_pick(confirmation(picker, task->lines.at(0)), kPicker).ok());
  ASSERT_TRUE(s.wait_for([&] { return s.packed(next); }));
  const auto packed = s.live->order(next);
  ASSERT_TRUE(packed.ok() && packed->robot.has_value());
  EXPECT_NE(*packed->robot, gone) << "the other robot took the queued order";
  EXPECT_EQ(s.gauge("fleetpick_refused_events_total"), 0);

  s.restart(sim::PickerMode::kExternal);
  EXPECT_THAT(s.live->robot(gone)->cancelled_aboard, ::testing::IsEmpty()) << "unloaded once";
  const auto stored = stored_after_closing(s, order);
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->state, store::OrderState::kCancelled);
  EXPECT_FALSE(stored->robot.has_value());
  auto reopened = store::open_sqlite_store(s.dir.file("orders.db"));
  ASSERT_TRUE(reopened.ok()) << reopened.error().message;
  const auto audit = (*reopened)->audit_log(100);
  ASSERT_TRUE(audit.ok());
  EXPECT_EQ(std::count_if(audit->begin(), audit->end(),
                          [](const store::AuditRecord& r) {
                            return r.entry.action == "unload_cancelled" &&
                                   r.entry.target == "RESTART-CANCEL";
                          }),
            1);
}

TEST(LiveSiteAdapter, APersonWalkingToARobotThatGoesOutOfServiceIsSentToAnother) {
  Site s(2, 1, sim::PickerMode::kExternal);
  const PickerId picker{0};
  ASSERT_TRUE(s.live->log_in(srv::LogIn{picker, std::nullopt}, kPicker).ok());
  const OrderId order = s.submit("WALK-1", s.skus_at_distinct_sites(1));
  // Sent to the robot dwelling at the stop; not there yet.
  std::optional<srv::PickTask> first;
  ASSERT_TRUE(s.wait_for([&] { return (first = task_of(*s.live, picker)).has_value(); }));
  const RobotId gone = first->robot;
  EXPECT_EQ(s.live->robot(gone)->state, srv::RobotState::kWaiting);
  ASSERT_TRUE(s.fleet->take_out(gone).ok());
  // Asking for the next task ends the wasted walk; the other robot brings
  // the order and this person is sent to it.
  std::optional<srv::PickTask> second;
  ASSERT_TRUE(s.wait_for([&] {
    second = task_of(*s.live, picker);
    return second && second->robot != gone;
  }));
  ASSERT_EQ(second->lines.size(), 1u);
  EXPECT_EQ(second->lines[0].sku, first->lines[0].sku);
  ASSERT_TRUE(s.live->confirm_pick(confirmation(picker, second->lines[0]), kPicker).ok());
  ASSERT_TRUE(s.wait_for([&] { return s.packed(order); }));
  EXPECT_EQ(s.gauge("fleetpick_refused_events_total"), 0);
}

TEST(LiveSiteAdapter, PauseIsForwardedToTheFleet) {
  Site s(1, 1, sim::PickerMode::kSimulated);
  const RobotId robot{0};
  EXPECT_FALSE(s.live->set_robot_paused(RobotId{7}, true, kAdmin).ok());
  auto paused = s.live->set_robot_paused(robot, true, kAdmin);
  ASSERT_TRUE(paused.ok()) << paused.error().message;
  EXPECT_TRUE(paused->paused);
  EXPECT_EQ(paused->state, srv::RobotState::kPaused);
  EXPECT_TRUE(s.fleet->paused(robot));
  const OrderId order = s.submit("PAUSE-1", s.skus_at_distinct_sites(1));
  // A paused robot stands still: ten snapshots later (about 50 s of site
  // time) the order has not moved on.
  int snapshots = 0;
  ASSERT_TRUE(s.wait_for([&] { return ++snapshots > 10; }));
  EXPECT_FALSE(s.packed(order));
  EXPECT_TRUE(s.live->robot(robot)->paused);
  auto resumed = s.live->set_robot_paused(robot, false, kAdmin);
  ASSERT_TRUE(resumed.ok());
  EXPECT_FALSE(resumed->paused);
  EXPECT_FALSE(s.fleet->paused(robot));
  ASSERT_TRUE(s.wait_for([&] { return s.packed(order); }));
  // An offline robot cannot be paused: the fleet's refusal is a conflict.
  ASSERT_TRUE(s.fleet->take_out(robot).ok());
  ASSERT_TRUE(s.wait_for([&] { return s.live->robot(robot)->state == srv::RobotState::kOffline; }));
  auto refused = s.live->set_robot_paused(robot, true, kAdmin);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().kind, srv::ErrorKind::kConflict);
}

TEST(LiveSiteAdapter, AVehiclePausedByItsOwnButtonShowsPausedAndTheServerCanResumeIt) {
  Site s(1, 1, sim::PickerMode::kSimulated);
  const RobotId robot{0};
  const OrderId order = s.submit("BUTTON-1", s.skus_at_distinct_sites(1));
  ASSERT_TRUE(s.fleet->press_pause_button(robot).ok());
  // The vehicle says it is paused; the server did not ask for it.
  ASSERT_TRUE(s.wait_for([&] { return s.live->robot(robot)->paused; }));
  const auto seen = s.live->robot(robot);
  EXPECT_EQ(seen->state, srv::RobotState::kPaused);
  EXPECT_FALSE(seen->pause_requested);
  ASSERT_TRUE(seen->vehicle);
  EXPECT_TRUE(seen->vehicle->paused);
  // Pausing it too is the server's own request; resuming ends both (VDA
  // 5050's stopPause restarts a robot its button stopped).
  auto paused = s.live->set_robot_paused(robot, true, kAdmin);
  ASSERT_TRUE(paused.ok()) << paused.error().message;
  EXPECT_TRUE(paused->pause_requested);
  auto resumed = s.live->set_robot_paused(robot, false, kAdmin);
  ASSERT_TRUE(resumed.ok()) << resumed.error().message;
  EXPECT_FALSE(resumed->paused);
  EXPECT_FALSE(s.fleet->paused(robot));
  ASSERT_TRUE(s.fleet->press_pause_button(robot).ok());
  ASSERT_TRUE(s.wait_for([&] { return s.live->robot(robot)->paused; }));
  // Resumed though the server never paused it this time.
  auto button_only = s.live->set_robot_paused(robot, false, kAdmin);
  ASSERT_TRUE(button_only.ok()) << button_only.error().message;
  EXPECT_FALSE(button_only->paused);
  EXPECT_FALSE(s.fleet->paused(robot));
  ASSERT_TRUE(s.wait_for([&] { return s.packed(order); }));
}

// robot_state events come with the snapshots: just before each one, one per
// robot whose state differs from the previous snapshot's, from that state to
// the new one, at the new snapshot's time; none for a robot that kept its
// state.
TEST(LiveSiteAdapter, RobotStateEventsSayWhatChangedSinceThePreviousSnapshot) {
  Site s(2, 1, sim::PickerMode::kSimulated);
  const auto skus = s.skus_at_distinct_sites(2);
  const OrderId order = s.submit("RS-1", {skus[0], skus[1]});
  std::vector<std::string> last;              // each robot's state in the last snapshot
  std::map<int64_t, nlohmann::json> changes;  // robot -> its event since that snapshot
  int events = 0;
  const auto deadline = steady_clock::now() + std::chrono::seconds{30};
  while (!s.packed(order) && steady_clock::now() < deadline) {
    const auto next = s.events->next(Millis{100});
    if (next.status != srv::EventSubscription::Status::kEvent) continue;
    const srv::Event& e = next.delivery.event;
    const auto data = nlohmann::json::parse(e.data);
    if (e.kind == srv::EventKind::kRobotState) {
      ++events;
      ASSERT_FALSE(last.empty()) << "robot_state before the first snapshot: " << e.data;
      const int64_t robot = data.at("robot_id");
      EXPECT_EQ(data.at("from"), last.at(static_cast<size_t>(robot))) << e.data;
      EXPECT_NE(data.at("from"), data.at("to")) << e.data;
      EXPECT_EQ(changes.count(robot), 0u) << "two events between snapshots: " << e.data;
      changes[robot] = data;
    } else if (e.kind == srv::EventKind::kSnapshot) {
      std::vector<std::string> now;
      for (const auto& robot : data.at("robots")) now.push_back(robot.at("state"));
      for (size_t r = 0; r < now.size() && !last.empty(); ++r) {
        const auto it = changes.find(static_cast<int64_t>(r));
        if (now[r] == last[r]) {
          EXPECT_EQ(it, changes.end()) << "robot " << r << " kept " << now[r];
        } else if (it == changes.end()) {
          ADD_FAILURE() << "robot " << r << ": " << last[r] << " -> " << now[r]
                        << " without an event";
        } else {
          EXPECT_EQ(it->second.at("to"), now[r]);
          EXPECT_EQ(it->second.at("at"), data.at("at"));
        }
      }
      changes.clear();
      last = std::move(now);
    }
  }
  EXPECT_TRUE(s.packed(order)) << "not packed in time";
  EXPECT_GT(events, 0);
}

TEST(LiveSiteAdapter, AFleetOfTheWrongSizeIsRefused) {
  const sim::Scenario scenario = small_scenario(3, 1);
  auto model = SiteModel::build(scenario, 1);
  ASSERT_TRUE(model.ok());
  TempDir dir;
  auto store = store::open_sqlite_store(dir.file("orders.db"));
  ASSERT_TRUE(store.ok());
  spdlog::logger logger{"live-adapter-test", std::make_shared<spdlog::sinks::null_sink_mt>()};
  LiveOptions options;
  options.adapter = std::move(ScriptedFleet::create(**model, 2, {})).value();
  auto created =
      LiveSite::create(scenario, **model, std::move(store).value(), std::move(options), logger);
  ASSERT_FALSE(created.ok());
  EXPECT_THAT(created.error().message, ::testing::HasSubstr("robots.count"));
}

}  // namespace
}  // namespace fleetpick::live
