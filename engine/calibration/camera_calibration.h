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

// Whether a higher radial distortion term is fitted: kAuto fits it only when the views
// reach the image edges and the fitted value is significant (over 3 standard
// deviations); an unsupported term trades off against the focal length.
enum class DistortionTerm { kAuto, kFit, kFix };

// Whether fx and fy are fitted apart: kAuto holds fx = fy (square pixels, as nearly
// every sensor has) unless freeing the ratio lowers the corner residual significantly
// (over 3 sigma). An unsupported ratio is not harmless: a 0.05% error in fy/fx tilts a
// millimetre board seen from 25 mm by ~0.5 deg, which the single-wall calibration
// inherits (bench_us_calibration), while a common error of fx and fy costs nothing.
enum class AspectRatio { kAuto, kFree, kFixed };

struct CameraCalibrationOptions {
  AspectRatio aspect_ratio = AspectRatio::kAuto;
  bool zero_tangential = false;   // p1 = p2 = 0
  DistortionTerm k3 = DistortionTerm::kAuto;
  DistortionTerm k2 = DistortionTerm::kAuto;  // kAuto drops k2 only once k3 is dropped
  // Coverage (as below) the views must reach before kAuto may fit k3: that of a
  // recording not warned about.
  double k3_min_coverage = 0.6;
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
  // One standard deviation of fx, fy, cx, cy and of the distortion terms, from the
  // fit's covariance scaled by its residual (0 for a term held fixed).
  std::array<double, 4> K_sd{};
  std::array<double, 5> distortion_sd{};
  std::string distortion_model;  // the terms fitted and why any was held at 0
  bool square_pixels = false;    // fx = fy held
  std::string aspect_ratio;      // "fx = fy" or "fx, fy free", and why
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

// {"width","height","K","distortion","rms_px","coverage","K_sd","distortion_sd",
// "distortion_model","aspect_ratio","views":[...],"warnings":[...]}:
// its first four fields are a session's `camera` block.
nlohmann::json calibration_to_json(const CameraCalibration& calibration);

}  // namespace skinmap
