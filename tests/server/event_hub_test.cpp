// The event hub: order, filters, bounded queues that drop the oldest and
// say so, close and the subscriber limit; publish never waits on a reader.
#include "fleetpick/server/event_hub.h"

#include <gtest/gtest.h>

#include <thread>

namespace fleetpick::server {
namespace {

TEST(EventHub, DeliversInOrderToEverySubscriberItsKinds) {
  EventHub hub;
  auto all = hub.subscribe();
  auto skips = hub.subscribe(EventFilter::only({EventKind::kSkip}));
  ASSERT_TRUE(all.ok() && skips.ok());
  EXPECT_EQ(hub.publish(Millis{10}, EventKind::kSnapshot, "{\"n\":1}"), 1u);
  EXPECT_EQ(hub.publish(Millis{20}, EventKind::kSkip, "{\"n\":2}"), 2u);
  for (uint64_t seq : {1u, 2u}) {
    const auto next = all.value()->next(Millis{0});
    ASSERT_EQ(next.status, EventSubscription::Status::kEvent);
    EXPECT_EQ(next.delivery.event.seq, seq);
  }
  EXPECT_EQ(all.value()->next(Millis{0}).status, EventSubscription::Status::kTimeout);
  const auto skip = skips.value()->next(Millis{0});
  ASSERT_EQ(skip.status, EventSubscription::Status::kEvent);
  EXPECT_EQ(skip.delivery.event.kind, EventKind::kSkip);
  EXPECT_EQ(skip.delivery.event.data, "{\"n\":2}");
  EXPECT_EQ(skip.delivery.event.at, Millis{20});
  EXPECT_EQ(hub.published_total(), 2u);
}

TEST(EventHub, AFullQueueDropsTheOldestAndTellsTheSubscriber) {
  EventHub hub(EventHubLimits{4, 8});
  auto slow = hub.subscribe();
  auto fast = hub.subscribe();
  ASSERT_TRUE(slow.ok() && fast.ok());
  for (int i = 0; i < 10; ++i) {
    hub.publish(Millis{i}, EventKind::kRobotState, "{}");
    ASSERT_EQ(fast.value()->next(Millis{0}).status, EventSubscription::Status::kEvent);
  }
  EXPECT_EQ(slow.value()->dropped_total(), 6u);
  EXPECT_EQ(fast.value()->dropped_total(), 0u);
  auto next = slow.value()->next(Millis{0});
  EXPECT_EQ(next.delivery.event.seq, 7u);
  EXPECT_EQ(next.delivery.dropped_before, 6u);
  next = slow.value()->next(Millis{0});
  EXPECT_EQ(next.delivery.event.seq, 8u);
  EXPECT_EQ(next.delivery.dropped_before, 0u);
  EXPECT_EQ(hub.dropped_total(), 6u);
  slow.value().reset();  // leaving keeps the count
  EXPECT_EQ(hub.dropped_total(), 6u);
  EXPECT_EQ(hub.subscribers(), 1u);
}

TEST(EventHub, CloseWakesAWaitingReader) {
  EventHub hub;
  auto sub = hub.subscribe();
  ASSERT_TRUE(sub.ok());
  EventSubscription* raw = sub.value().get();
  std::thread closer([&] { hub.close_all(); });
  // Long timeout: only close() can end this wait in time.
  EXPECT_EQ(raw->next(Millis{60'000}).status, EventSubscription::Status::kClosed);
  closer.join();
  EXPECT_TRUE(raw->closed());
  hub.publish(Millis{0}, EventKind::kSkip, "{}");
  EXPECT_EQ(raw->next(Millis{0}).status, EventSubscription::Status::kClosed);
}

TEST(EventHub, WakesAWaitingReaderOnPublish) {
  EventHub hub;
  auto sub = hub.subscribe();
  ASSERT_TRUE(sub.ok());
  std::thread publisher([&] { hub.publish(Millis{5}, EventKind::kDispatch, "{}"); });
  const auto next = sub.value()->next(Millis{60'000});
  publisher.join();
  EXPECT_EQ(next.status, EventSubscription::Status::kEvent);
}

TEST(EventHub, SubscriberLimit) {
  EventHub hub(EventHubLimits{4, 2});
  auto a = hub.subscribe();
  auto b = hub.subscribe();
  auto c = hub.subscribe();
  EXPECT_TRUE(a.ok() && b.ok());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().message.find("maximum of 2"), std::string::npos);
  a.value().reset();
  EXPECT_TRUE(hub.subscribe().ok());
}

TEST(EventHub, KindNames) {
  for (int i = 0; i < kEventKindCount; ++i) {
    const auto kind = static_cast<EventKind>(i);
    EXPECT_EQ(*parse_event_kind(to_string(kind)), kind);
  }
  const auto bad = parse_event_kind("skips");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("pick_confirmed"), std::string::npos);
}

}  // namespace
}  // namespace fleetpick::server
