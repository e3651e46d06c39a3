// Colour to grey for feature detection (thesis 3.2.2): Y of YIQ by default, which the
// thesis found to give the most skin-feature correspondences; the other channels are
// kept for the feature-quality study.
#pragma once

#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

namespace skinmap {

enum class GreyChannel { kY, kI, kQ, kR, kG, kB, kH, kS, kV };

const char* to_string(GreyChannel channel);
// "Y", "I", ... (case-insensitive); nothing for an unknown name.
std::optional<GreyChannel> grey_channel_from_string(const std::string& name);

// An 8-bit grey image from an 8-bit BGR (or already grey) image. Channels with a signed
// range (I, Q) are mapped linearly from their full theoretical range onto 0..255, so no
// value clips.
cv::Mat to_grey(const cv::Mat& image, GreyChannel channel);

}  // namespace skinmap
