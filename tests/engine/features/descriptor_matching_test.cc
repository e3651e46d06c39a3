#include "engine/features/descriptor_matching.h"

#include <gtest/gtest.h>

namespace skinmap {
namespace {

TEST(DescriptorMatching, RatioTestDropsAmbiguousMatchesAndMutualCheckDropsOneSided) {
  cv::Mat query = (cv::Mat_<float>(3, 2) << 0, 0, 10, 10, 5, 5);
  // query 0 -> train 0 clearly; query 1 is equally near train 1 and 2 (ambiguous);
  // query 2's best (train 3) prefers query 0... no: train 3 is nearest to query 2 only.
  cv::Mat train = (cv::Mat_<float>(4, 2) << 0.1f, 0, 10, 11, 11, 10, 5, 5.2f);
  MatchOptions options;
  auto matches = match_descriptors(query, train, options);
  ASSERT_EQ(matches.size(), 2u);
  EXPECT_EQ(matches[0].queryIdx, 0);
  EXPECT_EQ(matches[0].trainIdx, 0);
  EXPECT_EQ(matches[1].queryIdx, 2);
  EXPECT_EQ(matches[1].trainIdx, 3);
  // Without the mutual check a one-sided match survives: two queries near one train row.
  cv::Mat q2 = (cv::Mat_<float>(2, 2) << 0, 0, 0.2f, 0);
  cv::Mat t2 = (cv::Mat_<float>(2, 2) << 0.05f, 0, 50, 50);
  EXPECT_EQ(match_descriptors(q2, t2, options).size(), 1u);
  options.mutual = false;
  EXPECT_EQ(match_descriptors(q2, t2, options).size(), 2u);
}

}  // namespace
}  // namespace skinmap
