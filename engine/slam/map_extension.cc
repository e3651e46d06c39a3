#include "engine/slam/map_extension.h"

#include <algorithm>
#include <map>

#include "engine/estimators/triangulation.h"
#include "engine/slam/epipolar_matching.h"
#include "engine/slam/surface_consistency.h"

namespace skinmap {

bool needs_keyframe(double coverage, int inliers, const MappingOptions& options) {
  return coverage < options.min_coverage || inliers < options.min_tracked;
}

std::vector<int> covisible_keyframes(const SkinMap& map, int keyframe, int count) {
  std::map<int, int> shared;
  for (int p : map.keyframe(keyframe).point_of_keypoint) {
    if (p < 0) continue;
    for (const MapObservation& o : map.point(p).observations) {
      if (o.keyframe != keyframe) ++shared[o.keyframe];
    }
  }
  std::vector<std::pair<int, int>> ranked(shared.begin(), shared.end());
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
    return a.second != b.second ? a.second > b.second : a.first > b.first;
  });
  std::vector<int> result;
  for (const auto& [k, n] : ranked) {
    if (static_cast<int>(result.size()) >= count) break;
    result.push_back(k);
  }
  return result;
}

namespace {

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(values.size() / 2), values.end());
  return values[values.size() / 2];
}

// Recent keyframes sharing enough points with `keyframe` at a median parallax of at
// least `min_parallax_deg`, the widest baseline first (its points are the best
// conditioned; the later partners add points the first could not see).
std::vector<std::pair<int, double>> rank_partners(const SkinMap& map, int keyframe, const MappingOptions& options) {
  std::vector<std::pair<int, double>> ranked;
  const int first = std::max(0, keyframe - options.partner_candidates);
  for (int k = keyframe - 1; k >= first; --k) {
    std::vector<double> parallaxes;
    for (int p : map.keyframe(keyframe).point_of_keypoint) {
      if (p < 0) continue;
      for (const MapObservation& o : map.point(p).observations) {
        if (o.keyframe == k) {
          parallaxes.push_back(parallax_deg(map.keyframe(keyframe).camera_from_world,
                                            map.keyframe(k).camera_from_world, map.point(p).position));
        }
      }
    }
    if (parallaxes.size() < 20) continue;
    const double m = median(parallaxes);
    if (m >= options.min_parallax_deg) ranked.emplace_back(k, m);
  }
  std::sort(ranked.begin(), ranked.end(), [](const auto& x, const auto& y) { return x.second > y.second; });
  return ranked;
}

