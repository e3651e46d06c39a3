#include "engine/planar/planar_tracker.h"

#include <algorithm>
#include <array>
#include <chrono>


#include "engine/core/error.h"
#include "engine/estimators/homography.h"

namespace skinmap {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct TrackedFrame {
  FrameFeatures features;
  Eigen::Matrix3d image_from_world = Eigen::Matrix3d::Identity();  // ideal pixels from world mm
};

// World coordinates of the marker's corners, in the detector's corner order.
std::array<Eigen::Vector2d, 4> marker_world_corners(double side) {
  const double h = side / 2.0;
  return {Eigen::Vector2d(-h, -h), Eigen::Vector2d(h, -h), Eigen::Vector2d(h, h), Eigen::Vector2d(-h, h)};
}

// The detection's corners turned so that corner k is the one `predicted` puts nearest
// world corner k. The marker looks the same after a quarter turn, so without this a
// detection could turn the world's axes (a frame 40 mm from the marker then lands
// ~28 mm away). Any translation and turns below 45 degrees keep the right order.
ScaleMarkerDetection in_predicted_order(const ScaleMarkerDetection& marker, const CameraModel& camera, double side,
                                        const Eigen::Matrix3d& predicted) {
  const auto world = marker_world_corners(side);
  std::array<Eigen::Vector2d, 4> image;
  for (std::size_t k = 0; k < 4; ++k) image[k] = camera.undistort_pixels({marker.corners[k]}).front();
  int best_shift = 0;
  double best_error = 1e18;
  for (int shift = 0; shift < 4; ++shift) {
    double error = 0.0;
    for (int k = 0; k < 4; ++k) {
      error += (apply_homography(predicted, world[static_cast<std::size_t>(k)]) -
                image[static_cast<std::size_t>((k + shift) % 4)]).squaredNorm();
    }
    if (error < best_error) {
      best_error = error;
      best_shift = shift;
    }
  }
  ScaleMarkerDetection ordered = marker;
  for (int k = 0; k < 4; ++k)
    ordered.corners[static_cast<std::size_t>(k)] = marker.corners[static_cast<std::size_t>((k + best_shift) % 4)];
  return ordered;
}

// The world-to-image homography from a marker detection alone; when a prediction
// exists its corner order is used, otherwise the first detection defines the world axes.
Eigen::Matrix3d homography_from_marker(const ScaleMarkerDetection& marker, const CameraModel& camera, double side,
                                       const std::optional<Eigen::Matrix3d>& predicted) {
  const ScaleMarkerDetection ordered = predicted ? in_predicted_order(marker, camera, side, *predicted) : marker;
  const auto world = marker_world_corners(side);
  std::vector<Eigen::Vector2d> src, dst;
  for (int k = 0; k < 4; ++k) {
    src.push_back(world[static_cast<std::size_t>(k)]);
    dst.push_back(camera.undistort_pixels({ordered.corners[static_cast<std::size_t>(k)]}).front());
  }
  return fit_homography(src, dst);
}

// The world-to-image homography at the anchor from the marker's position, scale and
// in-plane direction and the plane normal from feature motion. A 3 mm square tilts
// poorly: 1.5 px of corner error (gel refraction, blur) is several degrees, and a
// wrong plane tilt turns into millimetres of error along the sweep. Hundreds of
// feature correspondences between two views with parallax fix the normal well.
Eigen::Matrix3d homography_from_marker_and_normal(const ScaleMarkerDetection& marker, const CameraModel& camera,
                                                  double side, const Eigen::Vector3d& normal) {
  const Eigen::Matrix3d K_inverse = camera.K().inverse();
  std::array<Eigen::Vector3d, 4> rays;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d ideal = camera.undistort_pixels({marker.corners[static_cast<std::size_t>(k)]}).front();
    rays[static_cast<std::size_t>(k)] = K_inverse * ideal.homogeneous();
  }
  // Corners on the plane n.X = 1, then scaled so the square has its true side.
  std::array<Eigen::Vector3d, 4> corners;
  for (int k = 0; k < 4; ++k) corners[static_cast<std::size_t>(k)] = rays[static_cast<std::size_t>(k)] / normal.dot(rays[static_cast<std::size_t>(k)]);
  double mean_side = 0.0;
  for (int k = 0; k < 4; ++k) mean_side += (corners[static_cast<std::size_t>(k)] - corners[static_cast<std::size_t>((k + 1) % 4)]).norm() / 4.0;
  for (auto& c : corners) c *= side / mean_side;
  const Eigen::Vector3d origin = (corners[0] + corners[1] + corners[2] + corners[3]) / 4.0;
  // X along the mean of the two sides running from corner 0 to 1 and 3 to 2 (the
  // detector's first side), in the plane.
  Eigen::Vector3d x = (corners[1] - corners[0]) + (corners[2] - corners[3]);
  x = (x - x.dot(normal) * normal).normalized();
  const Eigen::Vector3d y = normal.cross(x);
  Eigen::Matrix3d plane;
  plane.col(0) = x;
  plane.col(1) = y;
  plane.col(2) = origin;
  return camera.K() * plane;
}

