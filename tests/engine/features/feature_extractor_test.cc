#include "engine/features/feature_extractor.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"

namespace skinmap {
namespace {

cv::Mat textured_frame(int seed) {
  cv::Mat noise(480, 640, CV_32F);
  cv::RNG(seed).fill(noise, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(noise, noise, {0, 0}, 3);
  cv::Mat grey, bgr;
  noise.convertTo(grey, CV_8U, 300, 128);
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

CameraModel camera(double k1) {
  return CameraModel::from_k({617, 0, 320, 0, 617, 240, 0, 0, 1}, {k1, 0, 0, 0, 0}, 640, 480);
}

TEST(FeatureExtractor, KeypointsAreUndistortedAndInsideTheBorder) {
  FeatureOptions options;
  options.border_px = 20;
  const FeatureExtractor extractor(options, camera(-0.05));
  const FrameFeatures f = extractor.extract(textured_frame(1));
  ASSERT_GT(f.size(), 200u);
  EXPECT_EQ(f.descriptors.rows, static_cast<int>(f.size()));
  EXPECT_EQ(f.undistorted.size(), f.size());
  double max_shift = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    EXPECT_GE(f.keypoints[i].pt.x, 20 - 1);
    EXPECT_LE(f.keypoints[i].pt.x, 640 - 20);
    const Eigen::Vector2d distorted(f.keypoints[i].pt.x, f.keypoints[i].pt.y);
    // Barrel distortion (k1 < 0) pulls points in, so undistortion pushes them outwards.
    const Eigen::Vector2d centre(320, 240);
    EXPECT_GE((f.undistorted[i] - centre).norm() + 1e-9, (distorted - centre).norm());
    max_shift = std::max(max_shift, (f.undistorted[i] - distorted).norm());
  }
  EXPECT_GT(max_shift, 1.0);  // corners move by pixels at k1 = -0.05
}

TEST(FeatureExtractor, DownscaledDetectionMapsKeypointsBackToFullResolution) {
  FeatureOptions options;
  const cv::Mat frame = textured_frame(2);
  const FrameFeatures full = FeatureExtractor(options, camera(0.0)).extract(frame);
  options.sift.image_scale = 0.5;
  const FrameFeatures half = FeatureExtractor(options, camera(0.0)).extract(frame);
  ASSERT_GT(half.size(), 50u);
  // Most half-resolution keypoints coincide with a full-resolution one within 1.5 px.
  int close = 0;
  for (const auto& k : half.keypoints) {
    for (const auto& m : full.keypoints) {
      if (std::hypot(k.pt.x - m.pt.x, k.pt.y - m.pt.y) < 1.5) {
        ++close;
        break;
      }
    }
  }
  EXPECT_GT(close, static_cast<int>(half.size()) / 2);
}

TEST(FeatureExtractor, BadOptionsAndWrongFrameSizeAreNamed) {
  FeatureOptions options;
  options.clahe.clip_limit = 0.0;
  try {
    FeatureExtractor(options, camera(0.0));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(e.reason().find("clahe.clip_limit"), std::string::npos);
  }
  const FeatureExtractor extractor(FeatureOptions{}, camera(0.0));
  EXPECT_THROW(extractor.extract(cv::Mat(100, 100, CV_8UC3, cv::Scalar::all(0))), Error);
}

}  // namespace
}  // namespace skinmap
