// Correspondences between two views whose relative pose is known. Each keypoint of the
// first view is compared only with the keypoints of the second lying near the part of
// its epipolar line that the skin's depth range allows: a handful of candidates instead
// of the whole image, so a ratio test among them keeps most true matches where a ratio
// test over thousands of similar skin keypoints throws them away.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "engine/features/frame_features.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

struct EpipolarMatchOptions {
  double epipolar_px = 2.0;     // distance of a candidate from the epipolar segment
  float max_distance = 260.0f;  // SIFT L2 (see GuidedMatchOptions)
  double ratio = 0.9;           // best candidate against the second best on the segment

  std::string check() const;
};

// Depths (z in the first view's camera frame, map units) the scene can lie at.
struct DepthRange {
  double nearest = 0.0;
  double farthest = 0.0;
};

// The depth range of `depths` (robust percentiles) widened by `margin` (0.25: 25%).
DepthRange depth_range_of(std::vector<double> depths, double margin);

// Pairs (keypoint of `a`, keypoint of `b`) among the listed keypoints (all when a list
// is empty); each keypoint of `b` is used at most once (the closer descriptor wins).
std::vector<std::pair<int, int>> match_along_epipolar_lines(const FrameFeatures& a, const std::vector<int>& keypoints_a,
                                                            const FrameFeatures& b, const std::vector<int>& keypoints_b,
                                                            const Rigid3& b_from_a, const Eigen::Matrix3d& K,
                                                            const DepthRange& depths,
                                                            const EpipolarMatchOptions& options);

}  // namespace skinmap
