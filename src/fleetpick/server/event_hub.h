// The live event stream: the runtime publishes events (skips with their
// scores, assignments, confirmed picks, robot state changes, periodic
// snapshots); every subscriber (an SSE client of GET /v1/events) gets them in
// publish order.
//
// A slow subscriber never blocks the site: publish() only appends to each
// subscriber's bounded queue and, when that queue is full, drops the
// subscriber's oldest event. The subscriber learns how many it lost
// (Delivery::dropped_before) with the next event it gets, so a dashboard
// knows to wait for the next snapshot rather than trust its state.
//
// Resume: the hub keeps the most recent events (a count and a byte limit,
// EventHubLimits) in one ring shared by all subscribers; events are stored
// once (shared, immutable) and queues hold pointers to them. A subscriber
// that reconnects with the seq of the last event it saw (SSE Last-Event-ID)
// starts with every retained later event its filter takes, replayed
// atomically with joining: no event is lost or repeated between the replay
// and live delivery. What cannot be replayed is said by a Loss notice before
// anything else: kExpired when events after its seq have left the window,
// kUnknownId when its seq is ahead of this hub's (another server run, or a
// made-up id), and kRestarted when its seq is below this hub's first
// (EventHubLimits::seq_base: `fleetpick serve` starts each run's seqs above
// every earlier run's, run_seq_base, so an id from before a restart is
// recognised as one rather than taken for an id of this run).
//
// Thread safety: every member of both classes may be called concurrently.
// Lifetime: the hub must outlive its subscriptions (the HTTP server ends its
// streams in stop(), before the runtime that owns the hub goes away).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"

namespace fleetpick::server {

// Append new kinds at the end (their bit is their position).
enum class EventKind : uint8_t {
  kSnapshot,       // periodic: KPIs, robots and pickers
  kAssignment,     // an order set assigned to a robot at induction
  kDispatch,       // a picker sent to a robot
  kSkip,           // a robot skipped a stop: reason and candidate scores
  kPickConfirmed,  // a line picked
  kShortReported,  // a line marked short
  kRobotState,     // a robot changed state
  kOrderState,     // an order changed state
  kFleet,          // periodic, with the snapshot: the same in columns, compact
};
inline constexpr int kEventKindCount = 9;
std::string_view to_string(EventKind kind);
// The names of to_string; errors list them.
Result<EventKind> parse_event_kind(std::string_view text);

struct Event {
  uint64_t seq = 0;  // set by the hub: 1, 2, ... in publish order
  Millis at{0};      // site clock
  EventKind kind = EventKind::kSnapshot;
  std::string data;  // one JSON object, serialised once for all subscribers
};

// Which kinds a subscriber wants; the default takes all.
struct EventFilter {
  uint32_t kinds = (1u << kEventKindCount) - 1;
  bool accepts(EventKind kind) const { return (kinds >> static_cast<int>(kind)) & 1u; }
  static EventFilter only(std::initializer_list<EventKind> kinds);
};

struct Delivery {
  Event event;
  uint64_t dropped_before = 0;  // events this subscriber lost just before this one (slow)
};

// Why a subscriber lost events; the names (to_string) are the `reason` of
// the SSE `dropped` event.
enum class DropReason : uint8_t {
  kSlow,       // "slow": its queue was full (Delivery::dropped_before)
  kExpired,    // "expired": resumed after events that have left the replay window
  kUnknownId,  // "unknown_id": resumed from a seq this hub has not published
  kRestarted,  // "restarted": resumed from a seq below this hub's first (an earlier run)
};
std::string_view to_string(DropReason reason);

// What a resumed subscription could not replay; delivered before anything
// else (EventSubscription::Status::kLoss).
struct Loss {
  DropReason reason = DropReason::kExpired;
  // kExpired: events of every kind lost (the hub no longer knows the kinds
  // of those it evicted, so this may count some the filter would not have
  // taken); kUnknownId: 0, there is nothing this hub can count; kRestarted:
  // the events of this run no longer retained (of every kind, as for
  // kExpired), the earlier run's after the seq being beyond counting.
  uint64_t count = 0;
  // The seq this notice accounts up to: the next event's seq is above it,
  // and resuming from it does not repeat the notice.
  uint64_t through = 0;
};

class EventHub;

// One subscriber's queue. Destroying it leaves the hub.
class EventSubscription {
 public:
  ~EventSubscription();
  EventSubscription(const EventSubscription&) = delete;
  EventSubscription& operator=(const EventSubscription&) = delete;

