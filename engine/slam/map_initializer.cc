#include "engine/slam/map_initializer.h"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "engine/core/log.h"
#include "engine/estimators/relative_pose.h"
#include "engine/estimators/triangulation.h"
#include "engine/features/descriptor_matching.h"
#include "engine/slam/epipolar_matching.h"
#include "engine/slam/surface_consistency.h"

namespace skinmap {

namespace {

struct Triangulated {
  int query = -1, train = -1;
  Eigen::Vector3d position;
  double parallax = 0.0;
};

struct PairTrial {
  Rigid3 second_from_first;
  std::vector<Triangulated> points;
  int matches = 0;
  int inliers = 0;
  double median_parallax = 0.0;
};

std::optional<PairTrial> try_pair(const FrameFeatures& a, const FrameFeatures& b, const ViewGeometry& view,
                                  const InitializationOptions& options) {
  const std::vector<cv::DMatch> matches = match_descriptors(a.descriptors, b.descriptors, options.matching);
  if (static_cast<int>(matches.size()) < options.min_inliers) return std::nullopt;
  std::vector<Eigen::Vector2d> pa, pb;
  for (const cv::DMatch& m : matches) {
    pa.push_back(a.undistorted[static_cast<std::size_t>(m.queryIdx)]);
    pb.push_back(b.undistorted[static_cast<std::size_t>(m.trainIdx)]);
  }
  const auto relative = estimate_relative_pose(pa, pb, view.K, options.relative_pose);
  if (!relative || relative->inlier_count < options.min_inliers) return std::nullopt;
  PairTrial trial;
  trial.second_from_first = relative->second_from_first;
  trial.matches = static_cast<int>(matches.size());
  trial.inliers = relative->inlier_count;
  const Eigen::Matrix3d K_inv = view.K.inverse();
  const std::vector<Rigid3> poses = {Rigid3::identity(), trial.second_from_first};
  const double limit = options.relative_pose.threshold_px * options.relative_pose.threshold_px;
  const auto triangulate_pairs = [&](const std::vector<std::pair<int, int>>& pairs) {
    std::vector<Triangulated> points;
    for (const auto& [ka, kb] : pairs) {
      const Eigen::Vector2d& xa = a.undistorted[static_cast<std::size_t>(ka)];
      const Eigen::Vector2d& xb = b.undistorted[static_cast<std::size_t>(kb)];
      const auto X = triangulate_point(poses, {(K_inv * xa.homogeneous()).hnormalized(),
                                               (K_inv * xb.homogeneous()).hnormalized()});
      if (!X) continue;
      bool good = true;
      for (std::size_t v = 0; v < 2 && good; ++v) {
        const Eigen::Vector3d c = poses[v] * *X;
        good = c.z() > 0.0 && ((view.K * c).hnormalized() - (v == 0 ? xa : xb)).squaredNorm() < limit;
      }
      if (!good) continue;
      const double parallax = parallax_deg(poses[0], poses[1], *X);
      // Features that move with the camera (glints of the LED on the gel, vignetting
      // blobs) fit any forward motion and triangulate near infinity: keep them out.
      if (parallax < options.min_point_parallax_deg) continue;
      points.push_back({ka, kb, *X, parallax});
    }
    return points;
  };
  std::vector<std::pair<int, int>> inlier_pairs;
  for (std::size_t i = 0; i < matches.size(); ++i) {
    if (relative->inliers[i]) inlier_pairs.emplace_back(matches[i].queryIdx, matches[i].trainIdx);
  }
  trial.points = triangulate_pairs(inlier_pairs);
  if (static_cast<int>(trial.points.size()) < options.min_inliers) return std::nullopt;
  // With the pose known, the search along epipolar segments finds most of the
  // correspondences the ratio test over all keypoints threw away.
  std::vector<double> depths;
  for (const Triangulated& t : trial.points) depths.push_back(t.position.z());
  std::vector<Triangulated> dense = triangulate_pairs(match_along_epipolar_lines(
      a, {}, b, {}, trial.second_from_first, view.K, depth_range_of(std::move(depths), options.depth_margin),
      options.search));
  if (dense.size() > trial.points.size()) trial.points = std::move(dense);
  DepthSamples samples;
  for (const Triangulated& t : trial.points) {
    samples.pixels.push_back(a.undistorted[static_cast<std::size_t>(t.query)]);
    samples.depths.push_back(t.position.z());
  }
  const std::vector<bool> on_skin = consistent_with_local_surface({}, samples, options.surface);
  std::vector<Triangulated> kept;
  for (std::size_t i = 0; i < trial.points.size(); ++i) {
    if (on_skin[i]) kept.push_back(trial.points[i]);
  }
  trial.points = std::move(kept);
  if (static_cast<int>(trial.points.size()) < options.min_inliers) return std::nullopt;
  std::vector<double> parallaxes;
  for (const Triangulated& t : trial.points) parallaxes.push_back(t.parallax);
  if (static_cast<int>(trial.points.size()) < options.min_inliers) return std::nullopt;
  std::nth_element(parallaxes.begin(), parallaxes.begin() + static_cast<long>(parallaxes.size() / 2), parallaxes.end());
  trial.median_parallax = parallaxes[parallaxes.size() / 2];
  return trial;
}

}  // namespace

std::optional<MapInitialization> initialize_map(SkinMap& map, FrameFeatureStream& frames, std::size_t start,
                                                const ViewGeometry& view, const InitializationOptions& options,
                                                const BundleAdjustmentOptions& bundle) {
  const std::size_t n = frames.size();
  for (std::size_t first = start; first + 1 < n; ++first) {
    std::optional<PairTrial> chosen;
    std::size_t second = 0;
    std::optional<PairTrial> fallback;  // the best pair with at least half the parallax asked for
    std::size_t fallback_second = 0;
    const std::size_t last = std::min(n - 1, first + static_cast<std::size_t>(options.max_frame_span));
    for (std::size_t candidate = first + 1; candidate <= last; ++candidate) {
      // Copy: the stream may evict while reading ahead.
      const FrameFeatures a = frames.at(first).features;
      const auto trial = try_pair(a, frames.at(candidate).features, view, options);
      log(LogLevel::kDebug, "slam.initial_pair_tried",
          {{"first", first}, {"second", candidate}, {"keypoints", a.size()},
           {"inliers", trial ? trial->inliers : 0}, {"points", trial ? trial->points.size() : 0},
           {"median_parallax_deg", trial ? trial->median_parallax : 0.0}});
      if (!trial) {
        if (fallback) break;  // overlap is running out; the earlier pair is as good as it gets
        continue;
      }
      if (trial->median_parallax >= options.min_median_parallax_deg) {
        chosen = trial;
        second = candidate;
        break;
      }
      if (trial->median_parallax >= 0.5 * options.min_median_parallax_deg &&
          (!fallback || trial->median_parallax > fallback->median_parallax)) {
        fallback = trial;
        fallback_second = candidate;
      }
    }
    if (!chosen && fallback) {
      chosen = fallback;
      second = fallback_second;
    }
    if (!chosen) continue;

    // Set the unit: median depth = the rig's working distance.
    std::vector<double> depths;
    for (const Triangulated& t : chosen->points) depths.push_back(t.position.z());
    std::nth_element(depths.begin(), depths.begin() + static_cast<long>(depths.size() / 2), depths.end());
    const double unit = kNominalWorkingDistanceMm / depths[depths.size() / 2];
    Keyframe k0, k1;
    k0.frame_index = first;
    k0.features = frames.at(first).features;
    k1.frame_index = second;
    k1.features = frames.at(second).features;
    k1.camera_from_world = chosen->second_from_first;
    k1.camera_from_world.translation *= unit;
    const int a = map.add_keyframe(std::move(k0));
    const int b = map.add_keyframe(std::move(k1));
    for (const Triangulated& t : chosen->points) {
      const int p = map.add_point(t.position * unit);
      map.add_observation(p, a, t.query);
      map.add_observation(p, b, t.train);
    }
    MapInitialization result;
    result.first = first;
    result.second = second;
    result.matches = chosen->matches;
    result.inliers = chosen->inliers;
    result.median_parallax_deg = chosen->median_parallax;
    result.bundle = adjust_bundle(map, view.K, {b}, bundle);
    result.points = static_cast<int>(map.valid_point_count());
    return result;
  }
  return std::nullopt;
}

}  // namespace skinmap