// Without a marker the first frame defines the world: the plane one unit in front of
// the camera, axes along the image's (arbitrary scale).
Eigen::Matrix3d unit_plane_homography(const Eigen::Matrix3d& K) {
  Eigen::Matrix3d plane;
  plane << 1, 0, 0, 0, 1, 0, 0, 0, 1;
  return K * plane;
}

Rigid3 world_from_camera_of(const Eigen::Matrix3d& image_from_world, const Eigen::Matrix3d& K) {
  // Z of the marker frame points into the body, away from the camera: the plane's
  // normal as homography decomposition gives it.
  return camera_from_plane_homography(image_from_world, K).inverse();
}

// A detection that disagrees with the tracked prediction by more than this is taken
// as a misdetection (a hair across the ink, the marker half out of view) and not used.
constexpr double kMaxMarkerDisagreementPx = 4.0;

// Largest distance between the detected corners (undistorted) and the corners the
// chained homography predicts, in the best of the four corner orders.
double marker_disagreement_px(const ScaleMarkerDetection& marker, const CameraModel& camera, double side,
                              const Eigen::Matrix3d& predicted) {
  const auto world = marker_world_corners(side);
  double best = 1e18;
  for (int shift = 0; shift < 4; ++shift) {
    double worst = 0.0;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d detected =
          camera.undistort_pixels({marker.corners[static_cast<std::size_t>((k + shift) % 4)]}).front();
      worst = std::max(worst, (apply_homography(predicted, world[static_cast<std::size_t>(k)]) - detected).norm());
    }
    best = std::min(best, worst);
  }
  return best;
}

struct ChainInputs {
  const std::vector<FrameFeatures>& features;
  const std::vector<std::vector<std::int64_t>>& track_ids;  // empty with the SIFT front end
  const std::vector<std::optional<ScaleMarkerDetection>>& markers;
  const CameraModel& camera;
  const PlanarTrackerOptions& options;
  bool metric;
};

struct ChainResult {
  std::vector<std::optional<Eigen::Matrix3d>> image_from_world;
  std::vector<PlanarFrameResult> frames;
};

// The homography from frame `reference` to frame i and the correspondences it came
// from: shared tracks first, descriptors where the tracks do not join the two frames.
struct Link {
  std::vector<cv::DMatch> matches;
  std::vector<Eigen::Vector2d> src, dst;  // ideal pixels in `reference` and in i
  std::optional<HomographyEstimate> estimate;
  bool supported(int min_inliers) const { return estimate && estimate->inlier_count >= min_inliers; }
};

Link estimate_link(const ChainInputs& in, std::size_t reference, std::size_t i) {
  const PlanarTrackerOptions& options = in.options;
  Link link;
  const bool by_track = !in.track_ids.empty();
  for (const bool tracks : {true, false}) {
    if (tracks && !by_track) continue;
    if (!tracks && by_track && link.supported(options.min_inliers)) break;
    link.matches = tracks ? match_track_ids(in.track_ids[reference], in.track_ids[i])
                          : match_descriptors(in.features[reference].descriptors, in.features[i].descriptors,
                                              options.matching);
    link.src.clear();
    link.dst.clear();
    for (const cv::DMatch& m : link.matches) {
      link.src.push_back(in.features[reference].undistorted[static_cast<std::size_t>(m.queryIdx)]);
      link.dst.push_back(in.features[i].undistorted[static_cast<std::size_t>(m.trainIdx)]);
    }
    link.estimate = estimate_homography(link.src, link.dst, options.homography);
  }
  return link;
}

