// Guided descriptor search (thesis 2.2.2): map points projected at a predicted pose,
// each matched to the most similar keypoint within a window around its projection.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/features/frame_features.h"
#include "engine/geometry/rigid3.h"
#include "engine/slam/skin_map.h"

namespace skinmap {

struct GuidedMatchOptions {
  double window_px = 20.0;  // search radius around each projection (ideal pixels)
  // SIFT descriptors are 0..255 per entry; random pairs are near 400-500 apart. Under
  // gel drift, defocus and scale change, true matches between consecutive realistic
  // simulated frames spread from ~150 to ~450 (median ~300), but the ones beyond this
  // bound are mostly gel moving over the skin: admitting them (380) doubled the drift.
  float max_distance = 260.0f;
  // The best keypoint must beat the second best in the window by this ratio.
  double ratio = 0.85;

  std::string check() const;
};

struct PointMatch {
  int point = -1;
  int keypoint = -1;
  float distance = 0.0f;
};

// The smallest L2 distance between `descriptor` (1 x 128 CV_32F) and any row of `rows`.
float min_descriptor_distance(const float* descriptor, const cv::Mat& rows);

// Valid points projecting inside the ideal image (margin in px) at `camera_from_world`.
std::vector<int> points_in_view(const SkinMap& map, const Rigid3& camera_from_world, const Eigen::Matrix3d& K,
                                int width, int height, double margin_px);

// One match at most per keypoint and per point (the closer descriptor wins a keypoint).
std::vector<PointMatch> match_by_projection(const SkinMap& map, const std::vector<int>& candidates,
                                            const FrameFeatures& features, const Rigid3& camera_from_world,
                                            const Eigen::Matrix3d& K, const GuidedMatchOptions& options);

}  // namespace skinmap
