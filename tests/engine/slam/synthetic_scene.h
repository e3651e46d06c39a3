// A small synthetic skin scene for the SLAM geometry tests: points on a gently curved
// surface 27.5 mm below cameras sweeping along x, as the probe camera does.
#pragma once

#include <random>
#include <vector>

#include <Eigen/Core>

#include "engine/geometry/rigid3.h"

namespace skinmap::testing {

inline Eigen::Matrix3d rig_K() {
  Eigen::Matrix3d K;
  K << 617, 0, 320, 0, 617, 240, 0, 0, 1;
  return K;
}

// Camera i at x = 1.5 i mm, looking down +z at the skin, slightly tilted.
inline Rigid3 sweep_camera(int i) {
  const double tilt = 0.02 * std::sin(0.7 * i);
  Rigid3 world_from_camera;
  world_from_camera.rotation = Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.01 * i, Eigen::Vector3d::UnitZ());
  world_from_camera.translation = Eigen::Vector3d(1.5 * i, 0.2 * std::sin(0.5 * i), 0.0);
  return world_from_camera.inverse();
}

inline std::vector<Eigen::Vector3d> skin_points(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(-12.0, 22.0), y(-9.0, 9.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) {
    const double px = x(rng), py = y(rng);
    points.emplace_back(px, py, 27.5 + 0.8 * std::sin(0.2 * px) * std::cos(0.15 * py));
  }
  return points;
}

}  // namespace skinmap::testing
