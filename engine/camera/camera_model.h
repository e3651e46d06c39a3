// Pinhole camera with OpenCV's distortion model [k1, k2, p1, p2, k3].
//
// Conventions (OpenCV): camera frame x right, y down, z along the optical axis; pixel
// (0, 0) is the centre of the first pixel. For a point (X, Y, Z), Z > 0:
//   x = X/Z, y = Y/Z, r2 = x^2 + y^2, radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2),  yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx xd + skew yd + cx,                    v = fy yd + cy
// "Normalized" coordinates are (x, y) (undistorted) or (xd, yd) (distorted).
// A CameraModel is an immutable value: concurrent use from several threads is safe.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace skinmap {

class ProblemList;

class CameraModel {
 public:
  // `k_row_major9` is K as the session format writes it; `distortion` holds 0, 4 or 5
  // coefficients (missing ones are 0). Throws Error(kInvalidArgument) whose location is
  // the offending field under `json_pointer` ("/camera/K/0", "/camera/distortion",
  // "/camera/width") when the model cannot work: wrong sizes, non-finite numbers, a K
  // that is not [fx s cx; 0 fy cy; 0 0 1], fx or fy <= 0, or a size <= 0.
  // Plausibility (field of view, principal point...) is check_plausible_intrinsics' job.
  static CameraModel from_k(const std::vector<double>& k_row_major9,
                            const std::vector<double>& distortion, int width, int height,
                            const std::string& json_pointer = "/camera");

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  double skew() const { return skew_; }  // K[0][1]
  // Always 5 coefficients [k1, k2, p1, p2, k3].
  const std::array<double, 5>& distortion() const { return distortion_; }
  bool has_distortion() const;

  Eigen::Matrix3d K() const;
  std::array<double, 9> k_row_major9() const;

  // The pixel where a point in camera coordinates (mm) appears; nullopt when it is not
  // in front of the camera (z <= 0) or not finite. Points far outside the field of view
  // of a strongly distorted camera can fold back into the image, as with OpenCV;
  // callers that care check the angle to the optical axis themselves.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_camera) const;
  // Undistorted normalized -> pixel (distortion, then K).
  Eigen::Vector2d normalized_to_pixel(const Eigen::Vector2d& undistorted) const;

  Eigen::Vector2d distort_normalized(const Eigen::Vector2d& undistorted) const;
  // Inverse of distort_normalized by damped Newton iteration from the distorted point,
  // stopping when a step is below 1e-12 (normalized units, i.e. ~1e-9 px) or after 30
  // iterations. Where the distortion map is invertible the result is accurate to
  // ~1e-12, far better than cv::undistortPoints' default 5 fixed-point iterations.
  // `converged` (optional) is set false when the iteration did not converge or the
  // solution lies where the map folds over (Jacobian determinant <= 0: far outside the
  // calibrated field, where a pixel has several preimages); the best iterate is
  // returned then.
  Eigen::Vector2d undistort_normalized(const Eigen::Vector2d& distorted,
                                       bool* converged = nullptr) const;

  // Pixel -> undistorted normalized coordinates (K^-1, then undistortion).
  Eigen::Vector2d pixel_to_normalized(const Eigen::Vector2d& pixel, bool* converged = nullptr) const;
  // Pixel -> unit ray in the camera frame (z > 0).
  Eigen::Vector3d unproject(const Eigen::Vector2d& pixel, bool* converged = nullptr) const;
  // The pixels an ideal pinhole camera with the same K would see (distortion removed),
  // as cv::undistortPoints(pixels, K, dist, noArray(), K) but converged.
  std::vector<Eigen::Vector2d> undistort_pixels(const std::vector<Eigen::Vector2d>& pixels) const;

  // True when margin <= u <= width - 1 - margin and the same for v (pixel centres).
  bool in_image(const Eigen::Vector2d& pixel, double margin = 0.0) const;

 private:
  CameraModel() = default;
  // d(distorted)/d(undistorted) at `undistorted`.
  Eigen::Matrix2d distortion_jacobian(const Eigen::Vector2d& undistorted) const;

  int width_ = 0;
  int height_ = 0;
  double fx_ = 1.0;
  double fy_ = 1.0;
  double cx_ = 0.0;
  double cy_ = 0.0;
  double skew_ = 0.0;
  std::array<double, 5> distortion_{};
};

// Records in `problems` every way in which a K (row-major 9 numbers) is implausible for a
// real camera, each at json_pointer + "/index" of the entry to fix ("/camera/K/0"), or
// at json_pointer itself for a wrong count: last row not 0 0 1 (and K[1][0] not 0), fx or
// fy <= 0, fx/fy outside [0.5, 2], |skew| >= 0.1 fx, principal point outside
// [0, width] x [0, height], horizontal field of view 2 atan(width / 2 fx) outside
// [1, 170] degrees. Checks needing the image size are skipped when it is not positive
// (the size is validated, and reported, where it is read).
void check_plausible_intrinsics(const std::vector<double>& k_row_major9, int width, int height,
                                const std::string& json_pointer, ProblemList& problems);

// Records a problem unless `distortion` has 0, 4 or 5 finite coefficients, each with
// |k| < 10 (a sanity bound: real lenses stay well below it).
void check_distortion(const std::vector<double>& distortion, const std::string& json_pointer,
                      ProblemList& problems);

}  // namespace skinmap
