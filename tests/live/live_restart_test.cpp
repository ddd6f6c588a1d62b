// A restart of the twin (LiveSite on the same SQLite store): orders that
// were on robots go back to the queue, and from then on the store follows
// the site. Every order is packed in the store exactly as the site says,
// every line picked once, and no write of the site's is refused by the
// store (before the fix, the assignments made while recovering reached the
// store before the recovery's own writes, were refused, and the store kept
// packed orders queued: a second restart picked them again).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fleetpick/live/live_site.h"
#include "fleetpick/server/json_io.h"
#include "fleetpick/store/sqlite_store.h"

namespace fleetpick::live {
namespace {

namespace srv = fleetpick::server;
using std::chrono::steady_clock;

class LiveRestart : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fleetpick-live-restart-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    scenario_ = sim::default_scenario();
    scenario_.layout.generate.aisles = 4;
    scenario_.layout.generate.bays_per_side = 6;
    scenario_.robots.count = 3;
    scenario_.pickers.count = 2;
    scenario_.order_server.totes_per_robot = 2;
    auto built = SiteModel::build(scenario_, 1);
    ASSERT_TRUE(built.ok()) << built.error().message;
    model_ = std::move(built).value();
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  std::unique_ptr<store::OrderStore> open_store() {
    store::SqliteOptions options;
    options.on_background_error = [this](const store::StoreError& e) {
      std::lock_guard lock(mu_);
      refused_.push_back(e.message);
    };
    auto opened = store::open_sqlite_store((dir_ / "orders.db").string(), options);
    EXPECT_TRUE(opened.ok()) << (opened.ok() ? "" : opened.error().message);
    return opened.ok() ? std::move(opened).value() : nullptr;
  }

  std::unique_ptr<LiveSite> start_site(sim::PickerMode pickers = sim::PickerMode::kSimulated) {
    LiveOptions options;
    options.pickers = pickers;
    options.speed = 200;
    options.demo_orders = false;
    options.snapshot_interval = Millis{50};
    auto created = LiveSite::create(scenario_, *model_, open_store(), std::move(options), logger_);
    EXPECT_TRUE(created.ok()) << (created.ok() ? "" : created.error().message);
    if (!created.ok()) return nullptr;
    auto site = std::move(created).value();
    auto sub = site->subscribe(srv::EventFilter{}, std::nullopt);
    EXPECT_TRUE(sub.ok());
    events_ = std::move(sub).value();
    EXPECT_TRUE(site->start().ok());
    return site;
  }

  void stop_site(std::unique_ptr<LiveSite>& site) {
    events_.reset();
    site->stop();
    site.reset();
  }

  OrderId submit(LiveSite& site, int n) {
    const auto& skus = model_->warehouse().slotting.skus();
    srv::SubmitOrders request;
    request.idempotency_key = "key-" + std::to_string(n);
    srv::NewOrder& order = request.orders.emplace_back();
    order.external_id = "SO-" + std::to_string(n);
    for (int line = 0; line < 3; ++line)
      order.lines.push_back({skus[static_cast<size_t>(7 * n + 5 * line) % skus.size()], 1, {}});
    auto reply = site.submit_orders(request, srv::Caller{srv::Role::kWms, "test-wms"});
    EXPECT_TRUE(reply.ok()) << (reply.ok() ? "" : reply.error().message);
    return reply.ok() ? reply->orders.at(0).id : OrderId{0};
  }

  template <typename Done>
  bool wait_for(Done done, std::chrono::seconds limit = std::chrono::seconds{60}) {
    const auto deadline = steady_clock::now() + limit;
    while (!done()) {
      if (steady_clock::now() > deadline) return false;
      events_->next(Millis{100});
    }
    return true;
  }

