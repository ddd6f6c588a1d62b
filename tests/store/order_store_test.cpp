// The OrderStore contract, on the SQLite and the PostgreSQL store alike: round trip, idempotent
// resubmission, conflicts, atomic requests, group commit (one transaction for
// what queued up, a refused request failing alone, a failed commit failing its
// group only), the bounded queue, state changes with their refusals, recovery
// of unfinished orders, fire-and-forget writes, the audit log, listing
// orders by id page by page with a state filter, and the change feed.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <future>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "store/store_test_util.h"

namespace fleetpick::store {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::make_order;
using testing::make_submission;
using ::testing::Not;

class OrderStoreTest : public testing::StoreFixture {};

TEST_P(OrderStoreTest, RoundTripSurvivesReopen) {
  NewOrder a = make_order("WMS-1", 2, 5);
  a.due = Millis{1'700'000'600'000};
  a.lines[1].function = LineFunction::kPlace;
  NewOrder b = make_order("WMS-2", 1);
  b.lines[0].function = LineFunction::kMaintenance;
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    auto r = store->submit(make_submission("key-1", {a, b}, Millis{1'700'000'000'123}));
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_FALSE(r->replayed);
    ASSERT_EQ(r->orders.size(), 2u);
    EXPECT_EQ(r->orders[0].id, OrderId{0});
    EXPECT_EQ(r->orders[1].id, OrderId{1});
    EXPECT_TRUE(r->orders[0].created);
    EXPECT_EQ(r->orders[1].external_id, "WMS-2");
  }
  auto store = open_store();
  ASSERT_TRUE(store);
  auto got = store->get(OrderId{0});
  ASSERT_TRUE(got.ok()) << got.error().message;
  EXPECT_EQ(got->external_id, "WMS-1");
  EXPECT_EQ(got->idempotency_key, "key-1");
  EXPECT_EQ(got->priority, 5);
  EXPECT_EQ(got->due, Millis{1'700'000'600'000});
  EXPECT_EQ(got->received_at, Millis{1'700'000'000'123});
  EXPECT_EQ(got->state, OrderState::kQueued);
  EXPECT_FALSE(got->robot.has_value());
  ASSERT_EQ(got->lines.size(), 2u);
  EXPECT_EQ(got->lines[0].line.sku, a.lines[0].sku);
  EXPECT_EQ(got->lines[0].line.quantity, 1);
  EXPECT_EQ(got->lines[1].line.quantity, 2);
  EXPECT_EQ(got->lines[1].line.function, LineFunction::kPlace);
  EXPECT_EQ(got->lines[0].state, LineState::kOpen);

  auto by_external = store->find_order("WMS-2");
  ASSERT_TRUE(by_external.ok()) << by_external.error().message;
  EXPECT_EQ(by_external->id, OrderId{1});
  EXPECT_FALSE(by_external->due.has_value());
  ASSERT_EQ(by_external->lines.size(), 1u);
  EXPECT_EQ(by_external->lines[0].line.function, LineFunction::kMaintenance);

  auto missing = store->find_order("WMS-404");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, StoreErrc::kNotFound);
  EXPECT_THAT(missing.error().message, HasSubstr("WMS-404"));
  EXPECT_EQ(store->get(OrderId{2}).error().code, StoreErrc::kNotFound);

  // Ids stay dense across a reopen.
  auto next = store->submit(make_submission("key-2", {make_order("WMS-3")}));
  ASSERT_TRUE(next.ok()) << next.error().message;
  EXPECT_EQ(next->orders[0].id, OrderId{2});
}

TEST_P(OrderStoreTest, ResubmissionWithTheSameKeyReturnsTheFirstResultAndCreatesNothing) {
  auto store = open_store();
  ASSERT_TRUE(store);
  const auto batch = std::vector<NewOrder>{make_order("A"), make_order("B")};
  auto first = store->submit(make_submission("k", batch, Millis{1000}));
  ASSERT_TRUE(first.ok()) << first.error().message;
  auto again = store->submit(make_submission("k", batch, Millis{5000}));
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_TRUE(again->replayed);
  EXPECT_EQ(again->received_at, Millis{1000});
  ASSERT_EQ(again->orders.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(again->orders[i].id, first->orders[i].id);
    EXPECT_EQ(again->orders[i].external_id, first->orders[i].external_id);
    EXPECT_FALSE(again->orders[i].created);
  }
  auto counts = store->count_orders();
  ASSERT_TRUE(counts.ok()) << counts.error().message;
  EXPECT_EQ(counts->total(), 2);
  auto next = store->submit(make_submission("k2", {make_order("C")}));
  ASSERT_TRUE(next.ok()) << next.error().message;
  EXPECT_EQ(next->orders[0].id, OrderId{2});
}

TEST_P(OrderStoreTest, AReleaseTimeIsKeptAndIsPartOfTheSubmission) {
  NewOrder held = make_order("HELD");
  held.release_at = Millis{1'700'000'900'000};
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->submit(make_submission("k", {held, make_order("NOW")})).ok());
  }
  auto store = open_store();
  ASSERT_TRUE(store);
  auto unfinished = store->load_unfinished();
  ASSERT_TRUE(unfinished.ok()) << unfinished.error().message;
  ASSERT_EQ(unfinished->size(), 2u);
  EXPECT_EQ((*unfinished)[0].release_at, Millis{1'700'000'900'000});
  EXPECT_FALSE((*unfinished)[1].release_at.has_value());
  // The same body again is a replay; another release time is another body.
  auto again = store->submit(make_submission("k", {held, make_order("NOW")}));
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_TRUE(again->replayed);
  held.release_at = Millis{1'700'000'900'001};
  auto changed = store->submit(make_submission("k", {held, make_order("NOW")}));
  ASSERT_FALSE(changed.ok());
  EXPECT_EQ(changed.error().code, StoreErrc::kConflict);
  held.release_at = Millis{-1};
  auto negative = store->submit(make_submission("k2", {held}));
  ASSERT_FALSE(negative.ok());
  EXPECT_THAT(negative.error().message, HasSubstr("orders[0].release_at"));
}

TEST_P(OrderStoreTest, TheSameKeyWithDifferentOrdersIsAConflict) {
  auto store = open_store();
  ASSERT_TRUE(store);
  ASSERT_TRUE(
      store->submit(make_submission("k", {make_order("A")}, Millis{1'700'000'000'123})).ok());
  NewOrder changed = make_order("A");
  changed.lines[0].quantity = 7;
  auto r = store->submit(make_submission("k", {changed}));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, StoreErrc::kConflict);
  EXPECT_THAT(r.error().message, HasSubstr("idempotency_key 'k'"));
  // When, as people read it (not epoch ms), and what would be accepted.
  EXPECT_THAT(r.error().message, HasSubstr("already used at 2023-11-14T22:13:20.123Z"));
  EXPECT_EQ(r.error().expected, "the orders first submitted with this key, or a new key");
  EXPECT_EQ(store->get(OrderId{0})->lines[0].line.quantity, 1);
}

TEST_P(OrderStoreTest, AnExternalIdHeldByAnotherSubmissionIsAConflictAndNothingIsStored) {
  auto store = open_store();
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->submit(make_submission("k1", {make_order("X"), make_order("A")})).ok());
  // C comes first, so it is inserted before A clashes: the whole batch goes.
  auto r = store->submit(make_submission("k2", {make_order("C"), make_order("A")}));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, StoreErrc::kConflict);
  EXPECT_THAT(r.error().message, HasSubstr("orders[1].external_id: 'A' already exists as order 1"));
  EXPECT_EQ(r.error().field, "/orders/1/external_id");
  // Not the other caller's idempotency key: that is its retry token.
  EXPECT_THAT(r.error().message, Not(HasSubstr("k1")));
  EXPECT_EQ(r.error().expected, "an external_id no other order has");
  EXPECT_EQ(store->find_order("C").error().code, StoreErrc::kNotFound);
  EXPECT_EQ(store->count_orders()->total(), 2);
  // The refused submission used up neither its key nor an id.
  auto retry = store->submit(make_submission("k2", {make_order("C")}));
  ASSERT_TRUE(retry.ok()) << retry.error().message;
  EXPECT_FALSE(retry->replayed);
  EXPECT_EQ(retry->orders[0].id, OrderId{2});
}

