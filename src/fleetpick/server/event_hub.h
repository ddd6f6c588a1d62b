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
// Thread safety: every member of both classes may be called concurrently.
// Lifetime: the hub must outlive its subscriptions (the HTTP server ends its
// streams in stop(), before the runtime that owns the hub goes away).
#pragma once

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
  uint64_t dropped_before = 0;  // events this subscriber lost just before this one
};

class EventHub;

// One subscriber's queue. Destroying it leaves the hub.
class EventSubscription {
 public:
  ~EventSubscription();
  EventSubscription(const EventSubscription&) = delete;
  EventSubscription& operator=(const EventSubscription&) = delete;

  enum class Status { kEvent, kTimeout, kClosed };
  struct Next {
    Status status = Status::kTimeout;
    Delivery delivery;  // when status == kEvent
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
  EventSubscription(EventHub* hub, EventFilter filter, size_t capacity);
  // Under the hub's lock: queue the event if the filter takes it, dropping
  // the oldest when full.
  void push(const Event& event);

  EventHub* hub_;
  const EventFilter filter_;
  const size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Event> queue_;
  uint64_t dropped_pending_ = 0;  // dropped since the last delivery
  uint64_t dropped_total_ = 0;
  bool closed_ = false;
};

struct EventHubLimits {
  size_t queue_capacity = 1024;  // events per subscriber
  size_t max_subscribers = 64;
};

class EventHub {
 public:
  explicit EventHub(EventHubLimits limits = {});
  ~EventHub();  // REQUIRES: no subscription is alive
  EventHub(const EventHub&) = delete;
  EventHub& operator=(const EventHub&) = delete;

  // A new subscription, or an error naming the limit when max_subscribers
  // are already subscribed.
  Result<std::unique_ptr<EventSubscription>> subscribe(EventFilter filter = {});

  // Assigns the next seq and hands the event to every subscriber that wants
  // its kind. Never waits on a subscriber. Returns the seq.
  uint64_t publish(Millis at, EventKind kind, std::string data);

  // Closes every subscription (shutdown).
  void close_all();

  size_t subscribers() const;
  uint64_t published_total() const;
  // Summed over subscribers, including those that have left.
  uint64_t dropped_total() const;

 private:
  friend class EventSubscription;
  void leave(EventSubscription* subscription);

  const EventHubLimits limits_;
  mutable std::mutex mu_;
  std::vector<EventSubscription*> subscribers_;
  uint64_t seq_ = 0;
  uint64_t dropped_by_departed_ = 0;
};

}  // namespace fleetpick::server
