#include "engine/slam/frame_tracker.h"

#include <algorithm>

#include "engine/estimators/absolute_pose.h"
#include "engine/slam/covisibility_vote.h"
#include "engine/slam/pose_refinement.h"

namespace skinmap {

namespace {

struct Correspondences {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> pixels;
};

Correspondences gather(const SkinMap& map, const FrameFeatures& features, const std::vector<PointMatch>& matches) {
  Correspondences c;
  for (const PointMatch& m : matches) {
    c.points.push_back(map.point(m.point).position);
    c.pixels.push_back(features.undistorted[static_cast<std::size_t>(m.keypoint)]);
  }
  return c;
}

// RANSAC on the matches, then refinement on its inliers; nothing when too few agree.
std::optional<Rigid3> robust_pose(const SkinMap& map, const FrameFeatures& features,
                                  const std::vector<PointMatch>& matches, const ViewGeometry& view,
                                  const TrackingOptions& options) {
  if (static_cast<int>(matches.size()) < options.min_inliers) return std::nullopt;
  const Correspondences c = gather(map, features, matches);
  const auto estimate = estimate_absolute_pose(c.points, c.pixels, view.K, options.absolute_pose);
  if (!estimate || estimate->inlier_count < options.min_inliers) return std::nullopt;
  Correspondences inliers;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    if (!estimate->inliers[i]) continue;
    inliers.points.push_back(c.points[i]);
    inliers.pixels.push_back(c.pixels[i]);
  }
  PoseRefinementOptions refine;
  refine.inlier_px = options.inlier_px;
  return refine_pose(estimate->camera_from_world, inliers.points, inliers.pixels, view.K, refine).camera_from_world;
}

}  // namespace

FrameLocalization polish_pose(const SkinMap& map, const FrameFeatures& features, const Rigid3& camera_from_world,
                              const ViewGeometry& view, const TrackingOptions& options, bool covariance) {
  FrameLocalization result;
  GuidedMatchOptions narrow = options.search;
  narrow.window_px = options.refine_window_px;
  const std::vector<int> candidates =
      points_in_view(map, camera_from_world, view.K, view.width, view.height, -options.refine_window_px);
  const std::vector<PointMatch> matches = match_by_projection(map, candidates, features, camera_from_world, view.K, narrow);
  result.matches = static_cast<int>(matches.size());
  if (result.matches < options.min_inliers) return result;
  const Correspondences c = gather(map, features, matches);
  PoseRefinementOptions refine;
  refine.inlier_px = options.inlier_px;
  refine.covariance = covariance;
  PoseRefinement refined = refine_pose(camera_from_world, c.points, c.pixels, view.K, refine);
  // A second pass on the inliers alone, so outliers of the wide pass stop pulling.
  Correspondences kept;
  std::vector<PointMatch> kept_matches;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (!refined.inlier[i]) continue;
    kept.points.push_back(c.points[i]);
    kept.pixels.push_back(c.pixels[i]);
    kept_matches.push_back(matches[i]);
  }
  if (static_cast<int>(kept_matches.size()) < options.min_inliers) return result;
  refined = refine_pose(refined.camera_from_world, kept.points, kept.pixels, view.K, refine);
  result.camera_from_world = refined.camera_from_world;
  result.covariance = refined.covariance;
  result.rms_px = refined.rms_px;
  for (std::size_t i = 0; i < kept_matches.size(); ++i) {
    if (refined.inlier[i]) result.inlier_matches.push_back(kept_matches[i]);
  }
  result.inliers = static_cast<int>(result.inlier_matches.size());
  result.tracked = result.inliers >= options.min_inliers &&
                   result.inliers >= options.min_inlier_ratio * static_cast<double>(result.matches);
  return result;
}

FrameLocalization track_frame(const SkinMap& map, const FrameFeatures& features, const Rigid3& predicted,
                              const ViewGeometry& view, const TrackingOptions& options, bool covariance) {
  for (const double window : {options.search.window_px, options.wide_window_px}) {
    GuidedMatchOptions search = options.search;
    search.window_px = window;
    const std::vector<int> candidates = points_in_view(map, predicted, view.K, view.width, view.height, -window);
    const std::vector<PointMatch> matches = match_by_projection(map, candidates, features, predicted, view.K, search);
    const auto pose = robust_pose(map, features, matches, view, options);
    if (!pose) continue;
    FrameLocalization result = polish_pose(map, features, *pose, view, options, covariance);
    if (result.tracked) return result;
  }
  return {};
}

FrameLocalization relocalize_frame(const SkinMap& map, const MapDescriptorIndex& index,
                                   const FrameFeatures& features, const ViewGeometry& view,
                                   const TrackingOptions& tracking, bool covariance) {
  TrackingOptions options = tracking;
  options.min_inliers = tracking.min_relocalization_inliers;  // no prediction to vouch for the pose
  const std::vector<PointMatch> accepted = index.retrieve(features);
  std::vector<PointMatch> retrieved = keep_covisible_matches(map, accepted, index.options().vote);
  auto pose = robust_pose(map, features, retrieved, view, options);
  FrameLocalization result;
  if (pose) result = polish_pose(map, features, *pose, view, options, covariance);
  if (!result.tracked && retrieved.size() < accepted.size()) {
    // The vote can split a view that spans two patches mapped apart; then all of them.
    retrieved = accepted;
    pose = robust_pose(map, features, retrieved, view, options);
    result = pose ? polish_pose(map, features, *pose, view, options, covariance) : FrameLocalization{};
  }
  result.descriptor_matches = static_cast<int>(accepted.size());
  result.retrieved = static_cast<int>(retrieved.size());
  if (pose) {
    // Retrieved correspondences consistent with the final pose: the thesis' precision.
    const double limit = options.inlier_px * options.inlier_px;
    int consistent = 0;
    for (const PointMatch& m : retrieved) {
      consistent += squared_reprojection_error(result.camera_from_world, view.K, map.point(m.point).position,
                                               features.undistorted[static_cast<std::size_t>(m.keypoint)]) < limit
                        ? 1
                        : 0;
    }
    result.retrieved_inliers = result.tracked ? consistent : 0;
  }
  return result;
}

double inlier_coverage(const FrameLocalization& frame, const FrameFeatures& features, const ViewGeometry& view) {
  constexpr int kCols = 8, kRows = 6;
  bool cell[kRows][kCols] = {};
  for (const PointMatch& m : frame.inlier_matches) {
    const Eigen::Vector2d& p = features.undistorted[static_cast<std::size_t>(m.keypoint)];
    const int c = std::clamp(static_cast<int>(p.x() * kCols / view.width), 0, kCols - 1);
    const int r = std::clamp(static_cast<int>(p.y() * kRows / view.height), 0, kRows - 1);
    cell[r][c] = true;
  }
  int filled = 0;
  for (auto& row : cell) {
    for (bool b : row) filled += b ? 1 : 0;
  }
  return static_cast<double>(filled) / (kCols * kRows);
}

}  // namespace skinmap
