// Map extension (thesis 2.2.3): when the tracked points cover too little of the image,
// the frame becomes a keyframe, new points are triangulated against a partner keyframe
// chosen for parallax (not blindly the nearest; nearer ones too while the keyframe holds
// too few points, as under fast motion), points inconsistent with the poses are
// rejected, and a local bundle adjustment runs over the new keyframe, its most
// covisible neighbours and their points.
#pragma once

#include <cstddef>

#include "engine/slam/bundle_adjustment.h"
#include "engine/slam/frame_tracker.h"
#include "engine/slam/skin_map.h"
#include "engine/slam/slam_options.h"

namespace skinmap {

bool needs_keyframe(double coverage, int inliers, const MappingOptions& options);

struct MapExtension {
  int keyframe = -1;
  int partner = -1;
  int new_points = 0;
  int starving_partners = 0;  // nearer partners taken because the keyframe had too few points
  double partner_parallax_deg = 0.0;
  BundleAdjustmentSummary bundle;
};

// Adds frame `frame_index` (tracked as `tracked`) as a keyframe and extends the map.
MapExtension extend_map(SkinMap& map, std::size_t frame_index, const FrameFeatures& features,
                        const FrameLocalization& tracked, const ViewGeometry& view, const MappingOptions& options,
                        const BundleAdjustmentOptions& bundle);

// Keyframes sharing the most valid points with `keyframe`, most first.
std::vector<int> covisible_keyframes(const SkinMap& map, int keyframe, int count);

}  // namespace skinmap
