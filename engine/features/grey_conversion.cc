#include "engine/features/grey_conversion.h"

#include <algorithm>
#include <cctype>

#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"

namespace skinmap {
namespace {

// NTSC YIQ rows (R, G, B weights). For inputs in [0, 1], I spans +-0.5959, Q +-0.5227.
constexpr float kYiq[3][3] = {{0.299f, 0.587f, 0.114f}, {0.5959f, -0.2746f, -0.3213f}, {0.2115f, -0.5227f, 0.3112f}};
constexpr float kIRange = 0.5959f;
constexpr float kQRange = 0.5227f;

// cv::transform takes weights in the image's channel order (B, G, R).
cv::Matx13f bgr_weights(const float* rgb, float scale) { return {rgb[2] * scale, rgb[1] * scale, rgb[0] * scale}; }

cv::Mat weighted_sum(const cv::Mat& bgr, const float* rgb_weights) {
  cv::Mat out;
  cv::transform(bgr, out, bgr_weights(rgb_weights, 1.0f));
  return out;
}

// A signed chroma channel: +-range is scaled onto +-127.5 around middle grey, so no value clips.
cv::Mat signed_channel(const cv::Mat& bgr, const float* rgb_weights, float range) {
  cv::Mat values, out;
  bgr.convertTo(values, CV_32FC3);
  cv::transform(values, values, bgr_weights(rgb_weights, 127.5f / range));
  values.convertTo(out, CV_8U, 1.0, 127.5);
  return out;
}

cv::Mat hsv_channel(const cv::Mat& bgr, int index) {
  cv::Mat hsv, out;
  // HSV_FULL puts hue on 0..255 instead of 0..179, using the whole 8-bit range.
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV_FULL);
  cv::extractChannel(hsv, out, index);
  return out;
}

cv::Mat bgr_channel(const cv::Mat& bgr, int index) {
  cv::Mat out;
  cv::extractChannel(bgr, out, index);
  return out;
}

constexpr GreyChannel kAllChannels[] = {GreyChannel::kY, GreyChannel::kI, GreyChannel::kQ,
                                        GreyChannel::kR, GreyChannel::kG, GreyChannel::kB,
                                        GreyChannel::kH, GreyChannel::kS, GreyChannel::kV};

}  // namespace

const char* to_string(GreyChannel channel) {
  switch (channel) {
    case GreyChannel::kY: return "Y";
    case GreyChannel::kI: return "I";
    case GreyChannel::kQ: return "Q";
    case GreyChannel::kR: return "R";
    case GreyChannel::kG: return "G";
    case GreyChannel::kB: return "B";
    case GreyChannel::kH: return "H";
    case GreyChannel::kS: return "S";
    case GreyChannel::kV: return "V";
  }
  return "?";
}

std::optional<GreyChannel> grey_channel_from_string(const std::string& name) {
  std::string upper = name;
  std::transform(upper.begin(), upper.end(), upper.begin(), [](unsigned char c) { return std::toupper(c); });
  for (GreyChannel c : kAllChannels) {
    if (upper == to_string(c)) return c;
  }
  return std::nullopt;
}

cv::Mat to_grey(const cv::Mat& image, GreyChannel channel) {
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    throw Error(ErrorKind::kInvalidArgument, "convert to grey", "image",
                "expected an 8-bit BGR or grey image, got " + std::to_string(image.channels()) +
                    " channels of depth " + std::to_string(image.depth()));
  }
  if (image.channels() == 1) return image;  // nothing to choose between
  switch (channel) {
    case GreyChannel::kY: return weighted_sum(image, kYiq[0]);
    case GreyChannel::kI: return signed_channel(image, kYiq[1], kIRange);
    case GreyChannel::kQ: return signed_channel(image, kYiq[2], kQRange);
    case GreyChannel::kB: return bgr_channel(image, 0);
    case GreyChannel::kG: return bgr_channel(image, 1);
    case GreyChannel::kR: return bgr_channel(image, 2);
    case GreyChannel::kH: return hsv_channel(image, 0);
    case GreyChannel::kS: return hsv_channel(image, 1);
    case GreyChannel::kV: return hsv_channel(image, 2);
  }
  return {};
}

}  // namespace skinmap