  std::filesystem::path dir_;
  sim::Scenario scenario_;
  std::unique_ptr<SiteModel> model_;
  spdlog::logger logger_{"live-restart-test", std::make_shared<spdlog::sinks::null_sink_mt>()};
  std::unique_ptr<srv::EventSubscription> events_;
  std::mutex mu_;
  std::vector<std::string> refused_;  // the store's background refusals
};

TEST_F(LiveRestart, OrdersOnRobotsAtARestartArePackedOnceAndTheStoreFollowsTheSite) {
  constexpr int kOrders = 12;
  std::vector<OrderId> ids;
  auto site = start_site();
  ASSERT_TRUE(site);
  std::vector<Millis> received;
  for (int n = 0; n < kOrders; ++n) {
    ids.push_back(submit(*site, n));
    received.push_back(site->order(ids.back())->received_at);
  }
  // Stopped while orders are on robots (3 robots x 2 totes take 6 at once).
  ASSERT_TRUE(wait_for([&] {
    int assigned = 0;
    for (OrderId id : ids) assigned += site->order(id)->state == srv::OrderState::kAssigned;
    return assigned >= 2;
  }));
  stop_site(site);

  for (int restart = 0; restart < 2; ++restart) {
    SCOPED_TRACE(::testing::Message() << "after restart " << restart + 1);
    site = start_site();
    ASSERT_TRUE(site);
    if (restart == 0) {
      // Run until a few are packed and others still on robots, then again.
      ASSERT_TRUE(wait_for([&] {
        int packed = 0;
        for (OrderId id : ids) packed += site->order(id)->state == srv::OrderState::kPacked;
        return packed >= 3;
      }));
    } else {
      ASSERT_TRUE(wait_for([&] {
        for (OrderId id : ids)
          if (site->order(id)->state != srv::OrderState::kPacked) return false;
        return true;
      })) << "not every order was packed";
    }
    // What the WMS was told at submission, whatever the site did since.
    for (size_t i = 0; i < ids.size(); ++i)
      EXPECT_EQ(site->order(ids[i])->received_at, received[i]) << "order " << ids[i].value;
    stop_site(site);
    std::lock_guard lock(mu_);
    EXPECT_TRUE(refused_.empty()) << refused_.size()
                                  << " writes refused, the first: " << refused_.front();
  }

  auto store = open_store();
  ASSERT_TRUE(store);
  for (OrderId id : ids) {
    auto stored = store->get(id);
    ASSERT_TRUE(stored.ok()) << stored.error().message;
    EXPECT_EQ(stored->state, store::OrderState::kPacked) << "order " << id.value;
    for (const store::StoredLine& line : stored->lines) {
      EXPECT_EQ(line.state, store::LineState::kPicked) << "order " << id.value;
      EXPECT_EQ(line.picked_quantity, line.line.quantity) << "order " << id.value;
    }
  }
}

// An order with units picked on a robot when the server stopped is that
// robot's after the restart, so one order stays in one robot's totes: the
// first order set that takes it is that robot's, though another robot was
// parked longer. One whose lines were all picked is not packed at the
// restart (its totes are on the robot): its robot takes it and unloads it.
// What a restart changes in the store it also says on the event stream: an
// order on a robot with nothing picked goes back to the queue, and one
// whose lines were all done with no robot known to hold it is packed.
TEST_F(LiveRestart, TheRestartsCorrectionsArePublishedAsOrderStateEvents) {
  auto site = start_site(sim::PickerMode::kExternal);
  ASSERT_TRUE(site);
  const OrderId back = submit(*site, 0), done = submit(*site, 1);
  stop_site(site);
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    std::vector<store::OrderEvent> events;
    for (OrderId id : {back, done}) {
      auto stored = store->get(id);
      ASSERT_TRUE(stored.ok());
      if (stored->state == store::OrderState::kAssigned)
        events.push_back(store::OrderUnassigned{id, Millis{1}});
    }
    events.push_back(store::OrderAssigned{back, RobotId{0}, Millis{2}});
    // `done`: on a robot this site does not have (a fleet shrunk between
    // runs), every line done, one short of its 1 unit.
    events.push_back(store::OrderAssigned{done, RobotId{99}, Millis{2}});
    events.push_back(store::LinePicked{done, 0, PickerId{0}, 1, Millis{3}});
    events.push_back(store::LinePicked{done, 1, PickerId{0}, 1, Millis{3}});
    events.push_back(store::LineShort{done, 2, PickerId{0}, "empty", Millis{3}});
    auto recorded = store->record(std::move(events));
    ASSERT_TRUE(recorded.ok()) << recorded.error().message;
  }
  site = start_site(sim::PickerMode::kExternal);
  ASSERT_TRUE(site);
  std::map<uint32_t, nlohmann::json> first_change;  // each order's first order_state
  const auto deadline = steady_clock::now() + std::chrono::seconds{30};
  while (first_change.size() < 2 && steady_clock::now() < deadline) {
    const auto got = events_->next(Millis{100});
    if (got.status != srv::EventSubscription::Status::kEvent ||
        got.delivery.event.kind != srv::EventKind::kOrderState)
      continue;
    auto data = nlohmann::json::parse(got.delivery.event.data);
    first_change.emplace(data["order_id"].get<uint32_t>(), data);
  }
  ASSERT_EQ(first_change.size(), 2u);
  EXPECT_EQ(first_change[back.value]["from"], "assigned");
  EXPECT_EQ(first_change[back.value]["to"], "queued");
  EXPECT_EQ(first_change[done.value]["from"], "assigned");
  EXPECT_EQ(first_change[done.value]["to"], "packed");
  EXPECT_EQ(first_change[done.value]["lines_short"], 1);
  EXPECT_EQ(first_change[done.value]["units_short"], 1);
  stop_site(site);
}

