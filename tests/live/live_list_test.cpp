// LiveSite::list_orders while the store lags the controller: the site's
// fire-and-forget writes (assignment, picks, packing) are held back by the
// test, so an order the controller has put on a robot is still queued in the
// store. The list must show every order under its live state, exactly as
// order(id) shows it, and a state filter must go by that state, not the
// stored one.
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "fleetpick/live/live_site.h"
#include "fleetpick/live/scripted_fleet.h"
#include "fleetpick/server/json_io.h"
#include "fleetpick/store/sqlite_store.h"

namespace fleetpick::live {
namespace {

namespace srv = fleetpick::server;
using std::chrono::steady_clock;

// The SQLite store, but Ack::kQueued writes wait in memory until release().
class LaggingStore final : public store::OrderStore {
 public:
  explicit LaggingStore(std::unique_ptr<store::OrderStore> inner) : inner_(std::move(inner)) {}

  std::future<store::StoreResult<store::SubmitResult>> submit_async(
      store::Submission submission) override {
    return inner_->submit_async(std::move(submission));
  }
  using store::OrderStore::record;
  store::StoreStatus record(std::vector<store::OrderEvent> events, store::Ack ack) override {
    {
      std::lock_guard lock(mu_);
      if (ack == store::Ack::kQueued && holding_) {
        held_.push_back(std::move(events));
        return {};
      }
    }
    return inner_->record(std::move(events), ack);
  }
  store::StoreStatus flush() override {
    release();
    return inner_->flush();
  }
  store::StoreResult<store::StoredOrder> get(OrderId id) override { return inner_->get(id); }
  store::StoreResult<store::StoredOrder> find_order(std::string_view external_id) override {
    return inner_->find_order(external_id);
  }
  store::StoreResult<std::vector<store::StoredOrder>> load_unfinished() override {
    return inner_->load_unfinished();
  }
  store::StoreResult<std::vector<store::StoredOrder>> list_orders(
      const store::OrderListQuery& query) override {
    return inner_->list_orders(query);
  }
  store::StoreResult<int64_t> latest_revision() override { return inner_->latest_revision(); }
  store::StoreResult<std::vector<store::AuditRecord>> audit_log(size_t limit) override {
    return inner_->audit_log(limit);
  }
  store::StoreResult<std::optional<store::AuditRecord>> last_audit(
      std::string_view action) override {
    return inner_->last_audit(action);
  }
  store::StoreResult<store::OrderCounts> count_orders() override { return inner_->count_orders(); }
  store::StoreStats stats() const override { return inner_->stats(); }
  void close() override {
    release();
    inner_->close();
  }

  size_t held() {
    std::lock_guard lock(mu_);
    return held_.size();
  }
  // Holds the queued writes from now on (again).
  void hold() {
    std::lock_guard lock(mu_);
    holding_ = true;
  }
  // Loses what is held, as a store that failed them for good would.
  void lose_held() {
    std::lock_guard lock(mu_);
    held_.clear();
    holding_ = false;
  }
  // Writes what was held, durably, and stops holding.
  void release() {
    std::vector<std::vector<store::OrderEvent>> held;
    {
      std::lock_guard lock(mu_);
      holding_ = false;
      held.swap(held_);
    }
    for (auto& events : held) EXPECT_TRUE(inner_->record(std::move(events)).ok());
  }

