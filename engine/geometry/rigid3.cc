#include "engine/geometry/rigid3.h"

#include <cmath>
#include <cstdio>

#include "engine/core/error.h"
#include "engine/core/format.h"
#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

constexpr const char* kFromMatrix = "build a rigid transform from a 4x4 matrix";

}  // namespace

Rigid3 Rigid3::from_rotation_matrix(const Eigen::Matrix3d& rotation,
                                    const Eigen::Vector3d& translation) {
  return Rigid3{Eigen::Quaterniond(rotation).normalized(), translation};
}

Rigid3 Rigid3::operator*(const Rigid3& rhs) const {
  // Renormalising here keeps long chains of compositions on the unit sphere.
  return Rigid3{(rotation * rhs.rotation).normalized(), rotation * rhs.translation + translation};
}

Rigid3 Rigid3::inverse() const {
  const Eigen::Quaterniond inverse_rotation = rotation.conjugate();
  return Rigid3{inverse_rotation, -(inverse_rotation * translation)};
}

Eigen::Matrix4d Rigid3::to_matrix4() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_matrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

std::array<double, 16> Rigid3::to_row_major16() const {
  const Eigen::Matrix4d m = to_matrix4();
  std::array<double, 16> values{};
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) values[static_cast<std::size_t>(4 * r + c)] = m(r, c);
  }
  return values;
}

Rigid3 Rigid3::from_matrix4(const Eigen::Matrix4d& m, double tolerance) {
  std::string why;
  if (!is_rigid_transform(m, tolerance, &why)) {
    throw Error(ErrorKind::kInvalidArgument, kFromMatrix, "", why);
  }
  return from_rotation_matrix(nearest_rotation(m.topLeftCorner<3, 3>()),
                              m.topRightCorner<3, 1>());
}

Eigen::Matrix4d matrix4_from_row_major16(const double* values) {
  // Eigen::Map of a row-major buffer avoids a hand-written index formula.
  return Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(values);
}

Eigen::Matrix4d matrix4_from_row_major16(const double* values, std::size_t count, const std::string& what) {
  if (values == nullptr || count != 16) {
    throw Error(ErrorKind::kInvalidArgument, what, "row-major numbers",
                "expected 16 numbers (a 4x4 matrix, row-major), got " + std::to_string(count));
  }
  return matrix4_from_row_major16(values);
}

Rigid3 Rigid3::from_row_major16(const double* values, std::size_t count, double tolerance) {
  return from_matrix4(matrix4_from_row_major16(values, count, kFromMatrix), tolerance);
}

Rigid3 Rigid3::from_row_major16(const std::array<double, 16>& values, double tolerance) {
  return from_row_major16(values.data(), values.size(), tolerance);
}

Rigid3 Rigid3::from_row_major16(const std::vector<double>& values, double tolerance) {
  return from_row_major16(values.data(), values.size(), tolerance);
}

bool is_rigid_transform(const Eigen::Matrix4d& m, double tolerance, std::string* why) {
  if (!m.allFinite()) {
    if (why) *why = "the matrix has a non-finite entry (NaN or infinity)";
    return false;
  }
  const Eigen::RowVector4d last = m.row(3);
  if (!((last - Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0)).cwiseAbs().maxCoeff() <= tolerance)) {
    if (why) {
      *why = "the last row is [" + format_number(last(0)) + " " + format_number(last(1)) + " " +
             format_number(last(2)) + " " + format_number(last(3)) +
             "], expected [0 0 0 1]";
    }
    return false;
  }
  std::string rotation_why;
  if (!is_rotation(m.topLeftCorner<3, 3>(), tolerance, &rotation_why)) {
    if (why) *why = "the rotation part (top-left 3x3) is " + rotation_why;
    return false;
  }
  return true;
}

double translation_distance(const Rigid3& a, const Rigid3& b) {
  return (a.translation - b.translation).norm();
}

double rotation_distance_deg(const Rigid3& a, const Rigid3& b) {
  return angle_between_deg(a.rotation, b.rotation);
}

Rigid3 interpolate(const Rigid3& a, const Rigid3& b, double s) {
  return Rigid3{a.rotation.slerp(s, b.rotation).normalized(),
                (1.0 - s) * a.translation + s * b.translation};
}

}  // namespace skinmap