// A line short before a restart is still short when the order is packed
// after it, though the controller only got the open lines: the packed event
// counts it, as the order does.
TEST_F(LiveRestart, APackedEventCountsTheLinesShortBeforeTheRestart) {
  auto site = start_site(sim::PickerMode::kExternal);
  ASSERT_TRUE(site);
  const OrderId order = submit(*site, 0);
  stop_site(site);
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    std::vector<store::OrderEvent> events;
    if (store->get(order)->state == store::OrderState::kAssigned)
      events.push_back(store::OrderUnassigned{order, Millis{1}});
    events.push_back(store::OrderAssigned{order, RobotId{0}, Millis{2}});
    events.push_back(store::LineShort{order, 1, PickerId{0}, "empty", Millis{3}});
    auto recorded = store->record(std::move(events));
    ASSERT_TRUE(recorded.ok()) << recorded.error().message;
  }
  // Nothing picked: back to the queue, with its two open lines; simulated
  // pickers pick them.
  site = start_site(sim::PickerMode::kSimulated);
  ASSERT_TRUE(site);
  std::optional<nlohmann::json> packed;
  const auto deadline = steady_clock::now() + std::chrono::seconds{60};
  while (!packed && steady_clock::now() < deadline) {
    const auto got = events_->next(Millis{100});
    if (got.status != srv::EventSubscription::Status::kEvent ||
        got.delivery.event.kind != srv::EventKind::kOrderState)
      continue;
    auto data = nlohmann::json::parse(got.delivery.event.data);
    if (data["order_id"] == order.value && data["to"] == "packed") packed = std::move(data);
  }
  ASSERT_TRUE(packed) << "the order was not packed";
  EXPECT_EQ((*packed)["lines_short"], 1) << packed->dump();
  EXPECT_EQ((*packed)["units_short"], 1) << packed->dump();
  const nlohmann::json view = srv::to_json(site->order(order).value());
  EXPECT_EQ(view["lines_short"], 1) << view.dump();
  stop_site(site);
}

