#include "fleetpick/server/site_service.h"

namespace fleetpick::server {

std::string_view to_string(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::kBadInput:
      return "bad_input";
    case ErrorKind::kForbidden:
      return "forbidden";
    case ErrorKind::kNotFound:
      return "not_found";
    case ErrorKind::kConflict:
      return "conflict";
    case ErrorKind::kUnknownSku:
      return "unknown_sku";
    case ErrorKind::kMismatch:
      return "mismatch";
    case ErrorKind::kUnavailable:
      return "unavailable";
    case ErrorKind::kInternal:
      return "internal";
  }
  return "internal";
}

std::string_view to_string(Role role) {
  switch (role) {
    case Role::kWms:
      return "wms";
    case Role::kPicker:
      return "picker";
    case Role::kViewer:
      return "viewer";
    case Role::kAdmin:
      return "admin";
  }
  return "viewer";
}

std::string_view to_string(RobotState state) {
  switch (state) {
    case RobotState::kIdle:
      return "idle";
    case RobotState::kInducting:
      return "inducting";
    case RobotState::kDriving:
      return "driving";
    case RobotState::kWaiting:
      return "waiting";
    case RobotState::kPicking:
      return "picking";
    case RobotState::kPacking:
      return "packing";
    case RobotState::kPaused:
      return "paused";
    case RobotState::kOffline:
      return "offline";
    case RobotState::kCharging:
      return "charging";
  }
  return "idle";
}

std::string_view to_string(PickerState state) {
  switch (state) {
    case PickerState::kLoggedOut:
      return "logged_out";
    case PickerState::kIdle:
      return "idle";
    case PickerState::kWalking:
      return "walking";
    case PickerState::kPicking:
      return "picking";
    case PickerState::kAtStation:
      return "at_station";
  }
  return "logged_out";
}

std::string_view to_string(PositionSource source) {
  switch (source) {
    case PositionSource::kExact:
      return "exact";
    case PositionSource::kFeed:
      return "feed";
    case PositionSource::kLastPick:
      return "last_pick";
    case PositionSource::kDispatch:
      return "dispatch";
  }
  return "last_pick";
}

std::string_view to_string(VisitOutcome outcome) {
  switch (outcome) {
    case VisitOutcome::kInProgress:
      return "in_progress";
    case VisitOutcome::kPicked:
      return "picked";
    case VisitOutcome::kSkipped:
      return "skipped";
  }
  return "in_progress";
}

}  // namespace fleetpick::server