 private:
  std::unique_ptr<store::OrderStore> inner_;
  std::mutex mu_;
  std::vector<std::vector<store::OrderEvent>> held_;
  bool holding_ = true;
};

class ListWhileTheStoreLags : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fleetpick-live-list-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    scenario_ = sim::default_scenario();
    scenario_.layout.generate.aisles = 4;
    scenario_.layout.generate.bays_per_side = 6;
    scenario_.robots.count = 1;
    scenario_.pickers.count = 1;
    scenario_.order_server.totes_per_robot = 1;
    scenario_.policy.skipping_enabled = false;  // the robot waits for a picker who never comes
    auto built = SiteModel::build(scenario_, 1);
    ASSERT_TRUE(built.ok()) << built.error().message;
    model_ = std::move(built).value();
    auto fleet = ScriptedFleet::create(*model_, 1, ScriptedFleetOptions{});
    ASSERT_TRUE(fleet.ok());
    auto sqlite = store::open_sqlite_store((dir_ / "orders.db").string());
    ASSERT_TRUE(sqlite.ok()) << sqlite.error().message;
    auto store = std::make_unique<LaggingStore>(std::move(sqlite).value());
    store_ = store.get();
    LiveOptions options;
    options.speed = 100;
    options.pickers = sim::PickerMode::kExternal;  // nobody logs in: nothing is picked
    options.demo_orders = false;
    options.snapshot_interval = Millis{50};
    options.retire_interval = Millis{3'600'000};  // only when a test calls retire_finished()
    options.adapter = std::move(fleet).value();
    auto live = LiveSite::create(scenario_, *model_, std::move(store), std::move(options), logger_);
    ASSERT_TRUE(live.ok()) << live.error().message;
    live_ = std::move(live).value();
    auto events = live_->subscribe(srv::EventFilter{}, std::nullopt);
    ASSERT_TRUE(events.ok());
    events_ = std::move(events).value();
    ASSERT_TRUE(live_->start().ok());
  }
  void TearDown() override {
    events_.reset();
    if (live_) live_->stop();
    live_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  OrderId submit(const std::string& external_id) {
    srv::SubmitOrders request;
    request.idempotency_key = "key-" + external_id;
    srv::NewOrder& order = request.orders.emplace_back();
    order.external_id = external_id;
    order.lines.push_back({model_->warehouse().slotting.skus().front(), 1, {}});
    auto reply = live_->submit_orders(request, srv::Caller{srv::Role::kWms, "test-wms"});
    EXPECT_TRUE(reply.ok()) << (reply.ok() ? "" : reply.error().message);
    return reply.ok() ? reply->orders.at(0).id : OrderId{0};
  }
  // Waits (30 s at most) until a robot has taken the order.
  ::testing::AssertionResult taken_by_a_robot(OrderId order) {
    const auto deadline = steady_clock::now() + std::chrono::seconds(30);
    while (live_->order(order)->state == srv::OrderState::kQueued) {
      if (steady_clock::now() >= deadline)
        return ::testing::AssertionFailure() << "no robot took order " << order.value;
      events_->next(Millis{100});
    }
    return ::testing::AssertionSuccess();
  }
  std::string view_of(OrderId id) {
    auto view = live_->order(id);
    EXPECT_TRUE(view.ok());
    return view.ok() ? srv::to_json(view.value()).dump() : "";
  }
  // The ids of every page of the list, each entry checked against order(id).
  std::vector<uint32_t> list(std::optional<srv::OrderState> state, size_t limit = 1) {
    srv::OrderQuery query;
    query.state = state;
    query.limit = limit;
    std::vector<uint32_t> ids;
    for (int pages = 0; pages < 10; ++pages) {
      auto page = live_->list_orders(query);
      EXPECT_TRUE(page.ok()) << (page.ok() ? "" : page.error().message);
      if (!page.ok()) break;
      for (const srv::OrderView& o : page->orders) {
        ids.push_back(o.id.value);
        if (state) {
          EXPECT_EQ(o.state, *state) << o.id.value;
        }
        EXPECT_EQ(srv::to_json(o).dump(), view_of(o.id));
      }
      if (!page->next_after) break;
      query.after = page->next_after;
    }
    return ids;
  }

  // The change feed followed from `from` until it has nothing more: the ids
  // in the order given, each checked against order(id); `from` ends at the
  // page's last next_changed_after.
  std::vector<uint32_t> follow(int64_t& from, std::optional<srv::OrderState> state,
                               size_t limit = 1) {
    srv::OrderQuery query;
    query.state = state;
    query.limit = limit;
    std::vector<uint32_t> ids;
    for (int pages = 0; pages < 10; ++pages) {
      query.changed_after = from;
      auto page = live_->list_orders(query);
      EXPECT_TRUE(page.ok()) << (page.ok() ? "" : page.error().message);
      if (!page.ok()) break;
      EXPECT_FALSE(page->next_after);
      EXPECT_TRUE(page->next_changed_after);
      if (!page->next_changed_after) break;
      EXPECT_GE(*page->next_changed_after, from);
      from = *page->next_changed_after;
      for (const srv::OrderView& o : page->orders) {
        ids.push_back(o.id.value);
        if (state) {
          EXPECT_EQ(o.state, *state) << o.id.value;
        }
        EXPECT_EQ(srv::to_json(o).dump(), view_of(o.id));
      }
      if (page->orders.size() < limit) break;
    }
    return ids;
  }

  std::filesystem::path dir_;
  sim::Scenario scenario_;
  std::unique_ptr<SiteModel> model_;
  spdlog::logger logger_{"live-list-test", std::make_shared<spdlog::sinks::null_sink_mt>()};
  LaggingStore* store_ = nullptr;  // owned by live_
  std::unique_ptr<LiveSite> live_;
  std::unique_ptr<srv::EventSubscription> events_;
};

TEST_F(ListWhileTheStoreLags, AnOrderOnARobotIsListedAsAssignedWhileTheStoreStillSaysQueued) {
  const OrderId on_robot = submit("ON-ROBOT");
  const OrderId waiting = submit("WAITING");  // one robot with one tote: it waits
  ASSERT_TRUE(taken_by_a_robot(on_robot));
  ASSERT_EQ(live_->order(on_robot)->state, srv::OrderState::kAssigned);
  ASSERT_GE(store_->held(), 1u);
  ASSERT_EQ(store_->get(on_robot)->state, store::OrderState::kQueued) << "the store does not lag";

  for (const size_t limit : {size_t{1}, size_t{100}}) {
    SCOPED_TRACE(limit);
    EXPECT_EQ(list(srv::OrderState::kAssigned, limit), std::vector<uint32_t>{on_robot.value});
    EXPECT_EQ(list(srv::OrderState::kQueued, limit), std::vector<uint32_t>{waiting.value});
    EXPECT_EQ(list(std::nullopt, limit), (std::vector<uint32_t>{on_robot.value, waiting.value}));
    EXPECT_TRUE(list(srv::OrderState::kPacked, limit).empty());
  }

  // Once the store has caught up, the same answers.
  store_->release();
  ASSERT_TRUE(store_->flush().ok());
  ASSERT_EQ(store_->get(on_robot)->state, store::OrderState::kAssigned);
  EXPECT_EQ(list(srv::OrderState::kAssigned), std::vector<uint32_t>{on_robot.value});
  EXPECT_EQ(list(srv::OrderState::kQueued), std::vector<uint32_t>{waiting.value});
}

// The backlog KPI is every acknowledged order not on a robot yet: the
// queued one and the one held for its release time (it once left the held
// ones out).
TEST_F(ListWhileTheStoreLags, TheBacklogCountsOrdersHeldForTheirReleaseTime) {
  const OrderId on_robot = submit("ON-ROBOT");
  submit("WAITING");  // one robot with one tote, and nobody picks: it waits
  srv::SubmitOrders request;
  request.idempotency_key = "key-HELD";
  srv::NewOrder& order = request.orders.emplace_back();
  order.external_id = "HELD";
  order.lines.push_back({model_->warehouse().slotting.skus().front(), 1, {}});
  order.release_at = Millis{live_->clock().epoch_ms(Millis{0}) + 24 * 3600 * 1000};
  ASSERT_TRUE(live_->submit_orders(request, srv::Caller{srv::Role::kWms, "test-wms"}).ok());
  ASSERT_TRUE(taken_by_a_robot(on_robot));
  EXPECT_EQ(live_->kpis().backlog_orders, 2);
  // On /metrics the two are apart: one waits for a robot, one for its time.
  const auto gauge = [&](std::string_view name) {
    for (const srv::Gauge& g : live_->gauges())
      if (g.name == name) return g.value;
    return -1.0;
  };
  EXPECT_EQ(gauge("fleetpick_orders_queued"), 1.0);
  EXPECT_EQ(gauge("fleetpick_orders_held"), 1.0);
}

// A PATCH that repeats the current values writes nothing: the order's
// revision stays, so a change-feed follower does not see it again (it once
// did, with an audit entry for a change that changed nothing).
TEST_F(ListWhileTheStoreLags, APatchThatChangesNothingLeavesTheRevisionAlone) {
  const OrderId on_robot = submit("ON-ROBOT");
  const OrderId waiting = submit("WAITING");
  ASSERT_TRUE(taken_by_a_robot(on_robot));
  const srv::Caller wms{srv::Role::kWms, "test-wms"};
  const auto revision = [&] { return store_->get(waiting)->revision; };
  srv::OrderUpdate update;
  update.priority = 3;
  ASSERT_TRUE(live_->update_order(waiting, update, wms).ok());
  const int64_t after_change = revision();
  const size_t audited = store_->audit_log(100)->size();
  auto again = live_->update_order(waiting, update, wms);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->priority, 3);
  EXPECT_EQ(revision(), after_change);
  EXPECT_EQ(store_->audit_log(100)->size(), audited);
  update.priority.reset();
  update.clear_due = true;  // it has no due: nothing to clear
  ASSERT_TRUE(live_->update_order(waiting, update, wms).ok());
  EXPECT_EQ(revision(), after_change);
  update.priority = 4;  // one field changes: that one is written
  ASSERT_TRUE(live_->update_order(waiting, update, wms).ok());
  EXPECT_GT(revision(), after_change);
  EXPECT_EQ(store_->get(waiting)->priority, 4);
}

