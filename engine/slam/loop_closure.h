// Loop closure (beyond the thesis, see its 6.4): a new keyframe is matched by
// descriptor retrieval against skin mapped long before (points no recent keyframe
// sees). When a pose consistent with enough of those points is found, the drift
// accumulated since is spread over the keyframes in between (a linear pose-graph-like
// correction), the re-found points are merged with their duplicates, and a global
// bundle adjustment settles everything.
#pragma once

#include <optional>

#include "engine/slam/bundle_adjustment.h"
#include "engine/slam/frame_tracker.h"
#include "engine/slam/skin_map.h"
#include "engine/slam/slam_options.h"

namespace skinmap {

struct LoopClosureEvent {
  int keyframe = -1;
  int old_keyframe = -1;   // the earlier keyframe seeing most of the re-found points
  int retrieved = 0;
  int inliers = 0;
  double correction_mm = 0.0;   // how far the keyframe's camera moved
  double correction_deg = 0.0;
  int merged_points = 0;
  int linked_observations = 0;
  BundleAdjustmentSummary bundle;
};

// `old_points` is the session's index of old skin, brought up to date here (an index
// kept across calls rather than one built per call: the old skin only grows).
std::optional<LoopClosureEvent> close_loop(SkinMap& map, int keyframe, const ViewGeometry& view,
                                           const SlamOptions& options, MapDescriptorIndex& old_points);

}  // namespace skinmap
