#include "engine/slam/guided_matching.h"

#include "engine/slam/keypoint_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace skinmap {

std::string GuidedMatchOptions::check() const {
  if (!(window_px > 0.0)) return "window_px must be positive";
  if (!(max_distance > 0.0f)) return "max_distance must be positive";
  if (!(ratio > 0.0 && ratio <= 1.0)) return "ratio must be in (0, 1]";
  return {};
}

float min_descriptor_distance(const float* descriptor, const cv::Mat& rows) {
  float best = std::numeric_limits<float>::infinity();
  for (int r = 0; r < rows.rows; ++r) {
    const float* row = rows.ptr<float>(r);
    float sum = 0.0f;
    for (int i = 0; i < rows.cols; ++i) {
      const float d = row[i] - descriptor[i];
      sum += d * d;
    }
    best = std::min(best, sum);
  }
  return std::sqrt(best);
}

std::vector<int> points_in_view(const SkinMap& map, const Rigid3& camera_from_world, const Eigen::Matrix3d& K,
                                int width, int height, double margin_px) {
  std::vector<int> visible;
  const Eigen::Matrix3d R = camera_from_world.rotation_matrix();
  for (int p = 0; p < map.point_count(); ++p) {
    const MapPoint& point = map.point(p);
    if (!point.valid) continue;
    const Eigen::Vector3d c = R * point.position + camera_from_world.translation;
    if (c.z() <= 1e-6) continue;
    const Eigen::Vector3d h = K * c;
    const double u = h.x() / h.z(), v = h.y() / h.z();
    if (u >= margin_px && v >= margin_px && u <= width - 1 - margin_px && v <= height - 1 - margin_px) {
      visible.push_back(p);
    }
  }
  return visible;
}


std::vector<PointMatch> match_by_projection(const SkinMap& map, const std::vector<int>& candidates,
                                            const FrameFeatures& features, const Rigid3& camera_from_world,
                                            const Eigen::Matrix3d& K, const GuidedMatchOptions& options) {
  std::vector<PointMatch> best_of_keypoint(features.size());
  if (features.size() == 0) return {};
  const KeypointGrid grid(features.undistorted, std::max(8.0, options.window_px));
  const double r2 = options.window_px * options.window_px;
  for (int p : candidates) {
    const MapPoint& point = map.point(p);
    const Eigen::Vector3d c = camera_from_world * point.position;
    if (c.z() <= 1e-6) continue;
    const Eigen::Vector3d h = K * c;
    const Eigen::Vector2d projected = h.head<2>() / h.z();
    float best = std::numeric_limits<float>::infinity(), second = best;
    int best_keypoint = -1;
    grid.for_each_near(projected, options.window_px, [&](int i) {
      if ((features.undistorted[static_cast<std::size_t>(i)] - projected).squaredNorm() > r2) return;
      // Compare each descriptor of the point with the keypoint's: the point's look from
      // several keyframes covers the change of view.
      const float d = min_descriptor_distance(features.descriptors.ptr<float>(i), point.descriptors);
      if (d < best) {
        second = best;
        best = d;
        best_keypoint = i;
      } else if (d < second) {
        second = d;
      }
    });
    if (best_keypoint < 0 || best > options.max_distance) continue;
    if (std::isfinite(second) && best > options.ratio * second) continue;
    PointMatch& slot = best_of_keypoint[static_cast<std::size_t>(best_keypoint)];
    if (slot.point < 0 || best < slot.distance) slot = {p, best_keypoint, best};
  }
  std::vector<PointMatch> matches;
  for (const PointMatch& m : best_of_keypoint) {
    if (m.point >= 0) matches.push_back(m);
  }
  return matches;
}

}  // namespace skinmap
