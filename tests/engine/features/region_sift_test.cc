#include "engine/features/region_sift.h"

#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/features/contrast_enhancement.h"

namespace skinmap {
namespace {

cv::Mat textured_image() {
  cv::Mat noise(480, 640, CV_32F);
  cv::RNG(11).fill(noise, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(noise, noise, {0, 0}, 3);
  cv::Mat grey;
  noise.convertTo(grey, CV_8U, 300, 128);
  return enhance_contrast(grey, ClaheOptions{});
}

CameraModel camera() { return CameraModel::from_k({617, 0, 320, 0, 617, 240, 0, 0, 1}, {0, 0, 0, 0, 0}, 640, 480); }

TEST(RegionSift, FindsWhatWholeImageSiftFindsInsideTheRegions) {
  const cv::Mat image = textured_image();
  FeatureOptions options;
  const FrameFeatures whole = FeatureExtractor(options, camera()).extract_prepared(image);
  const std::vector<cv::Rect> regions = {cv::Rect(512, 0, 128, 480), cv::Rect(128, 128, 128, 128)};
  const FrameFeatures part = sift_in_regions(image, regions, options.sift, options.border_px, 16);
  ASSERT_GT(part.size(), 50u);
  ASSERT_EQ(part.descriptors.rows, static_cast<int>(part.size()));
  for (const cv::KeyPoint& k : part.keypoints) {
    // The pixel a point rounds to decides, as SIFT's mask does: adjacent regions do
    // not both keep a point refined across their edge.
    const cv::Point p(cvRound(k.pt.x), cvRound(k.pt.y));
    const bool in_region = regions[0].contains(p) || regions[1].contains(p);
    const bool off_border = p.x >= 8 && p.y >= 8 && p.x < 632 && p.y < 472;
    EXPECT_TRUE(in_region && off_border) << k.pt;
  }
  // The same points with the same descriptors, but for large-scale points whose blur
  // reaches past the margin.
  std::size_t expected = 0, same = 0;
  for (int i = 0; i < static_cast<int>(whole.size()); ++i) {
    const cv::KeyPoint& w = whole.keypoints[static_cast<std::size_t>(i)];
    if (!regions[0].contains(w.pt) && !regions[1].contains(w.pt)) continue;
    ++expected;
    for (int j = 0; j < static_cast<int>(part.size()); ++j) {
      const cv::KeyPoint& p = part.keypoints[static_cast<std::size_t>(j)];
      if (cv::norm(p.pt - w.pt) < 0.1 && std::abs(p.angle - w.angle) < 1.0 &&
          cv::norm(part.descriptors.row(j), whole.descriptors.row(i)) < 0.1 * cv::norm(whole.descriptors.row(i))) {
        ++same;
        break;
      }
    }
  }
  std::printf("[ measure ] %zu of %zu whole-image points in the regions found again (%zu found)\n", same, expected,
              part.size());
  EXPECT_GT(same, expected * 85 / 100);
  EXPECT_LT(part.size(), expected * 115 / 100);
  // Strongest first, as the extractor orders them.
  for (std::size_t i = 1; i < part.size(); ++i) EXPECT_GE(part.keypoints[i - 1].response, part.keypoints[i].response);
}

TEST(RegionSift, DescribingChosenPointsGivesTheDescriptorsDescribingAllGives) {
  const cv::Mat image = textured_image();
  const SiftOptions sift;
  const std::vector<cv::Rect> regions = {cv::Rect(0, 0, 320, 480), cv::Rect(320, 0, 320, 480)};
  const RegionKeypoints detected = detect_sift_in_regions(image, regions, sift, 8, 16);
  ASSERT_GT(detected.size(), 400u);
  ASSERT_EQ(detected.crop_index.size(), detected.size());
  ASSERT_EQ(detected.in_crop.size(), detected.size());
  for (std::size_t i = 1; i < detected.size(); ++i)
    EXPECT_GE(detected.keypoints[i - 1].response, detected.keypoints[i].response);
  const FrameFeatures all = sift_in_regions(image, regions, sift, 8, 16);
  ASSERT_EQ(all.size(), detected.size());
  // Every fifth point, weakest first: the rows follow `chosen`, not the detector.
  std::vector<int> chosen;
  for (int i = static_cast<int>(detected.size()) - 1; i >= 0; i -= 5) chosen.push_back(i);
  const cv::Mat described = describe_sift_points(image, detected, chosen, sift);
  ASSERT_EQ(described.rows, static_cast<int>(chosen.size()));
  // Exactly, though the weakest points lie mostly in the coarser octaves.
  for (std::size_t r = 0; r < chosen.size(); ++r)
    ASSERT_EQ(cv::norm(described.row(static_cast<int>(r)), all.descriptors.row(chosen[r]), cv::NORM_INF), 0.0) << r;
  // And as OpenCV describes them when detecting.
  const FrameFeatures one_pass = [&] {
    cv::Mat mask(image.size(), CV_8U, cv::Scalar(0));
    mask(cv::Rect(8, 8, 624, 464)).setTo(255);
    FrameFeatures f;
    cv::SIFT::create()->detectAndCompute(image, mask, f.keypoints, f.descriptors);
    return f;
  }();
  const RegionKeypoints detected_whole = detect_sift_in_regions(image, {cv::Rect(0, 0, 640, 480)}, sift, 8, 16);
  ASSERT_EQ(detected_whole.size(), one_pass.size());
  std::vector<int> weak = {static_cast<int>(detected_whole.size()) - 1};
  const cv::Mat weakest = describe_sift_points(image, detected_whole, weak, sift);
  bool found = false;
  for (std::size_t i = 0; i < one_pass.size() && !found; ++i) {
    const cv::KeyPoint& k = one_pass.keypoints[i];
    const cv::KeyPoint& w = detected_whole.keypoints.back();
    if (k.pt == w.pt && k.angle == w.angle && k.size == w.size)
      found = cv::norm(one_pass.descriptors.row(static_cast<int>(i)), weakest, cv::NORM_INF) == 0.0;
  }
  EXPECT_TRUE(found) << "the weakest point alone is described as one-pass SIFT describes it";
  EXPECT_THROW(describe_sift_points(image, detected, {static_cast<int>(detected.size())}, sift), Error);
  EXPECT_EQ(describe_sift_points(image, detected, {}, sift).rows, 0);
}

TEST(RegionSift, NoRegionsNoPointsButTheDescriptorShape) {
  const FrameFeatures none = sift_in_regions(textured_image(), {}, SiftOptions{}, 8, 16);
  EXPECT_EQ(none.size(), 0u);
  EXPECT_EQ(none.descriptors.cols, 128);
  EXPECT_EQ(none.descriptors.type(), CV_32F);
}

}  // namespace
}  // namespace skinmap
