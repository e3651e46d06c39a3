#include "engine/calibration/single_wall_bundle.h"

#include <algorithm>
#include <cmath>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Eigenvalues>

#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

// Intrinsics block: fx, fy, cx, cy, k1, k2, p1, p2, k3 (CameraModel's model, no skew).
using Intrinsics = std::array<double, 9>;
using Pose6 = std::array<double, 6>;  // angle-axis (rad), translation (mm)

Pose6 to_pose6(const Rigid3& r) {
  const Eigen::Vector3d aa = angle_axis_from_quaternion(r.rotation);
  return {aa.x(), aa.y(), aa.z(), r.translation.x(), r.translation.y(), r.translation.z()};
}

Rigid3 from_pose6(const Pose6& p) {
  return Rigid3::from_rotation_matrix(rotation_from_angle_axis(Eigen::Vector3d(p[0], p[1], p[2])),
                                      Eigen::Vector3d(p[3], p[4], p[5]));
}

struct CornerResidual {
  double u, v, x, y, sigma;
  template <typename T>
  bool operator()(const T* k, const T* camera_from_board, T* residual) const {
    const T board[3] = {T(x), T(y), T(0.0)};
    T p[3];
    ceres::AngleAxisRotatePoint(camera_from_board, board, p);
    for (int i = 0; i < 3; ++i) p[i] += camera_from_board[3 + i];
    const T xn = p[0] / p[2], yn = p[1] / p[2];
    const T r2 = xn * xn + yn * yn;
    const T radial = T(1.0) + k[4] * r2 + k[5] * r2 * r2 + k[8] * r2 * r2 * r2;
    const T xd = xn * radial + T(2.0) * k[6] * xn * yn + k[7] * (r2 + T(2.0) * xn * xn);
    const T yd = yn * radial + k[6] * (r2 + T(2.0) * yn * yn) + T(2.0) * k[7] * xn * yn;
    residual[0] = (k[0] * xd + k[2] - T(u)) / T(sigma);
    residual[1] = (k[1] * yd + k[3] - T(v)) / T(sigma);
    return true;
  }
};

struct FloorResidual {
  double u, v, depth, sigma;
  template <typename T>
  bool operator()(const T* camera_from_image, const T* camera_from_board, T* residual) const {
    const T image[3] = {T(u), T(v), T(0.0)};
    T c[3];
    ceres::AngleAxisRotatePoint(camera_from_image, image, c);
    for (int i = 0; i < 3; ++i) c[i] += camera_from_image[3 + i] - camera_from_board[3 + i];
    const T inverse[3] = {-camera_from_board[0], -camera_from_board[1], -camera_from_board[2]};
    T b[3];
    ceres::AngleAxisRotatePoint(inverse, c, b);
    residual[0] = (b[2] - T(depth)) / T(sigma);
    return true;
  }
};

double floor_distance(const Rigid3& pattern_from_camera, const Rigid3& camera_from_image, const Eigen::Vector2d& px,
                      const Eigen::Vector2d& spacing, double depth) {
  return (pattern_from_camera * (camera_from_image * Eigen::Vector3d(px.x() * spacing.x(), px.y() * spacing.y(), 0))).z() -
         depth;
}

// The floor as two points, the ends of its least-squares line: the points along one
// line share the view's systematic errors (echo shape, speckle), so they carry about two
// constraints however many there are.
std::vector<Eigen::Vector2d> ends_of_fitted_line(const std::vector<Eigen::Vector2d>& px) {
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, lo = 1e300, hi = -1e300;
  for (const Eigen::Vector2d& p : px) {
    n += 1, sx += p.x(), sy += p.y(), sxx += p.x() * p.x(), sxy += p.x() * p.y();
    lo = std::min(lo, p.x()), hi = std::max(hi, p.x());
  }
  const double det = n * sxx - sx * sx;
  if (px.size() < 2 || std::abs(det) < 1e-9) return {};
  const double b = (n * sxy - sx * sy) / det, a = (sy - b * sx) / n;
  return {Eigen::Vector2d(lo, a + b * lo), Eigen::Vector2d(hi, a + b * hi)};
}

}  // namespace