// Links frame i to the tracked frame `reference`: the frame-to-frame homography, then
// re-anchoring to the marker when it is visible. Returns whether i is now tracked.
bool link_frame(const ChainInputs& in, std::size_t i, std::size_t reference, ChainResult& chain, double& seconds) {
  const PlanarTrackerOptions& options = in.options;
  PlanarFrameResult& out = chain.frames[i];
  const auto start = Clock::now();
  const Link link = estimate_link(in, reference, i);
  const std::vector<cv::DMatch>& matches = link.matches;
  const std::vector<Eigen::Vector2d>& src = link.src;
  const std::vector<Eigen::Vector2d>& dst = link.dst;
  const std::optional<HomographyEstimate>& estimate = link.estimate;
  seconds += seconds_since(start);
  std::optional<Eigen::Matrix3d> chained;
  if (estimate && estimate->inlier_count >= options.min_inliers) {
    chained = estimate->H * *chain.image_from_world[reference];
    out.matches = static_cast<int>(matches.size());
    out.inliers = estimate->inlier_count;
    out.rms_transfer_px = estimate->rms_transfer_px;
  } else if (out.matches == 0) {
    // Keep the best failed attempt's figures for the report.
    out.matches = static_cast<int>(matches.size());
    out.inliers = estimate ? estimate->inlier_count : 0;
  }
  const auto& marker = in.markers[i];
  if (in.metric && marker && !chained) {
    // No link to the reference frame: the marker alone places the frame, in the
    // reference's corner order and with its skin tilt (a frame apart the tilt changes
    // by a fraction of a degree; four corners of a 3 mm square fix it to several).
    const Eigen::Matrix3d& predicted = *chain.image_from_world[reference];
    const Eigen::Vector3d normal = camera_from_plane_homography(predicted, in.camera.K()).rotation_matrix().col(2);
    chain.image_from_world[i] = homography_from_marker_and_normal(
        in_predicted_order(*marker, in.camera, options.marker_size_mm, predicted), in.camera, options.marker_size_mm,
        normal);
    out.marker_anchored = true;
  } else if (in.metric && marker && options.reanchor &&
             marker_disagreement_px(*marker, in.camera, options.marker_size_mm, *chained) <= kMaxMarkerDisagreementPx) {
    // Four corners of a 3 mm square pin position and scale well but tilt poorly, so
    // the marker is fitted together with the chained feature correspondences, which
    // span the image and fix the perspective.
    const Eigen::Matrix3d world_from_reference = chain.image_from_world[reference]->inverse();
    std::vector<Eigen::Vector2d> world_points, image_points;
    for (std::size_t m = 0; m < src.size(); ++m) {
      if (!estimate->inliers[m]) continue;
      world_points.push_back(apply_homography(world_from_reference, src[m]));
      image_points.push_back(dst[m]);
    }
    const Eigen::Matrix3d marker_only = homography_from_marker(*marker, in.camera, options.marker_size_mm, chained);
    // The corners weigh as a tenth of the features: enough to stop drift, not enough
    // for their pixel noise to tilt the plane.
    const std::size_t weight = std::max<std::size_t>(1, world_points.size() / 40);
    for (std::size_t w = 0; w < weight; ++w) {
      for (const Eigen::Vector2d& c : marker_world_corners(options.marker_size_mm)) {
        world_points.push_back(c);
        image_points.push_back(apply_homography(marker_only, c));
      }
    }
    chain.image_from_world[i] = fit_homography(world_points, image_points);
    out.marker_anchored = true;
  } else if (chained) {
    chain.image_from_world[i] = chained;
  }
  return chain.image_from_world[i].has_value();
}

// Chains outwards from the anchor, forwards then backwards; `reference` is the last
// tracked frame in the current direction, so a lost frame does not break the chain.
// Frames still lost are then linked to their nearest tracked neighbours, in either
// direction, until nothing changes: a sweep that starts with a jump too large to match
// is recovered from the frames after it.
ChainResult chain_from_anchor(const ChainInputs& in, std::size_t anchor, const Eigen::Matrix3d& anchor_homography,
                              double& seconds) {
  const std::size_t n = in.features.size();
  constexpr std::size_t kRecoveryWindow = 8;
  ChainResult chain;
  chain.image_from_world.resize(n);
  chain.frames.resize(n);
  chain.image_from_world[anchor] = anchor_homography;
  std::size_t reference = anchor;
  for (std::size_t i = anchor + 1; i < n; ++i) {
    if (link_frame(in, i, reference, chain, seconds)) reference = i;
  }
  reference = anchor;
  for (std::size_t i = anchor; i-- > 0;) {
    if (link_frame(in, i, reference, chain, seconds)) reference = i;
  }
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t i = 0; i < n; ++i) {
      if (chain.image_from_world[i]) continue;
      for (std::size_t d = 1; d <= kRecoveryWindow && !chain.image_from_world[i]; ++d) {
        for (const std::size_t j : {i + d, i - d}) {
          if (j >= n || !chain.image_from_world[j] || j == i) continue;  // i - d wraps past 0 to a huge index
          if (link_frame(in, i, j, chain, seconds)) {
            changed = true;
            break;
          }
        }
      }
    }
  }
  return chain;
}

