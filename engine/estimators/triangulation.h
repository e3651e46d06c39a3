// Triangulation of a point seen in several calibrated views (linear, DLT on normalized
// coordinates), and the geometry checks that decide whether a triangulated point is
// trustworthy.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/geometry/rigid3.h"

namespace skinmap {

// `normalized[i]` is the undistorted normalized image point (x/z, y/z) in the view whose
// pose is `camera_from_world[i]`. Nothing for fewer than two views or a degenerate system.
std::optional<Eigen::Vector3d> triangulate_point(const std::vector<Rigid3>& camera_from_world,
                                                 const std::vector<Eigen::Vector2d>& normalized);

// The angle (degrees) at `point` between the rays to the two camera centres.
double parallax_deg(const Rigid3& first_camera_from_world, const Rigid3& second_camera_from_world,
                    const Eigen::Vector3d& point);

// The camera centre in world coordinates.
inline Eigen::Vector3d camera_centre(const Rigid3& camera_from_world) {
  return -(camera_from_world.rotation.conjugate() * camera_from_world.translation);
}

}  // namespace skinmap
