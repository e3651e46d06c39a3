#include "engine/slam/epipolar_matching.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/slam/keypoint_grid.h"

namespace skinmap {

std::string EpipolarMatchOptions::check() const {
  if (!(epipolar_px > 0.0)) return "epipolar_px must be positive";
  if (!(max_distance > 0.0f)) return "max_distance must be positive";
  if (!(ratio > 0.0 && ratio <= 1.0)) return "ratio must be in (0, 1]";
  return {};
}

DepthRange depth_range_of(std::vector<double> depths, double margin) {
  depths.erase(std::remove_if(depths.begin(), depths.end(), [](double d) { return !(d > 0.0); }), depths.end());
  if (depths.empty()) return {};
  std::sort(depths.begin(), depths.end());
  const auto at = [&](double q) { return depths[static_cast<std::size_t>(q * static_cast<double>(depths.size() - 1))]; };
  return {at(0.02) / (1.0 + margin), at(0.98) * (1.0 + margin)};
}

namespace {

float descriptor_distance(const float* x, const float* y, int n) {
  float sum = 0.0f;
  for (int i = 0; i < n; ++i) {
    const float d = x[i] - y[i];
    sum += d * d;
  }
  return std::sqrt(sum);
}

double distance_to_segment(const Eigen::Vector2d& p, const Eigen::Vector2d& s0, const Eigen::Vector2d& s1) {
  const Eigen::Vector2d d = s1 - s0;
  const double length2 = d.squaredNorm();
  const double t = length2 > 0.0 ? std::clamp((p - s0).dot(d) / length2, 0.0, 1.0) : 0.0;
  return (p - (s0 + t * d)).norm();
}

std::vector<int> all_or(const std::vector<int>& listed, std::size_t n) {
  if (!listed.empty()) return listed;
  std::vector<int> all(n);
  for (std::size_t i = 0; i < n; ++i) all[i] = static_cast<int>(i);
  return all;
}

}  // namespace

std::vector<std::pair<int, int>> match_along_epipolar_lines(const FrameFeatures& a, const std::vector<int>& keypoints_a,
                                                            const FrameFeatures& b, const std::vector<int>& keypoints_b,
                                                            const Rigid3& b_from_a, const Eigen::Matrix3d& K,
                                                            const DepthRange& depths,
                                                            const EpipolarMatchOptions& options) {
  if (a.size() == 0 || b.size() == 0 || !(depths.nearest > 0.0) || !(depths.farthest > depths.nearest)) return {};
  const std::vector<int> listed_a = all_or(keypoints_a, a.size());
  const std::vector<int> listed_b = all_or(keypoints_b, b.size());
  const double cell = 16.0;
  const KeypointGrid grid(b.undistorted, cell, listed_b);
  const Eigen::Matrix3d K_inv = K.inverse();
  const Eigen::Matrix3d R = b_from_a.rotation_matrix();
  const Eigen::Vector3d& t = b_from_a.translation;
  const int n = a.descriptors.cols;

  struct Claim {
    int keypoint_a = -1;
    float distance = std::numeric_limits<float>::infinity();
  };
  std::vector<Claim> claim_of_b(b.size());
  for (int ka : listed_a) {
    const Eigen::Vector3d ray = K_inv * a.undistorted[static_cast<std::size_t>(ka)].homogeneous();
    const Eigen::Vector3d near_b = R * (ray * depths.nearest) + t;
    const Eigen::Vector3d far_b = R * (ray * depths.farthest) + t;
    if (near_b.z() <= 1e-9 || far_b.z() <= 1e-9) continue;  // the depth range reaches behind the second view
    const Eigen::Vector2d s0 = (K * near_b).hnormalized(), s1 = (K * far_b).hnormalized();
    const float* descriptor = a.descriptors.ptr<float>(ka);
    float best = std::numeric_limits<float>::infinity(), second = best;
    int best_b = -1;
    grid.for_each_near(0.5 * (s0 + s1), 0.5 * (s1 - s0).norm() + options.epipolar_px, [&](int kb) {
      if (distance_to_segment(b.undistorted[static_cast<std::size_t>(kb)], s0, s1) > options.epipolar_px) return;
      const float d = descriptor_distance(descriptor, b.descriptors.ptr<float>(kb), n);
      if (d < best) {
        second = best;
        best = d;
        best_b = kb;
      } else if (d < second) {
        second = d;
      }
    });
    if (best_b < 0 || best > options.max_distance) continue;
    if (std::isfinite(second) && best > options.ratio * second) continue;
    Claim& claim = claim_of_b[static_cast<std::size_t>(best_b)];
    if (best < claim.distance) claim = {ka, best};
  }
  std::vector<std::pair<int, int>> pairs;
  for (std::size_t kb = 0; kb < claim_of_b.size(); ++kb) {
    if (claim_of_b[kb].keypoint_a >= 0) pairs.emplace_back(claim_of_b[kb].keypoint_a, static_cast<int>(kb));
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

}  // namespace skinmap