SingleWallBundle refine_single_wall_bundle(const std::vector<SingleWallView>& views, const CameraModel& camera,
                                           const CheckerboardSpec& board, const Eigen::Vector2d& spacing, double depth,
                                           const Rigid3& start, bool refine_intrinsics, double sigma_mm) {
  const std::size_t corners_expected = static_cast<std::size_t>(board.inner_cols * board.inner_rows);
  Intrinsics k = {camera.fx(), camera.fy(), camera.cx(), camera.cy(), camera.distortion()[0], camera.distortion()[1],
                  camera.distortion()[2], camera.distortion()[3], camera.distortion()[4]};
  Pose6 image = to_pose6(start);
  std::vector<Pose6> poses(views.size());
  std::vector<bool> used(views.size(), false);

  // Corner noise from the start poses, so that both residual kinds are in sigmas.
  double corner_sum2 = 0.0, corner_dof = 0.0;
  for (std::size_t v = 0; v < views.size(); ++v) {
    used[v] = views[v].corners_px.size() == corners_expected && views[v].line_px.size() >= 2;
    if (!used[v]) continue;
    const Rigid3 camera_from_board = views[v].pattern_from_camera.inverse();
    poses[v] = to_pose6(camera_from_board);
    for (std::size_t c = 0; c < corners_expected; ++c) {
      const Eigen::Vector3d X((c % static_cast<std::size_t>(board.inner_cols)) * board.square_mm,
                              (c / static_cast<std::size_t>(board.inner_cols)) * board.square_mm, 0.0);
      if (const auto px = camera.project(camera_from_board * X)) corner_sum2 += (*px - views[v].corners_px[c]).squaredNorm();
    }
    corner_dof += 2.0 * static_cast<double>(corners_expected) - 6.0;
  }
  const double sigma_px = corner_dof > 0 ? std::max(0.02, std::sqrt(corner_sum2 / corner_dof)) : 0.1;


  ceres::Problem problem;
  problem.AddParameterBlock(k.data(), 9);
  problem.AddParameterBlock(image.data(), 6);
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (!used[v]) continue;
    problem.AddParameterBlock(poses[v].data(), 6);
    for (std::size_t c = 0; c < corners_expected; ++c) {
      const double x = (c % static_cast<std::size_t>(board.inner_cols)) * board.square_mm;
      const double y = (c / static_cast<std::size_t>(board.inner_cols)) * board.square_mm;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CornerResidual, 2, 9, 6>(new CornerResidual{
                                   views[v].corners_px[c].x(), views[v].corners_px[c].y(), x, y, sigma_px}),
                               new ceres::HuberLoss(3.0), k.data(), poses[v].data());
    }
    for (const Eigen::Vector2d& px : ends_of_fitted_line(views[v].line_px)) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<FloorResidual, 1, 6, 6>(
                                   new FloorResidual{px.x() * spacing.x(), px.y() * spacing.y(), depth, sigma_mm}),
                               new ceres::HuberLoss(3.0), image.data(), poses[v].data());
    }
  }
  if (refine_intrinsics) {
    problem.SetManifold(k.data(), new ceres::SubsetManifold(9, {6, 7, 8}));  // p1, p2, k3 held
  } else {
    problem.SetParameterBlockConstant(k.data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_SCHUR;
  options.max_num_iterations = 100;
  options.function_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  SingleWallBundle out;
  out.camera_from_image = from_pose6(image);
  const CameraModel refined = CameraModel::from_k({k[0], 0.0, k[2], 0.0, k[1], k[3], 0.0, 0.0, 1.0},
                                                  {k[4], k[5], k[6], k[7], k[8]}, camera.width(), camera.height());
  out.K = refined.k_row_major9();
  out.distortion = refined.distortion();
  out.pattern_from_camera.resize(views.size());
  out.view_floor_rms_mm.assign(views.size(), 0.0);
  double floor_sum2 = 0.0, corner_sum = 0.0;
  std::size_t floor_n = 0, corner_n = 0;
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (!used[v]) {
      out.pattern_from_camera[v] = views[v].pattern_from_camera;
      continue;
    }
    const Rigid3 camera_from_board = from_pose6(poses[v]);
    out.pattern_from_camera[v] = camera_from_board.inverse();
    double view_sum2 = 0.0;
    for (const Eigen::Vector2d& px : views[v].line_px) {
      const double d = floor_distance(out.pattern_from_camera[v], out.camera_from_image, px, spacing, depth);
      view_sum2 += d * d;
      out.floor_max_mm = std::max(out.floor_max_mm, std::abs(d));
    }
    floor_sum2 += view_sum2;
    floor_n += views[v].line_px.size();
    out.view_floor_rms_mm[v] = std::sqrt(view_sum2 / static_cast<double>(views[v].line_px.size()));
    for (std::size_t c = 0; c < corners_expected; ++c) {
      const Eigen::Vector3d X((c % static_cast<std::size_t>(board.inner_cols)) * board.square_mm,
                              (c / static_cast<std::size_t>(board.inner_cols)) * board.square_mm, 0.0);
      if (const auto px = refined.project(camera_from_board * X)) {
        corner_sum += (*px - views[v].corners_px[c]).squaredNorm();
        ++corner_n;
      }
    }
  }
  out.floor_rms_mm = floor_n ? std::sqrt(floor_sum2 / static_cast<double>(floor_n)) : 0.0;
  out.corner_rms_px = corner_n ? std::sqrt(corner_sum / static_cast<double>(corner_n)) : 0.0;

  ceres::Covariance::Options cov_options;
  ceres::Covariance covariance(cov_options);
  const std::vector<std::pair<const double*, const double*>> blocks = {{image.data(), image.data()}};
  if (covariance.Compute(blocks, &problem)) {
    out.covariance.assign(36, 0.0);
    covariance.GetCovarianceBlock(image.data(), image.data(), out.covariance.data());
    // Residuals are in units of their pooled sigmas; rescale by the fit's own variance.
    const double dof = static_cast<double>(summary.num_residuals_reduced - summary.num_effective_parameters_reduced);
    const double scale = dof > 0 ? 2.0 * summary.final_cost / dof : 1.0;
    for (double& c : out.covariance) c *= scale;
    Eigen::Matrix<double, 6, 6> C = Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(out.covariance.data());
    const Eigen::Matrix<double, 6, 1> s = (Eigen::Matrix<double, 6, 1>() << 30, 30, 30, 1, 1, 1).finished();
    C = s.asDiagonal() * C * s.asDiagonal();
    const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(C).eigenvalues();
    out.reciprocal_condition = ev.maxCoeff() > 0 ? std::max(0.0, ev.minCoeff()) / ev.maxCoeff() : 0.0;
  }
  return out;
}

}  // namespace skinmap
