// The event hub: order, filters, bounded queues that drop the oldest and
// say so, close and the subscriber limit; publish never waits on a reader;
// the replay window and resuming from it (expired, unknown ids, filters,
// capacity), with no event lost or repeated while a publisher runs.
#include "fleetpick/server/event_hub.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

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

// ------------------------------------------------------------- resume --

using Status = EventSubscription::Status;

// What a subscription has queued now: seqs, with a Loss notice as -1 and
// its fields in `loss`, and slow drops in `dropped`.
struct Drained {
  std::vector<int64_t> seqs;
  std::vector<Loss> losses;
  uint64_t dropped = 0;
};
Drained drain(EventSubscription& sub) {
  Drained out;
  while (true) {
    const auto next = sub.next(Millis{0});
    if (next.status == Status::kLoss) {
      out.seqs.push_back(-1);
      out.losses.push_back(next.loss);
    } else if (next.status == Status::kEvent) {
      out.seqs.push_back(static_cast<int64_t>(next.delivery.event.seq));
      out.dropped += next.delivery.dropped_before;
    } else {
      return out;
    }
  }
}

void publish_n(EventHub& hub, int n, EventKind kind = EventKind::kRobotState,
               const std::string& data = "{}") {
  for (int i = 0; i < n; ++i) hub.publish(Millis{i}, kind, data);
}

TEST(EventHubReplay, TheWindowKeepsTheNewestWithinBothLimits) {
  EventHub hub(EventHubLimits{16, 4, 5, 100});
  EXPECT_EQ(hub.window().first, 1u);
  EXPECT_EQ(hub.window().events, 0u);
  EXPECT_EQ(hub.window().first_at, std::nullopt);
  publish_n(hub, 10, EventKind::kSkip, std::string(10, 'x'));
  // The count limit: 6..10, published at 5..9 ms.
  EXPECT_EQ(hub.window().first, 6u);
  EXPECT_EQ(hub.window().events, 5u);
  EXPECT_EQ(hub.window().bytes, 50u);
  EXPECT_EQ(hub.window().first_at, Millis{5});
  // The byte limit: 50 + 60 > 100, so 6 goes; 7..11 is 40 + 60 bytes.
  hub.publish(Millis{11}, EventKind::kSkip, std::string(60, 'y'));
  EXPECT_EQ(hub.window().first, 7u);
  EXPECT_EQ(hub.window().events, 5u);
  EXPECT_EQ(hub.window().bytes, 100u);
  hub.publish(Millis{12}, EventKind::kSkip, std::string(50, 'z'));
  EXPECT_EQ(hub.window().first, 12u);  // 11 (60) + 12 (50) > 100: 12 alone
  EXPECT_EQ(hub.window().events, 1u);
  EXPECT_EQ(hub.window().first_at, Millis{12});
  // An event larger than the byte limit is not kept, nor is anything before it.
  hub.publish(Millis{13}, EventKind::kSkip, std::string(101, 'w'));
  EXPECT_EQ(hub.window().events, 0u);
  EXPECT_EQ(hub.window().bytes, 0u);
  EXPECT_EQ(hub.window().first, 14u);
  EXPECT_EQ(hub.published_total(), 13u);
}

TEST(EventHubReplay, ResumesWithExactlyTheEventsAfterItsIdThenLive) {
  EventHub hub;
  publish_n(hub, 5);
  auto sub = hub.subscribe({}, 2);
  ASSERT_TRUE(sub.ok());
  EXPECT_EQ(drain(*sub.value()).seqs, (std::vector<int64_t>{3, 4, 5}));
  publish_n(hub, 1);
  EXPECT_EQ(drain(*sub.value()).seqs, (std::vector<int64_t>{6}));
  // From the latest id: nothing to replay, nothing lost.
  auto latest = hub.subscribe({}, 6);
  ASSERT_TRUE(latest.ok());
  EXPECT_TRUE(drain(*latest.value()).seqs.empty());
  // From 0 (every event of this run) while all are retained.
  auto all = hub.subscribe({}, 0);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(drain(*all.value()).seqs, (std::vector<int64_t>{1, 2, 3, 4, 5, 6}));
  // Without resume_after: live only, as before.
  auto live = hub.subscribe();
  ASSERT_TRUE(live.ok());
  EXPECT_TRUE(drain(*live.value()).seqs.empty());
}

