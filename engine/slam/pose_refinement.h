// Refinement of one camera pose against fixed map points (the map held fixed, as in the
// thesis' tracking stage): robust reprojection least squares in Ceres, and the pose's
// covariance from the solver.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/geometry/rigid3.h"

namespace skinmap {

struct PoseRefinement {
  Rigid3 camera_from_world;
  double rms_px = 0.0;  // over the correspondences within `inlier_px` after refinement
  int inliers = 0;
  std::vector<bool> inlier;
  // Covariance of [rotation (rad, angle-axis of camera_from_world), translation] when
  // asked for and computable; 6x6.
  std::optional<Eigen::Matrix<double, 6, 6>> covariance;
};

struct PoseRefinementOptions {
  double huber_px = 1.5;
  double inlier_px = 2.0;
  int max_iterations = 20;
  bool covariance = false;
};

PoseRefinement refine_pose(const Rigid3& initial, const std::vector<Eigen::Vector3d>& points,
                           const std::vector<Eigen::Vector2d>& pixels, const Eigen::Matrix3d& K,
                           const PoseRefinementOptions& options);

}  // namespace skinmap
