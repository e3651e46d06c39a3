#include "engine/estimators/relative_pose.h"

#include <gtest/gtest.h>

#include <random>

#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

TEST(RelativePose, FivePointRansacRecoversMotionAndRejectsOutliersAtTwoPixels) {
  const Eigen::Matrix3d K = (Eigen::Matrix3d() << 617, 0, 320, 0, 617, 240, 0, 0, 1).finished();
  const Rigid3 second_from_first = Rigid3::from_rotation_matrix(
      rotation_from_angle_axis(Eigen::Vector3d(0.02, -0.03, 0.05)), Eigen::Vector3d(5.0, 0.5, 0.2));
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> xy(-14, 14), depth(-2, 2), pixel(0, 640), noise(-0.5, 0.5);
  std::vector<Eigen::Vector2d> a, b;
  int outliers = 0;
  for (int i = 0; i < 400; ++i) {
    // Skin ~27.5 mm away with some relief, as the probe camera sees it.
    const Eigen::Vector3d p(xy(rng), xy(rng), 27.5 + depth(rng));
    const Eigen::Vector3d q = second_from_first * p;
    a.push_back((K * p).hnormalized() + Eigen::Vector2d(noise(rng), noise(rng)));
    if (i % 4 == 0) {
      b.emplace_back(pixel(rng), pixel(rng) * 0.75);
      ++outliers;
    } else {
      b.push_back((K * q).hnormalized() + Eigen::Vector2d(noise(rng), noise(rng)));
    }
  }
  const auto estimate = estimate_relative_pose(a, b, K, RansacOptions{});
  ASSERT_TRUE(estimate);
  EXPECT_NEAR(estimate->inlier_count, 400 - outliers, 8);
  EXPECT_LT(rotation_distance_deg(estimate->second_from_first, second_from_first), 0.2);
  const Eigen::Vector3d direction = second_from_first.translation.normalized();
  EXPECT_GT(estimate->second_from_first.translation.normalized().dot(direction), 0.999);
}

}  // namespace
}  // namespace skinmap