TEST(EventHubReplay, OlderThanTheWindowSaysHowManyExpiredThenReplays) {
  EventHub hub(EventHubLimits{16, 4, 3, 1000});
  publish_n(hub, 10);  // 8, 9, 10 retained
  auto sub = hub.subscribe({}, 2);
  ASSERT_TRUE(sub.ok());
  const Drained got = drain(*sub.value());
  EXPECT_EQ(got.seqs, (std::vector<int64_t>{-1, 8, 9, 10}));
  ASSERT_EQ(got.losses.size(), 1u);
  EXPECT_EQ(got.losses[0].reason, DropReason::kExpired);
  EXPECT_EQ(got.losses[0].count, 5u);  // 3..7
  EXPECT_EQ(got.losses[0].through, 7u);
  EXPECT_EQ(got.dropped, 0u);
  EXPECT_EQ(to_string(got.losses[0].reason), "expired");

  // From just before the window: nothing lost.
  auto edge = hub.subscribe({}, 7);
  ASSERT_TRUE(edge.ok());
  EXPECT_EQ(drain(*edge.value()).seqs, (std::vector<int64_t>{8, 9, 10}));

  // With replay off, every id behind the latest has expired.
  EventHub off(EventHubLimits{16, 4, 0, 0});
  publish_n(off, 4);
  auto late = off.subscribe({}, 1);
  ASSERT_TRUE(late.ok());
  const Drained none = drain(*late.value());
  EXPECT_EQ(none.seqs, (std::vector<int64_t>{-1}));
  EXPECT_EQ(none.losses[0].count, 3u);
  EXPECT_EQ(none.losses[0].through, 4u);
}

TEST(EventHubReplay, AnIdAheadOfTheHubIsUnknownThenLive) {
  EventHub hub;
  publish_n(hub, 3);
  auto sub = hub.subscribe({}, 7);  // from a previous run of the server
  ASSERT_TRUE(sub.ok());
  // The notice comes at once, without waiting for an event.
  const auto first = sub.value()->next(Millis{0});
  ASSERT_EQ(first.status, Status::kLoss);
  EXPECT_EQ(first.loss.reason, DropReason::kUnknownId);
  EXPECT_EQ(first.loss.count, 0u);
  EXPECT_EQ(first.loss.through, 3u);
  EXPECT_EQ(to_string(first.loss.reason), "unknown_id");
  EXPECT_EQ(sub.value()->next(Millis{0}).status, Status::kTimeout);
  publish_n(hub, 2);
  EXPECT_EQ(drain(*sub.value()).seqs, (std::vector<int64_t>{4, 5}));

  EventHub fresh;
  auto early = fresh.subscribe({}, 1);
  ASSERT_TRUE(early.ok());
  const Drained got = drain(*early.value());
  ASSERT_EQ(got.losses.size(), 1u);
  EXPECT_EQ(got.losses[0].reason, DropReason::kUnknownId);
  EXPECT_EQ(got.losses[0].through, 0u);
  auto max = fresh.subscribe({}, UINT64_MAX);
  ASSERT_TRUE(max.ok());
  EXPECT_EQ(drain(*max.value()).losses.at(0).reason, DropReason::kUnknownId);
}