int triangulate_with_partner(SkinMap& map, int keyframe, int partner, const ViewGeometry& view,
                             const MappingOptions& options) {
  const Keyframe& a = map.keyframe(keyframe);
  const Keyframe& b = map.keyframe(partner);
  std::vector<int> free_a, free_b;
  for (std::size_t i = 0; i < a.point_of_keypoint.size(); ++i) {
    if (a.point_of_keypoint[i] < 0) free_a.push_back(static_cast<int>(i));
  }
  for (std::size_t i = 0; i < b.point_of_keypoint.size(); ++i) {
    if (b.point_of_keypoint[i] < 0) free_b.push_back(static_cast<int>(i));
  }
  if (free_a.empty() || free_b.empty()) return 0;
  std::vector<double> depths;
  for (int p : a.point_of_keypoint) {
    if (p >= 0 && map.point(p).valid) depths.push_back((a.camera_from_world * map.point(p).position).z());
  }
  if (depths.size() < 10) return 0;
  const Rigid3 b_from_a = b.camera_from_world * a.camera_from_world.inverse();
  const std::vector<std::pair<int, int>> matches =
      match_along_epipolar_lines(a.features, free_a, b.features, free_b, b_from_a, view.K,
                                 depth_range_of(std::move(depths), options.depth_margin), options.search);

  const Eigen::Matrix3d K_inv = view.K.inverse();
  const std::vector<Rigid3> poses = {a.camera_from_world, b.camera_from_world};
  const double limit = options.triangulation_px * options.triangulation_px;
  std::vector<std::pair<int, int>> accepted;
  std::vector<Eigen::Vector3d> positions;
  for (const auto& [ka, kb] : matches) {
    const Eigen::Vector2d& pa = a.features.undistorted[static_cast<std::size_t>(ka)];
    const Eigen::Vector2d& pb = b.features.undistorted[static_cast<std::size_t>(kb)];
    const auto X = triangulate_point(poses, {(K_inv * pa.homogeneous()).hnormalized(),
                                             (K_inv * pb.homogeneous()).hnormalized()});
    if (!X) continue;
    const Eigen::Vector3d ca = a.camera_from_world * *X, cb = b.camera_from_world * *X;
    if (ca.z() <= 0.0 || cb.z() <= 0.0) continue;
    if (((view.K * ca).hnormalized() - pa).squaredNorm() > limit) continue;
    if (((view.K * cb).hnormalized() - pb).squaredNorm() > limit) continue;
    if (parallax_deg(a.camera_from_world, b.camera_from_world, *X) < options.min_parallax_deg) continue;
    accepted.emplace_back(ka, kb);
    positions.push_back(*X);
  }
  DepthSamples references, candidates;
  for (std::size_t kp = 0; kp < a.point_of_keypoint.size(); ++kp) {
    const int p = a.point_of_keypoint[kp];
    if (p < 0 || !map.point(p).valid) continue;
    references.pixels.push_back(a.features.undistorted[kp]);
    references.depths.push_back((a.camera_from_world * map.point(p).position).z());
  }
  for (std::size_t i = 0; i < accepted.size(); ++i) {
    candidates.pixels.push_back(a.features.undistorted[static_cast<std::size_t>(accepted[i].first)]);
    candidates.depths.push_back((a.camera_from_world * positions[i]).z());
  }
  const std::vector<bool> on_skin = consistent_with_local_surface(references, candidates, options.surface);
  int added = 0;
  for (std::size_t i = 0; i < accepted.size(); ++i) {
    if (!on_skin[i]) continue;
    ++added;
    const int p = map.add_point(positions[i]);
    map.add_observation(p, keyframe, accepted[i].first);
    map.add_observation(p, partner, accepted[i].second);
  }
  return added;
}

}  // namespace

MapExtension extend_map(SkinMap& map, std::size_t frame_index, const FrameFeatures& features,
                        const FrameLocalization& tracked, const ViewGeometry& view, const MappingOptions& options,
                        const BundleAdjustmentOptions& bundle) {
  MapExtension result;
  Keyframe frame;
  frame.frame_index = frame_index;
  frame.camera_from_world = tracked.camera_from_world;
  frame.features = features;
  result.keyframe = map.add_keyframe(std::move(frame));
  // The tracked points gain this view's descriptors: a point's look from every keyframe.
  for (const PointMatch& m : tracked.inlier_matches) {
    if (map.point(m.point).valid) map.add_observation(m.point, result.keyframe, m.keypoint);
  }
  std::vector<std::pair<int, double>> ranked = rank_partners(map, result.keyframe, options);
  const std::size_t widest = std::min(ranked.size(), static_cast<std::size_t>(options.max_partners));
  for (std::size_t i = 0; i < widest; ++i) {
    if (result.partner < 0) {
      result.partner = ranked[i].first;
      result.partner_parallax_deg = ranked[i].second;
    }
    result.new_points += triangulate_with_partner(map, result.keyframe, ranked[i].first, view, options);
  }
  // A starving keyframe (the widest partners overlap too little of its view) takes the
  // nearest remaining partners too, whose views it shares most.
  std::sort(ranked.begin() + static_cast<long>(widest), ranked.end(),
            [](const auto& x, const auto& y) { return x.first > y.first; });
  for (std::size_t i = widest; i < ranked.size(); ++i) {
    if (map.keyframe(result.keyframe).mapped_keypoints() >= options.min_keyframe_points) break;
    result.new_points += triangulate_with_partner(map, result.keyframe, ranked[i].first, view, options);
    ++result.starving_partners;
  }
  std::vector<int> variable = {result.keyframe};
  for (int k : covisible_keyframes(map, result.keyframe, options.local_neighbours)) {
    if (k != 0) variable.push_back(k);  // the first keyframe holds the world frame
  }
  result.bundle = adjust_bundle(map, view.K, variable, bundle);
  return result;
}

}  // namespace skinmap