// An order is forgotten only once the store has it finished: a packing the
// store lost would otherwise turn its view back to "assigned" for good. It
// stays in memory instead, its view the site's.
TEST_F(ListWhileTheStoreLags, AnOrderWhoseEndTheStoreLostIsNotForgotten) {
  const srv::Caller tablet{srv::Role::kPicker, "tablet"};
  const PickerId person{0};
  ASSERT_TRUE(live_->log_in(srv::LogIn{person, std::nullopt}, tablet).ok());
  const OrderId order = submit("LOST-PACKING");
  std::optional<srv::PickTask> task;
  const auto deadline = steady_clock::now() + std::chrono::seconds(30);
  while (!task) {
    ASSERT_LT(steady_clock::now(), deadline) << "no task";
    auto next = live_->next_task(person, tablet);
    if (next.ok())
      if (const auto* t = std::get_if<srv::PickTask>(&next.value())) task = *t;
    if (!task) events_->next(Millis{100});
  }
  const srv::TaskLine& line = task->lines.at(0);
  ASSERT_TRUE(
      live_
          ->confirm_pick(
              srv::PickConfirmation{person, line.line, line.bin, line.sku, line.quantity}, tablet)
          .ok());
  store_->hold();  // the packing to come is held, then lost
  while (live_->order(order)->state != srv::OrderState::kPacked) {
    ASSERT_LT(steady_clock::now(), deadline) << "not packed";
    events_->next(Millis{100});
  }
  ASSERT_GE(store_->held(), 1u);
  store_->lose_held();
  EXPECT_EQ(live_->retire_finished(), 0u);
  EXPECT_EQ(store_->get(order)->state, store::OrderState::kAssigned) << "the store lost it";
  auto view = live_->order(order);
  ASSERT_TRUE(view.ok());
  EXPECT_EQ(view->state, srv::OrderState::kPacked);
  EXPECT_TRUE(view->lines.at(0).id) << "still the site's view";
}

