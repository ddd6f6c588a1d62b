// The discrete-event engine: a priority queue of events ordered by
// (time, priority, insertion sequence), so events at the same instant never
// depend on heap internals. Time is integer milliseconds. Cancelled events are
// marked and dropped when they reach the front.
//
// The queue stores only small PODs (an event kind and a target entity); the
// model owns the behaviour and dispatches on the kind. Single-threaded.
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
  uint8_t priority = 0;  // lower runs first at the same instant
  uint32_t kind = 0;
  uint32_t target = 0;
  EventId id;
};

class EventQueue {
 public:
  // REQUIRES: at >= now() (time never goes back).
  EventId schedule(Millis at, uint8_t priority, uint32_t kind, uint32_t target);
  // Marks the event; it is dropped when popped. Cancelling twice or cancelling
  // an event that already ran is harmless.
  void cancel(EventId id);
  // The next live event, advancing now(); nullopt when empty.
  std::optional<Event> pop();
  bool empty() const { return live_ == 0; }
  size_t size() const { return live_; }
  Millis now() const { return now_; }
  uint64_t events_processed() const { return processed_; }

 private:
  struct Entry {
    int64_t at;
    uint64_t order;  // priority << 56 | sequence
    uint32_t kind;
    uint32_t target;
  };
  static bool before(const Entry& a, const Entry& b) {
    return a.at < b.at || (a.at == b.at && a.order < b.order);
  }
  static bool test(const std::vector<uint64_t>& bits, uint64_t seq) {
    return seq < bits.size() * 64 && (bits[seq >> 6] >> (seq & 63) & 1);
  }
  static void assign(std::vector<uint64_t>& bits, uint64_t seq, bool value);
  void sift_up(size_t i);
  void sift_down(size_t i);

  std::vector<Entry> heap_;  // 4-ary min-heap
  std::vector<uint64_t> cancelled_;  // bitsets by sequence number
  std::vector<uint64_t> pending_;    // scheduled and not yet popped
  uint64_t next_seq_ = 0;
  size_t live_ = 0;  // pending and not cancelled
  Millis now_{0};
  uint64_t processed_ = 0;
};

}  // namespace fleetpick::sim