TEST_F(LiveRestart, AnOrderWithUnitsOnARobotAtAStopIsThatRobotsAfterTheRestart) {
  // Nobody logged in: nothing is picked but what the store is told below.
  auto site = start_site(sim::PickerMode::kExternal);
  ASSERT_TRUE(site);
  const OrderId partly = submit(*site, 0), done = submit(*site, 1), free = submit(*site, 2);
  stop_site(site);
  {
    // As if robot 2 had picked a unit of `partly`, and robot 1 every line
    // of `done`, when the server stopped.
    auto store = open_store();
    ASSERT_TRUE(store);
    std::vector<store::OrderEvent> events;
    for (OrderId id : {partly, done, free}) {
      auto stored = store->get(id);
      ASSERT_TRUE(stored.ok());
      if (stored->state == store::OrderState::kAssigned)
        events.push_back(store::OrderUnassigned{id, Millis{1}});
    }
    events.push_back(store::OrderAssigned{partly, RobotId{2}, Millis{2}});
    events.push_back(store::LinePicked{partly, 0, PickerId{0}, 1, Millis{3}});
    events.push_back(store::OrderAssigned{done, RobotId{1}, Millis{2}});
    for (uint32_t line = 0; line < 3; ++line)
      events.push_back(store::LinePicked{done, line, PickerId{0}, 1, Millis{3}});
    // Only those two are left, so each robot's order set is its own order.
    events.push_back(store::OrderCancelled{free, Millis{4}});
    auto recorded = store->record(std::move(events));
    ASSERT_TRUE(recorded.ok()) << recorded.error().message;
  }

  site = start_site(sim::PickerMode::kExternal);
  ASSERT_TRUE(site);
  EXPECT_NE(site->order(done)->state, srv::OrderState::kPacked) << "its totes are on robot 1";
  // Waiting for its robot, or on it already: it cannot be cancelled, and
  // the refusal writes nothing.
  const auto cancel = site->cancel_order(partly, srv::Caller{srv::Role::kWms, "test-wms"});
  ASSERT_FALSE(cancel.ok());
  EXPECT_EQ(cancel.error().kind, srv::ErrorKind::kConflict);
  std::map<uint32_t, uint32_t> first_taken_by;
  std::optional<int> stops_of_done;  // of the order set that took `done`
  ASSERT_TRUE(wait_for([&] {
    while (true) {
      auto next = events_->next(Millis{0});
      if (next.status != srv::EventSubscription::Status::kEvent) break;
      if (next.delivery.event.kind != srv::EventKind::kAssignment) continue;
      const auto json = nlohmann::json::parse(next.delivery.event.data);
      for (const auto& order : json["orders"]) {
        first_taken_by.emplace(order.get<uint32_t>(), json["robot_id"].get<uint32_t>());
        if (order.get<uint32_t>() == done.value && json["orders"].size() == 1)
          stops_of_done = json["stops"].get<int>();
      }
    }
    return first_taken_by.count(partly.value) && first_taken_by.count(done.value) &&
           site->order(done)->state == srv::OrderState::kPacked;
  })) << "not taken, or not packed";
  // Alone on its robot, every line picked: no stop to drive to.
  ASSERT_TRUE(stops_of_done.has_value()) << "order `done` was not alone in its order set";
  EXPECT_EQ(*stops_of_done, 0);
  EXPECT_EQ(first_taken_by.at(partly.value), 2u) << "the order went to another robot";
  EXPECT_EQ(first_taken_by.at(done.value), 1u);
  // Its picked line stays picked; the others wait for a picker on robot 2.
  const auto view = site->order(partly);
  ASSERT_TRUE(view.ok());
  EXPECT_EQ(view->lines.at(0).state, srv::LineState::kPicked);
  EXPECT_EQ(view->lines.at(0).picked_quantity, 1);
  EXPECT_NE(view->lines.at(1).state, srv::LineState::kPicked);
  stop_site(site);
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    auto stored = store->get(partly);
    ASSERT_TRUE(stored.ok());
    EXPECT_NE(stored->state, store::OrderState::kCancelled);
  }
  std::lock_guard lock(mu_);
  EXPECT_TRUE(refused_.empty()) << refused_.front();
}

// A due time is shown as the WMS gave it, also one before the site's start
// (the controller has that one late from the first instant, at the start's
// time) and over restarts, which start the site clock elsewhere.
TEST_F(LiveRestart, ADueBeforeTheStartIsShownAsSubmittedAndKeptOverARestart) {
  const Millis long_ago{1'577'836'800'000};  // 2020-01-01T00:00:00Z
  const Millis later{1'577'840'400'123};     // an hour and 123 ms after
  auto site = start_site();
  ASSERT_TRUE(site);
  // The robots are kept busy so that the orders stay open.
  for (int n = 0; n < 12; ++n) submit(*site, n);
  const auto& skus = model_->warehouse().slotting.skus();
  srv::SubmitOrders request;
  request.idempotency_key = "due-key";
  srv::NewOrder& order = request.orders.emplace_back();
  order.external_id = "SO-DUE";
  order.due = long_ago;
  order.lines.push_back({skus[3], 1, {}});
  auto reply = site->submit_orders(request, srv::Caller{srv::Role::kWms, "test-wms"});
  ASSERT_TRUE(reply.ok()) << reply.error().message;
  const OrderId id = reply->orders.at(0).id;
  auto view = site->order(id);
  ASSERT_TRUE(view.ok());
  EXPECT_EQ(view->due, long_ago);
  srv::OrderUpdate update;
  update.due = later;
  auto updated = site->update_order(id, update, srv::Caller{srv::Role::kWms, "test-wms"});
  ASSERT_TRUE(updated.ok()) << updated.error().message;
  EXPECT_EQ(updated->due, later);
  stop_site(site);
  for (int restart = 0; restart < 2; ++restart) {
    SCOPED_TRACE(restart);
    site = start_site();
    ASSERT_TRUE(site);
    view = site->order(id);
    ASSERT_TRUE(view.ok());
    EXPECT_EQ(view->due, later);
    stop_site(site);
  }
}

