#include "engine/camera/camera_model.h"

#include <cmath>
#include <cstdio>

#include "engine/core/error.h"
#include "engine/core/format.h"
#include "engine/core/problems.h"
#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

constexpr const char* kBuild = "build a camera model";
constexpr const char* kKEntryNames[9] = {"fx (K[0][0])", "skew (K[0][1])", "cx (K[0][2])",
                                         "K[1][0]",      "fy (K[1][1])",   "cy (K[1][2])",
                                         "K[2][0]",      "K[2][1]",        "K[2][2]"};
// JSON writers print 0 and 1 exactly; this only forgives rounding in computed K.
constexpr double kStructureTolerance = 1e-9;

std::string index_pointer(const std::string& pointer, std::size_t index) {
  return pointer + "/" + std::to_string(index);
}

// Why a K entry breaks the [fx s cx; 0 fy cy; 0 0 1] structure, or "" when it does not.
std::string structure_problem(std::size_t index, double value) {
  const double expected = index == 8 ? 1.0 : 0.0;
  if ((index == 3 || index >= 6) && !(std::abs(value - expected) <= kStructureTolerance)) {
    return std::string(kKEntryNames[index]) + " must be " + format_number(expected) +
           " (K is [fx s cx; 0 fy cy; 0 0 1]), got " + format_number(value);
  }
  return "";
}

constexpr int kMaxUndistortIterations = 30;
constexpr double kStepTolerance = 1e-12;

}  // namespace

CameraModel CameraModel::from_k(const std::vector<double>& k_row_major9,
                                const std::vector<double>& distortion, int width, int height,
                                const std::string& json_pointer) {
  if (width <= 0) {
    throw Error(ErrorKind::kInvalidArgument, kBuild, json_pointer + "/width",
                "the width must be a positive number of pixels, got " + std::to_string(width));
  }
  if (height <= 0) {
    throw Error(ErrorKind::kInvalidArgument, kBuild, json_pointer + "/height",
                "the height must be a positive number of pixels, got " + std::to_string(height));
  }
  const std::string k_pointer = json_pointer + "/K";
  if (k_row_major9.size() != 9) {
    throw Error(ErrorKind::kInvalidArgument, kBuild, k_pointer,
                "K must have 9 numbers (3x3, row-major), got " +
                    std::to_string(k_row_major9.size()));
  }
  for (std::size_t i = 0; i < 9; ++i) {
    const double value = k_row_major9[i];
    if (!std::isfinite(value)) {
      throw Error(ErrorKind::kInvalidArgument, kBuild, index_pointer(k_pointer, i),
                  std::string(kKEntryNames[i]) + " is not a finite number");
    }
    const std::string why = structure_problem(i, value);
    if (!why.empty()) {
      throw Error(ErrorKind::kInvalidArgument, kBuild, index_pointer(k_pointer, i), why);
    }
  }
  for (std::size_t i : {std::size_t{0}, std::size_t{4}}) {
    if (!(k_row_major9[i] > 0.0)) {
      throw Error(ErrorKind::kInvalidArgument, kBuild, index_pointer(k_pointer, i),
                  std::string(kKEntryNames[i]) + " must be positive, got " +
                      format_number(k_row_major9[i]));
    }
  }
  const std::string d_pointer = json_pointer + "/distortion";
  if (distortion.size() != 0 && distortion.size() != 4 && distortion.size() != 5) {
    throw Error(ErrorKind::kInvalidArgument, kBuild, d_pointer,
                "expected 0, 4 or 5 coefficients [k1, k2, p1, p2, k3], got " +
                    std::to_string(distortion.size()));
  }
  CameraModel camera;
  for (std::size_t i = 0; i < distortion.size(); ++i) {
    if (!std::isfinite(distortion[i])) {
      throw Error(ErrorKind::kInvalidArgument, kBuild, index_pointer(d_pointer, i),
                  "the coefficient is not a finite number");
    }
    camera.distortion_[i] = distortion[i];
  }
  camera.width_ = width;
  camera.height_ = height;
  camera.fx_ = k_row_major9[0];
  camera.skew_ = k_row_major9[1];
  camera.cx_ = k_row_major9[2];
  camera.fy_ = k_row_major9[4];
  camera.cy_ = k_row_major9[5];
  return camera;
}

