#include "engine/slam/epipolar_matching.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/engine/slam/synthetic_scene.h"

namespace skinmap {
namespace {

using testing::rig_K;
using testing::skin_points;
using testing::sweep_camera;

// Two views of the synthetic skin: every point seen in both with a noisy copy of one
// random descriptor (so true pairs are close but not identical), plus distractor
// keypoints with descriptors of their own in the second view.
struct TwoViews {
  FrameFeatures a, b;
  std::vector<int> truth_of_a;  // keypoint of b seen at keypoint a, or -1
  Rigid3 b_from_a;
};

TwoViews make_views(int distractors, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> value(0.0f, 60.0f);
  std::normal_distribution<float> noise(0.0f, 6.0f);
  std::normal_distribution<double> pixel_noise(0.0, 0.3);
  const Rigid3 ca = sweep_camera(0), cb = sweep_camera(1);
  TwoViews v;
  v.b_from_a = cb * ca.inverse();
  const Eigen::Matrix3d K = rig_K();
  std::vector<cv::Mat> rows_a, rows_b;
  for (const Eigen::Vector3d& X : skin_points(600, seed)) {
    const Eigen::Vector3d xa = ca * X, xb = cb * X;
    const Eigen::Vector2d pa = (K * xa).hnormalized(), pb = (K * xb).hnormalized();
    if (pa.x() < 0 || pa.x() > 639 || pa.y() < 0 || pa.y() > 479 || pb.x() < 0 || pb.x() > 639 || pb.y() < 0 ||
        pb.y() > 479) {
      continue;
    }
    cv::Mat d(1, 128, CV_32F), e(1, 128, CV_32F);
    for (int i = 0; i < 128; ++i) {
      d.at<float>(i) = value(rng);
      e.at<float>(i) = d.at<float>(i) + noise(rng);
    }
    v.truth_of_a.push_back(static_cast<int>(v.b.undistorted.size()));
    v.a.undistorted.push_back(pa + Eigen::Vector2d(pixel_noise(rng), pixel_noise(rng)));
    v.b.undistorted.push_back(pb + Eigen::Vector2d(pixel_noise(rng), pixel_noise(rng)));
    rows_a.push_back(d);
    rows_b.push_back(e);
  }
  std::uniform_real_distribution<double> u(0.0, 639.0), w(0.0, 479.0);
  for (int k = 0; k < distractors; ++k) {
    cv::Mat d(1, 128, CV_32F);
    for (int i = 0; i < 128; ++i) d.at<float>(i) = value(rng);
    v.b.undistorted.emplace_back(u(rng), w(rng));
    rows_b.push_back(d);
  }
  cv::vconcat(rows_a, v.a.descriptors);
  cv::vconcat(rows_b, v.b.descriptors);
  v.a.keypoints.resize(v.a.undistorted.size());
  v.b.keypoints.resize(v.b.undistorted.size());
  return v;
}

TEST(EpipolarMatching, FindsTruePairsAmongDistractorsOnTheSkinsDepthRange) {
  const TwoViews v = make_views(1500, 3);
  const auto pairs = match_along_epipolar_lines(v.a, {}, v.b, {}, v.b_from_a, rig_K(), {20.0, 36.0}, {});
  int correct = 0;
  for (const auto& [ka, kb] : pairs) correct += v.truth_of_a[static_cast<std::size_t>(ka)] == kb ? 1 : 0;
  const double recall = static_cast<double>(correct) / static_cast<double>(v.truth_of_a.size());
  const double precision = static_cast<double>(correct) / static_cast<double>(pairs.size());
  EXPECT_GT(recall, 0.95) << correct << " of " << v.truth_of_a.size();
  EXPECT_GT(precision, 0.99) << correct << " of " << pairs.size();
}

TEST(EpipolarMatching, FindsNothingWhereTheDepthRangeExcludesTheSkin) {
  const TwoViews v = make_views(0, 4);
  // The skin is 26.7-28.3 mm away; searching 40-60 mm looks at the wrong part of each line.
  const auto pairs = match_along_epipolar_lines(v.a, {}, v.b, {}, v.b_from_a, rig_K(), {40.0, 60.0}, {});
  int correct = 0;
  for (const auto& [ka, kb] : pairs) correct += v.truth_of_a[static_cast<std::size_t>(ka)] == kb ? 1 : 0;
  EXPECT_EQ(correct, 0);
}

TEST(EpipolarMatching, DepthRangeIsRobustToOutlyingDepths) {
  std::vector<double> depths(100, 27.5);
  depths[0] = 500.0;  // one wild triangulation must not open the range
  depths[1] = 0.01;
  const DepthRange range = depth_range_of(depths, 0.25);
  EXPECT_NEAR(range.nearest, 27.5 / 1.25, 1e-9);
  EXPECT_NEAR(range.farthest, 27.5 * 1.25, 1e-9);
}

}  // namespace
}  // namespace skinmap
