#include "engine/slam/marker_scale.h"

#include <algorithm>
#include <cmath>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Geometry>

#include "engine/estimators/triangulation.h"

namespace skinmap {

namespace {

// The corner order of `s` rotated so that its corners best match `reference` after
// removing the centroid shift (views of a slowly moving probe differ little).
std::array<Eigen::Vector2d, 4> aligned(const std::array<Eigen::Vector2d, 4>& corners,
                                       const std::array<Eigen::Vector2d, 4>& reference) {
  Eigen::Vector2d ca = Eigen::Vector2d::Zero(), cb = Eigen::Vector2d::Zero();
  for (int i = 0; i < 4; ++i) {
    ca += corners[static_cast<std::size_t>(i)] / 4.0;
    cb += reference[static_cast<std::size_t>(i)] / 4.0;
  }
  int best_shift = 0;
  double best = 1e300;
  for (int shift = 0; shift < 4; ++shift) {
    double sum = 0.0;
    for (int i = 0; i < 4; ++i) {
      sum += ((corners[static_cast<std::size_t>((i + shift) % 4)] - ca) -
              (reference[static_cast<std::size_t>(i)] - cb)).squaredNorm();
    }
    if (sum < best) {
      best = sum;
      best_shift = shift;
    }
  }
  std::array<Eigen::Vector2d, 4> out;
  for (int i = 0; i < 4; ++i) out[static_cast<std::size_t>(i)] = corners[static_cast<std::size_t>((i + best_shift) % 4)];
  return out;
}

// Corner i of a unit square centred at the origin in its own plane z = 0, clockwise.
Eigen::Vector3d unit_corner(int i) {
  static const double xy[4][2] = {{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}};
  return {xy[i][0], xy[i][1], 0.0};
}

struct SquareCornerCost {
  SquareCornerCost(const Rigid3& camera_from_world, const Eigen::Matrix3d& camera_matrix, int corner_index,
                   const Eigen::Vector2d& observed_px)
      : R(camera_from_world.rotation_matrix()), t(camera_from_world.translation), K(camera_matrix),
        corner(corner_index), observed(observed_px) {}

