// The reprojection residual shared by bundle adjustment and pose refinement (internal:
// pulls in Ceres). A camera is 6 numbers: angle-axis rotation and translation of
// camera_from_world; the minimal rotation parameterization of the issue.
#pragma once

#include <array>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Core>

#include "engine/geometry/rigid3.h"

namespace skinmap::slam_detail {

struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& observed_px, const Eigen::Matrix3d& camera_matrix)
      : observed(observed_px), K(camera_matrix) {}

  template <typename T>
  bool operator()(const T* camera, const T* point, T* residual) const {
    T p[3];
    ceres::AngleAxisRotatePoint(camera, point, p);
    p[0] += camera[3];
    p[1] += camera[4];
    p[2] += camera[5];
    // A point drifting behind the camera gets a large but finite residual rather than a
    // division blow-up; the robust loss then caps its pull.
    const T z = p[2] > T(1e-6) ? p[2] : T(1e-6);
    const T x = p[0] / z, y = p[1] / z;
    residual[0] = T(K(0, 0)) * x + T(K(0, 1)) * y + T(K(0, 2)) - T(observed.x());
    residual[1] = T(K(1, 1)) * y + T(K(1, 2)) - T(observed.y());
    return true;
  }

  static ceres::CostFunction* create(const Eigen::Vector2d& observed, const Eigen::Matrix3d& K) {
    return new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 3>(new ReprojectionCost(observed, K));
  }

  Eigen::Vector2d observed;
  Eigen::Matrix3d K;
};

inline std::array<double, 6> camera_parameters(const Rigid3& camera_from_world) {
  std::array<double, 6> c{};
  const Eigen::Quaterniond& q = camera_from_world.rotation;
  const double quaternion[4] = {q.w(), q.x(), q.y(), q.z()};
  ceres::QuaternionToAngleAxis(quaternion, c.data());
  for (int i = 0; i < 3; ++i) c[3 + static_cast<std::size_t>(i)] = camera_from_world.translation[i];
  return c;
}

inline Rigid3 camera_from_parameters(const std::array<double, 6>& c) {
  double quaternion[4];
  ceres::AngleAxisToQuaternion(c.data(), quaternion);
  Rigid3 pose;
  pose.rotation = Eigen::Quaterniond(quaternion[0], quaternion[1], quaternion[2], quaternion[3]).normalized();
  pose.translation = Eigen::Vector3d(c[3], c[4], c[5]);
  return pose;
}

}  // namespace skinmap::slam_detail
