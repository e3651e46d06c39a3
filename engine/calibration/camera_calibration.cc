#include "engine/calibration/camera_calibration.h"

#include <cstdio>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/core/format.h"
#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

constexpr int kCoverageCols = 8;
constexpr int kCoverageRows = 6;

std::vector<cv::Point3f> board_points(const CheckerboardSpec& board) {
  std::vector<cv::Point3f> points;
  for (int j = 0; j < board.inner_rows; ++j)
    for (int i = 0; i < board.inner_cols; ++i)
      points.emplace_back(static_cast<float>(i * board.square_mm), static_cast<float>(j * board.square_mm), 0.0f);
  return points;
}

// Half-size of the corner refinement window: most of the closest spacing to a row or
// column neighbour, never reaching the next corner. (Half the spacing gains ~5% in
// corner noise on simulated views but loses a tilted, blurred view of OpenCV's set.)
int refinement_half_window(const std::vector<cv::Point2f>& corners, int cols) {
  double spacing = 1e9;
  const std::size_t step = static_cast<std::size_t>(cols);
  for (std::size_t k = 0; k < corners.size(); ++k) {
    if ((k + 1) % step != 0 && k + 1 < corners.size()) spacing = std::min(spacing, static_cast<double>(cv::norm(corners[k + 1] - corners[k])));
    if (k + step < corners.size()) spacing = std::min(spacing, static_cast<double>(cv::norm(corners[k + step] - corners[k])));
  }
  return std::clamp(static_cast<int>(0.4 * spacing), 2, 11);
}

struct Fit {
  cv::Mat K, distortion;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat sd;  // OpenCV's order: fx fy cx cy k1 k2 p1 p2 k3 ...
  double rms_px = 0.0;
};

// One Levenberg-Marquardt fit, from `start`'s intrinsics unless `from_start` is false
// (OpenCV's closed-form start).
Fit fit_intrinsics(const std::vector<std::vector<cv::Point3f>>& object_points,
                   const std::vector<std::vector<cv::Point2f>>& image_points, cv::Size size, const Fit& start,
                   int flags, bool from_start = true) {
  Fit fit;
  fit.K = start.K.clone();
  fit.distortion = start.distortion.clone();
  cv::Mat extrinsic_sd, per_view;
  fit.rms_px = cv::calibrateCamera(object_points, image_points, size, fit.K, fit.distortion, fit.rvecs, fit.tvecs,
                                   fit.sd, extrinsic_sd, per_view, flags | (from_start ? cv::CALIB_USE_INTRINSIC_GUESS : 0));
  return fit;
}

std::string fixed(double value, int digits) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", digits, value);
  return text;
}

bool significant(const Fit& fit, int index) {
  const double sd = fit.sd.at<double>(index + 4);
  return std::abs(fit.distortion.at<double>(index)) > 3.0 * sd;
}

std::vector<double> per_view_rms(const std::vector<std::vector<cv::Point3f>>& object_points,
                                 const std::vector<std::vector<cv::Point2f>>& image_points,
                                 const std::vector<cv::Mat>& rvecs, const std::vector<cv::Mat>& tvecs, const cv::Mat& K,
                                 const cv::Mat& distortion) {
  std::vector<double> rms;
  for (std::size_t k = 0; k < image_points.size(); ++k) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object_points[k], rvecs[k], tvecs[k], K, distortion, projected);
    double sum = 0.0;
    for (std::size_t p = 0; p < projected.size(); ++p) {
      const cv::Point2f d = projected[p] - image_points[k][p];
      sum += d.dot(d);
    }
    rms.push_back(std::sqrt(sum / static_cast<double>(projected.size())));
  }
  return rms;
}

}  // namespace

std::string CheckerboardSpec::check() const {
  if (inner_cols < 2 || inner_rows < 2) return "the board needs at least 2x2 inner corners";
  if (inner_cols == inner_rows) return "a square board (equal inner corner counts) is ambiguous in orientation";
  if (!(square_mm > 0.0)) return "square_mm must be positive";
  return {};
}

std::string CameraCalibrationOptions::check() const {
  if (min_views < 3) return "min_views must be at least 3";
  if (!(min_coverage >= 0.0 && min_coverage <= 1.0)) return "min_coverage must be in [0, 1]";
  if (!(k3_min_coverage >= 0.0 && k3_min_coverage <= 1.0)) return "k3_min_coverage must be in [0, 1]";
  return {};
}

