// Keypoints strongest first, ties broken by position, size and angle: one fixed order
// whatever order OpenCV's threads (or a caller's image regions) produced them in, so
// everything downstream - RANSAC samples, matching ties, a max_features cut - repeats
// from run to run.
#pragma once

#include <algorithm>
#include <numeric>
#include <vector>

#include <opencv2/core/types.hpp>

namespace skinmap {

// Indices into `keypoints` in that order.
inline std::vector<int> strongest_first(const std::vector<cv::KeyPoint>& keypoints) {
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const cv::KeyPoint &x = keypoints[static_cast<std::size_t>(a)], &y = keypoints[static_cast<std::size_t>(b)];
    if (x.response != y.response) return x.response > y.response;
    if (x.pt.y != y.pt.y) return x.pt.y < y.pt.y;
    if (x.pt.x != y.pt.x) return x.pt.x < y.pt.x;
    if (x.size != y.size) return x.size < y.size;
    return x.angle < y.angle;
  });
  return order;
}

}  // namespace skinmap
