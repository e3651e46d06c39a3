// The features of one camera frame: SIFT keypoints where they were detected (distorted
// pixels), the same points undistorted to the ideal pinhole image, and descriptors.
//
// Keypoints are undistorted instead of whole images: cheaper, and no resampling blur.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace skinmap {

struct FrameFeatures {
  std::vector<cv::KeyPoint> keypoints;        // as detected, in the distorted image
  std::vector<Eigen::Vector2d> undistorted;   // ideal pinhole pixels (same K, no distortion)
  cv::Mat descriptors;                        // one CV_32F row of 128 per keypoint

  std::size_t size() const { return keypoints.size(); }
};

}  // namespace skinmap