bool CameraModel::has_distortion() const {
  for (double k : distortion_) {
    if (k != 0.0) return true;
  }
  return false;
}

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fx_, skew_, cx_, 0.0, fy_, cy_, 0.0, 0.0, 1.0;
  return k;
}

std::array<double, 9> CameraModel::k_row_major9() const {
  return {fx_, skew_, cx_, 0.0, fy_, cy_, 0.0, 0.0, 1.0};
}

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& p_camera) const {
  if (!p_camera.allFinite() || !(p_camera.z() > 0.0)) return std::nullopt;
  return normalized_to_pixel(p_camera.head<2>() / p_camera.z());
}

Eigen::Vector2d CameraModel::normalized_to_pixel(const Eigen::Vector2d& undistorted) const {
  const Eigen::Vector2d d = distort_normalized(undistorted);
  return {fx_ * d.x() + skew_ * d.y() + cx_, fy_ * d.y() + cy_};
}

Eigen::Vector2d CameraModel::distort_normalized(const Eigen::Vector2d& undistorted) const {
  const auto& [k1, k2, p1, p2, k3] = distortion_;
  const double x = undistorted.x();
  const double y = undistorted.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + ((k3 * r2 + k2) * r2 + k1) * r2;
  return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
          y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

Eigen::Matrix2d CameraModel::distortion_jacobian(const Eigen::Vector2d& undistorted) const {
  const auto& [k1, k2, p1, p2, k3] = distortion_;
  const double x = undistorted.x();
  const double y = undistorted.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + ((k3 * r2 + k2) * r2 + k1) * r2;
  const double d_radial = (3.0 * k3 * r2 + 2.0 * k2) * r2 + k1;  // d radial / d r2
  const double cross = 2.0 * x * y * d_radial + 2.0 * p1 * x + 2.0 * p2 * y;
  Eigen::Matrix2d j;
  j << radial + 2.0 * x * x * d_radial + 2.0 * p1 * y + 6.0 * p2 * x, cross,
       cross, radial + 2.0 * y * y * d_radial + 6.0 * p1 * y + 2.0 * p2 * x;
  return j;
}

Eigen::Vector2d CameraModel::undistort_normalized(const Eigen::Vector2d& distorted,
                                                  bool* converged) const {
  if (converged) *converged = distorted.allFinite();
  if (!has_distortion() || !distorted.allFinite()) return distorted;

  // Newton converges quadratically where fixed-point iteration (OpenCV's) crawls at
  // the image corners of a strongly distorted lens; halving the step keeps it from
  // overshooting where the map is strongly curved.
  Eigen::Vector2d x = distorted;
  double residual = (distort_normalized(x) - distorted).norm();
  bool done = residual == 0.0;
  for (int iteration = 0; !done && iteration < kMaxUndistortIterations; ++iteration) {
    const Eigen::Matrix2d j = distortion_jacobian(x);
    const double det = j.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-300) break;
    Eigen::Vector2d step = j.inverse() * (distort_normalized(x) - distorted);
    Eigen::Vector2d candidate = x - step;
    double candidate_residual = (distort_normalized(candidate) - distorted).norm();
    for (int halving = 0; halving < 20 && !(candidate_residual < residual); ++halving) {
      step *= 0.5;
      candidate = x - step;
      candidate_residual = (distort_normalized(candidate) - distorted).norm();
    }
    // Rounding can stall the residual at the solution; a tiny step still counts.
    if (candidate_residual <= residual) {
      x = candidate;
      residual = candidate_residual;
    }
    done = step.norm() <= kStepTolerance || residual == 0.0;
  }
  if (converged) *converged = done && distortion_jacobian(x).determinant() > 0.0;
  return x;
}

Eigen::Vector2d CameraModel::pixel_to_normalized(const Eigen::Vector2d& pixel,
                                                 bool* converged) const {
  const double yd = (pixel.y() - cy_) / fy_;
  const double xd = (pixel.x() - cx_ - skew_ * yd) / fx_;
  return undistort_normalized({xd, yd}, converged);
}

Eigen::Vector3d CameraModel::unproject(const Eigen::Vector2d& pixel, bool* converged) const {
  const Eigen::Vector2d n = pixel_to_normalized(pixel, converged);
  return Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
}

