#include "engine/slam/pose_refinement.h"

#include <cmath>

#include "engine/estimators/absolute_pose.h"
#include "engine/slam/reprojection_cost.h"

namespace skinmap {

PoseRefinement refine_pose(const Rigid3& initial, const std::vector<Eigen::Vector3d>& points,
                           const std::vector<Eigen::Vector2d>& pixels, const Eigen::Matrix3d& K,
                           const PoseRefinementOptions& options) {
  std::array<double, 6> camera = slam_detail::camera_parameters(initial);
  std::vector<Eigen::Vector3d> fixed_points = points;
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss loss(options.huber_px);
  for (std::size_t i = 0; i < fixed_points.size(); ++i) {
    problem.AddResidualBlock(slam_detail::ReprojectionCost::create(pixels[i], K), &loss, camera.data(),
                             fixed_points[i].data());
    problem.SetParameterBlockConstant(fixed_points[i].data());
  }
  PoseRefinement result;
  result.camera_from_world = initial;
  if (!fixed_points.empty()) {
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_QR;
    solver.max_num_iterations = options.max_iterations;
    solver.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    result.camera_from_world = slam_detail::camera_from_parameters(camera);
    if (options.covariance) {
      ceres::Covariance::Options covariance_options;
      ceres::Covariance covariance(covariance_options);
      std::vector<std::pair<const double*, const double*>> blocks = {{camera.data(), camera.data()}};
      if (covariance.Compute(blocks, &problem)) {
        Eigen::Matrix<double, 6, 6, Eigen::RowMajor> c;
        covariance.GetCovarianceBlock(camera.data(), camera.data(), c.data());
        result.covariance = c;
      }
    }
  }
  result.inlier.resize(points.size());
  double sq = 0.0;
  const double limit = options.inlier_px * options.inlier_px;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double e2 = squared_reprojection_error(result.camera_from_world, K, points[i], pixels[i]);
    result.inlier[i] = e2 < limit;
    if (result.inlier[i]) {
      sq += e2;
      ++result.inliers;
    }
  }
  result.rms_px = result.inliers > 0 ? std::sqrt(sq / result.inliers) : 0.0;
  return result;
}

}  // namespace skinmap
