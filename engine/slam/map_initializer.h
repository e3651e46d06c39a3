// Two-frame initialization of the skin map (thesis 2.2.1): SIFT matches, five-point
// RANSAC, triangulation, bundle adjustment. The pair is chosen for the map it gives,
// not blindly the neighbours: of the later frames whose triangulated points reach the
// median parallax asked for (the first of them and a few after it), the one whose
// points condition the map best. The relative pose is the best-triangulating of the
// five-point RANSAC's and the homography's decompositions (skin is nearly flat, and a
// plane's matches fit a wrong "twisted" motion too); a pair that cannot tell two
// different motions apart is not used.
#pragma once

#include <cstddef>
#include <optional>

#include "engine/slam/bundle_adjustment.h"
#include "engine/slam/frame_stream.h"
#include "engine/slam/frame_tracker.h"
#include "engine/slam/skin_map.h"
#include "engine/slam/slam_options.h"

namespace skinmap {

struct MapInitialization {
  std::size_t first = 0;
  std::size_t second = 0;
  int matches = 0;
  int inliers = 0;  // matches triangulating well under the chosen relative pose
  int points = 0;
  double median_parallax_deg = 0.0;
  BundleAdjustmentSummary bundle;
};

// The map's unit before the marker fixes the scale: the median depth of the initial
// points is set to the rig's working distance, so that "mm" thresholds mean roughly
// millimetres even without a marker.
inline constexpr double kNominalWorkingDistanceMm = 27.5;

// Searches pairs starting at frame `start`, moving the first frame on when no partner
// works. On success `map` holds the two keyframes (the first at the identity) and
// their points.
std::optional<MapInitialization> initialize_map(SkinMap& map, FrameStream& frames, std::size_t start,
                                                const ViewGeometry& view, const InitializationOptions& options,
                                                const BundleAdjustmentOptions& bundle);

}  // namespace skinmap