// A picker's 200 means the pick is durable, as an order's 201 does (the
// units are in a tote: a crash must not send someone to pick them again):
// with the site's fire-and-forget writes held back, the pick and the short
// are in the store when their answers come, not some time later.
TEST_F(ListWhileTheStoreLags, APickAndAShortAreDurableWhenTheirAnswerComes) {
  const srv::Caller tablet{srv::Role::kPicker, "tablet"};
  const PickerId person{0};
  ASSERT_TRUE(live_->log_in(srv::LogIn{person, std::nullopt}, tablet).ok());
  const OrderId picked = submit("PICKED");
  const OrderId shorted = submit("SHORTED");
  const auto task_for = [&](OrderId order) -> std::optional<srv::PickTask> {
    const auto deadline = steady_clock::now() + std::chrono::seconds(30);
    while (steady_clock::now() < deadline) {
      auto next = live_->next_task(person, tablet);
      if (next.ok())
        if (const auto* task = std::get_if<srv::PickTask>(&next.value()))
          if (!task->lines.empty() && task->lines[0].order == order) return *task;
      events_->next(Millis{100});
    }
    return std::nullopt;
  };
  const auto first = task_for(picked);
  ASSERT_TRUE(first) << "no task for the first order";
  ASSERT_GE(store_->held(), 1u) << "the store does not lag";
  const srv::TaskLine& line = first->lines.at(0);
  auto receipt = live_->confirm_pick(
      srv::PickConfirmation{person, line.line, line.bin, line.sku, line.quantity}, tablet);
  ASSERT_TRUE(receipt.ok()) << receipt.error().message;
  EXPECT_EQ(store_->held(), 0u);
  auto stored = store_->get(picked);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->lines.at(0).state, store::LineState::kPicked);
  EXPECT_EQ(stored->lines.at(0).picked_quantity, line.quantity);

  const auto second = task_for(shorted);
  ASSERT_TRUE(second) << "no task for the second order";
  auto short_receipt = live_->report_short(
      srv::ShortReport{person, second->lines.at(0).line, 0, "Empty bin"}, tablet);
  ASSERT_TRUE(short_receipt.ok()) << short_receipt.error().message;
  stored = store_->get(shorted);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->lines.at(0).state, store::LineState::kShort);
  EXPECT_EQ(stored->lines.at(0).short_reason, "Empty bin");
}