std::vector<Eigen::Vector2d> CameraModel::undistort_pixels(
    const std::vector<Eigen::Vector2d>& pixels) const {
  std::vector<Eigen::Vector2d> ideal;
  ideal.reserve(pixels.size());
  for (const auto& pixel : pixels) {
    const Eigen::Vector2d n = pixel_to_normalized(pixel);
    ideal.emplace_back(fx_ * n.x() + skew_ * n.y() + cx_, fy_ * n.y() + cy_);
  }
  return ideal;
}

bool CameraModel::in_image(const Eigen::Vector2d& pixel, double margin) const {
  return pixel.x() >= margin && pixel.y() >= margin &&
         pixel.x() <= width_ - 1 - margin && pixel.y() <= height_ - 1 - margin;
}

void check_plausible_intrinsics(const std::vector<double>& k, int width, int height,
                                const std::string& json_pointer, ProblemList& problems) {
  if (k.size() != 9) {
    problems.add(json_pointer, "K must have 9 numbers (3x3, row-major), got " +
                                   std::to_string(k.size()));
    return;
  }
  bool all_finite = true;
  for (std::size_t i = 0; i < 9; ++i) {
    if (!std::isfinite(k[i])) {
      problems.add(index_pointer(json_pointer, i),
                   std::string(kKEntryNames[i]) + " is not a finite number");
      all_finite = false;
    }
  }
  if (!all_finite) return;
  for (std::size_t i = 0; i < 9; ++i) {
    std::string why = structure_problem(i, k[i]);
    if (!why.empty()) problems.add(index_pointer(json_pointer, i), std::move(why));
  }
  const double fx = k[0], skew = k[1], cx = k[2], fy = k[4], cy = k[5];
  if (!(fx > 0.0)) {
    problems.add(index_pointer(json_pointer, 0),
                 "fx (K[0][0]) must be positive, got " + format_number(fx));
  }
  if (!(fy > 0.0)) {
    problems.add(index_pointer(json_pointer, 4),
                 "fy (K[1][1]) must be positive, got " + format_number(fy));
  }
  if (fx > 0.0 && fy > 0.0) {
    const double aspect = fx / fy;
    if (aspect < 0.5 || aspect > 2.0) {
      problems.add(index_pointer(json_pointer, 4),
                   "fx/fy is " + format_number(aspect) +
                       ", outside [0.5, 2]; pixels are close to square on real cameras");
    }
  }
  if (fx > 0.0 && !(std::abs(skew) < 0.1 * fx)) {
    problems.add(index_pointer(json_pointer, 1),
                 "skew (K[0][1]) is " + format_number(skew) + ", not small against fx " +
                     format_number(fx) + " (expected |skew| < 0.1 fx, usually 0)");
  }
  if (width <= 0 || height <= 0) return;
  if (cx < 0.0 || cx > width) {
    problems.add(index_pointer(json_pointer, 2),
                 "cx (K[0][2]) is " + format_number(cx) + ", outside the image [0, " +
                     std::to_string(width) + "]");
  }
  if (cy < 0.0 || cy > height) {
    problems.add(index_pointer(json_pointer, 5),
                 "cy (K[1][2]) is " + format_number(cy) + ", outside the image [0, " +
                     std::to_string(height) + "]");
  }
  if (fx > 0.0) {
    const double fov_deg = rad_to_deg(2.0 * std::atan(0.5 * width / fx));
    if (fov_deg < 1.0 || fov_deg > 170.0) {
      problems.add(index_pointer(json_pointer, 0),
                   "the horizontal field of view is " + format_number(fov_deg) +
                       " degrees (fx " + format_number(fx) + ", width " +
                       std::to_string(width) + "), outside [1, 170]; is fx in pixels?");
    }
  }
}

void check_distortion(const std::vector<double>& distortion, const std::string& json_pointer,
                      ProblemList& problems) {
  if (distortion.size() != 0 && distortion.size() != 4 && distortion.size() != 5) {
    problems.add(json_pointer, "expected 0, 4 or 5 coefficients [k1, k2, p1, p2, k3], got " +
                                   std::to_string(distortion.size()));
    return;
  }
  for (std::size_t i = 0; i < distortion.size(); ++i) {
    const double value = distortion[i];
    if (!std::isfinite(value)) {
      problems.add(index_pointer(json_pointer, i), "the coefficient is not a finite number");
    } else if (!(std::abs(value) < 10.0)) {
      problems.add(index_pointer(json_pointer, i),
                   "the coefficient " + format_number(value) +
                       " is beyond the sanity bound |k| < 10 of real lenses");
    }
  }
}

}  // namespace skinmap
