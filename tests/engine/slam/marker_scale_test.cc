#include "engine/slam/marker_scale.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/engine/slam/synthetic_scene.h"

namespace skinmap {
namespace {

// A 3 mm square on the skin seen by the sweep cameras, in map units of `unit` mm.
std::vector<MarkerSighting> sightings(double unit, double noise_px, int views, unsigned seed) {
  const Eigen::Matrix3d K = testing::rig_K();
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  const Eigen::Vector3d centre(2.0, 1.0, 27.5);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<MarkerSighting> out;
  for (int v = 0; v < views; ++v) {
    MarkerSighting s;
    Rigid3 pose = testing::sweep_camera(v);
    s.camera_from_world = pose;
    s.camera_from_world.translation /= unit;
    const double xy[4][2] = {{-1.5, -1.5}, {1.5, -1.5}, {1.5, 1.5}, {-1.5, 1.5}};
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector3d corner = centre + R * Eigen::Vector3d(xy[c][0], xy[c][1], 0.0);
      s.corners[static_cast<std::size_t>((c + v) % 4)] =
          (K * (pose * corner)).hnormalized() + Eigen::Vector2d(noise(rng), noise(rng));
    }
    out.push_back(s);
  }
  return out;
}

TEST(MarkerScale, RecoversTheSideInMapUnitsDespiteRotatedCornerOrder) {
  const double unit = 1.7;  // one map unit is 1.7 mm
  const auto fit = fit_marker_square(sightings(unit, 0.2, 8, 1), testing::rig_K());
  ASSERT_TRUE(fit);
  EXPECT_NEAR(fit->side * unit, 3.0, 3.0 * 0.003);  // scale within 0.3% at 0.2 px noise
  EXPECT_EQ(fit->views, 8);
  EXPECT_LT(fit->triangulation_residual * unit, 0.02);
  EXPECT_LT(fit->reprojection_rms_px, 0.4);
  EXPECT_GT(std::abs(fit->normal.z()), 0.99);
}

TEST(MarkerScale, DropsAFalseDetectionAndRefusesDisagreeingViews) {
  auto views = sightings(1.0, 0.2, 6, 2);
  views[3].corners[0] += Eigen::Vector2d(25, 10);  // a glint took one corner away
  views[3].corners[2] += Eigen::Vector2d(-15, 20);
  const auto fit = fit_marker_square(views, testing::rig_K());
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->views, 5);
  EXPECT_NEAR(fit->side, 3.0, 0.015);

  // Two views of different squares (false detections) cannot give a scale.
  auto two = sightings(1.0, 0.2, 2, 3);
  for (auto& c : two[1].corners) c = (c - Eigen::Vector2d(320, 240)) * 0.5 + Eigen::Vector2d(100, 80);
  EXPECT_FALSE(fit_marker_square(two, testing::rig_K()));
}

TEST(MarkerScale, NeedsParallax) {
  auto views = sightings(1.0, 0.2, 3, 4);
  for (auto& v : views) v = views[0];
  EXPECT_FALSE(fit_marker_square(views, testing::rig_K()));
}

}  // namespace
}  // namespace skinmap
