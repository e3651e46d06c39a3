#include "engine/slam/loop_closure.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "engine/estimators/triangulation.h"
#include "engine/slam/covisibility_vote.h"
#include "engine/slam/map_descriptor_index.h"

namespace skinmap {

namespace {

constexpr int kPoseSampleSize = 3;  // P3P's minimal sample

// Samples for `confidence` of drawing one all-inlier minimal sample at inlier ratio `ratio`.
int ransac_samples_needed(double ratio, int sample_size, double confidence) {
  if (ratio <= 0.0) return std::numeric_limits<int>::max();
  const double all_inliers = std::pow(std::min(ratio, 1.0), sample_size);
  if (all_inliers >= 1.0) return 1;
  return static_cast<int>(std::ceil(std::log(1.0 - confidence) / std::log(1.0 - all_inliers)));
}

// Links keypoints of keyframe `k` to the `old` points they show (narrow guided search at
// the keyframe's corrected pose), merging any younger duplicate point. Returns
// {links, merges}.
std::pair<int, int> associate_old_points(SkinMap& map, int k, const std::vector<char>& old, const ViewGeometry& view,
                                         const TrackingOptions& tracking) {
  const Keyframe& frame = map.keyframe(k);
  std::vector<int> candidates;
  for (int p : points_in_view(map, frame.camera_from_world, view.K, view.width, view.height, 0.0)) {
    if (old[static_cast<std::size_t>(p)]) candidates.push_back(p);
  }
  GuidedMatchOptions narrow = tracking.search;
  narrow.window_px = tracking.refine_window_px;
  const std::vector<PointMatch> matches =
      match_by_projection(map, candidates, frame.features, frame.camera_from_world, view.K, narrow);
  int links = 0, merges = 0;
  for (const PointMatch& m : matches) {
    const int current = map.keyframe(k).point_of_keypoint[static_cast<std::size_t>(m.keypoint)];
    if (current == m.point) continue;
    if (current >= 0) {
      map.merge_points(m.point, current);
      ++merges;
    } else {
      map.add_observation(m.point, k, m.keypoint);
      ++links;
    }
  }
  return {links, merges};
}

}  // namespace

std::optional<LoopClosureEvent> close_loop(SkinMap& map, int keyframe, const ViewGeometry& view,
                                           const SlamOptions& options, MapDescriptorIndex& old_points) {
  const LoopClosureOptions& loop = options.loop_closure;
  const int recent_from = keyframe - loop.min_keyframe_gap + 1;
  if (recent_from <= 0) return std::nullopt;
  std::vector<char> old(static_cast<std::size_t>(map.point_count()), 0);
  int old_count = 0;
  for (int p = 0; p < map.point_count(); ++p) {
    const MapPoint& point = map.point(p);
    if (!point.valid) continue;
    const bool seen_recently = std::any_of(point.observations.begin(), point.observations.end(),
                                           [&](const MapObservation& o) { return o.keyframe >= recent_from; });
    if (!seen_recently) {
      old[static_cast<std::size_t>(p)] = 1;
      ++old_count;
    }
  }
  if (old_count < loop.min_inliers) return std::nullopt;
  old_points.update(map, old);
  const Keyframe& current = map.keyframe(keyframe);
  // A loop needs min_inlier_ratio of the retrieved correspondences to agree, so RANSAC
  // need not draw more samples than that ratio asks for: without a loop (nearly every
  // look) it ran to max_iterations on outliers, most of loop detection's time.
  TrackingOptions tracking = options.tracking;
  tracking.absolute_pose.max_iterations =
      std::min(tracking.absolute_pose.max_iterations,
               ransac_samples_needed(loop.min_inlier_ratio, kPoseSampleSize, tracking.absolute_pose.confidence));
  const FrameLocalization found = relocalize_frame(map, old_points, current.features, view, tracking, false);
  if (!found.tracked || found.retrieved_inliers < loop.min_inliers ||
      found.retrieved_inliers < loop.min_inlier_ratio * found.retrieved) {
    return std::nullopt;
  }
  // The earlier keyframe the re-found old points belong to (the first of equals).
  std::vector<PointMatch> old_inliers;
  for (const PointMatch& m : found.inlier_matches) {
    if (old[static_cast<std::size_t>(m.point)]) old_inliers.push_back(m);
  }
  const std::vector<int> votes = keyframe_votes(map, old_inliers);
  const auto most = std::max_element(votes.begin(), votes.end());
  if (most == votes.end() || *most == 0) return std::nullopt;
  LoopClosureEvent event;
  event.keyframe = keyframe;
  event.retrieved = found.retrieved;
  event.inliers = found.retrieved_inliers;
  event.old_keyframe = static_cast<int>(most - votes.begin());

  const Rigid3 before = current.camera_from_world;
  event.correction_mm = (camera_centre(found.camera_from_world) - camera_centre(before)).norm();
  event.correction_deg = rotation_distance_deg(found.camera_from_world, before);
  if (event.correction_mm >= loop.min_correction_mm || event.correction_deg >= 0.1) {
    // World-frame correction of the current keyframe, spread linearly back to the old one.
    const Rigid3 correction = found.camera_from_world.inverse() * before;
    const int span = std::max(1, keyframe - event.old_keyframe);
    auto share = [&](int k) {
      return std::clamp(static_cast<double>(k - event.old_keyframe) / span, 0.0, 1.0);
    };
    std::vector<int> creator(static_cast<std::size_t>(map.point_count()), -1);
    for (int p = 0; p < map.point_count(); ++p) {
      const MapPoint& point = map.point(p);
      if (!point.valid || point.observations.empty()) continue;
      int first = point.observations.front().keyframe;
      for (const MapObservation& o : point.observations) first = std::min(first, o.keyframe);
      creator[static_cast<std::size_t>(p)] = first;
    }
    for (int p = 0; p < map.point_count(); ++p) {
      const int k = creator[static_cast<std::size_t>(p)];
      if (k <= event.old_keyframe || old[static_cast<std::size_t>(p)]) continue;
      map.point(p).position = interpolate(Rigid3::identity(), correction, share(k)) * map.point(p).position;
    }
    for (int k = event.old_keyframe + 1; k <= keyframe; ++k) {
      Keyframe& frame = map.keyframe(k);
      frame.camera_from_world = frame.camera_from_world * interpolate(Rigid3::identity(), correction, share(k)).inverse();
    }
  }
  for (int k = std::max(event.old_keyframe + 1, keyframe - 3); k <= keyframe; ++k) {
    const auto [links, merges] = associate_old_points(map, k, old, view, options.tracking);
    event.linked_observations += links;
    event.merged_points += merges;
  }
  const BundleAdjustmentOptions& global = options.bundle;  // one thread: repeatable
  event.bundle = adjust_whole_map(map, view.K, global);
  return event;
}

}  // namespace skinmap
