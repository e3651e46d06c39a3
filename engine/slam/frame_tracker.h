// Tracking one frame against the skin map (thesis 2.2.2): map points projected at a
// predicted pose, guided descriptor search around each projection, P3P RANSAC, pose
// refinement with the map held fixed, then a second, narrow search at the refined pose
// and a final refinement. Also relocalization of a frame with no usable prediction
// against the whole map (thesis 2.4).
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/features/frame_features.h"
#include "engine/slam/guided_matching.h"
#include "engine/slam/map_descriptor_index.h"
#include "engine/slam/skin_map.h"
#include "engine/slam/slam_options.h"

namespace skinmap {

struct FrameLocalization {
  bool tracked = false;
  Rigid3 camera_from_world;
  int matches = 0;            // correspondences offered to the final refinement
  int inliers = 0;
  double rms_px = 0.0;
  std::vector<PointMatch> inlier_matches;
  int descriptor_matches = 0;  // relocalization: accepted by the descriptor criterion,
  int retrieved = 0;           // ... and kept by the covisibility vote (all when it is off)
  int retrieved_inliers = 0;   // ... of which consistent with the pose found
  std::optional<Eigen::Matrix<double, 6, 6>> covariance;  // rotation (rad), translation; unit pixel noise
};

struct ViewGeometry {
  Eigen::Matrix3d K;
  int width = 0;
  int height = 0;
};

// From a pose close to the truth: narrow search, refinement, inliers, the final figures.
FrameLocalization polish_pose(const SkinMap& map, const FrameFeatures& features, const Rigid3& camera_from_world,
                              const ViewGeometry& view, const TrackingOptions& options, bool covariance);

// Tracking with a prediction; `tracked` is false when the frame cannot be localised.
FrameLocalization track_frame(const SkinMap& map, const FrameFeatures& features, const Rigid3& predicted,
                              const ViewGeometry& view, const TrackingOptions& options, bool covariance);

// No prediction: correspondences by descriptor retrieval over the indexed map; the
// stricter min_relocalization_inliers applies.
FrameLocalization relocalize_frame(const SkinMap& map, const MapDescriptorIndex& index,
                                   const FrameFeatures& features, const ViewGeometry& view,
                                   const TrackingOptions& options, bool covariance);

// Fraction of an 8 x 6 grid over the image holding at least one inlier.
double inlier_coverage(const FrameLocalization& frame, const FrameFeatures& features, const ViewGeometry& view);

}  // namespace skinmap
