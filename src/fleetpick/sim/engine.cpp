#include "fleetpick/sim/engine.h"

#include <cassert>

namespace fleetpick::sim {
namespace {
constexpr size_t kArity = 4;
}  // namespace

EventId EventQueue::schedule(Millis at, uint8_t priority, uint32_t kind, uint32_t target) {
  assert(at >= now_ && "time never goes back");
  assert(at.count() <= kMaxTime && kind <= kMaxKind && target <= kMaxTarget);
  const uint64_t seq = next_seq_++;
  heap_.push_back(
      Entry{(static_cast<uint64_t>(at.count()) << 16) | (static_cast<uint64_t>(priority) << 8),
            (seq << 24) | (static_cast<uint64_t>(kind) << 20) | target});
  sift_up(heap_.size() - 1);
  return EventId{seq};
}

void EventQueue::cancel(EventId id) {
  if (id.seq >= next_seq_) return;
  const size_t word = id.seq >> 6;
  if (cancelled_.size() <= word) cancelled_.resize(word + 1 + cancelled_.size() / 2, 0);
  cancelled_[word] |= uint64_t{1} << (id.seq & 63);
  drop_cancelled_front();
}

void EventQueue::drop_cancelled_front() {
  while (!heap_.empty() && is_cancelled(heap_.front().order >> 24)) {
    heap_.front() = heap_.back();
    heap_.pop_back();
    if (!heap_.empty()) sift_down(0);
  }
}

void EventQueue::advance(Millis t) {
  assert((heap_.empty() || next_time() >= t) && "no event is skipped");
  if (t > now_) now_ = t;
}

std::optional<Event> EventQueue::pop() {
  while (!heap_.empty()) {
    const Entry top = heap_.front();
    heap_.front() = heap_.back();
    heap_.pop_back();
    if (!heap_.empty()) sift_down(0);
    const uint64_t seq = top.order >> 24;
    if (is_cancelled(seq)) continue;
    now_ = Millis{static_cast<int64_t>(top.when >> 16)};
    ++processed_;
    drop_cancelled_front();
    return Event{now_, static_cast<uint8_t>(top.when >> 8),
                 static_cast<uint32_t>(top.order >> 20) & kMaxKind,
                 static_cast<uint32_t>(top.order) & kMaxTarget, EventId{seq}};
  }
  return std::nullopt;
}

void EventQueue::sift_up(size_t i) {
  const Entry item = heap_[i];
  while (i > 0) {
    const size_t parent = (i - 1) / kArity;
    if (!before(item, heap_[parent])) break;
    heap_[i] = heap_[parent];
    i = parent;
  }
  heap_[i] = item;
}

void EventQueue::sift_down(size_t i) {
  const size_t n = heap_.size();
  const Entry item = heap_[i];
  while (true) {
    const size_t first = i * kArity + 1;
    if (first >= n) break;
    size_t best = first;
    const size_t last = std::min(first + kArity, n);
    for (size_t c = first + 1; c < last; ++c)
      if (before(heap_[c], heap_[best])) best = c;
    if (!before(heap_[best], item)) break;
    heap_[i] = heap_[best];
    i = best;
  }
  heap_[i] = item;
}

}  // namespace fleetpick::sim
