// Rigid transforms of 3D space (rotation + translation), in millimetres.
//
// Naming: a Rigid3 called `b_from_a` maps coordinates in frame a into frame b,
// x_b = b_from_a * x_a. It is the session format's T_b_a, so `camera_from_image` holds
// T_camera_image and `world_from_camera` holds T_world_camera. Names chain like the
// matrices they stand for: world_from_image = world_from_camera * camera_from_image.
//
// Invariant: `rotation` is a unit quaternion. Every function here returns normalised
// quaternions; code that assigns the member directly must normalise it.
// Rigid3 is a plain value: copying is cheap and concurrent reads are safe.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace skinmap {

struct Rigid3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  static Rigid3 identity() { return Rigid3{}; }
  // `rotation` must be a proper rotation (check with is_rotation, or clean it up with
  // nearest_rotation); it is not validated here.
  static Rigid3 from_rotation_matrix(const Eigen::Matrix3d& rotation,
                                     const Eigen::Vector3d& translation);

  // Composition: (b_from_c * c_from_a) is b_from_a.
  Rigid3 operator*(const Rigid3& rhs) const;
  Rigid3 inverse() const;

  // A point: R x + t.
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation * point + translation;
  }
  // A direction or displacement: R v (translation does not apply).
  Eigen::Vector3d rotate(const Eigen::Vector3d& direction) const { return rotation * direction; }

  Eigen::Matrix3d rotation_matrix() const { return rotation.toRotationMatrix(); }
  Eigen::Matrix4d to_matrix4() const;
  // The session format's 16 numbers, row-major: translation at indices 3, 7, 11.
  std::array<double, 16> to_row_major16() const;

  // Throws Error(kInvalidArgument) naming why when `m` is not rigid within `tolerance`
  // (see is_rigid_transform). The rotation part is projected onto SO(3), so
  // inputs written with few digits give an exactly orthonormal result.
  static Rigid3 from_matrix4(const Eigen::Matrix4d& m, double tolerance = 1e-6);
  // The same, from 16 row-major numbers. The vector and pointer forms also throw
  // when there are not exactly 16 numbers.
  static Rigid3 from_row_major16(const std::array<double, 16>& values, double tolerance = 1e-6);
  static Rigid3 from_row_major16(const std::vector<double>& values, double tolerance = 1e-6);
  static Rigid3 from_row_major16(const double* values, std::size_t count,
                                 double tolerance = 1e-6);
};

// The 4x4 matrix as Eigen lays it out from 16 row-major numbers (no validation).
Eigen::Matrix4d matrix4_from_row_major16(const double* values);
// The same, after checking there are exactly 16 numbers; throws Error(kInvalidArgument)
// naming `what` otherwise.
Eigen::Matrix4d matrix4_from_row_major16(const double* values, std::size_t count, const std::string& what);

// True when `m` is a rigid transform: finite, last row 0 0 0 1 within `tolerance`,
// top-left 3x3 a proper rotation (see is_rotation). Otherwise false and, when `why` is
// not null, sets it to a sentence naming the first failure, for validators to report.
bool is_rigid_transform(const Eigen::Matrix4d& m, double tolerance, std::string* why);

// Distances between two poses of the same frame, for benchmarks: the Euclidean
// distance between the translations (mm), and the angle of a^-1 b's rotation (deg).
double translation_distance(const Rigid3& a, const Rigid3& b);
double rotation_distance_deg(const Rigid3& a, const Rigid3& b);

// Geodesic interpolation: slerp of the rotation, lerp of the translation. s = 0 gives
// a, s = 1 gives b; values outside [0, 1] extrapolate. Takes the shorter rotation arc.
Rigid3 interpolate(const Rigid3& a, const Rigid3& b, double s);

}  // namespace skinmap
