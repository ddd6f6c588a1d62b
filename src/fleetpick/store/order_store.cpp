#include "fleetpick/store/order_store.h"

namespace fleetpick::store {

std::string_view to_string(StoreErrc code) {
  switch (code) {
    case StoreErrc::kInvalidArgument:
      return "invalid argument";
    case StoreErrc::kNotFound:
      return "not found";
    case StoreErrc::kConflict:
      return "conflict";
    case StoreErrc::kUnavailable:
      return "unavailable";
    case StoreErrc::kIo:
      return "i/o error";
  }
  return "?";
}

std::string_view to_string(OrderState state) {
  switch (state) {
    case OrderState::kQueued:
      return "queued";
    case OrderState::kAssigned:
      return "assigned";
    case OrderState::kPacked:
      return "packed";
    case OrderState::kCancelled:
      return "cancelled";
  }
  return "?";
}

std::string_view to_string(LineState state) {
  switch (state) {
    case LineState::kOpen:
      return "open";
    case LineState::kPicked:
      return "picked";
    case LineState::kShort:
      return "short";
  }
  return "?";
}

}  // namespace fleetpick::store