  // kLoss: `loss` is set and there is no event; it comes once, first.
  enum class Status { kEvent, kTimeout, kClosed, kLoss };
  struct Next {
    Status status = Status::kTimeout;
    Delivery delivery;  // when status == kEvent
    Loss loss;          // when status == kLoss
  };
  // The next event, waiting up to `timeout` for one. kClosed at once after
  // close() (from either side): what is still queued is discarded, since
  // its reader is leaving.
  Next next(Millis timeout);

  // Wakes a waiting next() with kClosed; later next() calls return kClosed.
  void close();
  bool closed() const;
  // Events this subscriber lost because its queue was full.
  uint64_t dropped_total() const;

 private:
  friend class EventHub;
  using Shared = std::shared_ptr<const Event>;
  EventSubscription(EventHub* hub, EventFilter filter, size_t capacity, std::optional<Loss> loss);
  // Under the hub's lock: queue the event if the filter takes it, dropping
  // the oldest when full.
  void push(const Shared& event);

  EventHub* hub_;
  const EventFilter filter_;
  const size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::optional<Loss> loss_;  // not yet delivered
  std::deque<Shared> queue_;
  uint64_t dropped_pending_ = 0;  // dropped since the last delivery
  uint64_t dropped_total_ = 0;
  bool closed_ = false;
};

// New members go at the end: callers initialise these positionally.
struct EventHubLimits {
  size_t queue_capacity = 1024;  // events per subscriber
  size_t max_subscribers = 64;
  // The replay window: the most recent events, at most this many and at
  // most this many bytes of their data (an event alone larger than
  // replay_bytes is not retained). 0 turns replay off.
  size_t replay_events = 4096;
  size_t replay_bytes = size_t{8} << 20;
  // The seq before the first: events are seq_base + 1, + 2, ...
  uint64_t seq_base = 0;
};

// A seq_base for a server run that starts at `start`: above every seq an
// earlier run published (ms since 1970 × 1024, so a run would have to
// publish 1024 events per ms it was up to reach the next run's), below 2^53
// until the year 2248, so a JavaScript client reads ids exactly. REQUIRES:
// the wall clock does not go back between runs.
uint64_t run_seq_base(std::chrono::system_clock::time_point start);

class EventHub {
 public:
  explicit EventHub(EventHubLimits limits = {});
  ~EventHub();  // REQUIRES: no subscription is alive
  EventHub(const EventHub&) = delete;
  EventHub& operator=(const EventHub&) = delete;

  // A new subscription, or an error naming the limit when max_subscribers
  // are already subscribed. With resume_after (the seq of the last event
  // the subscriber saw), its queue starts, atomically with joining, with
  // the retained events after it that the filter takes (beyond the queue's
  // capacity the oldest of them are dropped as for a slow reader), after a
  // Loss notice when some are no longer retained (kExpired), the seq is
  // ahead of the last published (kUnknownId), or below this hub's first
  // (kRestarted: every retained event is replayed). resume_after equal to the
  // last published seq is a clean resume with nothing to replay.
  Result<std::unique_ptr<EventSubscription>> subscribe(
      EventFilter filter = {}, std::optional<uint64_t> resume_after = std::nullopt);

  // Assigns the next seq, keeps the event in the replay window and hands it
  // to every subscriber that wants its kind. Never waits on a subscriber.
  // Returns the seq.
  uint64_t publish(Millis at, EventKind kind, std::string data);

  // Closes every subscription (shutdown).
  void close_all();

  size_t subscribers() const;
  uint64_t published_total() const;  // by this hub (its last seq less seq_base)
  // Summed over subscribers, including those that have left.
  uint64_t dropped_total() const;
  // The replay window now: the seq of its oldest event (published_total()
  // + 1 when empty), its events and their data's bytes, and its oldest
  // event's `at` (nullopt when empty): a client away since before then
  // cannot resume without a loss.
  struct Window {
    uint64_t first = 1;
    size_t events = 0;
    size_t bytes = 0;
    std::optional<Millis> first_at;
  };
  Window window() const;

 private:
  friend class EventSubscription;
  void leave(EventSubscription* subscription);

  const EventHubLimits limits_;
  mutable std::mutex mu_;
  std::vector<EventSubscription*> subscribers_;
  // Seqs ring_.front()->seq .. seq_, contiguous: events leave from the front.
  std::deque<EventSubscription::Shared> ring_;
  size_t ring_bytes_ = 0;
  uint64_t seq_ = 0;
  uint64_t dropped_by_departed_ = 0;
};

}  // namespace fleetpick::server