// Two runs of a server, the second with its seqs above the first's
// (run_seq_base): an id the first gave is recognised as from before the
// restart, whatever the second has published, and the second's retained
// events are replayed after the notice, which counts those it no longer has.
TEST(EventHubReplay, AnIdFromAnEarlierRunIsARestartThenEveryRetainedEvent) {
  using std::chrono::milliseconds;
  const std::chrono::system_clock::time_point started{milliseconds{1'766'553'662'345}};
  const uint64_t first_base = run_seq_base(started);
  const uint64_t second_base = run_seq_base(started + milliseconds{1});
  ASSERT_GT(second_base, first_base + 1000) << "a run that published 1000 events in 1 ms";
  EXPECT_LT(run_seq_base(started + std::chrono::hours{24 * 365 * 200}), uint64_t{1} << 53);

  EventHub before(EventHubLimits{16, 4, 8, 1 << 20, first_base});
  publish_n(before, 5);
  uint64_t last_seen = 0;
  {
    auto sub = before.subscribe({}, first_base);
    ASSERT_TRUE(sub.ok());
    const Drained got = drain(*sub.value());
    ASSERT_EQ(got.seqs.size(), 5u);
    EXPECT_EQ(got.seqs.front(), static_cast<int64_t>(first_base + 1));
    last_seen = static_cast<uint64_t>(got.seqs.back());
  }
  EXPECT_EQ(before.published_total(), 5u);

  // The restarted server has published more than the old one ever did.
  EventHub after(EventHubLimits{16, 4, 8, 1 << 20, second_base});
  publish_n(after, 12);  // the last 8 retained: base + 5 .. base + 12
  auto resumed = after.subscribe({}, last_seen);
  ASSERT_TRUE(resumed.ok());
  const Drained got = drain(*resumed.value());
  ASSERT_EQ(got.losses.size(), 1u);
  EXPECT_EQ(got.losses[0].reason, DropReason::kRestarted);
  EXPECT_EQ(to_string(got.losses[0].reason), "restarted");
  EXPECT_EQ(got.losses[0].count, 4u);  // base + 1 .. base + 4 left the window
  EXPECT_EQ(got.losses[0].through, second_base + 4);
  ASSERT_EQ(got.seqs.size(), 9u);
  EXPECT_EQ(got.seqs[1], static_cast<int64_t>(second_base + 5));
  EXPECT_EQ(got.seqs.back(), static_cast<int64_t>(second_base + 12));
  // Resuming from the notice's id is clean: nothing told twice.
  auto again = after.subscribe({}, got.losses[0].through);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(drain(*again.value()).losses.empty());
  // Nothing published yet: the notice counts nothing and is the base.
  EventHub quiet(EventHubLimits{16, 4, 8, 1 << 20, second_base});
  auto early = quiet.subscribe({}, last_seen);
  ASSERT_TRUE(early.ok());
  const Drained none = drain(*early.value());
  ASSERT_EQ(none.losses.size(), 1u);
  EXPECT_EQ(none.losses[0].count, 0u);
  EXPECT_EQ(none.losses[0].through, second_base);
}

TEST(EventHubReplay, TheFilterAppliesToTheReplay) {
  EventHub hub;
  for (int i = 1; i <= 6; ++i) {
    hub.publish(Millis{i}, i % 2 == 1 ? EventKind::kSkip : EventKind::kRobotState, "{}");
  }
  auto skips = hub.subscribe(EventFilter::only({EventKind::kSkip}), 1);
  ASSERT_TRUE(skips.ok());
  EXPECT_EQ(drain(*skips.value()).seqs, (std::vector<int64_t>{3, 5}));
  hub.publish(Millis{7}, EventKind::kRobotState, "{}");
  hub.publish(Millis{8}, EventKind::kSkip, "{}");
  EXPECT_EQ(drain(*skips.value()).seqs, (std::vector<int64_t>{8}));
}