// The feed goes by the store's revisions while the views are live: an order
// the controller has moved on shows under its live state, and once more when
// the store has the change.
TEST_F(ListWhileTheStoreLags, TheChangeFeedShowsAnOrderAgainOnceTheStoreHasItsChange) {
  const OrderId on_robot = submit("ON-ROBOT");
  const OrderId waiting = submit("WAITING");
  ASSERT_TRUE(taken_by_a_robot(on_robot));
  ASSERT_EQ(store_->get(on_robot)->state, store::OrderState::kQueued) << "the store does not lag";
  const int64_t submitted = store_->get(waiting)->revision;

  for (const size_t limit : {size_t{1}, size_t{100}}) {
    SCOPED_TRACE(limit);
    int64_t from = 0;
    EXPECT_EQ(follow(from, std::nullopt, limit),
              (std::vector<uint32_t>{on_robot.value, waiting.value}));
    EXPECT_EQ(from, submitted);
    // The cursor passes the rows a state filter leaves out.
    from = 0;
    EXPECT_EQ(follow(from, srv::OrderState::kAssigned, limit),
              std::vector<uint32_t>{on_robot.value});
    EXPECT_EQ(from, submitted);
    EXPECT_TRUE(follow(from, std::nullopt, limit).empty());
    EXPECT_EQ(from, submitted);  // nothing new: the cursor stays
  }

  store_->release();
  ASSERT_TRUE(store_->flush().ok());
  int64_t from = submitted;
  EXPECT_EQ(follow(from, std::nullopt), std::vector<uint32_t>{on_robot.value});
  EXPECT_EQ(from, store_->get(on_robot)->revision);
  EXPECT_GT(from, submitted);
}

// A follower of a rare state: the feed's cursor passes every change read,
// the ones in other states too, in windows of the revision index (4,096
// revisions each) up to the newest change, so the next poll does not read
// them again. Each new order takes the next revision and the robot's
// assignment is held back (the lagging store), so 4,095 orders take
// revisions 1 to 4,095 and a cancel the next: one cancelled order ends
// the first window exactly (4,096), the other is in the second.
TEST_F(ListWhileTheStoreLags, AStateFilteredFeedPassesTheChangesInOtherStates) {
  const srv::Caller wms{srv::Role::kWms, "test-wms"};
  std::vector<OrderId> ids;
  const auto submit_batch = [&](int batch, int count) {
    srv::SubmitOrders request;
    request.idempotency_key = "batch-" + std::to_string(batch);
    for (int i = 0; i < count; ++i) {
      srv::NewOrder& order = request.orders.emplace_back();
      order.external_id = "B" + std::to_string(batch) + "-" + std::to_string(i);
      order.lines.push_back({model_->warehouse().slotting.skus().front(), 1, {}});
    }
    auto reply = live_->submit_orders(request, wms);
    ASSERT_TRUE(reply.ok()) << reply.error().message;
    for (const auto& o : reply->orders) ids.push_back(o.id);
  };
  for (int batch = 0; batch < 4; ++batch) submit_batch(batch, 1000);
  submit_batch(4, 95);
  ASSERT_EQ(ids.size(), 4095u);
  // The robot holds the first order; the rest are queued and may be cancelled.
  ASSERT_TRUE(live_->cancel_order(ids[10], wms).ok());
  ASSERT_EQ(store_->get(ids[10])->revision, 4096) << "the first window's last revision";
  submit_batch(5, 500);
  ASSERT_TRUE(live_->cancel_order(ids[4400], wms).ok());
  submit("LAST");  // the newest change, in another state
  const auto newest = store_->latest_revision();
  ASSERT_TRUE(newest.ok());
  ASSERT_GT(*newest, store_->get(ids[4400])->revision);
  for (const size_t limit : {size_t{1}, size_t{2}, size_t{100}}) {
    SCOPED_TRACE(limit);
    int64_t from = 0;
    EXPECT_EQ(follow(from, srv::OrderState::kCancelled, limit),
              (std::vector<uint32_t>{ids[10].value, ids[4400].value}));
    EXPECT_EQ(from, *newest) << "the cursor passed the changes after the last cancel";
    EXPECT_TRUE(follow(from, srv::OrderState::kCancelled, limit).empty());
    EXPECT_EQ(from, *newest);
  }
  // From inside a window: the rest of the first, then the second.
  int64_t from = 4'000;
  EXPECT_EQ(follow(from, srv::OrderState::kCancelled, 100),
            (std::vector<uint32_t>{ids[10].value, ids[4400].value}));
  from = 4'096;
  EXPECT_EQ(follow(from, srv::OrderState::kCancelled, 100), std::vector<uint32_t>{ids[4400].value});
  // A cursor past the newest change stays where it was asked.
  int64_t ahead = *newest + 10;
  EXPECT_TRUE(follow(ahead, srv::OrderState::kCancelled).empty());
  EXPECT_EQ(ahead, *newest + 10);
}

}  // namespace
}  // namespace fleetpick::live