std::size_t tracked_count(const ChainResult& chain) {
  return static_cast<std::size_t>(std::count_if(chain.image_from_world.begin(), chain.image_from_world.end(),
                                                [](const auto& h) { return h.has_value(); }));
}

// The skin plane's normal in the anchor camera, from the chained image-to-image
// homography to the nearest tracked frame that moved enough for the tilt to show
// (median shift of a grid of image points >= 25 px).
std::optional<Eigen::Vector3d> normal_from_chain(const ChainResult& chain, std::size_t anchor, const Eigen::Matrix3d& K,
                                                 const CameraModel& camera, const Eigen::Vector3d& prior) {
  constexpr double kMinMedianShiftPx = 25.0;
  constexpr double kMaxMedianShiftPx = 300.0;
  const std::size_t n = chain.image_from_world.size();
  std::vector<Eigen::Vector2d> grid;
  for (int y = 1; y < 8; ++y)
    for (int x = 1; x < 10; ++x) grid.emplace_back(camera.width() * x / 10.0, camera.height() * y / 8.0);
  for (std::size_t d = 1; d < n; ++d) {
    for (const std::size_t j : {anchor + d, anchor - d}) {
      if (j >= n || !chain.image_from_world[j]) continue;
      const Eigen::Matrix3d H = *chain.image_from_world[j] * chain.image_from_world[anchor]->inverse();
      std::vector<Eigen::Vector2d> a, b;
      std::vector<double> shifts;
      for (const Eigen::Vector2d& p : grid) {
        const Eigen::Vector2d q = apply_homography(H, p);
        if (!camera.in_image(q)) continue;
        a.push_back(p);
        b.push_back(q);
        shifts.push_back((q - p).norm());
      }
      if (shifts.size() < 20) continue;
      std::nth_element(shifts.begin(), shifts.begin() + static_cast<std::ptrdiff_t>(shifts.size() / 2), shifts.end());
      const double median = shifts[shifts.size() / 2];
      if (median < kMinMedianShiftPx || median > kMaxMedianShiftPx) continue;
      if (auto normal = plane_normal_from_homography(H, K, a, b, prior)) return normal;
    }
  }
  return std::nullopt;
}

}  // namespace

const char* to_string(PlanarFrontEnd front_end) { return front_end == PlanarFrontEnd::kKlt ? "klt" : "sift"; }

std::optional<PlanarFrontEnd> planar_front_end_from_string(const std::string& name) {
  if (name == "sift") return PlanarFrontEnd::kSift;
  if (name == "klt") return PlanarFrontEnd::kKlt;
  return std::nullopt;
}

std::string PlanarTrackerOptions::check() const {
  if (std::string bad = features.check(); !bad.empty()) return "features." + bad;
  if (front_end != PlanarFrontEnd::kSift && front_end != PlanarFrontEnd::kKlt) return "front_end must be sift or klt";
  if (std::string bad = tracking.check(); !bad.empty()) return "tracking." + bad;
  if (std::string bad = matching.check(); !bad.empty()) return "matching." + bad;
  if (std::string bad = homography.check(); !bad.empty()) return "homography." + bad;
  if (std::string bad = marker.check(); !bad.empty()) return "marker." + bad;
  if (marker_size_mm < 0.0) return "marker_size_mm must be 0 (no marker) or positive";
  if (min_inliers < 4) return "min_inliers must be at least 4";
  return {};
}

