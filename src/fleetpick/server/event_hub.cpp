#include "fleetpick/server/event_hub.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>

namespace fleetpick::server {

namespace {

constexpr std::array<std::string_view, kEventKindCount> kKindNames = {
    "snapshot",       "assignment",     "dispatch",    "skip",
    "pick_confirmed", "short_reported", "robot_state", "order_state", "fleet"};

}  // namespace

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

EventSubscription::EventSubscription(EventHub* hub, EventFilter filter, size_t capacity)
    : hub_(hub), filter_(filter), capacity_(std::max<size_t>(capacity, 1)) {}

EventSubscription::~EventSubscription() { hub_->leave(this); }

void EventSubscription::push(const Event& event) {
  if (!filter_.accepts(event.kind)) return;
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
  cv_.wait_for(lock, timeout, [&] { return closed_ || !queue_.empty(); });
  if (closed_) return {Status::kClosed, {}};
  if (queue_.empty()) return {Status::kTimeout, {}};
  Next next{Status::kEvent, {std::move(queue_.front()), dropped_pending_}};
  queue_.pop_front();
  dropped_pending_ = 0;
  return next;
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

EventHub::EventHub(EventHubLimits limits) : limits_(limits) {}

EventHub::~EventHub() = default;

Result<std::unique_ptr<EventSubscription>> EventHub::subscribe(EventFilter filter) {
  std::lock_guard lock(mu_);
  if (subscribers_.size() >= limits_.max_subscribers) {
    return Error{
        fmt::format("the event stream has its maximum of {} subscribers", limits_.max_subscribers)};
  }
  // Not make_unique: the constructor is private to the hub.
  std::unique_ptr<EventSubscription> subscription(
      new EventSubscription(this, filter, limits_.queue_capacity));
  subscribers_.push_back(subscription.get());
  return subscription;
}

uint64_t EventHub::publish(Millis at, EventKind kind, std::string data) {
  std::lock_guard lock(mu_);
  const Event event{++seq_, at, kind, std::move(data)};
  for (EventSubscription* subscriber : subscribers_) subscriber->push(event);
  return event.seq;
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
  return seq_;
}

uint64_t EventHub::dropped_total() const {
  std::lock_guard lock(mu_);
  uint64_t total = dropped_by_departed_;
  for (const EventSubscription* subscriber : subscribers_) total += subscriber->dropped_total();
  return total;
}

}  // namespace fleetpick::server