TEST(EventHubReplay, AReplayLargerThanTheQueueDropsTheOldestAndCountsThem) {
  EventHub hub(EventHubLimits{4, 4, 100, 1 << 20});
  publish_n(hub, 10);
  auto sub = hub.subscribe({}, 0);
  ASSERT_TRUE(sub.ok());
  EXPECT_EQ(sub.value()->dropped_total(), 6u);
  const auto next = sub.value()->next(Millis{0});
  ASSERT_EQ(next.status, Status::kEvent);
  EXPECT_EQ(next.delivery.event.seq, 7u);
  EXPECT_EQ(next.delivery.dropped_before, 6u);
  EXPECT_EQ(drain(*sub.value()).seqs, (std::vector<int64_t>{8, 9, 10}));

  // Expired and too many for the queue: both said, the expired first.
  EventHub small(EventHubLimits{2, 4, 5, 1 << 20});
  publish_n(small, 10);  // 6..10 retained
  auto behind = small.subscribe({}, 1);
  ASSERT_TRUE(behind.ok());
  const Drained got = drain(*behind.value());
  EXPECT_EQ(got.seqs, (std::vector<int64_t>{-1, 9, 10}));
  EXPECT_EQ(got.losses.at(0).count, 4u);  // 2..5
  EXPECT_EQ(got.dropped, 3u);             // 6..8
}

// The point of resuming: between the replay and live delivery nothing is
// lost or repeated. A publisher runs flat out while subscriptions resume
// from just behind the latest seq; each must see every seq after its id,
// once, in order. Expiry or overflow (the machine may stall this thread)
// is allowed but must be accounted for exactly by the notices, so the
// check is: each seq is the previous + 1 + what was said to be lost.
// Publishes flat out until destroyed (also when an assertion leaves the
// test early).
class Publisher {
 public:
  explicit Publisher(EventHub& hub)
      : thread_([this, &hub] {
          while (!stop_.load()) hub.publish(Millis{0}, EventKind::kFleet, "{\"x\":1}");
        }) {}
  ~Publisher() {
    stop_ = true;
    thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(EventHubReplay, ResumingWhilePublishingLosesAndRepeatsNothing) {
  EventHub hub(EventHubLimits{1 << 14, 4, 4096, 8 << 20});
  auto publisher = std::make_unique<Publisher>(hub);
  int resumed = 0, replayed_and_live = 0;
  for (int i = 0; i < 300; ++i) {
    const uint64_t latest = hub.published_total();
    const uint64_t after = latest - std::min<uint64_t>(latest, static_cast<uint64_t>(i % 64));
    auto sub = hub.subscribe({}, after);
    ASSERT_TRUE(sub.ok());
    // Seqs up to `latest` were published before the join (a replay), those
    // from `joined` on after it (live); read a few beyond.
    const uint64_t joined = hub.published_total() + 1;
    const uint64_t until = joined + 16;
    uint64_t last = after;
    bool saw_live = false;
    while (last < until) {
      const auto next = sub.value()->next(Millis{10'000});
      ASSERT_NE(next.status, Status::kTimeout) << "stuck after " << last;
      ASSERT_NE(next.status, Status::kClosed);
      if (next.status == Status::kLoss) {
        ASSERT_EQ(next.loss.reason, DropReason::kExpired) << "from " << after;
        ASSERT_EQ(next.loss.count, next.loss.through - last) << "from " << after;
        last = next.loss.through;
        continue;
      }
      const uint64_t seq = next.delivery.event.seq;
      ASSERT_EQ(seq, last + 1 + next.delivery.dropped_before)
          << "resumed after " << after << ", the one before was " << last;
      saw_live = saw_live || seq >= joined;
      last = seq;
    }
    ++resumed;
    if (saw_live && after < latest) ++replayed_and_live;
  }
  publisher.reset();
  EXPECT_EQ(resumed, 300);
  // Not vacuous: subscriptions did get a replay followed by live events.
  EXPECT_GT(replayed_and_live, 0);
}

}  // namespace
}  // namespace fleetpick::server
