// Bundle adjustment of the skin map in Ceres (thesis eq. 2.7): reprojection errors in
// ideal pixels under a robust (Huber) loss, cameras as angle-axis + translation.
// Local (new keyframe, its neighbours and their points, the other observers held) or
// global (every keyframe but the first).
#pragma once

#include <array>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/slam/skin_map.h"

namespace ceres {
class Problem;
}

namespace skinmap {

struct BundleAdjustmentOptions {
  // Residuals beyond this (px) weigh linearly, not quadratically: the thesis' L1-like
  // distance (2.10) in a form Ceres' trust region handles well.
  double huber_px = 1.5;
  int max_iterations = 50;
  int threads = 1;
  // After solving, observations with a larger reprojection error are dropped, and
  // points left with fewer than two observations are invalidated.
  double outlier_px = 4.0;

  std::string check() const;
};

struct BundleAdjustmentSummary {
  int cameras = 0;
  int points = 0;
  int residuals = 0;
  double initial_rms_px = 0.0;
  double final_rms_px = 0.0;
  int observations_dropped = 0;
  int points_dropped = 0;
};

// Further terms of an adjustment on its parameter blocks (the probe's contact with the
// skin): added once the reprojection terms are in, given the cameras (angle-axis and
// translation of camera_from_world, by keyframe) and the points (by map index) it holds.
// The problem does not own loss functions; the terms must keep theirs.
class BundleTerms {
 public:
  virtual ~BundleTerms() = default;
  virtual void add_to(ceres::Problem& problem, std::map<int, std::array<double, 6>>& cameras,
                      std::map<int, Eigen::Vector3d>& points) = 0;
};

// Adjusts the keyframes in `variable` and every valid point they observe; other
// keyframes observing those points constrain them but stay fixed. At least one
// keyframe must stay fixed to hold the gauge: if every observer is variable, the
// lowest-numbered keyframe is held.
BundleAdjustmentSummary adjust_bundle(SkinMap& map, const Eigen::Matrix3d& K, const std::vector<int>& variable,
                                      const BundleAdjustmentOptions& options, BundleTerms* extra = nullptr);

// Every keyframe but the first.
BundleAdjustmentSummary adjust_whole_map(SkinMap& map, const Eigen::Matrix3d& K,
                                         const BundleAdjustmentOptions& options, BundleTerms* extra = nullptr);

}  // namespace skinmap
