#include "fleetpick/server/event_hub.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <utility>

namespace fleetpick::server {

namespace {

constexpr std::array<std::string_view, kEventKindCount> kKindNames = {
    "snapshot",       "assignment",  "dispatch",    "skip", "pick_confirmed",
    "short_reported", "robot_state", "order_state", "fleet"};

constexpr std::array<std::string_view, 4> kReasonNames = {"slow", "expired", "unknown_id",
                                                          "restarted"};

}  // namespace

std::string_view to_string(DropReason reason) { return kReasonNames[static_cast<size_t>(reason)]; }

std::string_view to_string(EventKind kind) { return kKindNames[static_cast<size_t>(kind)]; }

Result<EventKind> parse_event_kind(std::string_view text) {
  for (size_t i = 0; i < kKindNames.size(); ++i) {
    if (kKindNames[i] == text) return static_cast<EventKind>(i);
  }
  std::string names;
  for (const auto name : kKindNames) names += fmt::format("{}{}", names.empty() ? "" : ", ", name);
  return Error{fmt::format("unknown event type '{}': expected one of {}", text, names)};
}

EventFilter EventFilter::only(std::initializer_list<EventKind> kinds) {
  EventFilter filter{0};
  for (const EventKind kind : kinds) filter.kinds |= 1u << static_cast<int>(kind);
  return filter;
}

EventSubscription::EventSubscription(EventHub* hub, EventFilter filter, size_t capacity,
                                     std::optional<Loss> loss)
    : hub_(hub), filter_(filter), capacity_(std::max<size_t>(capacity, 1)), loss_(loss) {}

EventSubscription::~EventSubscription() { hub_->leave(this); }

void EventSubscription::push(const Shared& event) {
  if (!filter_.accepts(event->kind)) return;
  {
    std::lock_guard lock(mu_);
    if (closed_) return;
    if (queue_.size() >= capacity_) {
      queue_.pop_front();
      ++dropped_pending_;
      ++dropped_total_;
    }
    queue_.push_back(event);
  }
  cv_.notify_one();
}

EventSubscription::Next EventSubscription::next(Millis timeout) {
  std::unique_lock lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || loss_ || !queue_.empty(); });
  if (closed_) return {Status::kClosed, {}, {}};
  if (loss_) {
    Next next{Status::kLoss, {}, *loss_};
    loss_.reset();
    return next;
  }
  if (queue_.empty()) return {Status::kTimeout, {}, {}};
  const Shared event = std::move(queue_.front());
  queue_.pop_front();
  const uint64_t dropped = std::exchange(dropped_pending_, 0);
  lock.unlock();
  // The copy of the data is the reader's, made outside both locks.
  return {Status::kEvent, {*event, dropped}, {}};
}

void EventSubscription::close() {
  {
    std::lock_guard lock(mu_);
    closed_ = true;
    queue_.clear();
  }
  cv_.notify_all();
}

bool EventSubscription::closed() const {
  std::lock_guard lock(mu_);
  return closed_;
}

uint64_t EventSubscription::dropped_total() const {
  std::lock_guard lock(mu_);
  return dropped_total_;
}

uint64_t run_seq_base(std::chrono::system_clock::time_point start) {
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(start.time_since_epoch()).count();
  return static_cast<uint64_t>(std::max<int64_t>(ms, 0)) << 10;
}

EventHub::EventHub(EventHubLimits limits) : limits_(limits), seq_(limits.seq_base) {}

EventHub::~EventHub() = default;

Result<std::unique_ptr<EventSubscription>> EventHub::subscribe(
    EventFilter filter, std::optional<uint64_t> resume_after) {
  // One critical section with publish(): the replay ends exactly where live
  // delivery begins.
  std::lock_guard lock(mu_);
  if (subscribers_.size() >= limits_.max_subscribers) {
    return Error{
        fmt::format("the event stream has its maximum of {} subscribers", limits_.max_subscribers)};
  }
  const uint64_t first = ring_.empty() ? seq_ + 1 : ring_.front()->seq;
  std::optional<Loss> loss;
  size_t replay_from = ring_.size();  // nothing
  if (resume_after) {
    const uint64_t after = *resume_after;
    if (after > seq_) {
      loss = Loss{DropReason::kUnknownId, 0, seq_};
    } else if (after < limits_.seq_base) {
      loss = Loss{DropReason::kRestarted, first - 1 - limits_.seq_base, first - 1};
      replay_from = 0;
    } else {
      if (after + 1 < first) loss = Loss{DropReason::kExpired, first - 1 - after, first - 1};
      replay_from = after + 1 < first ? 0 : static_cast<size_t>(after + 1 - first);
    }
  }
  // Not make_unique: the constructor is private to the hub.
  std::unique_ptr<EventSubscription> subscription(
      new EventSubscription(this, filter, limits_.queue_capacity, loss));
  for (size_t i = replay_from; i < ring_.size(); ++i) subscription->push(ring_[i]);
  subscribers_.push_back(subscription.get());
  return subscription;
}

uint64_t EventHub::publish(Millis at, EventKind kind, std::string data) {
  // Built before the lock; only the seq is assigned under it.
  auto built = std::make_shared<Event>(Event{0, at, kind, std::move(data)});
  const size_t bytes = built->data.size();
  std::lock_guard lock(mu_);
  built->seq = ++seq_;
  const EventSubscription::Shared event = std::move(built);
  if (limits_.replay_events > 0) {
    ring_.push_back(event);
    ring_bytes_ += bytes;
    while (!ring_.empty() &&
           (ring_.size() > limits_.replay_events || ring_bytes_ > limits_.replay_bytes)) {
      ring_bytes_ -= ring_.front()->data.size();
      ring_.pop_front();
    }
  }
  for (EventSubscription* subscriber : subscribers_) subscriber->push(event);
  return event->seq;
}

void EventHub::close_all() {
  std::lock_guard lock(mu_);
  for (EventSubscription* subscriber : subscribers_) subscriber->close();
}

void EventHub::leave(EventSubscription* subscription) {
  std::lock_guard lock(mu_);
  dropped_by_departed_ += subscription->dropped_total();
  std::erase(subscribers_, subscription);
}

size_t EventHub::subscribers() const {
  std::lock_guard lock(mu_);
  return subscribers_.size();
}

uint64_t EventHub::published_total() const {
  std::lock_guard lock(mu_);
  return seq_ - limits_.seq_base;
}

EventHub::Window EventHub::window() const {
  std::lock_guard lock(mu_);
  if (ring_.empty()) return {seq_ + 1, 0, 0, std::nullopt};
  return {ring_.front()->seq, ring_.size(), ring_bytes_, ring_.front()->at};
}

uint64_t EventHub::dropped_total() const {
  std::lock_guard lock(mu_);
  uint64_t total = dropped_by_departed_;
  for (const EventSubscription* subscriber : subscribers_) total += subscriber->dropped_total();
  return total;
}

}  // namespace fleetpick::server
