#include "engine/estimators/absolute_pose.h"

#include <random>

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/estimators/triangulation.h"

namespace skinmap {
namespace {

Eigen::Matrix3d rig_K() {
  Eigen::Matrix3d K;
  K << 617, 0, 320, 0, 617, 240, 0, 0, 1;
  return K;
}

TEST(AbsolutePose, FindsThePoseAmongSixtyPercentOutliers) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> x(-12, 12), y(-9, 9), z(26, 29), u(0, 640), v(0, 480);
  std::normal_distribution<double> noise(0.0, 0.5);
  Rigid3 truth;
  truth.rotation = Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 2, 0.5).normalized());
  truth.translation = Eigen::Vector3d(1.0, -0.5, 0.8);
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> pixels;
  for (int i = 0; i < 250; ++i) {
    const Eigen::Vector3d X(x(rng), y(rng), z(rng));
    points.push_back(truth.inverse() * X);  // X is in the camera frame; store world points
    if (i < 100) {
      pixels.push_back((rig_K() * X).hnormalized() + Eigen::Vector2d(noise(rng), noise(rng)));
    } else {
      pixels.emplace_back(u(rng), v(rng));
    }
  }
  RansacOptions options;
  options.threshold_px = 2.0;
  const auto estimate = estimate_absolute_pose(points, pixels, rig_K(), options);
  ASSERT_TRUE(estimate);
  EXPECT_LT(translation_distance(estimate->camera_from_world, truth), 0.05);
  EXPECT_LT(rotation_distance_deg(estimate->camera_from_world, truth), 0.1);
  EXPECT_GE(estimate->inlier_count, 95);
  EXPECT_LE(estimate->inlier_count, 110);
  for (int i = 0; i < 100; ++i) EXPECT_TRUE(estimate->inliers[static_cast<std::size_t>(i)]) << i;
}

TEST(AbsolutePose, NeedsSixCorrespondencesAndEqualCounts) {
  const std::vector<Eigen::Vector3d> points(5, Eigen::Vector3d(0, 0, 27));
  const std::vector<Eigen::Vector2d> pixels(5, Eigen::Vector2d(320, 240));
  EXPECT_FALSE(estimate_absolute_pose(points, pixels, rig_K(), RansacOptions{}));
  EXPECT_THROW(estimate_absolute_pose(points, {}, rig_K(), RansacOptions{}), Error);
}

TEST(Triangulation, RecoversAPointFromThreeViewsAndMeasuresParallax) {
  const Eigen::Vector3d X(1.0, -2.0, 27.5);
  std::vector<Rigid3> poses;
  std::vector<Eigen::Vector2d> normalized;
  for (int i = 0; i < 3; ++i) {
    Rigid3 world_from_camera;
    world_from_camera.translation = Eigen::Vector3d(2.0 * i, 0.0, 0.0);
    poses.push_back(world_from_camera.inverse());
    normalized.push_back((poses.back() * X).hnormalized());
  }
  const auto point = triangulate_point(poses, normalized);
  ASSERT_TRUE(point);
  EXPECT_LT((*point - X).norm(), 1e-9);
  // Baseline 4 mm at 27.5 mm: atan(1/27.5) + atan(3/27.5) ~ 8.3 degrees.
  EXPECT_NEAR(parallax_deg(poses[0], poses[2], X), 8.31, 0.05);
  EXPECT_FALSE(triangulate_point({poses[0]}, {normalized[0]}));
}

}  // namespace
}  // namespace skinmap