  template <typename T>
  bool operator()(const T* square_pose, const T* log_side, T* residual) const {
    const Eigen::Vector3d u = unit_corner(corner);
    const T side = ceres::exp(log_side[0]);
    const T local[3] = {T(u.x()) * side, T(u.y()) * side, T(0)};
    T world[3];
    ceres::AngleAxisRotatePoint(square_pose, local, world);
    for (int i = 0; i < 3; ++i) world[i] += square_pose[3 + i];
    T cam[3];
    for (int r = 0; r < 3; ++r) {
      cam[r] = T(R(r, 0)) * world[0] + T(R(r, 1)) * world[1] + T(R(r, 2)) * world[2] + T(t(r));
    }
    const T x = cam[0] / cam[2], y = cam[1] / cam[2];
    residual[0] = T(K(0, 0)) * x + T(K(0, 1)) * y + T(K(0, 2)) - T(observed.x());
    residual[1] = T(K(1, 1)) * y + T(K(1, 2)) - T(observed.y());
    return true;
  }

  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  Eigen::Matrix3d K;
  int corner;
  Eigen::Vector2d observed;
};

}  // namespace

namespace {

struct SingleFit {
  MarkerSquareFit fit;
  std::vector<double> view_rms_px;
};

std::optional<SingleFit> fit_once(const std::vector<MarkerSighting>& sightings, const Eigen::Matrix3d& K,
                                  double min_parallax_deg) {
  if (sightings.size() < 2) return std::nullopt;
  std::vector<std::array<Eigen::Vector2d, 4>> corners;
  for (const MarkerSighting& s : sightings) {
    corners.push_back(corners.empty() ? s.corners : aligned(s.corners, corners.back()));
  }
  const Eigen::Matrix3d K_inv = K.inverse();
  std::vector<Rigid3> poses;
  for (const MarkerSighting& s : sightings) poses.push_back(s.camera_from_world);
  Eigen::Matrix<double, 3, 4> triangulated;
  for (int c = 0; c < 4; ++c) {
    std::vector<Eigen::Vector2d> normalized;
    for (const auto& view : corners) {
      normalized.push_back((K_inv * view[static_cast<std::size_t>(c)].homogeneous()).hnormalized());
    }
    const auto point = triangulate_point(poses, normalized);
    if (!point) return std::nullopt;
    triangulated.col(c) = *point;
  }
  MarkerSquareFit fit;
  fit.views = static_cast<int>(sightings.size());
  const Eigen::Vector3d centre = triangulated.rowwise().mean();
  for (std::size_t a = 0; a < poses.size(); ++a) {
    for (std::size_t b = a + 1; b < poses.size(); ++b) {
      fit.max_parallax_deg = std::max(fit.max_parallax_deg, parallax_deg(poses[a], poses[b], centre));
    }
  }
  if (fit.max_parallax_deg < min_parallax_deg) return std::nullopt;

  // Closed form: the similarity taking the unit square onto the four points.
  Eigen::Matrix<double, 3, 4> unit;
  for (int c = 0; c < 4; ++c) unit.col(c) = unit_corner(c);
  const Eigen::Matrix4d similarity = Eigen::umeyama(unit, triangulated, true);
  const Eigen::Matrix3d sR = similarity.topLeftCorner<3, 3>();
  const double side0 = std::cbrt(sR.determinant());
  if (!(side0 > 0.0) || !std::isfinite(side0)) return std::nullopt;
  const Eigen::Matrix3d rotation = sR / side0;

  // Refinement against the corner observations of every view.
  double square_pose[6];
  const Eigen::Quaterniond q(rotation);
  const double quaternion[4] = {q.w(), q.x(), q.y(), q.z()};
  ceres::QuaternionToAngleAxis(quaternion, square_pose);
  for (int i = 0; i < 3; ++i) square_pose[3 + i] = similarity(i, 3);
  double log_side = std::log(side0);
  ceres::Problem problem;
  for (std::size_t v = 0; v < corners.size(); ++v) {
    for (int c = 0; c < 4; ++c) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<SquareCornerCost, 2, 6, 1>(
              new SquareCornerCost(poses[v], K, c, corners[v][static_cast<std::size_t>(c)])),
          new ceres::HuberLoss(1.0), square_pose, &log_side);
    }
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 50;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  fit.side = std::exp(log_side);
  double angle_axis_rotation[9];
  ceres::AngleAxisToRotationMatrix(square_pose, angle_axis_rotation);  // column-major
  const Eigen::Map<const Eigen::Matrix3d> R(angle_axis_rotation);
  fit.centre = Eigen::Vector3d(square_pose[3], square_pose[4], square_pose[5]);
  fit.normal = R.col(2);
  double tri_sq = 0.0, reproj_sq = 0.0;
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector3d corner = R * (unit_corner(c) * fit.side) + fit.centre;
    tri_sq += (corner - triangulated.col(c)).squaredNorm();
    for (std::size_t v = 0; v < corners.size(); ++v) {
      const Eigen::Vector3d h = K * (poses[v] * corner);
      reproj_sq += (h.head<2>() / h.z() - corners[v][static_cast<std::size_t>(c)]).squaredNorm();
    }
  }
  fit.triangulation_residual = std::sqrt(tri_sq / 4.0);
  fit.reprojection_rms_px = std::sqrt(reproj_sq / (4.0 * static_cast<double>(corners.size())));
  SingleFit single{fit, {}};
  for (std::size_t v = 0; v < corners.size(); ++v) {
    double view_sq = 0.0;
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector3d corner = R * (unit_corner(c) * fit.side) + fit.centre;
      const Eigen::Vector3d h = K * (poses[v] * corner);
      view_sq += (h.head<2>() / h.z() - corners[v][static_cast<std::size_t>(c)]).squaredNorm();
    }
    single.view_rms_px.push_back(std::sqrt(view_sq / 4.0));
  }
  return single;
}

}  // namespace

std::optional<MarkerSquareFit> fit_marker_square(const std::vector<MarkerSighting>& sightings,
                                                 const Eigen::Matrix3d& K, const MarkerFitOptions& options) {
  std::vector<MarkerSighting> kept = sightings;
  while (kept.size() >= 2) {
    const auto single = fit_once(kept, K, options.min_parallax_deg);
    if (!single) return std::nullopt;
    const auto worst = std::max_element(single->view_rms_px.begin(), single->view_rms_px.end());
    if (*worst <= options.max_view_rms_px) {
      if (single->fit.reprojection_rms_px > options.max_rms_px) return std::nullopt;
      return single->fit;
    }
    kept.erase(kept.begin() + (worst - single->view_rms_px.begin()));
  }
  return std::nullopt;
}

}  // namespace skinmap