TEST_P(OrderStoreTest, OneBadLineRefusesTheWholeBatch) {
  auto store = open_store();
  ASSERT_TRUE(store);
  std::vector<NewOrder> batch = {make_order("A"), make_order("B"), make_order("C")};
  batch[2].lines[1].quantity = 0;
  auto r = store->submit(make_submission("k", batch));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, StoreErrc::kInvalidArgument);
  EXPECT_THAT(r.error().message,
              HasSubstr("orders[2].lines[1].quantity: expected a positive integer, got 0"));
  EXPECT_EQ(store->count_orders()->total(), 0);
  EXPECT_EQ(store->find_order("A").error().code, StoreErrc::kNotFound);
}

TEST_P(OrderStoreTest, ValidationErrorsNameTheField) {
  auto store = open_store();
  ASSERT_TRUE(store);
  struct Case {
    Submission submission;
    std::string expected;
  };
  std::vector<Case> cases;
  cases.push_back(
      {make_submission("", {make_order("A")}), "idempotency_key: expected a non-empty"});
  cases.push_back({make_submission("k", {}), "orders: expected at least one order"});
  cases.push_back({make_submission("k", {make_order("A"), make_order("A")}),
                   "orders[1].external_id: 'A' appears twice"});
  cases.push_back({make_submission("k", {make_order("")}), "orders[0].external_id: expected"});
  cases.push_back(
      {make_submission("k", {make_order("A", 0)}), "orders[0].lines: expected at least one line"});
  NewOrder no_sku = make_order("A");
  no_sku.lines[2].sku.clear();
  cases.push_back({make_submission("k", {no_sku}), "orders[0].lines[2].sku: expected a non-empty"});
  NewOrder early = make_order("A");
  early.due = Millis{-1};
  cases.push_back({make_submission("k", {early}), "orders[0].due: expected a time at or after"});
  cases.push_back({make_submission(std::string(300, 'k'), {make_order("A")}),
                   "idempotency_key: expected at most 256 bytes, got 300"});
  for (auto& c : cases) {
    auto r = store->submit(c.submission);
    ASSERT_FALSE(r.ok()) << c.expected;
    EXPECT_EQ(r.error().code, StoreErrc::kInvalidArgument);
    EXPECT_THAT(r.error().message, HasSubstr(c.expected));
  }
  EXPECT_EQ(store->count_orders()->total(), 0);
}

