#include "engine/slam/map_initializer.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <nlohmann/json.hpp>

#include "engine/core/log.h"
#include "engine/estimators/homography.h"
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
  double score = 0.0;  // conditioned_points of the initial map
};

// Pose hypotheses for the pair: the five-point RANSAC's, and the decompositions of the
// homography over the same matches. Skin is nearly planar, and a plane's correspondences
// fit two essential matrices (the true motion and its "twisted" partner, which moves
// along the plane's normal); the five-point RANSAC returns either. The homography's
// decompositions hold both, so scoring all hypotheses by triangulation finds the true one.
std::vector<Rigid3> motion_hypotheses(const RelativePoseEstimate* relative, const std::vector<Eigen::Vector2d>& pa,
                                      const std::vector<Eigen::Vector2d>& pb, const Eigen::Matrix3d& K,
                                      const RansacOptions& ransac) {
  std::vector<Rigid3> hypotheses;
  if (relative != nullptr) hypotheses.push_back(relative->second_from_first);
  const auto homography = estimate_homography(pa, pb, ransac);
  if (!homography) return hypotheses;
  cv::Mat H, camera;
  cv::eigen2cv(homography->H, H);
  cv::eigen2cv(K, camera);
  std::vector<cv::Mat> rotations, translations, normals;
  const int solutions = cv::decomposeHomographyMat(H, camera, rotations, translations, normals);
  for (int i = 0; i < solutions; ++i) {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    cv::cv2eigen(rotations[static_cast<std::size_t>(i)], R);
    cv::cv2eigen(translations[static_cast<std::size_t>(i)], t);
    if (t.norm() < 1e-9) continue;  // a pure rotation: nothing to triangulate from
    hypotheses.push_back(Rigid3::from_rotation_matrix(R, t.normalized()));
  }
  return hypotheses;
}

// Hypotheses that move the camera in directions this far apart are different answers,
// not the same answer estimated twice (the twisted pair's are ~90 deg apart).
constexpr double kDistinctMotionDeg = 30.0;

// Of ambiguous hypotheses, one must spread the skin's depths over less than 1 / this
// of every other's spread to be taken.
constexpr double kClearlyFlatter = 2.0;

// The spread of the points' depths in the first view, relative to their median: the
// 10th to 90th percentile over the median.
double depth_spread(const std::vector<Triangulated>& points) {
  std::vector<double> z;
  for (const Triangulated& t : points) z.push_back(t.position.z());
  std::sort(z.begin(), z.end());
  return (z[z.size() * 9 / 10] - z[z.size() / 10]) / z[z.size() / 2];
}

double direction_angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

// How well the pair conditions a map: each point counts fully once its parallax reaches
// the median asked for, and in proportion below (its depth is that much less certain).
double conditioned_points(const std::vector<double>& parallaxes, double target_deg) {
  double score = 0.0;
  for (double p : parallaxes) score += std::min(1.0, p / target_deg);
  return score;
}

