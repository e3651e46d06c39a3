// Camera intrinsic calibration from checkerboard views (Zhang's method, OpenCV's
// implementation): sub-pixel corners, intrinsics and distortion, per-view and overall
// RMS reprojection error, and a check that the views cover the field of view, since
// distortion fitted from central views alone extrapolates badly to the edges.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

#include "engine/core/progress.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

struct CheckerboardSpec {
  int inner_cols = 9;  // inner corners along a row
  int inner_rows = 6;
  double square_mm = 0.5;

  std::string check() const;
};

struct CameraCalibrationOptions {
  bool fix_aspect_ratio = false;  // fx = fy (OpenCV's CALIB_FIX_ASPECT_RATIO)
  bool zero_tangential = false;   // p1 = p2 = 0
  bool fix_k3 = false;            // k3 = 0: safer with few or central views
  int min_views = 4;              // fewer usable views is an error
  // Fraction of the image grid cells (8 x 6) that corners must reach before no warning.
  double min_coverage = 0.6;

  std::string check() const;
};

struct CalibrationView {
  std::string name;
  bool found = false;
  double rms_px = 0.0;
  Rigid3 camera_from_board;  // board frame: corner (i, j) at (i * square, j * square, 0)
};

struct CameraCalibration {
  int width = 0;
  int height = 0;
  std::array<double, 9> K{};
  std::array<double, 5> distortion{};
  double rms_px = 0.0;
  double coverage = 0.0;  // fraction of grid cells with at least one corner
  std::vector<CalibrationView> views;
  std::vector<std::string> warnings;
};

// `images` are 8-bit grey or BGR views of one size; `names` label them in the result.
// Throws Error(kInvalidData) when fewer than min_views show the whole board.
CameraCalibration calibrate_camera(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                                   const CheckerboardSpec& board, const CameraCalibrationOptions& options,
                                   Progress& progress);

// {"width","height","K","distortion","rms_px","coverage","views":[...],"warnings":[...]}:
// its first four fields are a session's `camera` block.
nlohmann::json calibration_to_json(const CameraCalibration& calibration);

}  // namespace skinmap
