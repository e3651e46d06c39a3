#include "engine/estimators/triangulation.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SVD>

namespace skinmap {

std::optional<Eigen::Vector3d> triangulate_point(const std::vector<Rigid3>& camera_from_world,
                                                 const std::vector<Eigen::Vector2d>& normalized) {
  const std::size_t n = camera_from_world.size();
  if (n < 2 || normalized.size() != n) return std::nullopt;
  Eigen::MatrixXd A(2 * n, 4);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Matrix<double, 3, 4> P;
    P.leftCols<3>() = camera_from_world[i].rotation_matrix();
    P.col(3) = camera_from_world[i].translation;
    A.row(2 * i) = normalized[i].x() * P.row(2) - P.row(0);
    A.row(2 * i + 1) = normalized[i].y() * P.row(2) - P.row(1);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h.w()) < 1e-12) return std::nullopt;  // a point at infinity: no parallax
  const Eigen::Vector3d point = h.head<3>() / h.w();
  if (!point.allFinite()) return std::nullopt;
  return point;
}

double parallax_deg(const Rigid3& first_camera_from_world, const Rigid3& second_camera_from_world,
                    const Eigen::Vector3d& point) {
  const Eigen::Vector3d a = (camera_centre(first_camera_from_world) - point).normalized();
  const Eigen::Vector3d b = (camera_centre(second_camera_from_world) - point).normalized();
  return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / M_PI;
}

}  // namespace skinmap
