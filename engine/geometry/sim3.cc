#include "engine/geometry/sim3.h"

#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/SVD>

#include "engine/core/error.h"
#include "engine/core/format.h"
#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

constexpr const char* kFromMatrix = "build a similarity transform from a 4x4 matrix";
constexpr const char* kAlign = "align point sets (Umeyama)";

// Relative spread below which a point set counts as a line: far below any measured
// trajectory, far above the rounding left by points computed exactly on a line.
constexpr double kCollinearRatio = 1e-8;

void check_not_degenerate(const std::vector<Eigen::Vector3d>& points, const char* name) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  // Singular values of the scatter are the squared spreads along the principal axes.
  const Eigen::Vector3d spread =
      Eigen::JacobiSVD<Eigen::Matrix3d>(scatter).singularValues().cwiseSqrt();
  const double scale_of_coordinates = 1.0 + mean.cwiseAbs().maxCoeff();
  if (spread(0) <= 1e-12 * scale_of_coordinates) {
    throw Error(ErrorKind::kInvalidArgument, kAlign, name,
                "all points coincide, so no rotation or scale can be determined");
  }
  if (spread(1) <= kCollinearRatio * spread(0)) {
    throw Error(ErrorKind::kInvalidArgument, kAlign, name,
                "all points lie on one line, so the rotation about that line is undetermined");
  }
}

}  // namespace

Sim3 Sim3::operator*(const Sim3& rhs) const {
  return Sim3{scale * rhs.scale,
              Rigid3{(rigid.rotation * rhs.rigid.rotation).normalized(),
                     scale * (rigid.rotation * rhs.rigid.translation) + rigid.translation}};
}

Sim3 Sim3::inverse() const {
  const Eigen::Quaterniond inverse_rotation = rigid.rotation.conjugate();
  const double inverse_scale = 1.0 / scale;
  return Sim3{inverse_scale,
              Rigid3{inverse_rotation, -inverse_scale * (inverse_rotation * rigid.translation)}};
}

Eigen::Matrix4d Sim3::to_matrix4() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rigid.rotation_matrix();
  m.topRightCorner<3, 1>() = rigid.translation;
  return m;
}

std::array<double, 16> Sim3::to_row_major16() const {
  const Eigen::Matrix4d m = to_matrix4();
  std::array<double, 16> values{};
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) values[static_cast<std::size_t>(4 * r + c)] = m(r, c);
  }
  return values;
}

Sim3 Sim3::from_matrix4(const Eigen::Matrix4d& m, double tolerance) {
  if (!m.allFinite()) {
    throw Error(ErrorKind::kInvalidArgument, kFromMatrix, "",
                "the matrix has a non-finite entry (NaN or infinity)");
  }
  const Eigen::RowVector4d last = m.row(3);
  if (!((last - Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0)).cwiseAbs().maxCoeff() <= tolerance)) {
    throw Error(ErrorKind::kInvalidArgument, kFromMatrix, "",
                "the last row is [" + format_number(last(0)) + " " + format_number(last(1)) +
                    " " + format_number(last(2)) + " " + format_number(last(3)) +
                    "], expected [0 0 0 1]");
  }
  const Eigen::Matrix3d a = m.topLeftCorner<3, 3>();
  const Eigen::Vector3d norms = a.colwise().norm().transpose();
  const double det = a.determinant();
  if (!(norms.minCoeff() > 0.0) || det == 0.0) {
    throw Error(ErrorKind::kInvalidArgument, kFromMatrix, "",
                "the top-left 3x3 is singular, so the scale is not positive");
  }
  if (det < 0.0) {
    throw Error(ErrorKind::kInvalidArgument, kFromMatrix, "",
                "the top-left 3x3 has a negative determinant (" + format_number(det) +
                    "): a reflection or negative scale, not a similarity");
  }
  const double scale = std::cbrt(det);
  if ((norms.array() / scale - 1.0).abs().maxCoeff() > tolerance) {
    throw Error(ErrorKind::kInvalidArgument, kFromMatrix, "",
                "the scale is not uniform (column norms " + format_number(norms(0)) + ", " +
                    format_number(norms(1)) + ", " + format_number(norms(2)) + ")");
  }
  std::string why;
  if (!is_rotation(a / scale, tolerance, &why)) {
    throw Error(ErrorKind::kInvalidArgument, kFromMatrix, "",
                "the top-left 3x3 divided by its scale " + format_number(scale) + " is " + why);
  }
  return Sim3{scale, Rigid3::from_rotation_matrix(nearest_rotation(a / scale),
                                                  m.topRightCorner<3, 1>())};
}

Sim3 Sim3::from_row_major16(const double* values, std::size_t count, double tolerance) {
  return from_matrix4(matrix4_from_row_major16(values, count, kFromMatrix), tolerance);
}

Sim3 Sim3::from_row_major16(const std::array<double, 16>& values, double tolerance) {
  return from_row_major16(values.data(), values.size(), tolerance);
}

Sim3 Sim3::from_row_major16(const std::vector<double>& values, double tolerance) {
  return from_row_major16(values.data(), values.size(), tolerance);
}

Sim3 align_umeyama(const std::vector<Eigen::Vector3d>& source,
                   const std::vector<Eigen::Vector3d>& target, bool with_scale) {
  if (source.size() != target.size()) {
    throw Error(ErrorKind::kInvalidArgument, kAlign, "source, target",
                "the point sets differ in size (" + std::to_string(source.size()) + " and " +
                    std::to_string(target.size()) + "); they must be pairs");
  }
  if (source.size() < 3) {
    throw Error(ErrorKind::kInvalidArgument, kAlign, "source, target",
                "need at least 3 point pairs, got " + std::to_string(source.size()));
  }
  for (std::size_t i = 0; i < source.size(); ++i) {
    if (!source[i].allFinite() || !target[i].allFinite()) {
      throw Error(ErrorKind::kInvalidArgument, kAlign, "pair " + std::to_string(i),
                  "a point has a non-finite coordinate (NaN or infinity)");
    }
  }
  check_not_degenerate(source, "source");
  check_not_degenerate(target, "target");

  const double n = static_cast<double>(source.size());
  Eigen::Vector3d mean_source = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_target = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < source.size(); ++i) {
    mean_source += source[i];
    mean_target += target[i];
  }
  mean_source /= n;
  mean_target /= n;

  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // target-by-source
  double source_variance = 0.0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    const Eigen::Vector3d x = source[i] - mean_source;
    covariance += (target[i] - mean_target) * x.transpose();
    source_variance += x.squaredNorm();
  }
  covariance /= n;
  source_variance /= n;

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  if (d(1) <= kCollinearRatio * d(0)) {
    // Both sets are spread out, yet uncorrelated: no rotation maps one onto the other.
    throw Error(ErrorKind::kInvalidArgument, kAlign, "source, target",
                "the point sets are not related by a rotation (their cross-covariance has "
                "rank < 2); check that the pairs correspond");
  }
  Eigen::Vector3d sign(1.0, 1.0, 1.0);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) sign(2) = -1.0;
  const Eigen::Matrix3d rotation =
      svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  const double scale = with_scale ? d.dot(sign) / source_variance : 1.0;
  return Sim3{scale, Rigid3::from_rotation_matrix(
                         rotation, mean_target - scale * (rotation * mean_source))};
}

}  // namespace skinmap
