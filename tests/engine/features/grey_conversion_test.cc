#include "engine/features/grey_conversion.h"

#include <gtest/gtest.h>

#include "engine/core/error.h"

namespace skinmap {
namespace {

cv::Mat pixel(int b, int g, int r) { return cv::Mat(1, 1, CV_8UC3, cv::Scalar(b, g, r)); }
int value(const cv::Mat& m) { return m.at<unsigned char>(0, 0); }

TEST(GreyConversion, YiqBrightnessWeighsGreenMost) {
  EXPECT_EQ(value(to_grey(pixel(0, 0, 255), GreyChannel::kY)), 76);   // 0.299 * 255
  EXPECT_EQ(value(to_grey(pixel(0, 255, 0), GreyChannel::kY)), 150);  // 0.587 * 255
  EXPECT_EQ(value(to_grey(pixel(255, 255, 255), GreyChannel::kY)), 255);
}

TEST(GreyConversion, SignedChromaIsCentredOnMiddleGreyWithoutClipping) {
  EXPECT_NEAR(value(to_grey(pixel(128, 128, 128), GreyChannel::kI)), 128, 1);
  EXPECT_NEAR(value(to_grey(pixel(128, 128, 128), GreyChannel::kQ)), 128, 1);
  EXPECT_GT(value(to_grey(pixel(0, 0, 255), GreyChannel::kI)), 200);  // red is +I
  EXPECT_LT(value(to_grey(pixel(255, 255, 0), GreyChannel::kI)), 30);  // cyan is -I
}

TEST(GreyConversion, PlainChannelsAndHsv) {
  const cv::Mat bgr = pixel(10, 20, 30);
  EXPECT_EQ(value(to_grey(bgr, GreyChannel::kB)), 10);
  EXPECT_EQ(value(to_grey(bgr, GreyChannel::kG)), 20);
  EXPECT_EQ(value(to_grey(bgr, GreyChannel::kR)), 30);
  EXPECT_EQ(value(to_grey(bgr, GreyChannel::kV)), 30);
  EXPECT_EQ(value(to_grey(pixel(0, 0, 200), GreyChannel::kS)), 255);
}

TEST(GreyConversion, NamesRoundTripAndBadInputIsRefused) {
  for (const char* name : {"Y", "i", "Q", "r", "G", "B", "h", "S", "V"}) {
    const auto channel = grey_channel_from_string(name);
    ASSERT_TRUE(channel) << name;
    EXPECT_EQ(grey_channel_from_string(to_string(*channel)), channel);
  }
  EXPECT_FALSE(grey_channel_from_string("L"));
  EXPECT_THROW(to_grey(cv::Mat(2, 2, CV_16UC3), GreyChannel::kY), Error);
}

}  // namespace
}  // namespace skinmap