// Holds the committer inside its first group's transaction until released, and
// records how many requests each group held.
class CommitGate {
 public:
  std::function<StoreStatus(size_t)> hook() {
    return [this](size_t requests) -> StoreStatus {
      std::unique_lock lock(mu_);
      groups_.push_back(requests);
      const size_t group = groups_.size();
      if (group == 1) {
        entered_.set_value();
        cv_.wait(lock, [&] { return released_; });
      }
      if (group == fail_group_) return StoreError{StoreErrc::kIo, "injected commit failure"};
      return {};
    };
  }
  void wait_entered() {
    ASSERT_EQ(entered_future_.wait_for(std::chrono::seconds(30)), std::future_status::ready);
  }
  void release() {
    {
      std::lock_guard lock(mu_);
      released_ = true;
    }
    cv_.notify_all();
  }
  void fail_group(size_t n) {
    std::lock_guard lock(mu_);
    fail_group_ = n;
  }
  std::vector<size_t> groups() {
    std::lock_guard lock(mu_);
    return groups_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool released_ = false;
  size_t fail_group_ = 0;
  std::vector<size_t> groups_;
  std::promise<void> entered_;
  std::future<void> entered_future_ = entered_.get_future();
};

TEST_P(OrderStoreTest, WhatQueuesUpCommitsInOneTransactionAndARefusedRequestFailsAlone) {
  CommitGate gate;
  StoreOptions options;
  options.before_commit_for_testing = gate.hook();
  auto store = open_store(options);
  ASSERT_TRUE(store);
  auto a = store->submit_async(make_submission("ka", {make_order("A")}));
  gate.wait_entered();  // A's transaction is open; the rest queues up behind it
  auto b = store->submit_async(make_submission("kb", {make_order("B")}));
  auto c = store->submit_async(make_submission("kc", {make_order("B")}));  // clashes with B
  auto b_again = store->submit_async(make_submission("kb", {make_order("B")}));
  auto d = store->submit_async(make_submission("kd", {make_order("D")}));
  gate.release();

  auto ra = a.get(), rb = b.get(), rc = c.get(), rb2 = b_again.get(), rd = d.get();
  ASSERT_TRUE(ra.ok()) << ra.error().message;
  ASSERT_TRUE(rb.ok()) << rb.error().message;
  ASSERT_FALSE(rc.ok());
  EXPECT_EQ(rc.error().code, StoreErrc::kConflict);
  EXPECT_THAT(rc.error().message, HasSubstr("'B' already exists as order 1"));
  ASSERT_TRUE(rb2.ok()) << rb2.error().message;
  EXPECT_TRUE(rb2->replayed);  // saw B's uncommitted insert in the same transaction
  EXPECT_EQ(rb2->orders[0].id, OrderId{1});
  ASSERT_TRUE(rd.ok()) << rd.error().message;
  EXPECT_EQ(rd->orders[0].id, OrderId{2});  // C's refusal used no id

  EXPECT_THAT(gate.groups(), ElementsAre(1u, 4u));
  const StoreStats stats = store->stats();
  EXPECT_EQ(stats.transactions, 2u);
  EXPECT_EQ(stats.requests, 5u);
  EXPECT_EQ(stats.orders_created, 3u);
  EXPECT_EQ(stats.largest_group, 4u);
  EXPECT_EQ(store->count_orders()->total(), 3);
}

TEST_P(OrderStoreTest, AFailedCommitFailsOnlyItsGroupAndAppliesNothingOfIt) {
  CommitGate gate;
  gate.fail_group(2);
  StoreOptions options;
  options.before_commit_for_testing = gate.hook();
  auto store = open_store(options);
  ASSERT_TRUE(store);
  auto a = store->submit_async(make_submission("ka", {make_order("A")}));
  gate.wait_entered();
  auto b = store->submit_async(make_submission("kb", {make_order("B")}));
  auto c = store->submit_async(make_submission("kc", {make_order("C"), make_order("C2")}));
  gate.release();
  auto ra = a.get(), rb = b.get(), rc = c.get();
  ASSERT_TRUE(ra.ok()) << ra.error().message;
  for (auto* r : {&rb, &rc}) {
    ASSERT_FALSE(r->ok());
    EXPECT_EQ(r->error().code, StoreErrc::kIo);
    EXPECT_THAT(r->error().message, HasSubstr("injected commit failure"));
  }
  EXPECT_EQ(store->find_order("B").error().code, StoreErrc::kNotFound);
  EXPECT_EQ(store->find_order("C2").error().code, StoreErrc::kNotFound);
  EXPECT_EQ(store->stats().failed_transactions, 1u);
  // Nothing of the failed group stuck: the same submission goes through as new.
  auto retry = store->submit(make_submission("kb", {make_order("B")}));
  ASSERT_TRUE(retry.ok()) << retry.error().message;
  EXPECT_FALSE(retry->replayed);
  EXPECT_EQ(retry->orders[0].id, OrderId{1});
}

TEST_P(OrderStoreTest, AFullQueueRefusesWithUnavailable) {
  CommitGate gate;
  StoreOptions options;
  options.before_commit_for_testing = gate.hook();
  options.max_queue = 2;
  options.enqueue_timeout = Millis{0};
  auto store = open_store(options);
  ASSERT_TRUE(store);
  auto a = store->submit_async(make_submission("ka", {make_order("A")}));
  gate.wait_entered();
  auto b = store->submit_async(make_submission("kb", {make_order("B")}));
  auto c = store->submit_async(make_submission("kc", {make_order("C")}));
  auto d = store->submit_async(make_submission("kd", {make_order("D")}));
  ASSERT_EQ(d.wait_for(std::chrono::seconds(0)), std::future_status::ready);
  auto rd = d.get();
  ASSERT_FALSE(rd.ok());
  EXPECT_EQ(rd.error().code, StoreErrc::kUnavailable);
  EXPECT_THAT(rd.error().message, HasSubstr("write queue is full"));
  EXPECT_EQ(store->stats().queue_depth, 2u);
  gate.release();
  EXPECT_TRUE(a.get().ok());
  EXPECT_TRUE(b.get().ok());
  EXPECT_TRUE(c.get().ok());
}

// Orders 0..4 with 2 lines each (quantities 1 and 2).
class StateChanges : public testing::StoreFixture {
 protected:
  void SetUp() override {
    StoreFixture::SetUp();
    store_ = open_store();
    ASSERT_TRUE(store_);
    std::vector<NewOrder> batch;
    batch.reserve(5);
    for (int i = 0; i < 5; ++i) batch.push_back(make_order(fmt::format("O{}", i), 2));
    auto r = store_->submit(make_submission("k", batch));
    ASSERT_TRUE(r.ok()) << r.error().message;
  }
  StoreStatus record(OrderEvent e) { return store_->record(std::move(e)); }
  StoredOrder order(uint32_t id) {
    auto o = store_->get(OrderId{id});
    EXPECT_TRUE(o.ok()) << o.error().message;
    return o.ok() ? *o : StoredOrder{};
  }
  std::unique_ptr<OrderStore> store_;
};

TEST_P(StateChanges, RecoveryLoadsExactlyTheUnfinishedOrdersWithTheirLineStates) {
  const OrderId o0{0}, o1{1}, o2{2}, o3{3};
  ASSERT_TRUE(record(OrderAssigned{o0, RobotId{7}, Millis{10}}));
  ASSERT_TRUE(record(LinePicked{o0, 0, PickerId{3}, 1, Millis{11}}));
  ASSERT_TRUE(record(LineShort{o0, 1, PickerId{3}, "bin empty", Millis{12}}));
  ASSERT_TRUE(record(OrderPacked{o0, Millis{13}}));
  ASSERT_TRUE(record(OrderAssigned{o1, RobotId{8}, Millis{20}}));
  ASSERT_TRUE(record(LinePicked{o1, 1, PickerId{4}, 1, Millis{21}}));  // 1 of 2
  ASSERT_TRUE(record(OrderAssigned{o2, RobotId{9}, Millis{30}}));
  ASSERT_TRUE(record(LinePicked{o2, 0, PickerId{4}, 1, Millis{31}}));
  ASSERT_TRUE(record(LineShort{o2, 1, std::nullopt, "damaged", Millis{32}}));
  ASSERT_TRUE(record(OrderCancelled{o3, Millis{40}}));
  // Order 4 stays queued.

  auto check = [&](OrderStore& store) {
    auto unfinished = store.load_unfinished();
    ASSERT_TRUE(unfinished.ok()) << unfinished.error().message;
    ASSERT_EQ(unfinished->size(), 3u);
    const auto& u1 = (*unfinished)[0];
    const auto& u2 = (*unfinished)[1];
    const auto& u4 = (*unfinished)[2];
    EXPECT_EQ(u1.id, o1);
    EXPECT_EQ(u1.state, OrderState::kAssigned);
    EXPECT_EQ(u1.robot, RobotId{8});
    EXPECT_EQ(u1.assigned_at, Millis{20});
    ASSERT_EQ(u1.lines.size(), 2u);
    EXPECT_EQ(u1.lines[0].state, LineState::kOpen);
    EXPECT_EQ(u1.lines[0].picked_quantity, 0);
    EXPECT_EQ(u1.lines[1].state, LineState::kOpen);
    EXPECT_EQ(u1.lines[1].picked_quantity, 1);
    EXPECT_EQ(u1.lines[1].picker, PickerId{4});
    EXPECT_EQ(u1.lines[1].picked_at, Millis{21});
    EXPECT_EQ(u2.id, o2);
    ASSERT_EQ(u2.lines.size(), 2u);
    EXPECT_EQ(u2.lines[0].state, LineState::kPicked);
    EXPECT_EQ(u2.lines[1].state, LineState::kShort);
    EXPECT_EQ(u2.lines[1].short_reason, "damaged");
    EXPECT_EQ(u2.lines[1].short_at, Millis{32});
    EXPECT_FALSE(u2.lines[1].picker.has_value());
    EXPECT_EQ(u4.id, OrderId{4});
    EXPECT_EQ(u4.state, OrderState::kQueued);
    EXPECT_EQ(u4.lines.size(), 2u);
  };
  check(*store_);
  store_->close();
  auto reopened = open_store();
  ASSERT_TRUE(reopened);
  check(*reopened);

  auto packed = reopened->get(o0);
  ASSERT_TRUE(packed.ok());
  EXPECT_EQ(packed->state, OrderState::kPacked);
  EXPECT_EQ(packed->finished_at, Millis{13});
  EXPECT_EQ(packed->robot, RobotId{7});
  EXPECT_EQ(packed->lines[0].state, LineState::kPicked);
  EXPECT_EQ(packed->lines[1].state, LineState::kShort);
  EXPECT_EQ(packed->lines[1].short_reason, "bin empty");
  auto cancelled = reopened->get(o3);
  EXPECT_EQ(cancelled->state, OrderState::kCancelled);
  EXPECT_EQ(cancelled->finished_at, Millis{40});
  auto counts = reopened->count_orders();
  ASSERT_TRUE(counts.ok());
  EXPECT_EQ(counts->queued, 1);
  EXPECT_EQ(counts->assigned, 2);
  EXPECT_EQ(counts->packed, 1);
  EXPECT_EQ(counts->cancelled, 1);
}

TEST_P(StateChanges, ImpossibleStepsAreRefusedAndNamed) {
  const OrderId o0{0}, o1{1};
  ASSERT_TRUE(record(OrderAssigned{o0, RobotId{2}, Millis{1}}));
  struct Case {
    OrderEvent event;
    StoreErrc code;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {OrderAssigned{o0, RobotId{3}, Millis{2}}, StoreErrc::kConflict,
       "order 0 is assigned to robot 2: cannot assign it to robot 3"},
      {LinePicked{o1, 0, PickerId{1}, 1, Millis{2}}, StoreErrc::kConflict,
       "order 1 is queued: cannot pick line 0"},
      {LinePicked{o0, 1, PickerId{1}, 3, Millis{2}}, StoreErrc::kConflict,
       "order 0 line 1: picking 3 more would exceed its quantity 2 (0 already picked)"},
      {LinePicked{o0, 9, PickerId{1}, 1, Millis{2}}, StoreErrc::kNotFound,
       "order 0 line 9: no such line"},
      {OrderPacked{o0, Millis{2}}, StoreErrc::kConflict, "lines 0, 1 are still open"},
      {OrderPacked{o1, Millis{2}}, StoreErrc::kConflict, "order 1 is queued: cannot pack it"},
      {OrderUnassigned{o1, Millis{2}}, StoreErrc::kConflict, "order 1 is queued"},
      {OrderAssigned{OrderId{99}, RobotId{1}, Millis{2}}, StoreErrc::kNotFound,
       "order 99: no such order"},
      {LinePicked{o0, 0, PickerId{1}, 0, Millis{2}}, StoreErrc::kInvalidArgument,
       "events[0].quantity: expected a positive integer, got 0"},
      {LineShort{o0, 0, std::nullopt, "", Millis{2}}, StoreErrc::kInvalidArgument,
       "events[0].reason"},
  };
  for (const auto& c : cases) {
    auto st = record(c.event);
    ASSERT_FALSE(st.ok()) << c.expected;
    EXPECT_EQ(st.error().code, c.code) << st.error().message;
    EXPECT_THAT(st.error().message, HasSubstr(c.expected));
  }
  // A refused pick left the line alone; a line once picked is closed.
  ASSERT_TRUE(record(LinePicked{o0, 0, PickerId{1}, 1, Millis{3}}));
  auto twice = record(LinePicked{o0, 0, PickerId{1}, 1, Millis{4}});
  ASSERT_FALSE(twice.ok());
  EXPECT_THAT(twice.error().message, HasSubstr("order 0 line 0 is picked: cannot pick it"));
  EXPECT_EQ(order(0).lines[0].picked_quantity, 1);
}

// An order on a robot may be cancelled (the controller allows it only
// while that robot is out of service, so that a robot that never returns
// holds no order for ever); a finished one may not, and neither may one
// cancelled already.
TEST_P(StateChanges, AnAssignedOrderMayBeCancelledAFinishedOneMayNot) {
  const OrderId o0{0}, o1{1};
  ASSERT_TRUE(record(OrderAssigned{o0, RobotId{2}, Millis{1}}));
  ASSERT_TRUE(record(LinePicked{o0, 0, PickerId{1}, 1, Millis{2}}));
  ASSERT_TRUE(record(OrderCancelled{o0, Millis{3}}));
  const StoredOrder cancelled = order(0);
  EXPECT_EQ(cancelled.state, OrderState::kCancelled);
  EXPECT_EQ(cancelled.finished_at, Millis{3});
  EXPECT_EQ(cancelled.robot, RobotId{2}) << "the robot that held it stays on record";
  EXPECT_EQ(cancelled.lines[0].picked_quantity, 1);
  auto again = record(OrderCancelled{o0, Millis{4}});
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().code, StoreErrc::kConflict);
  EXPECT_THAT(again.error().message,
              HasSubstr("order 0 is cancelled: cannot cancel it (expected an unfinished order)"));
  EXPECT_FALSE(record(LinePicked{o0, 1, PickerId{1}, 1, Millis{5}}).ok());
  // Packed: too late.
  ASSERT_TRUE(record(OrderAssigned{o1, RobotId{3}, Millis{6}}));
  ASSERT_TRUE(record(LineShort{o1, 0, std::nullopt, "gone", Millis{7}}));
  ASSERT_TRUE(record(LineShort{o1, 1, std::nullopt, "gone", Millis{7}}));
  ASSERT_TRUE(record(OrderPacked{o1, Millis{8}}));
  auto packed = record(OrderCancelled{o1, Millis{9}});
  ASSERT_FALSE(packed.ok());
  EXPECT_THAT(packed.error().message, HasSubstr("order 1 is packed: cannot cancel it"));
}

