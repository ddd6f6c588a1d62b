// Geometry in the warehouse frame: metres, origin at the lower-left corner of
// the map (the ROS map_server convention), x to the right, y up, z up.
// A Pose is a position plus an orientation quaternion (x, y, z, w), as in the
// patent's fiducial table (FIG. 6). All functions are pure.
#pragma once

#include <algorithm>
#include <cmath>
#include <compare>

namespace fleetpick {

struct Point2 {
  double x = 0, y = 0;
  friend bool operator==(const Point2&, const Point2&) = default;
};

inline double distance(Point2 a, Point2 b) { return std::hypot(a.x - b.x, a.y - b.y); }
inline double distance_squared(Point2 a, Point2 b) {
  const double dx = a.x - b.x, dy = a.y - b.y;
  return dx * dx + dy * dy;
}

struct Quaternion {
  double x = 0, y = 0, z = 0, w = 1;
  friend bool operator==(const Quaternion&, const Quaternion&) = default;
};

// Rotation about z by yaw radians (counter-clockwise seen from above).
inline Quaternion quaternion_from_yaw(double yaw) {
  return Quaternion{0, 0, std::sin(yaw / 2), std::cos(yaw / 2)};
}
// The z-axis rotation of q, in (-pi, pi].
inline double yaw_of(const Quaternion& q) {
  return std::atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z));
}

struct Pose {
  double x = 0, y = 0, z = 0;
  Quaternion orientation;
  Point2 position2d() const { return {x, y}; }
  double yaw() const { return yaw_of(orientation); }
  static Pose from_xy_yaw(double x, double y, double yaw) {
    return Pose{x, y, 0, quaternion_from_yaw(yaw)};
  }
  friend bool operator==(const Pose&, const Pose&) = default;
};

// Axis-aligned rectangle [min_x, max_x] x [min_y, max_y].
struct Rect {
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  double width() const { return max_x - min_x; }
  double height() const { return max_y - min_y; }
  double area() const { return width() * height(); }
  bool contains(Point2 p) const {
    return p.x >= min_x && p.x <= max_x && p.y >= min_y && p.y <= max_y;
  }
  // Strictly inside (a point on the edge is not inside).
  bool contains_strictly(Point2 p) const {
    return p.x > min_x && p.x < max_x && p.y > min_y && p.y < max_y;
  }
  bool intersects(const Rect& o) const {
    return min_x < o.max_x && o.min_x < max_x && min_y < o.max_y && o.min_y < max_y;
  }
  Rect united(const Rect& o) const {
    return {std::min(min_x, o.min_x), std::min(min_y, o.min_y), std::max(max_x, o.max_x),
            std::max(max_y, o.max_y)};
  }
  Point2 center() const { return {(min_x + max_x) / 2, (min_y + max_y) / 2}; }
  friend bool operator==(const Rect&, const Rect&) = default;
};

}  // namespace fleetpick
