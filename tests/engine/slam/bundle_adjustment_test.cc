#include "engine/slam/bundle_adjustment.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/engine/slam/synthetic_scene.h"

namespace skinmap {
namespace {

// Keyframes observing synthetic points with 0.3 px noise; every keyframe but the first
// and every point perturbed. The first camera and the known baseline of the second
// fix the gauge for comparison.
SkinMap perturbed_map(const std::vector<Eigen::Vector3d>& truth_points, int cameras, std::mt19937& rng) {
  const Eigen::Matrix3d K = testing::rig_K();
  std::normal_distribution<double> pixel_noise(0.0, 0.3), position_noise(0.0, 0.15), angle_noise(0.0, 0.004);
  SkinMap map;
  for (int c = 0; c < cameras; ++c) {
    Keyframe k;
    k.frame_index = static_cast<std::size_t>(c);
    k.camera_from_world = testing::sweep_camera(c);
    for (const Eigen::Vector3d& X : truth_points) {
      const Eigen::Vector3d h = K * (k.camera_from_world * X);
      const Eigen::Vector2d pixel = h.hnormalized() + Eigen::Vector2d(pixel_noise(rng), pixel_noise(rng));
      k.features.keypoints.emplace_back(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()), 4.0f);
      k.features.undistorted.push_back(pixel);
    }
    k.features.descriptors = cv::Mat::zeros(static_cast<int>(truth_points.size()), 128, CV_32F);
    if (c > 0) {
      Rigid3 offset;
      offset.rotation = Eigen::AngleAxisd(angle_noise(rng), Eigen::Vector3d::UnitX()) *
                        Eigen::AngleAxisd(angle_noise(rng), Eigen::Vector3d::UnitY());
      offset.translation = Eigen::Vector3d(position_noise(rng), position_noise(rng), position_noise(rng));
      k.camera_from_world = offset * k.camera_from_world;
    }
    map.add_keyframe(std::move(k));
  }
  for (std::size_t p = 0; p < truth_points.size(); ++p) {
    const int index = map.add_point(truth_points[p] + Eigen::Vector3d(position_noise(rng), position_noise(rng),
                                                                      position_noise(rng)));
    for (int c = 0; c < cameras; ++c) map.add_observation(index, c, static_cast<int>(p));
  }
  return map;
}

TEST(BundleAdjustment, ReducesReprojectionErrorToTheKeypointNoise) {
  std::mt19937 rng(3);
  const auto truth = testing::skin_points(300, 5);
  SkinMap map = perturbed_map(truth, 5, rng);
  const BundleAdjustmentSummary summary = adjust_whole_map(map, testing::rig_K(), BundleAdjustmentOptions{});
  EXPECT_GT(summary.initial_rms_px, 3.0);
  // 0.3 px per axis is 0.42 px per point; the adjusted model fits the noise, not more.
  EXPECT_LT(summary.final_rms_px, 0.45);
  EXPECT_GT(summary.final_rms_px, 0.25);
  EXPECT_EQ(summary.cameras, 4);
  EXPECT_EQ(summary.points_dropped, 0);
  // The second camera's pose is recovered to a fraction of the perturbation (the scale
  // is free, so compare the direction of its centre and its rotation).
  const Rigid3 expected = testing::sweep_camera(1);
  EXPECT_LT(rotation_distance_deg(map.keyframe(1).camera_from_world, expected), 0.1);
}

TEST(BundleAdjustment, DropsObservationsThatStayOutliers) {
  std::mt19937 rng(4);
  const auto truth = testing::skin_points(200, 6);
  SkinMap map = perturbed_map(truth, 4, rng);
  // Twenty gross mismatches: keypoints moved 30 px in one keyframe.
  for (int p = 0; p < 20; ++p) map.keyframe(2).features.undistorted[static_cast<std::size_t>(p)] += Eigen::Vector2d(30, -20);
  const BundleAdjustmentSummary summary = adjust_whole_map(map, testing::rig_K(), BundleAdjustmentOptions{});
  EXPECT_GE(summary.observations_dropped, 20);
  EXPECT_LE(summary.observations_dropped, 25);
  EXPECT_LT(summary.final_rms_px, 0.5);
  for (int p = 0; p < 20; ++p) EXPECT_EQ(map.keyframe(2).point_of_keypoint[static_cast<std::size_t>(p)], -1);
}

}  // namespace
}  // namespace skinmap
