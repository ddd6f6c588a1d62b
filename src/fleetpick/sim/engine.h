// The discrete-event engine: a priority queue of events ordered by
// (time, priority, insertion sequence), so events at the same instant never
// depend on heap internals. Time is integer milliseconds. Cancelled events are
// marked and dropped when they reach the front.
//
// The queue stores only small PODs (an event kind and a target entity); the
// model owns the behaviour and dispatches on the kind. An entry is 16 bytes:
// time (48 bits) | priority (8) in one word, sequence (40) | kind (4) |
// target (20) in the other, compared as a pair. Single-threaded.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "fleetpick/core/time.h"

namespace fleetpick::sim {

struct EventId {
  uint64_t seq = 0;
  friend bool operator==(const EventId&, const EventId&) = default;
};

struct Event {
  Millis at{0};
  uint8_t priority = 0;
  uint32_t kind = 0;
  uint32_t target = 0;
  EventId id;
};

class EventQueue {
 public:
  static constexpr uint32_t kMaxKind = 15;
  static constexpr uint32_t kMaxTarget = (1u << 20) - 1;
  static constexpr int64_t kMaxTime = (int64_t{1} << 47) - 1;  // ~4400 years in ms

  // REQUIRES: now() <= at <= kMaxTime, kind <= kMaxKind, target <= kMaxTarget.
  // Lower priority runs first at the same instant.
  EventId schedule(Millis at, uint8_t priority, uint32_t kind, uint32_t target);
  // Marks the event; it is dropped when it reaches the front. Cancelling twice,
  // or an event that already ran, is harmless.
  void cancel(EventId id);
  // The next event that is not cancelled, advancing now(); nullopt when none.
  std::optional<Event> pop();
  // The time of the event pop() would return next; nullopt when none.
  std::optional<Millis> next_time() const {
    if (heap_.empty()) return std::nullopt;
    return Millis{static_cast<int64_t>(heap_.front().when >> 16)};
  }
  // Moves now() on to `t` with no event popped (a stepped world standing at
  // t between its events). REQUIRES: no event queued before t.
  void advance(Millis t);
  // Entries still queued, cancelled ones included until they are dropped.
  size_t queued() const { return heap_.size(); }
  Millis now() const { return now_; }
  uint64_t events_processed() const { return processed_; }

 private:
  struct Entry {
    uint64_t when;   // time << 16 | priority << 8
    uint64_t order;  // sequence << 24 | kind << 20 | target
  };
  static bool before(const Entry& a, const Entry& b) {
    return a.when < b.when || (a.when == b.when && a.order < b.order);
  }
  bool is_cancelled(uint64_t seq) const {
    return seq < cancelled_.size() * 64 && (cancelled_[seq >> 6] >> (seq & 63) & 1);
  }
  // Keeps next_time() exact: a cancelled entry never stays at the front.
  void drop_cancelled_front();
  void sift_up(size_t i);
  void sift_down(size_t i);

  std::vector<Entry> heap_;          // 4-ary min-heap
  std::vector<uint64_t> cancelled_;  // bitset by sequence number
  uint64_t next_seq_ = 0;
  Millis now_{0};
  uint64_t processed_ = 0;
};

}  // namespace fleetpick::sim