// A supervisor's live change of the dwell settings outlives a restart: the
// last one in the store's audit log is applied over the scenario's.
// A robot the supervisor paused stays paused over a restart; one resumed
// before it runs.
TEST_F(LiveRestart, APausedRobotIsPausedAgainAfterARestart) {
  auto site = start_site();
  ASSERT_TRUE(site);
  const srv::Caller admin{srv::Role::kAdmin, "ops"};
  for (uint32_t r : {1u, 2u}) {
    auto paused = site->set_robot_paused(RobotId{r}, true, admin);
    ASSERT_TRUE(paused.ok()) << paused.error().message;
  }
  ASSERT_TRUE(site->set_robot_paused(RobotId{2}, false, admin).ok());
  stop_site(site);
  for (int restart = 0; restart < 2; ++restart) {
    site = start_site();
    ASSERT_TRUE(site);
    auto one = site->robot(RobotId{1});
    ASSERT_TRUE(one.ok());
    EXPECT_TRUE(one->pause_requested) << "restart " << restart;
    EXPECT_TRUE(one->paused) << "restart " << restart;
    auto two = site->robot(RobotId{2});
    ASSERT_TRUE(two.ok());
    EXPECT_FALSE(two->pause_requested) << "restart " << restart;
    stop_site(site);
  }
}

