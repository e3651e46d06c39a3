// Planar homographies (thesis 2.1): robust estimation from point correspondences, and
// the camera pose it implies for a plane of known metric coordinates.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine/estimators/ransac_options.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

struct HomographyEstimate {
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();  // dst ~ H * src
  std::vector<bool> inliers;                         // one per correspondence
  int inlier_count = 0;
  double rms_transfer_px = 0.0;                      // over inliers, after refinement
};

// RANSAC (seeded), then Levenberg-Marquardt refinement of the transfer error over the
// inliers. Nothing when there are fewer than 4 correspondences or no consensus.
std::optional<HomographyEstimate> estimate_homography(const std::vector<Eigen::Vector2d>& src,
                                                      const std::vector<Eigen::Vector2d>& dst,
                                                      const RansacOptions& options);

// The exact homography through four or more correspondences (least squares + LM), for
// a known pattern such as the scale marker's corners.
Eigen::Matrix3d fit_homography(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst);

Eigen::Vector2d apply_homography(const Eigen::Matrix3d& H, const Eigen::Vector2d& point);

// camera_from_plane for a homography mapping plane points (X, Y) on Z = 0 to ideal
// (undistorted) pixels: [r1 r2 t] = K^-1 H / ||K^-1 h1||, r3 = r1 x r2, then the
// nearest proper rotation (SVD), the plane in front of the camera (t_z > 0).
Rigid3 camera_from_plane_homography(const Eigen::Matrix3d& image_from_plane, const Eigen::Matrix3d& K);

// The normal (unit, pointing away from the first camera) of the plane that induces the
// homography `second_from_first` between two views of camera matrix K. Of the
// decompositions that keep the points seen in both views in front of both cameras,
// the one whose normal is closest to `prior` (a rough normal, e.g. from a marker).
// Nothing when the motion is too small to tell the plane's orientation.
std::optional<Eigen::Vector3d> plane_normal_from_homography(const Eigen::Matrix3d& second_from_first,
                                                           const Eigen::Matrix3d& K,
                                                           const std::vector<Eigen::Vector2d>& first_points,
                                                           const std::vector<Eigen::Vector2d>& second_points,
                                                           const Eigen::Vector3d& prior);

}  // namespace skinmap
