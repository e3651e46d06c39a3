// Rotations in 3D: exp/log maps, angle measures, projection onto SO(3), validation.
//
// Angle-axis vectors ("rotation vectors") are in radians, as in cv::Rodrigues: the
// direction is the axis and the norm is the angle. Reports use degrees (session format).
// All functions are pure and thread-safe.
#pragma once

#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace skinmap {

inline constexpr double kPi = 3.14159265358979323846;

constexpr double deg_to_rad(double degrees) { return degrees * (kPi / 180.0); }
constexpr double rad_to_deg(double radians) { return radians * (180.0 / kPi); }

// The cross-product matrix: hat(w) * v == w.cross(v).
Eigen::Matrix3d hat(const Eigen::Vector3d& w);

// Exp map: the rotation by |angle_axis| radians about angle_axis. Accurate to rounding
// for every angle, including 0.
Eigen::Matrix3d rotation_from_angle_axis(const Eigen::Vector3d& angle_axis);
Eigen::Quaterniond quaternion_from_angle_axis(const Eigen::Vector3d& angle_axis);

// Log map: the rotation vector with angle in [0, pi]. Goes through a quaternion
// (Shepperd's method) and atan2, so it stays accurate near 0 and near pi, where the
// trace/acos formula loses half the digits. At exactly pi the sign of the axis is
// arbitrary. `rotation` should be a rotation; small non-orthonormality is tolerated.
Eigen::Vector3d angle_axis_from_rotation(const Eigen::Matrix3d& rotation);
Eigen::Vector3d angle_axis_from_quaternion(const Eigen::Quaterniond& rotation);

// The angle in degrees, in [0, 180], of the relative rotation a^-1 * b. Accurate for
// tiny angles (atan2 on the quaternion, not acos of the trace).
double angle_between_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);
double angle_between_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// The proper rotation (det +1) nearest to `m` in the Frobenius norm, via SVD:
// U diag(1, 1, det(U V^T)) V^T. Used to clean up a rotation estimated linearly
// (from a homography, or after accumulating rounding). When m has rank < 2 the
// nearest rotation is not unique and one of them is returned.
// Throws Error(kInvalidArgument) when m has a non-finite entry.
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m);

// True when `m` is a proper rotation: every entry of m^T m - I within `tolerance` and
// det(m) > 0. Otherwise false and, when `why` is not null, sets it to what is wrong,
// phrased to follow "the matrix is ": "not orthonormal (...by how much...)",
// "a reflection, not a rotation (determinant -1)", "not finite (...)".
bool is_rotation(const Eigen::Matrix3d& m, double tolerance, std::string* why);

}  // namespace skinmap
