// Joint refinement of a single-wall calibration: every view's board pose, T_camera_image
// and optionally the camera intrinsics (fx, fy, cx, cy, k1, k2) in one Ceres problem
// whose residuals are the checkerboard corners' reprojection errors (px) and the floor
// points' distances from the floor plane (mm), each over its own noise level. A small
// board seen from 25 mm leaves its tilt uncertain, while the floor line is sharp; fitting
// both lets the floor correct each view's weak pose directions instead of treating the
// poses as exact (thesis 4.2.2 notes intrinsic and ultrasound calibration can be joint).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "engine/calibration/camera_calibration.h"
#include "engine/calibration/ultrasound_calibration.h"
#include "engine/camera/camera_model.h"

namespace skinmap {

struct SingleWallBundle {
  Rigid3 camera_from_image;
  std::array<double, 9> K{};                  // refined intrinsics, or the input ones
  std::array<double, 5> distortion{};
  std::vector<Rigid3> pattern_from_camera;    // per input view
  std::vector<double> covariance;             // 6x6 as UltrasoundCalibration's; empty if singular
  double corner_rms_px = 0.0;
  double floor_rms_mm = 0.0;                  // over the floor points, refined poses
  double floor_max_mm = 0.0;
  std::vector<double> view_floor_rms_mm;
  double reciprocal_condition = 0.0;          // of the 6x6 information of T_camera_image
};

// `views` carry corners_px (row by row, as the board's inner corners) and line_px; views
// without either are ignored. `start` is the plane fit's T_camera_image. Each view's
// floor enters as the two ends of its fitted line with `floor_sigma_mm`: points along
// one line share its systematic errors (echo shape, speckle), so many points would
// overweight the floor against the corners and bend the poses.
SingleWallBundle refine_single_wall_bundle(const std::vector<SingleWallView>& views, const CameraModel& camera,
                                           const CheckerboardSpec& board, const Eigen::Vector2d& spacing_mm,
                                           double wall_depth_mm, const Rigid3& start, bool refine_intrinsics,
                                           double floor_sigma_mm);

}  // namespace skinmap