std::optional<PairTrial> try_pair(const FrameFeatures& a, const FrameFeatures& b, const ViewGeometry& view,
                                  const InitializationOptions& options, std::string* refusal) {
  const auto refuse = [&](std::string why) -> std::optional<PairTrial> {
    if (refusal != nullptr) *refusal = std::move(why);
    return std::nullopt;
  };
  const std::vector<cv::DMatch> matches = match_descriptors(a.descriptors, b.descriptors, options.matching);
  if (static_cast<int>(matches.size()) < options.min_inliers) return refuse("too few matches");
  std::vector<Eigen::Vector2d> pa, pb;
  for (const cv::DMatch& m : matches) {
    pa.push_back(a.undistorted[static_cast<std::size_t>(m.queryIdx)]);
    pb.push_back(b.undistorted[static_cast<std::size_t>(m.trainIdx)]);
  }
  const auto relative = estimate_relative_pose(pa, pb, view.K, options.relative_pose);
  PairTrial trial;
  trial.matches = static_cast<int>(matches.size());
  const Eigen::Matrix3d K_inv = view.K.inverse();
  const double limit = options.relative_pose.threshold_px * options.relative_pose.threshold_px;
  const auto triangulate_pairs = [&](const Rigid3& second_from_first, const std::vector<std::pair<int, int>>& pairs) {
    const std::vector<Rigid3> poses = {Rigid3::identity(), second_from_first};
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
  std::vector<std::pair<int, int>> matched_pairs;
  for (const cv::DMatch& m : matches) matched_pairs.emplace_back(m.queryIdx, m.trainIdx);
  // Each hypothesis scored by the matches it triangulates well; the best must beat every
  // distinct one clearly, or the pair cannot tell them apart (ORB-SLAM's test).
  struct Scored {
    Rigid3 motion;
    std::vector<Triangulated> points;
  };
  std::vector<Scored> scored;
  for (const Rigid3& motion : motion_hypotheses(relative ? &*relative : nullptr, pa, pb, view.K, options.relative_pose)) {
    scored.push_back({motion, triangulate_pairs(motion, matched_pairs)});
  }
  if (scored.empty()) return refuse("no relative pose");
  std::stable_sort(scored.begin(), scored.end(),
                   [](const Scored& x, const Scored& y) { return x.points.size() > y.points.size(); });
  if (static_cast<int>(scored.front().points.size()) < options.min_inliers) return refuse("too few triangulated inliers");
  // The rivals: distinct motions triangulating nearly as many points as the best.
  std::vector<const Scored*> rivals = {&scored.front()};
  for (std::size_t i = 1; i < scored.size(); ++i) {
    if (static_cast<double>(scored[i].points.size()) <=
        options.max_ambiguity * static_cast<double>(scored.front().points.size())) {
      break;  // sorted: the rest score lower still
    }
    if (direction_angle_deg(scored[i].motion.translation, scored.front().motion.translation) >= kDistinctMotionDeg) {
      rivals.push_back(&scored[i]);
    }
  }
  // The probe holds the camera facing the skin at its standoff, so of rivals that fit
  // the matches alike the one putting the skin at nearly one depth is taken, when
  // clearly flatter than every other (the planar twin puts it steeply slanted).
  const Scored* chosen = rivals.front();
  if (rivals.size() > 1) {
    std::vector<double> spreads;
    for (const Scored* r : rivals) spreads.push_back(depth_spread(r->points));
    const std::size_t flattest =
        static_cast<std::size_t>(std::min_element(spreads.begin(), spreads.end()) - spreads.begin());
    for (std::size_t i = 0; i < rivals.size(); ++i) {
      if (i != flattest && !(kClearlyFlatter * spreads[flattest] < spreads[i])) return refuse("ambiguous motion");
    }
    chosen = rivals[flattest];
  }
  const Scored& best = *chosen;
  trial.second_from_first = best.motion;
  trial.inliers = static_cast<int>(best.points.size());
  trial.points = best.points;
  // With the pose known, the search along epipolar segments finds most of the
  // correspondences the ratio test over all keypoints threw away.
  std::vector<double> depths;
  for (const Triangulated& t : trial.points) depths.push_back(t.position.z());
  std::vector<Triangulated> dense = triangulate_pairs(trial.second_from_first, match_along_epipolar_lines(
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
  if (static_cast<int>(trial.points.size()) < options.min_inliers) return refuse("too few points on the skin");
  std::vector<double> parallaxes;
  for (const Triangulated& t : trial.points) parallaxes.push_back(t.parallax);
  trial.score = conditioned_points(parallaxes, options.min_median_parallax_deg);
  std::nth_element(parallaxes.begin(), parallaxes.begin() + static_cast<long>(parallaxes.size() / 2), parallaxes.end());
  trial.median_parallax = parallaxes[parallaxes.size() / 2];
  return trial;
}

struct Partner {
  std::size_t second = 0;
  PairTrial trial;
};

// The partner of `first` giving the best-conditioned initial map: the candidates from
// the first that reaches the median parallax asked for to `quality_window` frames after
// it, scored by conditioned_points (the first frame to pass is often a poor pair: few
// matches survive a turn, or the pose is the planar ambiguity's wrong twin). Without
// any that passes, the best with half that parallax.
std::optional<Partner> best_partner(FrameStream& frames, std::size_t first, const ViewGeometry& view,
                                    const InitializationOptions& options) {
  const std::size_t n = frames.size();
  std::optional<Partner> best, fallback;
  std::optional<std::size_t> window_end;
  const std::size_t last = std::min(n - 1, first + static_cast<std::size_t>(options.max_frame_span));
  // Copy, once: the stream may evict the first frame while reading ahead.
  const FrameFeatures a = frames.at(first).features;
  for (std::size_t candidate = first + 1; candidate <= last; ++candidate) {
    if (window_end && candidate > *window_end) break;
    std::string refusal;
    const auto trial = try_pair(a, frames.at(candidate).features, view, options, &refusal);
    log(LogLevel::kDebug, "slam.initial_pair_tried",
        {{"first", first}, {"second", candidate}, {"keypoints", a.size()}, {"refusal", refusal},
         {"inliers", trial ? trial->inliers : 0}, {"points", trial ? trial->points.size() : 0},
         {"median_parallax_deg", trial ? trial->median_parallax : 0.0}, {"score", trial ? trial->score : 0.0}});
    if (!trial) continue;
    if (trial->median_parallax >= options.min_median_parallax_deg) {
      if (!window_end) window_end = candidate + static_cast<std::size_t>(options.quality_window);
      if (!best || trial->score > best->trial.score) best = Partner{candidate, *trial};
    } else if (trial->median_parallax >= 0.5 * options.min_median_parallax_deg &&
               (!fallback || trial->score > fallback->trial.score)) {
      fallback = Partner{candidate, *trial};
    }
  }
  return best ? best : fallback;
}

}  // namespace

std::optional<MapInitialization> initialize_map(SkinMap& map, FrameStream& frames, std::size_t start,
                                                const ViewGeometry& view, const InitializationOptions& options,
                                                const BundleAdjustmentOptions& bundle) {
  const std::size_t n = frames.size();
  for (std::size_t from = start; from + 1 < n; from += static_cast<std::size_t>(options.first_frames)) {
    // The first frame too is chosen among a few: a session's first frames can be far
    // apart or turned, a poor base for every pair.
    std::optional<Partner> partner;
    std::size_t first = from;
    for (std::size_t f = from; f + 1 < n; ++f) {
      if (f >= from + static_cast<std::size_t>(options.first_frames)) {
        // A weak best pair (a fast first move leaves few shared points) is a map the
        // tracker soon loses: later first frames are tried too.
        const bool weak = partner && static_cast<int>(partner->trial.points.size()) < options.min_good_points;
        if (!weak || f >= from + static_cast<std::size_t>(options.max_first_frames)) break;
      }
      std::optional<Partner> p = best_partner(frames, f, view, options);
      if (p && (!partner || p->trial.score > partner->trial.score)) {
        partner = std::move(p);
        first = f;
      }
    }
    if (!partner) continue;
    const PairTrial* chosen = &partner->trial;
    const std::size_t second = partner->second;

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