// A cancelled order's robot says where units of it still are: kept by a
// cancel only with a unit picked, dropped when that robot unloads them, and
// such an order is among what a restart loads (its robot must unload them).
TEST_P(StateChanges, ACancelledOrderKeepsItsRobotOnlyWhileUnitsOfItAreAboard) {
  const OrderId o0{0}, o1{1}, o2{2};
  ASSERT_TRUE(record(OrderAssigned{o0, RobotId{2}, Millis{1}}));
  ASSERT_TRUE(record(LinePicked{o0, 1, PickerId{1}, 1, Millis{2}}));  // 1 of 2
  ASSERT_TRUE(record(OrderCancelled{o0, Millis{3}}));
  ASSERT_TRUE(record(OrderAssigned{o1, RobotId{3}, Millis{4}}));
  ASSERT_TRUE(record(OrderCancelled{o1, Millis{5}}));
  EXPECT_EQ(order(0).robot, RobotId{2});
  EXPECT_FALSE(order(1).robot.has_value()) << "nothing of it was picked";

  const auto loaded_ids = [](OrderStore& store) {
    std::vector<uint32_t> ids;
    auto loaded = store.load_unfinished();
    EXPECT_TRUE(loaded.ok()) << loaded.error().message;
    if (loaded.ok())
      for (const StoredOrder& o : *loaded) ids.push_back(o.id.value);
    return ids;
  };
  EXPECT_EQ(loaded_ids(*store_), (std::vector<uint32_t>{0, 2, 3, 4}));
  auto loaded = store_->load_unfinished();
  ASSERT_TRUE(loaded.ok());
  const StoredOrder& aboard = loaded->front();
  EXPECT_EQ(aboard.state, OrderState::kCancelled);
  EXPECT_EQ(aboard.robot, RobotId{2});
  ASSERT_EQ(aboard.lines.size(), 2u);
  EXPECT_EQ(aboard.lines[1].picked_quantity, 1);

  struct Case {
    OrderEvent event;
    StoreErrc code;
    std::string expected;
  };
  const std::vector<Case> refused = {
      {CancelledUnitsUnloaded{o1, Millis{6}}, StoreErrc::kConflict,
       "order 1 is cancelled with no robot holding units of it: nothing to unload"},
      {CancelledUnitsUnloaded{o2, Millis{6}}, StoreErrc::kConflict,
       "order 2 is queued: cannot unload it as cancelled (expected a cancelled order with a "
       "robot)"},
      {CancelledUnitsUnloaded{OrderId{99}, Millis{6}}, StoreErrc::kNotFound,
       "order 99: no such order"},
  };
  for (const Case& c : refused) {
    auto st = record(c.event);
    ASSERT_FALSE(st.ok()) << c.expected;
    EXPECT_EQ(st.error().code, c.code) << st.error().message;
    EXPECT_THAT(st.error().message, HasSubstr(c.expected));
  }

  const int64_t before = order(0).revision;
  ASSERT_TRUE(record(CancelledUnitsUnloaded{o0, Millis{7}}));
  const StoredOrder unloaded = order(0);
  EXPECT_FALSE(unloaded.robot.has_value());
  EXPECT_EQ(unloaded.state, OrderState::kCancelled);
  EXPECT_EQ(unloaded.lines[1].picked_quantity, 1) << "what was picked stays on record";
  EXPECT_GT(unloaded.revision, before) << "the feed shows the order again";
  EXPECT_EQ(store_->latest_revision().value(), unloaded.revision);
  EXPECT_FALSE(record(CancelledUnitsUnloaded{o0, Millis{8}}).ok()) << "unloaded once";
  EXPECT_EQ(loaded_ids(*store_), (std::vector<uint32_t>{2, 3, 4}));
  store_->close();
  auto reopened = open_store();
  ASSERT_TRUE(reopened);
  EXPECT_EQ(loaded_ids(*reopened), (std::vector<uint32_t>{2, 3, 4}));
}

TEST_P(StateChanges, SeveralEventsInOneCallAreAllOrNothing) {
  const OrderId o0{0};
  std::vector<OrderEvent> events = {OrderAssigned{o0, RobotId{1}, Millis{1}},
                                    LinePicked{o0, 0, PickerId{1}, 1, Millis{2}},
                                    LinePicked{o0, 5, PickerId{1}, 1, Millis{3}}};
  auto st = store_->record(events);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().code, StoreErrc::kNotFound);
  EXPECT_THAT(st.error().message, HasSubstr("events[2]: order 0 line 5: no such line"));
  EXPECT_EQ(order(0).state, OrderState::kQueued);
  EXPECT_EQ(order(0).lines[0].picked_quantity, 0);
  events.pop_back();
  ASSERT_TRUE(store_->record(events));
  EXPECT_EQ(order(0).state, OrderState::kAssigned);
  EXPECT_EQ(order(0).lines[0].state, LineState::kPicked);
}