TEST_F(LiveRestart, TheLastDwellSettingsChangeIsKeptOverARestart) {
  auto site = start_site();
  ASSERT_TRUE(site);
  const srv::DwellSettings scenario = site->dwell_settings();
  const srv::Caller admin{srv::Role::kAdmin, "ops"};
  srv::DwellSettingsPatch first;
  first.max_dwell = Millis{45'000};
  ASSERT_TRUE(site->update_dwell_settings(first, admin).ok());
  srv::DwellSettingsPatch second;
  second.rule =
      scenario.rule == NextItemRule::kDensity ? NextItemRule::kPopulation : NextItemRule::kDensity;
  second.skipping_enabled = !scenario.skipping_enabled;
  auto changed = site->update_dwell_settings(second, admin);
  ASSERT_TRUE(changed.ok()) << changed.error().message;
  stop_site(site);

  for (int restart = 0; restart < 2; ++restart) {
    site = start_site();
    ASSERT_TRUE(site);
    const srv::DwellSettings now = site->dwell_settings();
    EXPECT_EQ(now.max_dwell, Millis{45'000});
    EXPECT_EQ(now.rule, second.rule);
    EXPECT_EQ(now.skipping_enabled, !scenario.skipping_enabled);
    stop_site(site);
  }
  // A fresh store starts from the scenario.
  std::filesystem::remove_all(dir_);
  std::filesystem::create_directories(dir_);
  site = start_site();
  ASSERT_TRUE(site);
  EXPECT_EQ(site->dwell_settings().max_dwell, scenario.max_dwell);
  stop_site(site);
}

// The store says units of a cancelled order are on a robot this site does
// not have (the fleet shrank across the restart): the site starts, says so
// once in the audit log, and the store lets the robot go, so the next
// start is silent.
TEST_F(LiveRestart, CancelledUnitsOnARobotTheSiteNoLongerHasAreLeftToTheOperator) {
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    const auto& skus = model_->warehouse().slotting.skus();
    store::Submission submission;
    submission.idempotency_key = "gone-robot";
    submission.received_at = Millis{1'000};
    store::NewOrder& order = submission.orders.emplace_back();
    order.external_id = "ON-ROBOT-9";
    order.lines.push_back({skus.at(0), 2, LineFunction::kPick});
    ASSERT_TRUE(store->submit(submission).ok());
    ASSERT_TRUE(store->record({store::OrderAssigned{OrderId{0}, RobotId{9}, Millis{2'000}},
                               store::LinePicked{OrderId{0}, 0, PickerId{0}, 1, Millis{3'000}},
                               store::OrderCancelled{OrderId{0}, Millis{4'000}}}));
    ASSERT_EQ(store->get(OrderId{0})->robot, RobotId{9});
  }
  const auto audited = [&] {
    auto store = open_store();
    auto audit = store->audit_log(100);
    EXPECT_TRUE(audit.ok());
    return std::count_if(audit->begin(), audit->end(), [](const store::AuditRecord& r) {
      return r.entry.action == "cancelled_units_not_restored" && r.entry.target == "ON-ROBOT-9";
    });
  };
  for (int restart = 0; restart < 2; ++restart) {
    auto site = start_site();  // 3 robots: 0..2
    ASSERT_TRUE(site);
    for (uint32_t r = 0; r < 3; ++r)
      EXPECT_THAT(site->robot(RobotId{r})->cancelled_aboard, ::testing::IsEmpty());
    stop_site(site);
    EXPECT_EQ(audited(), 1) << "said once, at the first start";
  }
  auto store = open_store();
  EXPECT_FALSE(store->get(OrderId{0})->robot.has_value());
  EXPECT_EQ(store->get(OrderId{0})->state, store::OrderState::kCancelled);
  std::lock_guard lock(mu_);
  EXPECT_THAT(refused_, ::testing::IsEmpty());
}

// People logged in at the stop are logged in again after it, in their
// zones, over two restarts; one who logged out stays out; a site whose
// scenario has fewer pickers or zones keeps what it can and says so.
TEST_F(LiveRestart, PickersLoggedInAtAStopAreLoggedInAgainAfterIt) {
  scenario_.pickers.count = 4;
  scenario_.pickers.awareness = controller::PickerAwareness::kZone;
  scenario_.pickers.zones = 2;
  auto built = SiteModel::build(scenario_, 1);
  ASSERT_TRUE(built.ok()) << built.error().message;
  model_ = std::move(built).value();
  const auto logged_in = [](LiveSite& site) {
    std::vector<std::pair<uint32_t, std::optional<uint32_t>>> out;
    for (const srv::PickerView& p : site.pickers())
      if (p.state != srv::PickerState::kLoggedOut)
        out.emplace_back(p.id.value, p.zone ? std::optional(p.zone->value) : std::nullopt);
    return out;
  };
  // Every picker's zone, logged in or not (the one a log in is offered).
  const auto zones = [](LiveSite& site) {
    std::vector<std::optional<uint32_t>> out;
    for (const srv::PickerView& p : site.pickers())
      out.push_back(p.zone ? std::optional(p.zone->value) : std::nullopt);
    return out;
  };
  const srv::Caller person{srv::Role::kPicker, "tablet"};
  const srv::Caller supervisor{srv::Role::kAdmin, "ops"};
  auto site = start_site(sim::PickerMode::kExternal);
  ASSERT_TRUE(site);
  ASSERT_TRUE(site->log_in(srv::LogIn{PickerId{0}, ZoneId{1}}, person).ok());
  ASSERT_TRUE(site->log_in(srv::LogIn{PickerId{2}, std::nullopt}, person).ok());
  ASSERT_TRUE(site->log_in(srv::LogIn{PickerId{3}, ZoneId{0}}, person).ok());
  ASSERT_TRUE(site->log_out(PickerId{3}, person).ok());
  auto moved = site->set_picker_zone(PickerId{2}, ZoneId{0}, supervisor);
  ASSERT_TRUE(moved.ok()) << moved.error().message;
  // One never logged in (picker 1) keeps a zone given to it for its log in.
  auto never = site->set_picker_zone(PickerId{1}, ZoneId{1}, supervisor);
  ASSERT_TRUE(never.ok()) << never.error().message;
  EXPECT_EQ(never->zone, ZoneId{1}) << "one never logged in keeps it as well";
  // The zone of one logged out (picker 3) is audited too: that entry, the
  // newest, still holds the sessions of the others.
  auto out_moved = site->set_picker_zone(PickerId{3}, ZoneId{1}, supervisor);
  ASSERT_TRUE(out_moved.ok()) << out_moved.error().message;
  EXPECT_EQ(out_moved->state, srv::PickerState::kLoggedOut);
  EXPECT_EQ(out_moved->zone, ZoneId{1}) << "the zone its next log in is offered";
  using Sessions = std::vector<std::pair<uint32_t, std::optional<uint32_t>>>;
  const Sessions expected = {{0, 1}, {2, 0}};
  ASSERT_EQ(logged_in(*site), expected);
  stop_site(site);
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    auto last = store->last_audit("set_picker_zone");
    ASSERT_TRUE(last.ok()) << last.error().message;
    ASSERT_TRUE(last->has_value());
    EXPECT_EQ((*last)->entry.target, "P04");
    EXPECT_EQ((*last)->entry.actor, "ops");
  }

  for (int restart = 0; restart < 2; ++restart) {
    SCOPED_TRACE(restart);
    site = start_site(sim::PickerMode::kExternal);
    ASSERT_TRUE(site);
    EXPECT_EQ(logged_in(*site), expected);
    // The zones offered to those logged out (1 and 3) are kept as well.
    EXPECT_EQ(zones(*site), (std::vector<std::optional<uint32_t>>{1, 1, 0, 1}));
    // Their sessions are real: a second log-in is refused, a log-out works.
    auto again = site->log_in(srv::LogIn{PickerId{0}, std::nullopt}, person);
    ASSERT_FALSE(again.ok());
    EXPECT_EQ(again.error().kind, srv::ErrorKind::kConflict);
    EXPECT_EQ(again.error().expected, "a picker who is logged out");
    stop_site(site);
  }
  site = start_site(sim::PickerMode::kExternal);
  ASSERT_TRUE(site);
  ASSERT_TRUE(site->log_out(PickerId{0}, person).ok());
  stop_site(site);
  site = start_site(sim::PickerMode::kExternal);
  ASSERT_TRUE(site);
  EXPECT_EQ(logged_in(*site), (Sessions{{2, 0}}));
  EXPECT_EQ(zones(*site), (std::vector<std::optional<uint32_t>>{1, 1, 0, 1}))
      << "picker 0 is offered the zone it picked in";
  stop_site(site);

  // A site with two pickers: the one logged in (picker 2) is gone, so
  // nobody is logged in (the log says why).
  scenario_.pickers.count = 2;
  scenario_.pickers.zones = 1;
  built = SiteModel::build(scenario_, 1);
  ASSERT_TRUE(built.ok());
  model_ = std::move(built).value();
  site = start_site(sim::PickerMode::kExternal);
  ASSERT_TRUE(site);
  EXPECT_TRUE(logged_in(*site).empty());
  EXPECT_EQ(zones(*site), (std::vector<std::optional<uint32_t>>{std::nullopt, std::nullopt}))
      << "zone 1 is gone from a site of one zone";
  stop_site(site);
  // Simulated pickers: people's sessions are not theirs.
  scenario_.pickers.count = 4;
  built = SiteModel::build(scenario_, 1);
  ASSERT_TRUE(built.ok());
  model_ = std::move(built).value();
  site = start_site();
  ASSERT_TRUE(site);
  EXPECT_EQ(site->pickers().size(), 4u);
  stop_site(site);
}

// A simulated robot sent to charge shows `charging` (the controller has it
// driving back to induction) in its view and the robots gauge, until it is
// charged.
using LiveCharging = LiveRestart;

TEST_F(LiveCharging, ARobotSentToChargeShowsChargingUntilItIsCharged) {
  scenario_.charging.enabled = true;
  // Below the threshold (30 %): a robot charges on its way back from its
  // first order set (those parked at induction from the start do not).
  scenario_.charging.initial = 25;
  scenario_.charging.rate_per_hour = 1000;  // 25 % to 90 % in 4 min of site time, 1.2 s here
  auto built = SiteModel::build(scenario_, 1);
  ASSERT_TRUE(built.ok()) << built.error().message;
  model_ = std::move(built).value();
  auto site = start_site();
  ASSERT_TRUE(site);
  const OrderId order = submit(*site, 0);
  const auto charging = [&] {
    std::vector<uint32_t> out;
    for (const srv::RobotView& r : site->robots())
      if (r.state == srv::RobotState::kCharging) out.push_back(r.id.value);
    return out;
  };
  ASSERT_TRUE(wait_for([&] { return !charging().empty(); })) << "no robot went to charge";
  double gauge = -1;
  for (const srv::Gauge& g : site->gauges())
    if (g.name == "fleetpick_robots" && !g.labels.empty() && g.labels[0].second == "charging")
      gauge = g.value;
  EXPECT_GE(gauge, 1);
  // It charges after packing its order set.
  const auto packed = site->order(order);
  ASSERT_TRUE(packed.ok());
  EXPECT_EQ(packed->state, srv::OrderState::kPacked);
  EXPECT_TRUE(wait_for([&] { return charging().empty(); })) << "still charging";
  stop_site(site);
}

// At --speed 200 the site clock runs ahead of the wall clock; a restart
// carries on from the newest time the store holds instead of going back to
// the wall clock (which once gave orders packed before they were received).
TEST_F(LiveRestart, TheSiteClockNeverGoesBackAcrossARestart) {
  auto site = start_site();
  ASSERT_TRUE(site);
  const OrderId first = submit(*site, 0);
  ASSERT_TRUE(wait_for([&] {
    const auto view = site->order(first);
    return view.ok() && view->state == srv::OrderState::kPacked;
  })) << "not packed in time";
  const Millis packed_at = *site->order(first)->packed_at;
  const Millis before_stop = site->site().now;
  ASSERT_GT(before_stop.count(), std::chrono::duration_cast<std::chrono::milliseconds>(
                                     std::chrono::system_clock::now().time_since_epoch())
                                     .count())
      << "the site clock is not ahead of the wall clock: nothing to check";
  stop_site(site);
  site = start_site();
  ASSERT_TRUE(site);
  EXPECT_GT(site->site().now, packed_at);
  const OrderId second = submit(*site, 1);
  const auto view = site->order(second);
  ASSERT_TRUE(view.ok());
  EXPECT_GT(view->received_at, packed_at) << "received before the last order was packed";
  stop_site(site);
}

// An order held for its release_at is not on the site yet: its lines have
// no id (not 0, which is another line's), and once it starts its lines get
// theirs while its received_at stays the submission's, not the release's.
TEST_F(LiveRestart, AHeldOrderHasNoLineIdsAndKeepsItsReceivedAt) {
  auto site = start_site();
  ASSERT_TRUE(site);
  const OrderId first = submit(*site, 0);  // on the site at once: lines 0..2
  const auto now_epoch = site->site().now;
  srv::SubmitOrders request;
  request.idempotency_key = "key-held";
  srv::NewOrder& order = request.orders.emplace_back();
  order.external_id = "SO-HELD";
  order.release_at = now_epoch + Millis{120'000};  // two site minutes: 0.6 s at 200 x
  for (int line = 0; line < 2; ++line)
    order.lines.push_back({model_->warehouse().slotting.skus()[static_cast<size_t>(line)], 1, {}});
  auto reply = site->submit_orders(request, srv::Caller{srv::Role::kWms, "test-wms"});
  ASSERT_TRUE(reply.ok()) << reply.error().message;
  const OrderId held = reply->orders.at(0).id;
  const auto before = site->order(held);
  ASSERT_TRUE(before.ok());
  EXPECT_EQ(before->state, srv::OrderState::kQueued);
  for (const srv::OrderLineView& line : before->lines) EXPECT_FALSE(line.id);
  const std::string json = srv::to_json(before.value()).dump();
  EXPECT_NE(json.find("\"line_id\":null"), std::string::npos) << json;
  ASSERT_TRUE(wait_for([&] {
    const auto view = site->order(held);
    return view.ok() && view->lines.at(0).id.has_value();
  })) << "the held order never started";
  const auto after = site->order(held);
  const auto other = site->order(first);
  ASSERT_TRUE(after.ok() && other.ok());
  EXPECT_EQ(after->received_at, before->received_at);
  EXPECT_LT(after->received_at, *order.release_at);
  for (const srv::OrderLineView& line : after->lines) {
    ASSERT_TRUE(line.id);
    for (const srv::OrderLineView& o : other->lines) EXPECT_NE(*line.id, o.id) << "shared line id";
  }
  stop_site(site);
}

}  // namespace
}  // namespace fleetpick::live
