#include "engine/geometry/rotation.h"

#include <cmath>
#include <cstdio>

#include <Eigen/SVD>

#include "engine/core/error.h"
#include "engine/core/format.h"

namespace skinmap {
Eigen::Matrix3d hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0.0, -w.z(), w.y(),
       w.z(), 0.0, -w.x(),
       -w.y(), w.x(), 0.0;
  return m;
}

Eigen::Quaterniond quaternion_from_angle_axis(const Eigen::Vector3d& angle_axis) {
  const double angle = angle_axis.norm();
  // sin(angle/2)/angle has no cancellation; only angle == 0 needs the series.
  const double factor =
      angle < 1e-8 ? 0.5 - angle * angle / 48.0 : std::sin(0.5 * angle) / angle;
  const Eigen::Vector3d v = factor * angle_axis;
  return Eigen::Quaterniond(std::cos(0.5 * angle), v.x(), v.y(), v.z()).normalized();
}

Eigen::Matrix3d rotation_from_angle_axis(const Eigen::Vector3d& angle_axis) {
  return quaternion_from_angle_axis(angle_axis).toRotationMatrix();
}

Eigen::Vector3d angle_axis_from_quaternion(const Eigen::Quaterniond& rotation) {
  Eigen::Quaterniond q = rotation.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // the short way round: angle in [0, pi]
  const double n = q.vec().norm();
  // angle = 2 atan2(n, w); the factor angle/n tends to 2/w as n -> 0.
  const double factor = n < 1e-8 ? (2.0 / q.w()) * (1.0 - n * n / (3.0 * q.w() * q.w()))
                                 : 2.0 * std::atan2(n, q.w()) / n;
  return factor * q.vec();
}

Eigen::Vector3d angle_axis_from_rotation(const Eigen::Matrix3d& rotation) {
  // Eigen converts with Shepperd's method (largest diagonal pivot), stable near pi.
  return angle_axis_from_quaternion(Eigen::Quaterniond(rotation));
}

double angle_between_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const Eigen::Quaterniond relative = a.normalized().conjugate() * b.normalized();
  return rad_to_deg(2.0 * std::atan2(relative.vec().norm(), std::abs(relative.w())));
}

double angle_between_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return angle_between_deg(Eigen::Quaterniond(a), Eigen::Quaterniond(b));
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m) {
  if (!m.allFinite()) {
    throw Error(ErrorKind::kInvalidArgument, "find the nearest rotation", "3x3 matrix",
                "the matrix has a non-finite entry (NaN or infinity)");
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  // Flipping the axis of the smallest singular value turns a reflection into the
  // closest proper rotation (singular values are sorted in decreasing order).
  const double d = (u * v.transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return u * Eigen::Vector3d(1.0, 1.0, d).asDiagonal() * v.transpose();
}

bool is_rotation(const Eigen::Matrix3d& m, double tolerance, std::string* why) {
  if (!m.allFinite()) {
    if (why) *why = "not finite (it contains NaN or infinity)";
    return false;
  }
  const double deviation =
      (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = m.determinant();
  std::string reason;
  if (!(deviation <= tolerance)) {
    reason = "not orthonormal (an entry of R^T R - I is " + format_number(deviation) +
             ", tolerance " + format_number(tolerance) + ")";
  }
  if (det < 0.0) {
    if (!reason.empty()) reason += " and ";
    reason += "a reflection, not a rotation (determinant " + format_number(det) + ")";
  } else if (reason.empty() && !(det > 0.0)) {
    reason = "singular (determinant " + format_number(det) + ")";
  }
  if (reason.empty()) return true;
  if (why) *why = std::move(reason);
  return false;
}

}  // namespace skinmap
