// Single-wall ultrasound calibration (thesis 4.2.2): T_camera_image from views of a
// checkerboard (camera pose in the pattern frame) paired with the tank floor's line in
// the ultrasound image. Every line point mapped image -> camera -> pattern must lie on
// the floor plane z = wall_depth_mm. A linear solve (the thesis' 9 unknowns of the
// first two rotation columns and the translation) starts one Ceres problem over the six
// unknowns, angle-axis and translation, with a robust loss; with the camera and board
// given, a joint refinement of the board poses follows (single_wall_bundle.h). The
// result carries the residuals, the parameter covariance and warnings when the views do
// not constrain all six degrees of freedom.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "engine/geometry/rigid3.h"

namespace skinmap {

class CameraModel;
struct CheckerboardSpec;

struct SingleWallView {
  std::string name;
  Rigid3 pattern_from_camera;            // from the checkerboard in the camera view
  std::vector<Eigen::Vector2d> line_px;  // floor line points (column, row) in the ultrasound image
  std::vector<Eigen::Vector2d> corners_px;  // board corners row by row (for the joint refinement)
};

struct UltrasoundCalibrationOptions {
  int min_views = 6;              // fewer usable views is an error
  // Points per view taken evenly along a least-squares line through its points: a line
  // gives two independent constraints, so more points add weight, not information, and
  // would make the covariance optimistic. The thesis used the two ends.
  int points_per_view = 2;
  double huber_mm = 0.3;          // robust loss scale, about 5 sigma of good residuals
  // Warnings: views too alike (spread of the floor normal seen from the camera) or a
  // weakly determined parameter.
  double min_normal_spread_deg = 6.0;
  double max_rotation_sd_deg = 0.3;
  double max_translation_sd_mm = 0.3;
  // Warning: fewer than this many views tilted beyond `elevation_side_deg` in elevation
  // on one side of the floor's normal. The rotation about the transducer's axis is read
  // from how the floor's depth changes with that tilt (odd in it), and the echo's depth
  // bias grows with obliqueness either way (even in it): with one-sided tilts the two
  // mix, and the error exceeds the solver's sd. bench_us_calibration: of 11 recordings
  // only the worst (0.47 deg about that axis, 4.4 sd) had fewer than 3 views beyond -5.
  double elevation_side_deg = 5.0;
  int min_views_each_elevation_side = 3;
  // After the plane fit, refine board poses and T_camera_image jointly with the corners
  // (single_wall_bundle.h) when the camera and board are given; optionally with the
  // intrinsics too.
  bool joint = true;
  bool refine_intrinsics = false;
  // Uncertainty of a floor line's end in the joint refinement: its systematic part
  // (echo shape varies with incidence) dominates. On simulated recordings 0.005-0.02 mm
  // gave the smallest errors (0.05 and 0.1 mm were worse); the covariance is rescaled by
  // the fit's own residuals either way.
  double floor_sigma_mm = 0.01;

  std::string check() const;
};

struct UltrasoundCalibration {
  Rigid3 camera_from_image;
  int views_used = 0;
  int points = 0;
  double rms_mm = 0.0, max_mm = 0.0;       // point distances from the floor plane
  std::vector<double> view_rms_mm;          // per input view (0 for views with no line)
  // Covariance of [angle-axis x, y, z (rad), translation x, y, z (mm)] of T_camera_image,
  // scaled by the residual variance; row-major 6x6. Empty when the problem is singular.
  std::vector<double> covariance;
  std::array<double, 3> rotation_sd_deg{};    // sqrt of the diagonal
  std::array<double, 3> translation_sd_mm{};
  double reciprocal_condition = 0.0;   // of J^T J, rotation scaled by the image size
  double normal_spread_deg = 0.0;      // RMS angle of the floor normals (camera frame) about their mean
  std::vector<double> view_elevation_deg;  // per input view: the image plane's tilt out of the floor's normal (0: no line)
  int views_tilted_below = 0, views_tilted_above = 0;  // beyond -/+ elevation_side_deg
  Rigid3 plane_fit_camera_from_image;  // the six-unknown fit with the board poses held fixed
  bool joint_refined = false;
  double corner_rms_px = 0.0;          // after the joint refinement
  bool intrinsics_refined = false;
  std::array<double, 9> K{};           // refined intrinsics, when intrinsics_refined
  std::array<double, 5> distortion{};
  std::vector<std::string> warnings;
};

// `spacing_mm` maps pixels to the image frame: (c * sx, r * sy, 0). `camera` and
// `board` (both or neither) enable the joint refinement. Throws Error(kInvalidData) when
// fewer than min_views views carry a line.
UltrasoundCalibration calibrate_single_wall(const std::vector<SingleWallView>& views, const Eigen::Vector2d& spacing_mm,
                                            double wall_depth_mm, const UltrasoundCalibrationOptions& options,
                                            const CameraModel* camera = nullptr, const CheckerboardSpec* board = nullptr);

// {"T_camera_image": [16], "residual_mm": rms, "residual_max_mm", "covariance", ...}
nlohmann::json ultrasound_calibration_to_json(const UltrasoundCalibration& calibration);

}  // namespace skinmap
