#include "engine/slam/map_extension.h"

#include <algorithm>
#include <map>

#include "engine/estimators/triangulation.h"
#include "engine/features/descriptor_matching.h"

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

// The partner with enough shared points whose median parallax is largest, preferring
// those reaching `min_partner_parallax_deg` with the most overlap.
int choose_partner(const SkinMap& map, int keyframe, const MappingOptions& options, double* parallax) {
  int best = -1;
  double best_parallax = 0.0;
  int best_shared = 0;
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
    const int shared = static_cast<int>(parallaxes.size());
    const bool enough = m >= options.min_partner_parallax_deg;
    const bool best_enough = best_parallax >= options.min_partner_parallax_deg;
    const bool better = best < 0 || (enough && !best_enough) || (enough && best_enough && shared > best_shared) ||
                        (!enough && !best_enough && m > best_parallax);
    if (better) {
      best = k;
      best_parallax = m;
      best_shared = shared;
    }
  }
  *parallax = best_parallax;
  return best_parallax >= options.min_parallax_deg ? best : -1;
}

// Sampson distance (px) of a correspondence under the fundamental matrix F.
double sampson(const Eigen::Matrix3d& F, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector3d x = a.homogeneous(), y = b.homogeneous();
  const Eigen::Vector3d Fx = F * x, Fty = F.transpose() * y;
  const double e = y.dot(Fx);
  const double d = Fx.x() * Fx.x() + Fx.y() * Fx.y() + Fty.x() * Fty.x() + Fty.y() * Fty.y();
  return d > 0.0 ? std::abs(e) / std::sqrt(d) : 1e9;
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
  cv::Mat da(static_cast<int>(free_a.size()), 128, CV_32F), db(static_cast<int>(free_b.size()), 128, CV_32F);
  for (std::size_t i = 0; i < free_a.size(); ++i) a.features.descriptors.row(free_a[i]).copyTo(da.row(static_cast<int>(i)));
  for (std::size_t i = 0; i < free_b.size(); ++i) b.features.descriptors.row(free_b[i]).copyTo(db.row(static_cast<int>(i)));
  const std::vector<cv::DMatch> matches = match_descriptors(da, db, options.matching);

  const Rigid3 b_from_a = b.camera_from_world * a.camera_from_world.inverse();
  const Eigen::Vector3d t = b_from_a.translation;
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d K_inv = view.K.inverse();
  const Eigen::Matrix3d F = K_inv.transpose() * tx * b_from_a.rotation_matrix() * K_inv;
  const std::vector<Rigid3> poses = {a.camera_from_world, b.camera_from_world};
  const double limit = options.triangulation_px * options.triangulation_px;
  std::vector<std::pair<int, int>> accepted;
  std::vector<Eigen::Vector3d> positions;
  for (const cv::DMatch& m : matches) {
    const int ka = free_a[static_cast<std::size_t>(m.queryIdx)];
    const int kb = free_b[static_cast<std::size_t>(m.trainIdx)];
    const Eigen::Vector2d& pa = a.features.undistorted[static_cast<std::size_t>(ka)];
    const Eigen::Vector2d& pb = b.features.undistorted[static_cast<std::size_t>(kb)];
    if (sampson(F, pa, pb) > options.epipolar_px) continue;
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
  for (std::size_t i = 0; i < accepted.size(); ++i) {
    const int p = map.add_point(positions[i]);
    map.add_observation(p, keyframe, accepted[i].first);
    map.add_observation(p, partner, accepted[i].second);
  }
  return static_cast<int>(accepted.size());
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
  result.partner = choose_partner(map, result.keyframe, options, &result.partner_parallax_deg);
  if (result.partner >= 0) result.new_points = triangulate_with_partner(map, result.keyframe, result.partner, view, options);
  std::vector<int> variable = {result.keyframe};
  for (int k : covisible_keyframes(map, result.keyframe, options.local_neighbours)) {
    if (k != 0) variable.push_back(k);  // the first keyframe holds the world frame
  }
  result.bundle = adjust_bundle(map, view.K, variable, bundle);
  return result;
}

}  // namespace skinmap
