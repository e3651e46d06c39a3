#include "engine/planar/planar_tracker.h"

#include <chrono>

#include <opencv2/imgproc.hpp>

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

// The world-to-image homography from a marker detection. The marker looks the same
// after a quarter turn, so when a prediction exists the corner order that agrees with
// it is used; otherwise the first detection defines the world axes.
Eigen::Matrix3d homography_from_marker(const ScaleMarkerDetection& marker, const CameraModel& camera, double side,
                                       const std::optional<Eigen::Matrix3d>& predicted) {
  std::vector<Eigen::Vector2d> image;
  for (const auto& c : marker.corners) image.push_back(camera.undistort_pixels({c}).front());
  const auto world = marker_world_corners(side);
  int best_shift = 0;
  if (predicted) {
    double best_error = 1e18;
    for (int shift = 0; shift < 4; ++shift) {
      double error = 0.0;
      for (int k = 0; k < 4; ++k) {
        error += (apply_homography(*predicted, world[static_cast<std::size_t>(k)]) -
                  image[static_cast<std::size_t>((k + shift) % 4)]).squaredNorm();
      }
      if (error < best_error) {
        best_error = error;
        best_shift = shift;
      }
    }
  }
  std::vector<Eigen::Vector2d> src, dst;
  for (int k = 0; k < 4; ++k) {
    src.push_back(world[static_cast<std::size_t>(k)]);
    dst.push_back(image[static_cast<std::size_t>((k + best_shift) % 4)]);
  }
  return fit_homography(src, dst);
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

}  // namespace

std::string PlanarTrackerOptions::check() const {
  if (std::string bad = features.check(); !bad.empty()) return "features." + bad;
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
  std::vector<std::optional<ScaleMarkerDetection>> markers(n);
  progress.begin("extract features", static_cast<std::int64_t>(n));
  for (std::size_t i = 0; i < n; ++i) {
    progress.check_cancelled();
    const cv::Mat frame = frames.camera_frame(i);
    auto start = Clock::now();
    const cv::Mat prepared = extractor.prepare(frame);
    features[i] = extractor.extract_prepared(prepared);
    result.feature_seconds += seconds_since(start);
    if (use_marker) {
      start = Clock::now();
      cv::Mat grey;
      cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
      markers[i] = detect_scale_marker(grey, options.marker);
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
  std::vector<std::optional<Eigen::Matrix3d>> image_from_world(n);
  image_from_world[anchor] = anchor_homography;
  result.frames[anchor].marker_anchored = result.metric;

  // Pass 2: chain outwards from the anchor, forwards then backwards. `reference` is the
  // last tracked frame in the current direction, so a lost frame does not break the chain.
  progress.begin("track", static_cast<std::int64_t>(n - 1));
  const auto track_frame = [&](std::size_t i, std::size_t& reference) {
    progress.check_cancelled();
    PlanarFrameResult& out = result.frames[i];
    const auto start = Clock::now();
    const auto matches = match_descriptors(features[reference].descriptors, features[i].descriptors, options.matching);
    std::vector<Eigen::Vector2d> src, dst;
    for (const cv::DMatch& m : matches) {
      src.push_back(features[reference].undistorted[static_cast<std::size_t>(m.queryIdx)]);
      dst.push_back(features[i].undistorted[static_cast<std::size_t>(m.trainIdx)]);
    }
    out.matches = static_cast<int>(matches.size());
    const auto estimate = estimate_homography(src, dst, options.homography);
    result.matching_seconds += seconds_since(start);
    std::optional<Eigen::Matrix3d> chained;
    if (estimate) {
      out.inliers = estimate->inlier_count;
      out.rms_transfer_px = estimate->rms_transfer_px;
      if (estimate->inlier_count >= options.min_inliers) chained = estimate->H * *image_from_world[reference];
    }
    if (result.metric && markers[i] && !chained) {
      image_from_world[i] = homography_from_marker(*markers[i], camera, options.marker_size_mm, std::nullopt);
      out.marker_anchored = true;
    } else if (result.metric && markers[i] && options.reanchor) {
      // Four corners of a 3 mm square pin position and scale well but tilt poorly, so
      // the marker is fitted together with the chained feature correspondences, which
      // span the image and fix the perspective.
      const Eigen::Matrix3d reference_from_world_inverse = image_from_world[reference]->inverse();
      std::vector<Eigen::Vector2d> world_points, image_points;
      for (std::size_t m = 0; m < src.size(); ++m) {
        if (!estimate->inliers[m]) continue;
        world_points.push_back(apply_homography(reference_from_world_inverse, src[m]));
        image_points.push_back(dst[m]);
      }
      const Eigen::Matrix3d marker_only =
          homography_from_marker(*markers[i], camera, options.marker_size_mm, chained);
      const auto corners = marker_world_corners(options.marker_size_mm);
      const std::size_t weight = std::max<std::size_t>(1, world_points.size() / 8);
      for (std::size_t w = 0; w < weight; ++w) {
        for (const Eigen::Vector2d& c : corners) {
          world_points.push_back(c);
          image_points.push_back(apply_homography(marker_only, c));
        }
      }
      image_from_world[i] = fit_homography(world_points, image_points);
      out.marker_anchored = true;
    } else if (chained) {
      image_from_world[i] = chained;
    }
    if (image_from_world[i]) {
      reference = i;
      out.tracked = true;
    }
    progress.advance();
  };
  std::size_t reference = anchor;
  for (std::size_t i = anchor + 1; i < n; ++i) track_frame(i, reference);
  reference = anchor;
  for (std::size_t i = anchor; i-- > 0;) track_frame(i, reference);
  progress.end();
  result.frames[anchor].tracked = true;
  for (std::size_t i = 0; i < n; ++i) {
    if (result.frames[i].tracked) result.frames[i].world_from_camera = world_from_camera_of(*image_from_world[i], K);
  }
  return result;
}

}  // namespace skinmap