CameraCalibration calibrate_camera(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                                   const CheckerboardSpec& board, const CameraCalibrationOptions& options,
                                   Progress& progress) {
  for (const std::string& bad : {board.check(), options.check()}) {
    if (!bad.empty()) throw Error(ErrorKind::kInvalidArgument, "calibrate camera", "options", bad);
  }
  if (images.size() != names.size() || images.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "calibrate camera", "views", "need one name per image and at least one image");
  }
  CameraCalibration result;
  result.width = images.front().cols;
  result.height = images.front().rows;
  const cv::Size pattern(board.inner_cols, board.inner_rows);
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<std::size_t> used;
  cv::Mat covered(kCoverageRows, kCoverageCols, CV_8U, cv::Scalar(0));
  progress.begin("find corners", static_cast<std::int64_t>(images.size()));
  for (std::size_t v = 0; v < images.size(); ++v) {
    progress.check_cancelled();
    CalibrationView view;
    view.name = names[v];
    cv::Mat grey = images[v];
    if (grey.channels() == 3) cv::cvtColor(images[v], grey, cv::COLOR_BGR2GRAY);
    if (grey.cols != result.width || grey.rows != result.height || grey.depth() != CV_8U) {
      throw Error(ErrorKind::kInvalidData, "calibrate camera", names[v],
                  "every view must be an 8-bit image of the first view's size " + std::to_string(result.width) + "x" +
                      std::to_string(result.height));
    }
    std::vector<cv::Point2f> corners;
    view.found = cv::findChessboardCorners(grey, pattern, corners,
                                           cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (view.found) {
      const int half = refinement_half_window(corners, board.inner_cols);
      // The dead zone skips the centre pixels, whose gradient is noise around a saddle.
      cv::cornerSubPix(grey, corners, cv::Size(half, half), cv::Size(1, 1),
                       cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-3));
      for (const cv::Point2f& c : corners) {
        covered.at<unsigned char>(std::clamp(static_cast<int>(c.y * kCoverageRows / result.height), 0, kCoverageRows - 1),
                                  std::clamp(static_cast<int>(c.x * kCoverageCols / result.width), 0, kCoverageCols - 1)) = 1;
      }
      image_points.push_back(std::move(corners));
      used.push_back(v);
    } else {
      result.warnings.push_back(names[v] + ": the whole board was not found; view skipped");
    }
    result.views.push_back(std::move(view));
    progress.advance();
  }
  progress.end();
  if (static_cast<int>(image_points.size()) < options.min_views) {
    throw Error(ErrorKind::kInvalidData, "calibrate camera", "checkerboard views",
                "the board was found in " + std::to_string(image_points.size()) + " of " +
                    std::to_string(images.size()) + " views; at least " + std::to_string(options.min_views) +
                    " are needed");
  }
  result.coverage = cv::countNonZero(covered) / static_cast<double>(kCoverageCols * kCoverageRows);
  if (result.coverage < options.min_coverage) {
    result.warnings.push_back("the views cover " + format_number(100.0 * result.coverage) +
                              "% of the image; distortion is extrapolated where no corner was seen (move the board "
                              "towards the image corners)");
  }

  int flags = 0;
  if (options.aspect_ratio == AspectRatio::kFixed) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  std::vector<std::vector<cv::Point3f>> object_points(image_points.size(), board_points(board));
  progress.begin("calibrate", 0);
  const cv::Size size(result.width, result.height);
  // Two stages: small boards (a probe camera sees millimetre squares) leave OpenCV's
  // closed-form start far off, and the full model then settles in a wrong minimum
  // (fx 50% off on simulated recordings). A pinhole with a centred principal point and
  // no distortion is well conditioned; its focal length seeds the full fit.
  Fit seed;
  seed.K = cv::Mat::eye(3, 3, CV_64F);
  seed.distortion = cv::Mat::zeros(5, 1, CV_64F);
  seed = fit_intrinsics(object_points, image_points, size, seed,
                        cv::CALIB_FIX_PRINCIPAL_POINT | cv::CALIB_FIX_ASPECT_RATIO | cv::CALIB_ZERO_TANGENT_DIST |
                            cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3,
                        false);
  // The distortion model, chosen by the data: k3 only where the views reach the
  // image edges and the fit supports it; then k2 likewise.
  std::string model_note;
  const auto choose_model = [&](const Fit& start) {
    const int base = flags | (options.k2 == DistortionTerm::kFix ? cv::CALIB_FIX_K2 : 0);
    int model = base | (options.k3 == DistortionTerm::kFit ? 0 : cv::CALIB_FIX_K3);
    model_note.clear();
    if (options.k3 == DistortionTerm::kAuto && result.coverage < options.k3_min_coverage) {
      model_note = "k3 held at 0: the views cover " + fixed(100.0 * result.coverage, 0) + "% of the image, under " +
                   fixed(100.0 * options.k3_min_coverage, 0) + "%";
    } else if (options.k3 == DistortionTerm::kAuto) {
      const Fit free = fit_intrinsics(object_points, image_points, size, start, base);
      if (significant(free, 4)) {
        model &= ~cv::CALIB_FIX_K3;
      } else {
        model_note = "k3 held at 0: the fitted " + fixed(free.distortion.at<double>(4), 4) + " is within 3 sd (sd " +
                     fixed(free.sd.at<double>(8), 4) + ")";
      }
    }
    if (options.k2 == DistortionTerm::kAuto && (model & cv::CALIB_FIX_K3) != 0) {
      const Fit k1k2 = fit_intrinsics(object_points, image_points, size, start, model);
      if (!significant(k1k2, 1)) {
        model |= cv::CALIB_FIX_K2;
        model_note += std::string(model_note.empty() ? "" : "; ") + "k2 held at 0: the fitted " +
                      fixed(k1k2.distortion.at<double>(1), 4) + " is within 3 sd (sd " + fixed(k1k2.sd.at<double>(5), 4) + ")";
      }
    }
    return model;
  };
  // The aspect ratio by the data, at the distortion model chosen with it free; then the
  // model again under the ratio kept. The seed has fx = fy, which CALIB_FIX_ASPECT_RATIO
  // then holds.
  std::string aspect_note;
  const auto choose_aspect_and_model = [&]() {
    int chosen = choose_model(seed);
    if (options.aspect_ratio != AspectRatio::kAuto) {
      aspect_note = options.aspect_ratio == AspectRatio::kFixed ? "fx = fy (asked for)" : "fx, fy free (asked for)";
      return chosen;
    }
    const Fit free = fit_intrinsics(object_points, image_points, size, seed, chosen);
    const Fit square = fit_intrinsics(object_points, image_points, size, seed, chosen | cv::CALIB_FIX_ASPECT_RATIO);
    // calibrateCamera's RMS is over points; the residual's 2 per point less the
    // parameters (intrinsics and 6 per view) estimate its variance.
    double points = 0.0;
    for (const auto& v : image_points) points += static_cast<double>(v.size());
    const double dof = 2.0 * points - 6.0 * static_cast<double>(image_points.size()) - 9.0;
    const double variance = free.rms_px * free.rms_px * points / std::max(1.0, dof);
    const double chi2 = (square.rms_px * square.rms_px - free.rms_px * free.rms_px) * points / variance;
    const double ratio = free.K.at<double>(1, 1) / free.K.at<double>(0, 0);
    const std::string why = "the free fit's fy/fx " + fixed(ratio, 5) + " lowers the residual by " +
                            fixed(std::sqrt(std::max(0.0, chi2)), 1) + " sd";
    if (chi2 < 9.0) {
      flags |= cv::CALIB_FIX_ASPECT_RATIO;
      aspect_note = "fx = fy held: " + why + " (under 3)";
      chosen = choose_model(seed);
    } else {
      aspect_note = "fx, fy free: " + why;
    }
    return chosen;
  };
  int model = choose_aspect_and_model();
  Fit fit = fit_intrinsics(object_points, image_points, size, seed, model);
  // A view whose corners were mis-detected (a blurred corner snapping to its neighbour)
  // drags the whole fit; drop views far worse than the rest, once, and refit.
  std::vector<double> view_rms = per_view_rms(object_points, image_points, fit.rvecs, fit.tvecs, fit.K, fit.distortion);
  std::vector<double> sorted = view_rms;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double limit = std::max(0.5, 4.0 * sorted[sorted.size() / 2]);
  std::vector<std::size_t> kept;
  for (std::size_t k = 0; k < used.size(); ++k) {
    if (view_rms[k] <= limit) {
      kept.push_back(k);
    } else {
      result.warnings.push_back(result.views[used[k]].name + ": reprojection RMS " + format_number(view_rms[k]) +
                                " px, over " + format_number(limit) + " px (4x the median); view left out");
      result.views[used[k]].found = false;
    }
  }
  if (kept.size() != used.size() && static_cast<int>(kept.size()) >= options.min_views) {
    std::vector<std::vector<cv::Point2f>> kept_points;
    std::vector<std::size_t> kept_used;
    for (std::size_t k : kept) {
      kept_points.push_back(image_points[k]);
      kept_used.push_back(used[k]);
    }
    image_points = std::move(kept_points);
    used = std::move(kept_used);
    object_points.resize(image_points.size());
    flags &= ~(options.aspect_ratio == AspectRatio::kFixed ? 0 : cv::CALIB_FIX_ASPECT_RATIO);
    model = choose_aspect_and_model();
    fit = fit_intrinsics(object_points, image_points, size, seed, model);
    view_rms = per_view_rms(object_points, image_points, fit.rvecs, fit.tvecs, fit.K, fit.distortion);
  }
  result.rms_px = fit.rms_px;
  result.distortion_model = std::string("k1") + ((model & cv::CALIB_FIX_K2) ? "" : " k2") +
                            ((model & cv::CALIB_ZERO_TANGENT_DIST) ? "" : " p1 p2") + ((model & cv::CALIB_FIX_K3) ? "" : " k3");
  if (!model_note.empty()) result.distortion_model += " (" + model_note + ")";
  result.square_pixels = (model & cv::CALIB_FIX_ASPECT_RATIO) != 0;
  result.aspect_ratio = aspect_note;
  const cv::Mat& K = fit.K;
  const cv::Mat& distortion = fit.distortion;
  const std::vector<cv::Mat>& rvecs = fit.rvecs;
  const std::vector<cv::Mat>& tvecs = fit.tvecs;
  for (int i = 0; i < 4; ++i) result.K_sd[static_cast<std::size_t>(i)] = fit.sd.at<double>(i);
  // With fx tied to fy OpenCV reports fx's deviation as 0.
  if (result.square_pixels) result.K_sd[0] = result.K_sd[1] * K.at<double>(0, 0) / K.at<double>(1, 1);
  for (int i = 0; i < 5; ++i) result.distortion_sd[static_cast<std::size_t>(i)] = fit.sd.at<double>(i + 4);
  progress.end();
  for (int i = 0; i < 9; ++i) result.K[static_cast<std::size_t>(i)] = K.at<double>(i / 3, i % 3);
  for (int i = 0; i < 5; ++i) result.distortion[static_cast<std::size_t>(i)] = distortion.at<double>(i);
  for (std::size_t k = 0; k < used.size(); ++k) {
    CalibrationView& view = result.views[used[k]];
    view.rms_px = view_rms[k];
    Eigen::Vector3d rvec, tvec;
    cv::cv2eigen(rvecs[k], rvec);
    cv::cv2eigen(tvecs[k], tvec);
    view.camera_from_board = Rigid3::from_rotation_matrix(rotation_from_angle_axis(rvec), tvec);
  }
  return result;
}

nlohmann::json calibration_to_json(const CameraCalibration& c) {
  nlohmann::json views = nlohmann::json::array();
  for (const CalibrationView& v : c.views) {
    nlohmann::json view = {{"name", v.name}, {"found", v.found}};
    if (v.found) {
      view["rms_px"] = v.rms_px;
      const auto m = v.camera_from_board.to_row_major16();
      view["T_camera_board"] = std::vector<double>(m.begin(), m.end());
    }
    views.push_back(std::move(view));
  }
  return {{"width", c.width}, {"height", c.height}, {"K", c.K}, {"distortion", c.distortion},
          {"rms_px", c.rms_px}, {"coverage", c.coverage}, {"K_sd", c.K_sd}, {"distortion_sd", c.distortion_sd},
          {"distortion_model", c.distortion_model}, {"aspect_ratio", c.aspect_ratio}, {"views", views}, {"warnings", c.warnings}};
}

}  // namespace skinmap
