#include "fleetpick/sim/engine.h"

#include <cassert>

namespace fleetpick::sim {
namespace {
constexpr size_t kArity = 4;
constexpr uint64_t kSeqMask = (uint64_t{1} << 56) - 1;
}  // namespace

void EventQueue::assign(std::vector<uint64_t>& bits, uint64_t seq, bool value) {
  const size_t word = seq >> 6;
  if (bits.size() <= word) bits.resize(word + 1 + bits.size() / 2, 0);
  const uint64_t mask = uint64_t{1} << (seq & 63);
  bits[word] = value ? (bits[word] | mask) : (bits[word] & ~mask);
}

EventId EventQueue::schedule(Millis at, uint8_t priority, uint32_t kind, uint32_t target) {
  assert(at >= now_ && "time never goes back");
  const uint64_t seq = next_seq_++;
  heap_.push_back(Entry{at.count(), (static_cast<uint64_t>(priority) << 56) | seq, kind, target});
  sift_up(heap_.size() - 1);
  assign(pending_, seq, true);
  ++live_;
  return EventId{seq};
}

void EventQueue::cancel(EventId id) {
  if (!test(pending_, id.seq) || test(cancelled_, id.seq)) return;
  assign(cancelled_, id.seq, true);
  --live_;
}

std::optional<Event> EventQueue::pop() {
  while (!heap_.empty()) {
    const Entry top = heap_.front();
    heap_.front() = heap_.back();
    heap_.pop_back();
    if (!heap_.empty()) sift_down(0);
    const uint64_t seq = top.order & kSeqMask;
    assign(pending_, seq, false);
    if (test(cancelled_, seq)) continue;
    --live_;
    now_ = Millis{top.at};
    ++processed_;
    return Event{now_, static_cast<uint8_t>(top.order >> 56), top.kind, top.target, EventId{seq}};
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
