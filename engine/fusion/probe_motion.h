// The probe's frame-to-frame motion as the constant-velocity prior sees it: the step
// from one ultrasound image pose to the next, in the earlier image's frame, and the
// spread of its changes measured along a camera-only trajectory (E_prior's variances
// "from the data").
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/geometry/rigid3.h"

namespace skinmap {

struct ProbeStep {
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();     // angle-axis, rad
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // mm
};

// previous_image_from_image of two camera poses (camera_from_world) on the same probe.
ProbeStep probe_step(const Rigid3& previous_camera_from_world, const Rigid3& camera_from_world,
                     const Rigid3& camera_from_image);

// The step expected after `last` (taken over `last_dt` s) over the next `dt` s at
// constant velocity.
ProbeStep predicted_step(const ProbeStep& last, double last_dt, double dt);

struct PriorSpread {
  double translation_mm = 0.0;
  double rotation_deg = 0.0;
  int samples = 0;  // triples of consecutive tracked frames measured
};

// 1.4826 x the median absolute change of consecutive steps against their
// constant-velocity prediction, pooled over the three axes: a robust 1-sigma that
// outlying frames do not inflate. `camera_from_world[i]` is nothing when untracked.
PriorSpread measure_prior_spread(const std::vector<std::optional<Rigid3>>& camera_from_world,
                                 const std::vector<double>& times, const Rigid3& camera_from_image);

}  // namespace skinmap
