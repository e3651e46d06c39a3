#include "engine/slam/bundle_adjustment.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "engine/core/error.h"
#include "engine/slam/reprojection_cost.h"

namespace skinmap {

using slam_detail::camera_from_parameters;
using slam_detail::camera_parameters;
using slam_detail::ReprojectionCost;

std::string BundleAdjustmentOptions::check() const {
  if (!(huber_px > 0.0)) return "huber_px must be positive";
  if (max_iterations < 1) return "max_iterations must be at least 1";
  if (threads < 1) return "threads must be at least 1";
  if (!(outlier_px > 0.0)) return "outlier_px must be positive";
  return {};
}

namespace {

double reprojection_sq(const Rigid3& pose, const Eigen::Matrix3d& K, const Eigen::Vector3d& X,
                       const Eigen::Vector2d& observed) {
  const Eigen::Vector3d p = pose * X;
  if (p.z() <= 1e-9) return 1e12;
  const Eigen::Vector3d h = K * p;
  return (h.head<2>() / h.z() - observed).squaredNorm();
}

}  // namespace

BundleAdjustmentSummary adjust_bundle(SkinMap& map, const Eigen::Matrix3d& K, const std::vector<int>& variable,
                                      const BundleAdjustmentOptions& options, BundleTerms* extra) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "bundle adjustment", "BundleAdjustmentOptions", bad);
  }
  BundleAdjustmentSummary summary;
  std::set<int> variable_set(variable.begin(), variable.end());
  std::set<int> points;
  for (int k : variable_set) {
    for (int p : map.keyframe(k).point_of_keypoint) {
      if (p >= 0 && map.point(p).valid) points.insert(p);
    }
  }
  if (points.empty()) return summary;
  std::set<int> observers;
  for (int p : points) {
    for (const MapObservation& o : map.point(p).observations) observers.insert(o.keyframe);
  }
  bool any_fixed = false;
  for (int k : observers) any_fixed = any_fixed || variable_set.count(k) == 0;
  if (!any_fixed) variable_set.erase(*observers.begin());

  std::map<int, std::array<double, 6>> cameras;
  for (int k : observers) cameras[k] = camera_parameters(map.keyframe(k).camera_from_world);
  std::map<int, Eigen::Vector3d> positions;
  for (int p : points) positions[p] = map.point(p).position;

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss loss(options.huber_px);
  double initial_sq = 0.0;
  for (int p : points) {
    for (const MapObservation& o : map.point(p).observations) {
      const Keyframe& frame = map.keyframe(o.keyframe);
      const Eigen::Vector2d& observed = frame.features.undistorted[static_cast<std::size_t>(o.keypoint)];
      initial_sq += reprojection_sq(frame.camera_from_world, K, positions[p], observed);
      problem.AddResidualBlock(ReprojectionCost::create(observed, K), &loss, cameras[o.keyframe].data(),
                               positions[p].data());
      ++summary.residuals;
    }
  }
  if (extra != nullptr) extra->add_to(problem, cameras, positions);
  for (auto& [k, c] : cameras) {
    if (variable_set.count(k) == 0) problem.SetParameterBlockConstant(c.data());
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::SPARSE_SCHUR;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = options.threads;
  solver.minimizer_progress_to_stdout = false;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary result;
  ceres::Solve(solver, &problem, &result);

  for (int k : variable_set) map.keyframe(k).camera_from_world = camera_from_parameters(cameras[k]);
  summary.cameras = static_cast<int>(variable_set.size());
  summary.points = static_cast<int>(points.size());
  summary.initial_rms_px = std::sqrt(initial_sq / std::max(1, summary.residuals));
  double final_sq = 0.0;
  int kept = 0;
  const double outlier_sq = options.outlier_px * options.outlier_px;
  for (int p : points) {
    MapPoint& point = map.point(p);
    point.position = positions[p];
    std::vector<MapObservation> bad;
    for (const MapObservation& o : point.observations) {
      const Keyframe& frame = map.keyframe(o.keyframe);
      const double e2 = reprojection_sq(frame.camera_from_world, K, point.position,
                                        frame.features.undistorted[static_cast<std::size_t>(o.keypoint)]);
      if (e2 > outlier_sq) {
        bad.push_back(o);
      } else {
        final_sq += e2;
        ++kept;
      }
    }
    if (!bad.empty()) {
      // Rebuild the point without the bad observations (descriptors follow their rows).
      const std::vector<MapObservation> all = point.observations;
      map.invalidate_point(p);
      MapPoint& rebuilt = map.point(p);
      rebuilt.valid = true;
      for (const MapObservation& o : all) {
        const bool is_bad = std::any_of(bad.begin(), bad.end(), [&](const MapObservation& b) {
          return b.keyframe == o.keyframe && b.keypoint == o.keypoint;
        });
        if (!is_bad) map.add_observation(p, o.keyframe, o.keypoint);
      }
      summary.observations_dropped += static_cast<int>(bad.size());
    }
    if (map.point(p).observations.size() < 2) {
      map.invalidate_point(p);
      ++summary.points_dropped;
    }
  }
  summary.final_rms_px = std::sqrt(final_sq / std::max(1, kept));
  return summary;
}

BundleAdjustmentSummary adjust_whole_map(SkinMap& map, const Eigen::Matrix3d& K,
                                         const BundleAdjustmentOptions& options, BundleTerms* extra) {
  std::vector<int> variable;
  for (int k = 1; k < map.keyframe_count(); ++k) variable.push_back(k);
  return adjust_bundle(map, K, variable, options, extra);
}

}  // namespace skinmap
