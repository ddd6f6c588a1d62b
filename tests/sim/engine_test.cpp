#include "fleetpick/sim/engine.h"

#include <gtest/gtest.h>

#include "fleetpick/core/rng.h"

namespace fleetpick::sim {
namespace {

TEST(EventQueue, OrdersByTimeThenPriorityThenInsertion) {
  EventQueue q;
  q.schedule(Millis{10}, 5, 1, 0);
  q.schedule(Millis{5}, 9, 2, 0);
  q.schedule(Millis{10}, 1, 3, 0);
  q.schedule(Millis{10}, 5, 4, 0);  // same time and priority as kind 1: after it
  std::vector<uint32_t> kinds;
  while (auto e = q.pop()) kinds.push_back(e->kind);
  EXPECT_EQ(kinds, (std::vector<uint32_t>{2, 3, 1, 4}));
  EXPECT_EQ(q.now(), Millis{10});
}

TEST(EventQueue, CancelledEventsAreDropped) {
  EventQueue q;
  const EventId a = q.schedule(Millis{1}, 0, 1, 0);
  q.schedule(Millis{2}, 0, 2, 0);
  const EventId c = q.schedule(Millis{3}, 0, 3, 0);
  q.cancel(c);
  EXPECT_EQ(q.queued(), 3u);  // dropped lazily, when it reaches the front
  q.cancel(a);
  q.cancel(a);  // twice is harmless
  // The front is never a cancelled event: next_time() is the next pop's.
  EXPECT_EQ(q.queued(), 2u);
  EXPECT_EQ(q.next_time(), Millis{2});
  auto first = q.pop();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->kind, 2u);
  EXPECT_EQ(q.next_time(), std::nullopt);
  EXPECT_FALSE(q.pop());
  EXPECT_EQ(q.queued(), 0u);
  q.cancel(first->id);  // already ran: harmless
  EXPECT_EQ(q.events_processed(), 1u);
}

TEST(EventQueue, AdvanceMovesNowWithoutAnEvent) {
  EventQueue q;
  q.schedule(Millis{50}, 0, 1, 0);
  q.advance(Millis{20});
  EXPECT_EQ(q.now(), Millis{20});
  EXPECT_EQ(q.events_processed(), 0u);
  q.schedule(Millis{20}, 0, 2, 0);  // at the new now: allowed
  EXPECT_EQ(q.pop()->kind, 2u);
  EXPECT_EQ(q.pop()->at, Millis{50});
}

TEST(EventQueue, PacksKindAndTargetWithoutLoss) {
  EventQueue q;
  q.schedule(Millis{EventQueue::kMaxTime}, 255, EventQueue::kMaxKind, EventQueue::kMaxTarget);
  q.schedule(Millis{7}, 3, 9, 123456);
  auto a = q.pop();
  ASSERT_TRUE(a);
  EXPECT_EQ(a->at, Millis{7});
  EXPECT_EQ(a->priority, 3);
  EXPECT_EQ(a->kind, 9u);
  EXPECT_EQ(a->target, 123456u);
  auto b = q.pop();
  ASSERT_TRUE(b);
  EXPECT_EQ(b->at, Millis{EventQueue::kMaxTime});
  EXPECT_EQ(b->priority, 255);
  EXPECT_EQ(b->kind, EventQueue::kMaxKind);
  EXPECT_EQ(b->target, EventQueue::kMaxTarget);
}

TEST(EventQueue, TimeNeverGoesBackUnderRandomLoad) {
  EventQueue q;
  Rng rng(3);
  for (int i = 0; i < 1000; ++i)
    q.schedule(Millis{rng.uniform_int(0, 1000)}, static_cast<uint8_t>(rng.uniform_int(0, 3)), 0, 0);
  Millis last{0};
  int64_t popped = 0;
  while (auto e = q.pop()) {
    ASSERT_GE(e->at, last);
    last = e->at;
    if (++popped < 5000) q.schedule(e->at + Millis{rng.uniform_int(0, 50)}, 0, 0, 0);
  }
  EXPECT_EQ(popped, 1000 + 4999);
}

}  // namespace
}  // namespace fleetpick::sim
