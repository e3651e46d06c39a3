// The skin under the scale marker as the map has it, where the marker lies: a
// quadratic height field fitted to the map points seen around the marker, and its
// tangent plane where the marker's centre rays meet it.
//
// Why not the plane through those points: the points come from a few marker sides
// around it (fewer give no stable fit), and on a limb a plane over a disc of radius r
// passes about r^2 / 4R off the skin at the disc's centre: 0.5 mm at r = 9 mm on a
// 40 mm radius, 2% of the camera's distance, which the marker's side and so the metric
// scale inherit. The sticker itself (3 mm) is flat to 0.03 mm on that radius.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/slam/marker_scale.h"

namespace skinmap {

// Nothing when fit_marker_skin_plane gives nothing. The height field falls back to the
// plane (no curvature terms) when the points do not span enough of the disc to hold
// them. `offset_sigma` is the standard error of the height at the marker.
std::optional<MarkerSkinPlane> fit_skin_at_marker(const std::vector<Eigen::Vector3d>& points,
                                                  const std::vector<MarkerSighting>& sightings,
                                                  const Eigen::Matrix3d& K, int min_points = 12);

}  // namespace skinmap
