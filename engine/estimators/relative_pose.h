// Relative pose of two calibrated views from point correspondences: the five-point
// algorithm inside RANSAC (thesis 2.2.1), then the cheirality check.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/estimators/ransac_options.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

struct RelativePoseEstimate {
  Rigid3 second_from_first;        // unit-length translation: scale is unobservable
  std::vector<bool> inliers;       // consistent with the essential matrix
  int inlier_count = 0;
  int points_in_front = 0;         // inliers triangulating in front of both cameras
};

// `first` and `second` are ideal (undistorted) pixels of camera matrix K. Classic
// RANSAC scoring (inlier count) so that inlier ratios compare with the thesis.
std::optional<RelativePoseEstimate> estimate_relative_pose(const std::vector<Eigen::Vector2d>& first,
                                                           const std::vector<Eigen::Vector2d>& second,
                                                           const Eigen::Matrix3d& K, const RansacOptions& options);

}  // namespace skinmap
