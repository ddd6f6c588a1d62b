// Typed ids for every entity. A RobotId cannot be passed where a PickerId is
// expected; the wrapped value is a dense index (0..n-1) chosen by whoever
// creates the entities, so ids double as vector indices.
#pragma once

#include <compare>
#include <cstdint>
#include <functional>

namespace fleetpick {

template <typename Tag>
struct TypedId {
  uint32_t value = 0;
  constexpr auto operator<=>(const TypedId&) const = default;
};

using RobotId = TypedId<struct RobotTag>;
using PickerId = TypedId<struct PickerTag>;
using OrderId = TypedId<struct OrderTag>;
using LineId = TypedId<struct LineTag>;
// A fiducial id is the number printed on the marker (FIG. 6), not an index.
using FiducialId = TypedId<struct FiducialTag>;
using StationId = TypedId<struct StationTag>;
using ZoneId = TypedId<struct ZoneTag>;

}  // namespace fleetpick

template <typename Tag>
struct std::hash<fleetpick::TypedId<Tag>> {
  size_t operator()(fleetpick::TypedId<Tag> id) const noexcept {
    return std::hash<uint32_t>{}(id.value);
  }
};