PlanarTrackingResult track_planar(CameraFrameSource& frames, const CameraModel& camera, const PlanarTrackerOptions& options,
                                  Progress& progress) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "track planar skin", "PlanarTrackerOptions", bad);
  }
  const std::size_t n = frames.size();
  PlanarTrackingResult result;
  result.frames.resize(n);
  if (n == 0) return result;
  const FeatureExtractor extractor(options.features, camera);
  const Eigen::Matrix3d K = camera.K();
  const bool use_marker = options.marker_size_mm > 0.0;

  // Pass 1: features and marker detections, one frame decoded at a time.
  std::vector<FrameFeatures> features(n);
  std::vector<std::vector<std::int64_t>> track_ids;
  std::optional<FeatureTrackFrontEnd> tracker;
  if (options.front_end == PlanarFrontEnd::kKlt) {
    tracker.emplace(options.features, options.tracking, camera);
    track_ids.resize(n);
  }
  std::vector<std::optional<ScaleMarkerDetection>> markers(n);
  progress.begin("extract features", static_cast<std::int64_t>(n));
  for (std::size_t i = 0; i < n; ++i) {
    progress.check_cancelled();
    const cv::Mat frame = frames.camera_frame(i);
    auto start = Clock::now();
    if (tracker) {
      TrackedFeatures tracked = tracker->next(frame);
      features[i] = std::move(tracked.features);
      track_ids[i] = std::move(tracked.track_ids);
      result.keyframes += tracked.keyframe ? 1 : 0;
    } else {
      features[i] = extractor.extract_prepared(extractor.prepare(frame));
      ++result.keyframes;
    }
    result.feature_seconds += seconds_since(start);
    if (use_marker) {
      start = Clock::now();
      markers[i] = detect_scale_marker(marker_grey(frame), options.marker);
      result.marker_seconds += seconds_since(start);
    }
    progress.advance();
  }
  progress.end();

  std::size_t anchor = 0;
  Eigen::Matrix3d anchor_homography = unit_plane_homography(K);
  for (std::size_t i = 0; i < n && use_marker; ++i) {
    if (markers[i]) {
      anchor = i;
      anchor_homography = homography_from_marker(*markers[i], camera, options.marker_size_mm, std::nullopt);
      result.metric = true;
      break;
    }
  }
  ChainInputs inputs{features, track_ids, markers, camera, options, result.metric};
  progress.begin("track", 0);

  ChainResult chain = chain_from_anchor(inputs, anchor, anchor_homography, result.matching_seconds);
  if (tracked_count(chain) <= 1) {
    // The anchor linked to no other frame: a first step too long to match (dark skin,
    // the simulator's 4 mm two-view baseline) would leave every frame untracked. The
    // anchor moves to the first later frame that links to the next - one that sees the
    // marker, to stay metric, or else any, and the world is then that frame's view in
    // arbitrary scale. Frames before it are linked backwards where they can be.
    const auto start = Clock::now();
    const auto first_linked = [&](bool with_marker) -> std::optional<std::size_t> {
      for (std::size_t i = anchor + 1; i + 1 < n; ++i) {
        if (with_marker && !markers[i]) continue;
        if (estimate_link(inputs, i, i + 1).supported(options.min_inliers)) return i;
      }
      return std::nullopt;
    };
    std::optional<std::size_t> linked = result.metric ? first_linked(true) : std::nullopt;
    if (linked) {
      anchor_homography = homography_from_marker(*markers[*linked], camera, options.marker_size_mm, std::nullopt);
    } else if ((linked = first_linked(false))) {
      result.metric = inputs.metric = false;
      anchor_homography = unit_plane_homography(K);
    }
    result.matching_seconds += seconds_since(start);
    if (linked) {
      anchor = *linked;
      chain = chain_from_anchor(inputs, anchor, anchor_homography, result.matching_seconds);
    }
  }
  // The marker fixes position, scale and in-plane direction; its tilt is refined from
  // the plane-induced homography between the anchor and a frame with parallax, and the
  // chain is rebuilt from the refined anchor (image-to-image homographies do not depend
  // on the anchor, so the second pass only recomposes and re-anchors).
  if (result.metric) {
    const Eigen::Vector3d rough_normal = camera_from_plane_homography(anchor_homography, K).rotation_matrix().col(2);
    if (const auto normal = normal_from_chain(chain, anchor, K, camera, rough_normal)) {
      anchor_homography = homography_from_marker_and_normal(*markers[anchor], camera, options.marker_size_mm, *normal);
      result.plane_from_features = true;
      chain = chain_from_anchor(inputs, anchor, anchor_homography, result.matching_seconds);
    }
  }
  progress.end();
  for (std::size_t i = 0; i < n; ++i) {
    PlanarFrameResult& out = result.frames[i];
    out = chain.frames[i];
    out.tracked = chain.image_from_world[i].has_value();
  }
  result.frames[anchor].marker_anchored = result.metric;
  std::vector<std::optional<Eigen::Matrix3d>>& image_from_world = chain.image_from_world;
  result.frames[anchor].tracked = true;
  for (std::size_t i = 0; i < n; ++i) {
    if (result.frames[i].tracked) result.frames[i].world_from_camera = world_from_camera_of(*image_from_world[i], K);
  }
  return result;
}

}  // namespace skinmap
