// Camera pose from 2D-3D correspondences: P3P inside RANSAC with adaptive sample counts
// (thesis 2.2.2 used EPnP; P3P needs fewer points per sample, so fewer samples at the
// inlier ratios of skin), then the inliers re-counted at the caller's threshold.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/estimators/ransac_options.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

struct AbsolutePoseEstimate {
  Rigid3 camera_from_world;
  std::vector<bool> inliers;  // reprojection error below the threshold
  int inlier_count = 0;
};

// `pixels` are ideal (undistorted) pixels of camera matrix K. Nothing when fewer than
// six correspondences are given or no model is found.
std::optional<AbsolutePoseEstimate> estimate_absolute_pose(const std::vector<Eigen::Vector3d>& points,
                                                           const std::vector<Eigen::Vector2d>& pixels,
                                                           const Eigen::Matrix3d& K, const RansacOptions& options);

// Squared reprojection error (ideal pixels) of `point` seen at `pixel`; infinity when the
// point is behind the camera.
double squared_reprojection_error(const Rigid3& camera_from_world, const Eigen::Matrix3d& K,
                                  const Eigen::Vector3d& point, const Eigen::Vector2d& pixel);

}  // namespace skinmap
