// The three energies of thesis 2.3 as Ceres residuals on one camera pose (internal:
// pulls in Ceres). The pose is slam_detail's 6 numbers: angle-axis rotation and
// translation of camera_from_world. Each residual is whitened by its spread, so the
// solver's covariance is in absolute units.
#pragma once

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>
#include <ceres/rotation.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "engine/geometry/rigid3.h"

namespace skinmap::fusion_detail {

using Interpolator = ceres::BiCubicInterpolator<ceres::Grid2D<double>>;

// x_world -> R_i^T (x - t_i) applied to a camera-frame point: where a point fixed on the
// probe (camera frame) lies in the world for the pose being solved.
template <typename T>
void world_from_camera_point(const T* camera, const Eigen::Vector3d& in_camera, T* world) {
  const T shifted[3] = {T(in_camera.x()) - camera[3], T(in_camera.y()) - camera[4], T(in_camera.z()) - camera[5]};
  const T inverse[3] = {-camera[0], -camera[1], -camera[2]};
  ceres::AngleAxisRotatePoint(inverse, shifted, world);
}

template <typename T>
void apply(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const T* x, T* y) {
  for (int r = 0; r < 3; ++r) y[r] = T(R(r, 0)) * x[0] + T(R(r, 1)) * x[1] + T(R(r, 2)) * x[2] + T(t[r]);
}

// E_reproj: a tracked map point, held fixed, against its ideal pixel.
struct FixedPointReprojectionCost {
  template <typename T>
  bool operator()(const T* camera, T* residual) const {
    const T x[3] = {T(point.x()), T(point.y()), T(point.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(camera, x, p);
    p[0] += camera[3];
    p[1] += camera[4];
    p[2] += camera[5];
    const T z = p[2] > T(1e-6) ? p[2] : T(1e-6);
    const T u = p[0] / z, v = p[1] / z;
    residual[0] = (T(K(0, 0)) * u + T(K(0, 1)) * v + T(K(0, 2)) - T(observed.x())) * T(inverse_sigma);
    residual[1] = (T(K(1, 1)) * v + T(K(1, 2)) - T(observed.y())) * T(inverse_sigma);
    return true;
  }
  Eigen::Vector3d point;
  Eigen::Vector2d observed;
  Eigen::Matrix3d K;
  double inverse_sigma = 1.0;
};

// E_prior: the probe's motion from the previous image to this one (in the previous
// image's frame) against the constant-velocity prediction.
struct MotionPriorCost {
  template <typename T>
  bool operator()(const T* camera, T* residual) const {
    // previous_image_from_image = previous_image_from_world * world_from_camera * camera_from_image.
    T origin_world[3];
    world_from_camera_point(camera, camera_from_image.translation, origin_world);
    T t[3];
    apply(previous_from_world.rotation_matrix(), previous_from_world.translation, origin_world, t);
    const T inverse[3] = {-camera[0], -camera[1], -camera[2]};
    T world_from_camera_q[4], a[4], b[4], c[4];
    ceres::AngleAxisToQuaternion(inverse, world_from_camera_q);
    const Eigen::Quaterniond& qa = previous_from_world.rotation;
    const Eigen::Quaterniond& qc = camera_from_image.rotation;
    const T previous_q[4] = {T(qa.w()), T(qa.x()), T(qa.y()), T(qa.z())};
    const T image_q[4] = {T(qc.w()), T(qc.x()), T(qc.y()), T(qc.z())};
    ceres::QuaternionProduct(previous_q, world_from_camera_q, a);
    ceres::QuaternionProduct(a, image_q, b);
    ceres::QuaternionToAngleAxis(b, c);
    for (int k = 0; k < 3; ++k) {
      residual[k] = (t[k] - T(predicted_translation[k])) * T(inverse_sigma_translation);
      residual[3 + k] = (c[k] - T(predicted_rotation[k])) * T(inverse_sigma_rotation);
    }
    return true;
  }
  Rigid3 previous_from_world;  // previous image frame from world (fixed)
  Rigid3 camera_from_image;
  Eigen::Vector3d predicted_translation;
  Eigen::Vector3d predicted_rotation;  // angle-axis
  double inverse_sigma_translation = 1.0;
  double inverse_sigma_rotation = 1.0;
};

// E_us: one pixel of the current image's central region, projected into the previous
// image's plane (its elevational coordinate dropped) and compared with the previous
// image there. Outside the previous image the difference is the fixed `outside_grey`.
struct UltrasoundRegularityCost {
  template <typename T>
  bool operator()(const T* camera, T* residual) const {
    T world[3], p[3];
    world_from_camera_point(camera, in_camera, world);
    apply(previous_from_world_R, previous_from_world_t, world, p);
    const T column = p[0] * T(1.0 / spacing_x), row = p[1] * T(1.0 / spacing_y);
    if (!(column >= T(0.0) && column <= T(width - 1) && row >= T(0.0) && row <= T(height - 1))) {
      residual[0] = T(outside_grey * inverse_scale);
      return true;
    }
    T value;
    interpolator->Evaluate(row, column, &value);
    residual[0] = (T(grey) - value) * T(inverse_scale);
    return true;
  }
  Eigen::Vector3d in_camera;  // the pixel's position on the probe
  double grey = 0.0;
  Eigen::Matrix3d previous_from_world_R;
  Eigen::Vector3d previous_from_world_t;
  const Interpolator* interpolator = nullptr;
  double spacing_x = 1.0, spacing_y = 1.0;
  int width = 0, height = 0;
  double outside_grey = 255.0;
  double inverse_scale = 1.0;
};

}  // namespace skinmap::fusion_detail
