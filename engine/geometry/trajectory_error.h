// Pose errors of an estimated trajectory against ground truth, as the thesis measures
// them (6.3.2): every pose expressed in the frame of the first one (its "U1"), errors
// against the travelled distance, and the drift per 10 mm of travel as the slope of
// error over distance.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/geometry/rigid3.h"

namespace skinmap {

struct PoseError {
  std::size_t index = 0;
  double travel_mm = 0.0;          // ground-truth path length of the frame's origin so far
  double translation_mm = 0.0;     // |t_est - t_true| in the first frame's coordinates
  double rotation_deg = 0.0;       // angle of R_true^-1 R_est
  Eigen::Vector3d translation_xyz_mm = Eigen::Vector3d::Zero();  // per axis of the first frame
};

struct TrajectoryError {
  std::vector<PoseError> frames;   // the frames tracked in both
  std::size_t reference = 0;       // the first frame tracked in both
  double scale = 1.0;              // applied to the estimate (1 unless aligned)
  double mean_translation_mm = 0.0, max_translation_mm = 0.0;
  double mean_rotation_deg = 0.0, max_rotation_deg = 0.0;
  // Least-squares slope of error over travel through the origin, times 10 mm.
  double drift_mm_per_10mm = 0.0;
  double drift_deg_per_10mm = 0.0;
  double travel_mm = 0.0;
};

// `estimated[i]` is nothing for an untracked frame. With `align_scale` the estimate's
// translations (relative to the reference) are scaled by the least-squares factor
// first, for trajectories of arbitrary scale. Nothing when no frame is tracked.
std::optional<TrajectoryError> trajectory_error(const std::vector<std::optional<Rigid3>>& estimated,
                                                const std::vector<Rigid3>& truth, bool align_scale = false);

}  // namespace skinmap