TEST_P(StateChanges, UnassignReturnsAnOrderToTheQueueKeepingItsPicks) {
  const OrderId o0{0};
  ASSERT_TRUE(record(OrderAssigned{o0, RobotId{1}, Millis{1}}));
  ASSERT_TRUE(record(LinePicked{o0, 0, PickerId{1}, 1, Millis{2}}));
  ASSERT_TRUE(record(OrderUnassigned{o0, Millis{3}}));
  StoredOrder o = order(0);
  EXPECT_EQ(o.state, OrderState::kQueued);
  EXPECT_FALSE(o.robot.has_value());
  EXPECT_EQ(o.lines[0].state, LineState::kPicked);
  ASSERT_TRUE(record(OrderAssigned{o0, RobotId{4}, Millis{4}}));
  EXPECT_EQ(order(0).robot, RobotId{4});
}

TEST_P(StateChanges, PriorityAndDueChanges) {
  ASSERT_TRUE(record(PriorityChanged{OrderId{1}, 9, Millis{1}}));
  ASSERT_TRUE(record(DueChanged{OrderId{1}, Millis{123'456}, Millis{2}}));
  EXPECT_EQ(order(1).priority, 9);
  EXPECT_EQ(order(1).due, Millis{123'456});
  ASSERT_TRUE(record(DueChanged{OrderId{1}, std::nullopt, Millis{3}}));
  EXPECT_FALSE(order(1).due.has_value());
  ASSERT_TRUE(record(OrderCancelled{OrderId{1}, Millis{4}}));
  auto st = record(PriorityChanged{OrderId{1}, 1, Millis{5}});
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.error().message, HasSubstr("order 1 is cancelled: cannot change its priority"));
}

TEST_P(StateChanges, FireAndForgetWritesLandByFlushAndTheirFailuresAreReported) {
  std::mutex mu;
  std::vector<std::string> background;
  store_->close();
  StoreOptions options;
  options.on_background_error = [&](const StoreError& e) {
    std::lock_guard lock(mu);
    background.push_back(e.message);
  };
  auto store = open_store(options);
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->record(OrderAssigned{OrderId{0}, RobotId{1}, Millis{1}}, Ack::kQueued));
  ASSERT_TRUE(
      store->record(OrderAssigned{OrderId{0}, RobotId{2}, Millis{2}}, Ack::kQueued));  // refused
  ASSERT_TRUE(store->record(PriorityChanged{OrderId{0}, 3, Millis{3}}, Ack::kQueued));
  ASSERT_TRUE(store->flush());
  auto o = store->get(OrderId{0});
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(o->state, OrderState::kAssigned);
  EXPECT_EQ(o->priority, 3);
  EXPECT_EQ(store->stats().background_failures, 1u);
  std::lock_guard lock(mu);
  ASSERT_EQ(background.size(), 1u);
  EXPECT_THAT(background[0], HasSubstr("cannot assign it to robot 2"));
}

// A queued write was answered "queued", and its caller acted on it (a
// server that packed the order): a group that fails as a whole (a lock held
// past busy_timeout, an I/O error) keeps it and tries it again, until it
// commits or background_retry_for has passed.
TEST_P(StateChanges, AQueuedWriteWhoseGroupFailsIsTriedAgainUntilItCommits) {
  store_->close();
  for (const bool retried : {true, false}) {
    SCOPED_TRACE(retried ? "retried" : "background_retry_for 0");
    std::mutex mu;
    std::vector<std::string> background;
    std::atomic<int> failures_left{2};
    StoreOptions options;
    options.background_retry_for = retried ? Millis{60'000} : Millis{0};
    options.on_background_error = [&](const StoreError& e) {
      std::lock_guard lock(mu);
      background.push_back(e.message);
    };
    options.before_commit_for_testing = [&](size_t) -> StoreStatus {
      if (failures_left.fetch_sub(1) > 0)
        return StoreError{StoreErrc::kIo, "injected commit failure"};
      return {};
    };
    auto store = open_store(options);
    ASSERT_TRUE(store);
    const OrderId order{retried ? 0u : 1u};
    ASSERT_TRUE(store->record(OrderAssigned{order, RobotId{1}, Millis{1}}, Ack::kQueued));
    // A flush that shares a failed group fails with it: flush until one
    // commits (each failure above is one of the two injected).
    StoreStatus flushed = store->flush();
    for (int i = 0; i < 4 && !flushed; ++i) flushed = store->flush();
    ASSERT_TRUE(flushed) << flushed.error().message;
    const StoreStats stats = store->stats();
    std::lock_guard lock(mu);
    ASSERT_FALSE(background.empty());
    EXPECT_THAT(background[0], HasSubstr("injected commit failure"));
    if (retried) {
      EXPECT_EQ(store->get(order)->state, OrderState::kAssigned);
      EXPECT_EQ(stats.background_retries, 2u);
      EXPECT_EQ(stats.background_failures, 0u);
      ASSERT_EQ(background.size(), 2u);
      EXPECT_THAT(background[1], HasSubstr("tried again"));
    } else {
      EXPECT_EQ(store->get(order)->state, OrderState::kQueued) << "dropped";
      EXPECT_EQ(stats.background_retries, 0u);
      EXPECT_EQ(stats.background_failures, 1u);
      EXPECT_THAT(background[0], Not(HasSubstr("tried again")));
    }
    store->close();
  }
}

// A COMMIT whose answer is lost (the connection broke during it) may have
// committed. The queued write goes back to the queue as after any failure,
// but the commit marker tells the next group that it is in: a partial pick
// applied again would pick its unit twice, and a standalone audit entry
// would be written twice (before the marker, both did on PostgreSQL).
TEST_P(StateChanges, AQueuedWriteWhoseCommitAnswerWasLostIsNotAppliedTwice) {
  ASSERT_TRUE(record(OrderAssigned{OrderId{0}, RobotId{1}, Millis{1}}));
  store_->close();
  std::mutex mu;
  std::vector<std::string> background;
  std::atomic<int> lost_answers{1}, failed_begins{0}, lost_commits{0};
  StoreOptions options;
  options.on_background_error = [&](const StoreError& e) {
    std::lock_guard lock(mu);
    background.push_back(e.message);
  };
  options.after_commit_for_testing = [&](size_t) -> StoreStatus {
    if (lost_answers.fetch_sub(1) > 0) {
      failed_begins = 1;  // and the reconnect's first BEGIN fails too
      return StoreError{StoreErrc::kUnavailable, "injected: the COMMIT's answer was lost"};
    }
    return {};
  };
  options.before_begin_for_testing = [&]() -> StoreStatus {
    if (failed_begins.fetch_sub(1) > 0)
      return StoreError{StoreErrc::kUnavailable, "injected: BEGIN on a lost connection"};
    return {};
  };
  options.commit_lost_for_testing = [&](size_t) -> StoreStatus {
    if (lost_commits.fetch_sub(1) > 0)
      return StoreError{StoreErrc::kUnavailable, "injected: the COMMIT never arrived"};
    return {};
  };
  const auto flush = [](OrderStore& store) {
    StoreStatus flushed = store.flush();
    for (int i = 0; i < 4 && !flushed; ++i) flushed = store.flush();
    return flushed;
  };
  {
    auto store = open_store(options);
    ASSERT_TRUE(store);
    // Line 1 holds 2 units: a second pick of 1 would pass its guard.
    ASSERT_TRUE(store->record({LinePicked{OrderId{0}, 1, PickerId{3}, 1, Millis{2}},
                               AuditEntry{Millis{2}, "site", "note", "order 0", "once"}},
                              Ack::kQueued));
    const StoreStatus flushed = flush(*store);
    ASSERT_TRUE(flushed) << flushed.error().message;
    EXPECT_EQ(store->get(OrderId{0})->lines[1].picked_quantity, 1) << "picked twice";
    auto log = store->audit_log(10);
    ASSERT_TRUE(log.ok()) << log.error().message;
    EXPECT_EQ(std::count_if(log->begin(), log->end(),
                            [](const auto& a) { return a.entry.action == "note"; }),
              1);
    const StoreStats stats = store->stats();
    EXPECT_EQ(stats.background_retries, 2u) << "the lost answer, then the failed BEGIN";
    EXPECT_EQ(stats.background_failures, 0u) << "the retry was refused as a conflict";
    std::lock_guard lock(mu);
    ASSERT_EQ(background.size(), 2u);
    EXPECT_THAT(background[0], HasSubstr("injected: the COMMIT's answer was lost"));
    EXPECT_THAT(background[1], HasSubstr("injected: BEGIN on a lost connection"));
    store->close();
  }
  // After a restart the groups number on from the marker: a COMMIT that
  // never arrived is one that did not commit, and its write is applied
  // (numbered from 1 again, it would read as committed and be dropped).
  lost_commits = 1;
  auto again = open_store(options);
  ASSERT_TRUE(again);
  ASSERT_TRUE(again->record(LinePicked{OrderId{0}, 1, PickerId{3}, 1, Millis{3}}, Ack::kQueued));
  const StoreStatus flushed = flush(*again);
  ASSERT_TRUE(flushed) << flushed.error().message;
  EXPECT_EQ(again->get(OrderId{0})->lines[1].picked_quantity, 2) << "the second pick was dropped";
  EXPECT_EQ(again->stats().background_retries, 1u);
}

TEST_P(StateChanges, AuditEntriesCommitWithTheirChange) {
  auto st = store_->record({OrderCancelled{OrderId{2}, Millis{50}},
                            AuditEntry{Millis{50}, "admin-ann", "cancel", "order 2", "{}"}});
  ASSERT_TRUE(st.ok()) << st.error().message;
  // Refused change: its audit entry goes with it.
  auto refused = store_->record({OrderCancelled{OrderId{2}, Millis{60}},
                                 AuditEntry{Millis{60}, "admin-bob", "cancel", "order 2", ""}});
  ASSERT_FALSE(refused.ok());
  ASSERT_TRUE(store_->record(AuditEntry{Millis{70}, "admin-bob", "set-priority", "order 4", "7"}));
  auto log = store_->audit_log(10);
  ASSERT_TRUE(log.ok()) << log.error().message;
  ASSERT_EQ(log->size(), 2u);
  EXPECT_EQ((*log)[0].entry.actor, "admin-bob");
  EXPECT_EQ((*log)[0].entry.action, "set-priority");
  EXPECT_EQ((*log)[0].entry.at, Millis{70});
  EXPECT_EQ((*log)[1].entry.actor, "admin-ann");
  EXPECT_EQ((*log)[1].entry.target, "order 2");
  EXPECT_GT((*log)[0].sequence, (*log)[1].sequence);
  EXPECT_EQ(store_->audit_log(1)->size(), 1u);
  auto bad = store_->record(AuditEntry{Millis{80}, "", "x", "", ""});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, StoreErrc::kInvalidArgument);
}

TEST_P(StateChanges, TheLastAuditEntryOfAnActionIsTheNewestOfThatAction) {
  auto none = store_->last_audit("update_dwell_settings");
  ASSERT_TRUE(none.ok()) << none.error().message;
  EXPECT_FALSE(none->has_value());
  ASSERT_TRUE(
      store_->record(AuditEntry{Millis{10}, "ops", "update_dwell_settings", "policy", "a"}));
  ASSERT_TRUE(
      store_->record(AuditEntry{Millis{20}, "ops", "update_dwell_settings", "policy", "b"}));
  ASSERT_TRUE(store_->record(AuditEntry{Millis{30}, "ops", "pause_robot", "R1", "c"}));
  auto last = store_->last_audit("update_dwell_settings");
  ASSERT_TRUE(last.ok()) << last.error().message;
  ASSERT_TRUE(last->has_value());
  EXPECT_EQ((*last)->entry.detail, "b");
  EXPECT_EQ((*last)->entry.at, Millis{20});
  auto other = store_->last_audit("pause_robot");
  ASSERT_TRUE(other.ok() && other->has_value());
  EXPECT_EQ((*other)->entry.detail, "c");
  EXPECT_GT((*other)->sequence, (*last)->sequence);
  EXPECT_FALSE(store_->last_audit("update_dwell")->has_value());  // whole names only
}

// Orders 0..9 in every state, with 1..3 lines each: i % 5 == 0 queued, 1
// assigned, 2 packed (one line short), 3 cancelled, 4 queued again after its
// robot went (one line picked).
class ListOrders : public testing::StoreFixture {
 protected:
  static constexpr uint32_t kOrders = 10;
  void SetUp() override {
    StoreFixture::SetUp();
    store_ = open_store();
    ASSERT_TRUE(store_);
    std::vector<NewOrder> batch;
    for (uint32_t i = 0; i < kOrders; ++i)
      batch.push_back(make_order(fmt::format("L{}", i), 1 + static_cast<int>(i % 3)));
    ASSERT_TRUE(store_->submit(make_submission("k", batch)).ok());
    for (uint32_t i = 0; i < kOrders; ++i) {
      const OrderId id{i};
      const uint32_t lines = 1 + i % 3;
      std::vector<OrderEvent> events;
      switch (i % 5) {
        case 1:
          events.push_back(OrderAssigned{id, RobotId{i}, Millis{10}});
          break;
        case 2:
          events.push_back(OrderAssigned{id, RobotId{i}, Millis{10}});
          events.push_back(LineShort{id, 0, PickerId{1}, "bin empty", Millis{11}});
          for (uint32_t l = 1; l < lines; ++l)
            events.push_back(LinePicked{id, l, PickerId{1}, 1 + l, Millis{12}});
          events.push_back(OrderPacked{id, Millis{13}});
          break;
        case 3:
          events.push_back(OrderCancelled{id, Millis{10}});
          break;
        case 4:
          events.push_back(OrderAssigned{id, RobotId{i}, Millis{10}});
          events.push_back(LinePicked{id, 0, PickerId{2}, 1, Millis{11}});
          events.push_back(OrderUnassigned{id, Millis{12}});
          break;
      }
      if (!events.empty()) {
        ASSERT_TRUE(store_->record(std::move(events)).ok()) << i;
      }
    }
  }
  // What get() says, field by field: a listed order must be the same.
  static void expect_same(const StoredOrder& a, const StoredOrder& b) {
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.external_id, b.external_id);
    EXPECT_EQ(a.idempotency_key, b.idempotency_key);
    EXPECT_EQ(a.priority, b.priority);
    EXPECT_EQ(a.due, b.due);
    EXPECT_EQ(a.release_at, b.release_at);
    EXPECT_EQ(a.received_at, b.received_at);
    EXPECT_EQ(a.state, b.state);
    EXPECT_EQ(a.robot, b.robot);
    EXPECT_EQ(a.assigned_at, b.assigned_at);
    EXPECT_EQ(a.finished_at, b.finished_at);
    ASSERT_EQ(a.lines.size(), b.lines.size()) << a.id.value;
    for (size_t i = 0; i < a.lines.size(); ++i) {
      EXPECT_EQ(a.lines[i].line.sku, b.lines[i].line.sku);
      EXPECT_EQ(a.lines[i].line.quantity, b.lines[i].line.quantity);
      EXPECT_EQ(a.lines[i].state, b.lines[i].state);
      EXPECT_EQ(a.lines[i].picked_quantity, b.lines[i].picked_quantity);
      EXPECT_EQ(a.lines[i].picker, b.lines[i].picker);
      EXPECT_EQ(a.lines[i].short_reason, b.lines[i].short_reason);
    }
  }
  std::unique_ptr<OrderStore> store_;
};

TEST_P(ListOrders, PagesThroughEverySetOfStatesInIdOrderAsGetGivesEachOrder) {
  const OrderState all[] = {OrderState::kQueued, OrderState::kAssigned, OrderState::kPacked,
                            OrderState::kCancelled};
  // Every subset of the four states (the empty one: no filter), so that each
  // of the store's statements is used.
  for (unsigned mask = 0; mask < 16; ++mask) {
    OrderListQuery query;
    for (unsigned b = 0; b < 4; ++b) {
      if (mask & (1u << b)) query.states.push_back(all[b]);
    }
    std::vector<uint32_t> expected;
    for (uint32_t i = 0; i < kOrders; ++i) {
      auto got = store_->get(OrderId{i});
      ASSERT_TRUE(got.ok());
      if (mask == 0 || (mask & (1u << static_cast<unsigned>(got->state)))) expected.push_back(i);
    }
    for (const size_t limit : {size_t{1}, size_t{2}, size_t{3}, size_t{100}}) {
      SCOPED_TRACE(fmt::format("states mask {} limit {}", mask, limit));
      query.limit = limit;
      query.after.reset();
      std::vector<uint32_t> seen;
      for (int page = 0; page <= static_cast<int>(kOrders); ++page) {
        auto rows = store_->list_orders(query);
        ASSERT_TRUE(rows.ok()) << rows.error().message;
        EXPECT_EQ(rows->size(), std::min(limit, expected.size() - seen.size()));
        for (const StoredOrder& row : *rows) {
          seen.push_back(row.id.value);
          expect_same(row, store_->get(row.id).value());
        }
        if (rows->size() < limit) break;
        query.after = rows->back().id;
      }
      EXPECT_EQ(seen, expected);
    }
  }
}

TEST_P(ListOrders, AfterSkipsThroughThatIdAndPastTheEndIsEmpty) {
  OrderListQuery query;
  query.after = OrderId{6};
  auto rest = store_->list_orders(query);
  ASSERT_TRUE(rest.ok()) << rest.error().message;
  ASSERT_EQ(rest->size(), kOrders - 7);
  EXPECT_EQ(rest->front().id, OrderId{7});
  query.states = {OrderState::kCancelled};  // 3 and 8
  auto cancelled = store_->list_orders(query);
  ASSERT_TRUE(cancelled.ok());
  ASSERT_EQ(cancelled->size(), 1u);
  EXPECT_EQ(cancelled->front().id, OrderId{8});
  query.states.clear();
  for (const uint32_t past : {kOrders - 1, kOrders, uint32_t{4'294'967'295}}) {
    query.after = OrderId{past};
    auto none = store_->list_orders(query);
    ASSERT_TRUE(none.ok()) << none.error().message;
    EXPECT_TRUE(none->empty()) << past;
  }
}

TEST_P(ListOrders, AnEmptyStoreListsNothing) {
  store_->close();
  fresh_location();
  auto empty = open_store();
  ASSERT_TRUE(empty);
  for (const auto& states :
       {std::vector<OrderState>{}, std::vector<OrderState>{OrderState::kPacked},
        std::vector<OrderState>{OrderState::kQueued, OrderState::kAssigned}}) {
    OrderListQuery query;
    query.states = states;
    auto rows = empty->list_orders(query);
    ASSERT_TRUE(rows.ok()) << rows.error().message;
    EXPECT_TRUE(rows->empty());
  }
}

TEST_P(ListOrders, ALimitOutsideItsRangeIsRefusedNamingIt) {
  for (const size_t limit : {size_t{0}, kMaxListOrders + 1}) {
    OrderListQuery query;
    query.limit = limit;
    auto rows = store_->list_orders(query);
    ASSERT_FALSE(rows.ok()) << limit;
    EXPECT_EQ(rows.error().code, StoreErrc::kInvalidArgument);
    EXPECT_THAT(rows.error().message, HasSubstr(fmt::format("limit: expected 1..{} orders, got {}",
                                                            kMaxListOrders, limit)));
  }
  OrderListQuery most;
  most.limit = kMaxListOrders;
  auto rows = store_->list_orders(most);
  ASSERT_TRUE(rows.ok()) << rows.error().message;
  EXPECT_EQ(rows->size(), kOrders);
}

TEST_P(ListOrders, AListSeesADurableChangeAtOnce) {
  OrderListQuery queued;
  queued.states = {OrderState::kQueued};
  auto before = store_->list_orders(queued);
  ASSERT_TRUE(before.ok());
  ASSERT_FALSE(before->empty());
  const OrderId first = before->front().id;
  ASSERT_TRUE(store_->record(OrderAssigned{first, RobotId{1}, Millis{99}}).ok());
  auto after = store_->list_orders(queued);
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->size(), before->size() - 1);
  EXPECT_NE(after->front().id, first);
}

// The change feed (changed_after): what a WMS that follows it sees.
class ChangeFeed : public ListOrders {
 protected:
  // Every order once, by ascending revision, read `limit` at a time from
  // `from`; the cursor ends at the last revision read.
  std::vector<StoredOrder> follow(int64_t& from, size_t limit,
                                  std::vector<OrderState> states = {}) {
    std::vector<StoredOrder> seen;
    OrderListQuery query;
    query.limit = limit;
    query.states = std::move(states);
    for (int page = 0; page <= 100; ++page) {
      query.changed_after = from;
      auto rows = store_->list_orders(query);
      EXPECT_TRUE(rows.ok()) << rows.error().message;
      if (!rows.ok()) break;
      for (StoredOrder& row : *rows) {
        EXPECT_GT(row.revision, from) << row.id.value;
        from = row.revision;
        seen.push_back(std::move(row));
      }
      if (rows->size() < limit) break;
    }
    return seen;
  }
  int64_t revision_of(uint32_t id) { return store_->get(OrderId{id}).value().revision; }
  int64_t newest_revision() {
    int64_t newest = 0;
    for (uint32_t i = 0; i < kOrders; ++i) newest = std::max(newest, revision_of(i));
    return newest;
  }
};

TEST_P(ChangeFeed, EveryKindOfWriteGivesItsOrderTheNextRevision) {
  // Order 1 is assigned with lines open, 0 queued (ListOrders' setup).
  // Order 1 has two lines, of 1 and 2 units. The first pick leaves line 1
  // open: a part pick is a change too.
  struct Write {
    std::string what;
    uint32_t id;
    OrderEvent event;
  };
  const std::vector<Write> writes = {
      {"priority", 0, PriorityChanged{OrderId{0}, 5, Millis{20}}},
      {"due", 1, DueChanged{OrderId{1}, Millis{9'000}, Millis{21}}},
      {"part pick", 1, LinePicked{OrderId{1}, 1, PickerId{3}, 1, Millis{22}}},
      {"pick", 1, LinePicked{OrderId{1}, 1, PickerId{3}, 1, Millis{22}}},
      {"short", 1, LineShort{OrderId{1}, 0, PickerId{3}, "damaged", Millis{23}}},
      {"pack", 1, OrderPacked{OrderId{1}, Millis{24}}},
      {"assign", 0, OrderAssigned{OrderId{0}, RobotId{4}, Millis{25}}},
      {"unassign", 0, OrderUnassigned{OrderId{0}, Millis{26}}},
      {"cancel", 0, OrderCancelled{OrderId{0}, Millis{27}}},
  };
  for (const auto& [what, id, event] : writes) {
    SCOPED_TRACE(what);
    const int64_t before = newest_revision();
    auto st = store_->record(event);
    ASSERT_TRUE(st.ok()) << st.error().message;
    EXPECT_EQ(revision_of(id), before + 1);
  }
  // A refused step (order 0 is cancelled) and an audit entry change nothing.
  const int64_t before = newest_revision();
  EXPECT_FALSE(store_->record(OrderAssigned{OrderId{0}, RobotId{4}, Millis{28}}).ok());
  EXPECT_TRUE(store_->record(AuditEntry{Millis{28}, "ops", "note", "order 0", ""}).ok());
  EXPECT_EQ(newest_revision(), before);
  // A submission: each new order its own revision, above every other.
  ASSERT_TRUE(store_->submit(make_submission("k2", {make_order("N1"), make_order("N2")})).ok());
  const int64_t n1 = store_->find_order("N1").value().revision;
  EXPECT_EQ(n1, before + 1);
  EXPECT_EQ(store_->find_order("N2").value().revision, before + 2);
}

TEST_P(ChangeFeed, AFollowerSeesEveryOrderOnceAndThenEachChangeInCommitOrder) {
  for (const size_t limit : {size_t{1}, size_t{3}, size_t{100}}) {
    SCOPED_TRACE(limit);
    int64_t cursor = 0;
    const std::vector<StoredOrder> all = follow(cursor, limit);
    ASSERT_EQ(all.size(), kOrders);
    std::set<uint32_t> ids;
    for (const StoredOrder& o : all) {
      ids.insert(o.id.value);
      expect_same(o, store_->get(o.id).value());
    }
    EXPECT_EQ(ids.size(), kOrders);
    EXPECT_TRUE(follow(cursor, limit).empty());  // nothing changed since
  }
  int64_t cursor = newest_revision();
  // Two changes in one call and one in another, across a reopen: the feed
  // gives them in commit order, each order once with its last state.
  ASSERT_TRUE(store_
                  ->record({PriorityChanged{OrderId{6}, 1, Millis{30}},
                            PriorityChanged{OrderId{0}, 1, Millis{30}}})
                  .ok());
  ASSERT_TRUE(store_->record(PriorityChanged{OrderId{6}, 2, Millis{31}}).ok());
  store_->close();
  store_ = open_store();
  ASSERT_TRUE(store_);
  ASSERT_TRUE(store_->record(OrderCancelled{OrderId{5}, Millis{32}}).ok());
  const std::vector<StoredOrder> changed = follow(cursor, 2);
  ASSERT_EQ(changed.size(), 3u);
  EXPECT_EQ(changed[0].id, OrderId{0});
  EXPECT_EQ(changed[1].id, OrderId{6});
  EXPECT_EQ(changed[1].priority, 2);
  EXPECT_EQ(changed[2].id, OrderId{5});
  EXPECT_EQ(changed[2].state, OrderState::kCancelled);
}

TEST_P(ChangeFeed, AStateFilterGivesTheFeedsOrdersInThoseStates) {
  // Change some orders, so that revision order is not id order.
  ASSERT_TRUE(store_
                  ->record({PriorityChanged{OrderId{6}, 1, Millis{30}},
                            OrderCancelled{OrderId{0}, Millis{30}},
                            OrderAssigned{OrderId{5}, RobotId{2}, Millis{30}}})
                  .ok());
  int64_t start = 0;
  const std::vector<StoredOrder> everything = follow(start, 100);
  const OrderState all[] = {OrderState::kQueued, OrderState::kAssigned, OrderState::kPacked,
                            OrderState::kCancelled};
  for (unsigned mask = 1; mask < 16; ++mask) {
    std::vector<OrderState> states;
    for (unsigned b = 0; b < 4; ++b) {
      if (mask & (1u << b)) states.push_back(all[b]);
    }
    std::vector<uint32_t> expected;
    for (const StoredOrder& o : everything) {
      if (mask & (1u << static_cast<unsigned>(o.state))) expected.push_back(o.id.value);
    }
    for (const size_t limit : {size_t{1}, size_t{2}, size_t{100}}) {
      SCOPED_TRACE(fmt::format("states mask {} limit {}", mask, limit));
      int64_t cursor = 0;
      std::vector<uint32_t> seen;
      for (const StoredOrder& o : follow(cursor, limit, states)) seen.push_back(o.id.value);
      EXPECT_EQ(seen, expected);
    }
  }
}

// latest_revision is the newest change's; changed_through bounds the range,
// with and without a state filter.
TEST_P(ChangeFeed, TheLatestRevisionAndARangeEndingAtOne) {
  ASSERT_TRUE(store_
                  ->record({PriorityChanged{OrderId{6}, 1, Millis{30}},
                            OrderCancelled{OrderId{0}, Millis{30}}})
                  .ok());
  auto latest = store_->latest_revision();
  ASSERT_TRUE(latest.ok()) << latest.error().message;
  EXPECT_EQ(*latest, newest_revision());
  int64_t start = 0;
  const std::vector<StoredOrder> everything = follow(start, 100);
  ASSERT_EQ(everything.size(), kOrders);
  const int64_t middle = everything[kOrders / 2].revision;
  for (const std::vector<OrderState>& states :
       {std::vector<OrderState>{}, std::vector<OrderState>{OrderState::kQueued},
        std::vector<OrderState>{OrderState::kQueued, OrderState::kCancelled}}) {
    SCOPED_TRACE(states.size());
    OrderListQuery range;
    range.changed_after = everything[0].revision;
    range.changed_through = middle;
    range.states = states;
    range.limit = 100;
    auto rows = store_->list_orders(range);
    ASSERT_TRUE(rows.ok()) << rows.error().message;
    std::vector<uint32_t> expected, seen;
    for (const StoredOrder& o : everything) {
      const bool in_state =
          states.empty() || std::find(states.begin(), states.end(), o.state) != states.end();
      if (o.revision > everything[0].revision && o.revision <= middle && in_state)
        expected.push_back(o.id.value);
    }
    for (const StoredOrder& o : *rows) seen.push_back(o.id.value);
    EXPECT_EQ(seen, expected);
    EXPECT_FALSE(expected.empty() && states.empty()) << "the range holds orders";
  }
  OrderListQuery through_alone;
  through_alone.changed_through = 5;
  auto refused = store_->list_orders(through_alone);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, StoreErrc::kInvalidArgument);
  EXPECT_THAT(refused.error().message, HasSubstr("changed_through: expected a revision >= 0"));
}

TEST_P(ChangeFeed, ANegativeRevisionOrBothCursorsAreRefusedNamingTheField) {
  OrderListQuery negative;
  negative.changed_after = -1;
  auto rows = store_->list_orders(negative);
  ASSERT_FALSE(rows.ok());
  EXPECT_EQ(rows.error().code, StoreErrc::kInvalidArgument);
  EXPECT_THAT(rows.error().message, HasSubstr("changed_after: expected a revision >= 0, got -1"));
  OrderListQuery both;
  both.changed_after = 0;
  both.after = OrderId{1};
  rows = store_->list_orders(both);
  ASSERT_FALSE(rows.ok());
  EXPECT_EQ(rows.error().code, StoreErrc::kInvalidArgument);
  EXPECT_THAT(rows.error().message, HasSubstr("changed_after: expected either it or after"));
}

TEST_P(StateChanges, AClosedStoreRefusesEverything) {
  store_->close();
  store_->close();  // idempotent
  auto r = store_->submit(make_submission("k9", {make_order("Z")}));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, StoreErrc::kUnavailable);
  EXPECT_EQ(store_->get(OrderId{0}).error().code, StoreErrc::kUnavailable);
  EXPECT_EQ(store_->record(OrderCancelled{OrderId{0}, Millis{1}}).error().code,
            StoreErrc::kUnavailable);
  EXPECT_EQ(store_->list_orders({}).error().code, StoreErrc::kUnavailable);
}

const auto kBothStores = ::testing::Values(testing::Backend::kSqlite, testing::Backend::kPostgres);
INSTANTIATE_TEST_SUITE_P(Stores, OrderStoreTest, kBothStores, testing::backend_name);
INSTANTIATE_TEST_SUITE_P(Stores, StateChanges, kBothStores, testing::backend_name);
INSTANTIATE_TEST_SUITE_P(Stores, ListOrders, kBothStores, testing::backend_name);
INSTANTIATE_TEST_SUITE_P(Stores, ChangeFeed, kBothStores, testing::backend_name);

}  // namespace
}  // namespace fleetpick::store
