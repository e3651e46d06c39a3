#include "engine/calibration/ultrasound_calibration.h"

#include <algorithm>
#include <cmath>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "engine/calibration/single_wall_bundle.h"
#include "engine/core/error.h"
#include "engine/core/format.h"
#include "engine/estimators/dense_jacobian.h"
#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

// One floor point (u, v) mm in the image; the floor plane seen from the camera is
// n . x_camera + offset = depth, n and offset the pattern z row of pattern_from_camera.
struct FloorPoint {
  std::size_t view = 0;
  double u = 0.0, v = 0.0;
  Eigen::Vector3d normal;
  double offset = 0.0;
};

struct FloorResidual {
  FloorPoint p;
  double depth;
  template <typename T>
  bool operator()(const T* angle_axis, const T* translation, T* residual) const {
    const T image[3] = {T(p.u), T(p.v), T(0.0)};
    T camera[3];
    ceres::AngleAxisRotatePoint(angle_axis, image, camera);
    residual[0] = T(p.normal.x()) * (camera[0] + translation[0]) + T(p.normal.y()) * (camera[1] + translation[1]) +
                  T(p.normal.z()) * (camera[2] + translation[2]) + T(p.offset - depth);
    return true;
  }
};

FloorPoint floor_point(std::size_t view, const Rigid3& pattern_from_camera, double u, double v) {
  const Eigen::Matrix3d R = pattern_from_camera.rotation_matrix();
  return {view, u, v, R.row(2).transpose(), pattern_from_camera.translation.z()};
}

double signed_distance(const FloorPoint& p, const Rigid3& camera_from_image, double depth) {
  return p.normal.dot(camera_from_image * Eigen::Vector3d(p.u, p.v, 0.0)) + p.offset - depth;
}

// `count` points evenly along the least-squares line (row on column) through a view's
// points, between its outermost columns.
std::vector<Eigen::Vector2d> points_on_fitted_line(const std::vector<Eigen::Vector2d>& px, int count) {
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, lo = 1e300, hi = -1e300;
  for (const Eigen::Vector2d& p : px) {
    n += 1;
    sx += p.x();
    sy += p.y();
    sxx += p.x() * p.x();
    sxy += p.x() * p.y();
    lo = std::min(lo, p.x());
    hi = std::max(hi, p.x());
  }
  const double det = n * sxx - sx * sx;
  if (px.size() < 2 || std::abs(det) < 1e-9) return {};
  const double slope = (n * sxy - sx * sy) / det, intercept = (sy - slope * sx) / n;
  std::vector<Eigen::Vector2d> out;
  for (int k = 0; k < count; ++k) {
    const double c = count == 1 ? 0.5 * (lo + hi) : lo + (hi - lo) * k / (count - 1);
    out.emplace_back(c, intercept + slope * c);
  }
  return out;
}

// The thesis' linear form: n . (u c1 + v c2 + t) = depth - offset in the nine unknowns
// c1, c2 (first two rotation columns) and t; then the nearest rotation.
Rigid3 linear_start(const std::vector<FloorPoint>& points, double depth) {
  Eigen::MatrixXd A(points.size(), 9);
  Eigen::VectorXd b(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const FloorPoint& p = points[i];
    A.row(static_cast<Eigen::Index>(i)) << p.u * p.normal.transpose(), p.v * p.normal.transpose(), p.normal.transpose();
    b(static_cast<Eigen::Index>(i)) = depth - p.offset;
  }
  const Eigen::VectorXd x = A.jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(b);
  Eigen::Vector3d c1 = x.segment<3>(0), c2 = x.segment<3>(3);
  if (c1.norm() < 1e-6 || c2.norm() < 1e-6) return Rigid3::from_rotation_matrix(Eigen::Matrix3d::Identity(), x.segment<3>(6));
  Eigen::Matrix3d M;
  M << c1.normalized(), c2.normalized(), c1.normalized().cross(c2.normalized());
  return Rigid3::from_rotation_matrix(nearest_rotation(M), x.segment<3>(6));
}

struct Solved {
  Rigid3 camera_from_image;
  std::array<double, 3> angle_axis{};
  std::array<double, 3> translation{};
};

void solve(const std::vector<FloorPoint>& points, double depth, const Rigid3& start, double huber_mm,
           ceres::Problem* problem, Solved* storage) {
  const Eigen::Vector3d aa = angle_axis_from_quaternion(start.rotation);
  for (int i = 0; i < 3; ++i) {
    storage->angle_axis[static_cast<std::size_t>(i)] = aa[i];
    storage->translation[static_cast<std::size_t>(i)] = start.translation[i];
  }
  for (const FloorPoint& p : points) {
    problem->AddResidualBlock(new ceres::AutoDiffCostFunction<FloorResidual, 1, 3, 3>(new FloorResidual{p, depth}),
                              new ceres::HuberLoss(huber_mm), storage->angle_axis.data(), storage->translation.data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-12;
  options.gradient_tolerance = 1e-14;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, problem, &summary);
  const Eigen::Vector3d r(storage->angle_axis[0], storage->angle_axis[1], storage->angle_axis[2]);
  const Eigen::Vector3d t(storage->translation[0], storage->translation[1], storage->translation[2]);
  storage->camera_from_image = Rigid3::from_rotation_matrix(rotation_from_angle_axis(r), t);
}

// Smallest over largest eigenvalue of J^T J with rotations scaled to millimetres at
// `length_mm`, so that both halves of the parameter vector weigh alike.
double reciprocal_condition(ceres::Problem& problem, double length_mm) {
  Eigen::MatrixXd J = dense_jacobian(problem);
  J.leftCols(3) /= length_mm;
  const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(J.transpose() * J).eigenvalues();
  return ev.maxCoeff() > 0 ? std::max(0.0, ev.minCoeff()) / ev.maxCoeff() : 0.0;
}

double normal_spread_deg(const std::vector<Eigen::Vector3d>& normals) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& n : normals) mean += n;
  if (mean.norm() < 1e-12) return 0.0;
  mean.normalize();
  double sum2 = 0.0;
  for (const Eigen::Vector3d& n : normals) {
    const double a = std::atan2(n.cross(mean).norm(), n.dot(mean));
    sum2 += a * a;
  }
  return rad_to_deg(std::sqrt(sum2 / static_cast<double>(normals.size())));
}

}  // namespace

std::string UltrasoundCalibrationOptions::check() const {
  if (min_views < 3) return "min_views must be at least 3";
  if (points_per_view < 2) return "points_per_view must be at least 2";
  if (!(huber_mm > 0)) return "huber_mm must be positive";
  if (!(floor_sigma_mm > 0)) return "floor_sigma_mm must be positive";
  if (!(min_normal_spread_deg >= 0)) return "min_normal_spread_deg must not be negative";
  if (!(max_rotation_sd_deg > 0 && max_translation_sd_mm > 0)) return "the standard deviation limits must be positive";
  if (!(elevation_side_deg >= 0 && elevation_side_deg < 45)) return "elevation_side_deg must be in [0, 45)";
  if (min_views_each_elevation_side < 0) return "min_views_each_elevation_side must not be negative";
  return {};
}

UltrasoundCalibration calibrate_single_wall(const std::vector<SingleWallView>& views, const Eigen::Vector2d& spacing,
                                            double depth, const UltrasoundCalibrationOptions& o, const CameraModel* camera,
                                            const CheckerboardSpec* board) {
  if (const std::string bad = o.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "calibrate ultrasound", "options", bad);
  }
  if (!(spacing.x() > 0 && spacing.y() > 0 && std::isfinite(depth))) {
    throw Error(ErrorKind::kInvalidArgument, "calibrate ultrasound", "spacing_mm / wall_depth_mm",
                "the pixel spacing must be positive and the wall depth finite");
  }
  std::vector<bool> used(views.size(), false);
  for (std::size_t v = 0; v < views.size(); ++v) used[v] = views[v].line_px.size() >= 2;
  UltrasoundCalibration result;
  // Fit, then drop views far worse than the rest (a mis-detected board or line) once.
  for (int round = 0; round < 2; ++round) {
    std::vector<FloorPoint> points;
    std::vector<Eigen::Vector3d> normals;
    for (std::size_t v = 0; v < views.size(); ++v) {
      if (!used[v]) continue;
      const std::vector<Eigen::Vector2d> fitted = points_on_fitted_line(views[v].line_px, o.points_per_view);
      if (fitted.empty()) {
        used[v] = false;
        continue;
      }
      for (const Eigen::Vector2d& px : fitted) {
        points.push_back(floor_point(v, views[v].pattern_from_camera, px.x() * spacing.x(), px.y() * spacing.y()));
      }
      normals.push_back(points.back().normal);
    }
    const int n_views = static_cast<int>(normals.size());
    if (n_views < o.min_views) {
      throw Error(ErrorKind::kInvalidData, "calibrate ultrasound", "single-wall views",
                  std::to_string(n_views) + " of " + std::to_string(views.size()) +
                      " views have both a board pose and a floor line; at least " + std::to_string(o.min_views) +
                      " are needed");
    }
    ceres::Problem problem;
    Solved storage;
    solve(points, depth, linear_start(points, depth), o.huber_mm, &problem, &storage);
    result.camera_from_image = storage.camera_from_image;
    result.views_used = n_views;
    result.points = static_cast<int>(points.size());
    result.normal_spread_deg = normal_spread_deg(normals);

    // Residuals over every extracted point, not only the fitted ones.
    result.view_rms_mm.assign(views.size(), 0.0);
    double sum2 = 0.0, max_abs = 0.0;
    std::size_t count = 0;
    for (std::size_t v = 0; v < views.size(); ++v) {
      if (!used[v]) continue;
      double view_sum2 = 0.0;
      for (const Eigen::Vector2d& px : views[v].line_px) {
        const double d = signed_distance(floor_point(v, views[v].pattern_from_camera, px.x() * spacing.x(), px.y() * spacing.y()),
                                         result.camera_from_image, depth);
        view_sum2 += d * d;
        max_abs = std::max(max_abs, std::abs(d));
      }
      sum2 += view_sum2;
      count += views[v].line_px.size();
      result.view_rms_mm[v] = std::sqrt(view_sum2 / static_cast<double>(views[v].line_px.size()));
    }
    result.rms_mm = std::sqrt(sum2 / static_cast<double>(count));
    result.max_mm = max_abs;

    double fit_sum2 = 0.0;
    for (const FloorPoint& p : points) fit_sum2 += std::pow(signed_distance(p, result.camera_from_image, depth), 2);
    const double sigma2 = fit_sum2 / std::max<double>(1.0, static_cast<double>(points.size()) - 6.0);
    result.reciprocal_condition = reciprocal_condition(problem, 30.0);
    result.covariance.clear();
    ceres::Covariance::Options cov_options;
    cov_options.algorithm_type = ceres::DENSE_SVD;
    cov_options.min_reciprocal_condition_number = 1e-12;
    ceres::Covariance covariance(cov_options);
    const std::vector<std::pair<const double*, const double*>> blocks = {
        {storage.angle_axis.data(), storage.angle_axis.data()},
        {storage.angle_axis.data(), storage.translation.data()},
        {storage.translation.data(), storage.translation.data()}};
    // Gate on our own condition number: Ceres logs an error for a singular problem.
    if (result.reciprocal_condition > 1e-10 && covariance.Compute(blocks, &problem)) {
      result.covariance.assign(36, 0.0);
      covariance.GetCovarianceMatrix({storage.angle_axis.data(), storage.translation.data()}, result.covariance.data());
      for (double& c : result.covariance) c *= sigma2;
      for (int i = 0; i < 3; ++i) {
        result.rotation_sd_deg[static_cast<std::size_t>(i)] = rad_to_deg(std::sqrt(result.covariance[static_cast<std::size_t>(7 * i)]));
        result.translation_sd_mm[static_cast<std::size_t>(i)] = std::sqrt(result.covariance[static_cast<std::size_t>(7 * (i + 3))]);
      }
    }

    if (round == 1) break;
    std::vector<double> sorted;
    for (std::size_t v = 0; v < views.size(); ++v) {
      if (used[v]) sorted.push_back(result.view_rms_mm[v]);
    }
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double limit = std::max(4.0 * sorted[sorted.size() / 2], o.huber_mm);
    int dropped = 0;
    for (std::size_t v = 0; v < views.size(); ++v) {
      if (used[v] && result.view_rms_mm[v] > limit && n_views - dropped > o.min_views) {
        used[v] = false;
        ++dropped;
        result.warnings.push_back(views[v].name + ": floor residual " + format_number(result.view_rms_mm[v]) +
                                  " mm RMS, over " + format_number(limit) + " mm (4x the median); view left out");
      }
    }
    if (dropped == 0) break;
  }
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (!used[v]) result.view_rms_mm[v] = 0.0;
  }
  result.plane_fit_camera_from_image = result.camera_from_image;
  if (o.joint && camera != nullptr && board != nullptr) {
    std::vector<SingleWallView> kept = views;
    for (std::size_t v = 0; v < views.size(); ++v) {
      if (!used[v]) kept[v].line_px.clear();
    }
    const SingleWallBundle bundle =
        refine_single_wall_bundle(kept, *camera, *board, spacing, depth, result.camera_from_image, o.refine_intrinsics,
                                  o.floor_sigma_mm);
    result.joint_refined = true;
    result.camera_from_image = bundle.camera_from_image;
    result.rms_mm = bundle.floor_rms_mm;
    result.max_mm = bundle.floor_max_mm;
    result.view_rms_mm = bundle.view_floor_rms_mm;
    result.corner_rms_px = bundle.corner_rms_px;
    result.covariance = bundle.covariance;
    result.reciprocal_condition = bundle.reciprocal_condition;
    for (int i = 0; i < 3 && !result.covariance.empty(); ++i) {
      result.rotation_sd_deg[static_cast<std::size_t>(i)] = rad_to_deg(std::sqrt(result.covariance[static_cast<std::size_t>(7 * i)]));
      result.translation_sd_mm[static_cast<std::size_t>(i)] = std::sqrt(result.covariance[static_cast<std::size_t>(7 * (i + 3))]);
    }
    if (o.refine_intrinsics) {
      result.intrinsics_refined = true;
      result.K = bundle.K;
      result.distortion = bundle.distortion;
    }
  }

  result.view_elevation_deg.assign(views.size(), 0.0);
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (!used[v]) continue;
    // The image's normal in the pattern frame; its floor-normal component is the sine of
    // the elevational tilt.
    const double s = (views[v].pattern_from_camera * result.camera_from_image).rotation_matrix()(2, 2);
    const double tilt = rad_to_deg(std::asin(std::clamp(s, -1.0, 1.0)));
    result.view_elevation_deg[v] = tilt;
    if (tilt < -o.elevation_side_deg) ++result.views_tilted_below;
    if (tilt > o.elevation_side_deg) ++result.views_tilted_above;
  }
  if (result.normal_spread_deg < o.min_normal_spread_deg) {
    result.warnings.push_back("the probe poses are too alike: the floor's normal seen from the camera varies by " +
                              format_number(result.normal_spread_deg) + " deg RMS (under " +
                              format_number(o.min_normal_spread_deg) +
                              "); tilt the probe in several directions so that all six degrees of freedom are constrained");
  }
  if (std::min(result.views_tilted_below, result.views_tilted_above) < o.min_views_each_elevation_side) {
    result.warnings.push_back("the probe was tilted in elevation mostly one way (" + std::to_string(result.views_tilted_below) +
                              " views beyond -" + format_number(o.elevation_side_deg) + " deg, " +
                              std::to_string(result.views_tilted_above) + " beyond +" + format_number(o.elevation_side_deg) +
                              "): the rotation about the transducer's axis may be off by several times its standard "
                              "deviation; record at least " + std::to_string(o.min_views_each_elevation_side) +
                              " views tilted each way");
  }
  if (result.covariance.empty()) {
    result.warnings.push_back("the calibration is singular: the views do not constrain all six degrees of freedom "
                              "(no covariance; the transform is one of many that fit)");
  } else {
    const double rot = *std::max_element(result.rotation_sd_deg.begin(), result.rotation_sd_deg.end());
    const double tra = *std::max_element(result.translation_sd_mm.begin(), result.translation_sd_mm.end());
    if (rot > o.max_rotation_sd_deg || tra > o.max_translation_sd_mm) {
      result.warnings.push_back("weakly constrained: standard deviation up to " + format_number(rot) + " deg and " +
                                format_number(tra) + " mm (limits " + format_number(o.max_rotation_sd_deg) + " deg, " +
                                format_number(o.max_translation_sd_mm) + " mm); record more views with more varied tilt");
    }
  }
  return result;
}

nlohmann::json ultrasound_calibration_to_json(const UltrasoundCalibration& c) {
  const auto m = c.camera_from_image.to_row_major16();
  nlohmann::json out = {{"T_camera_image", std::vector<double>(m.begin(), m.end())},
                        {"residual_mm", c.rms_mm},
                        {"residual_max_mm", c.max_mm},
                        {"views_used", c.views_used},
                        {"points", c.points},
                        {"normal_spread_deg", c.normal_spread_deg},
                        {"views_tilted_in_elevation", {{"below", c.views_tilted_below}, {"above", c.views_tilted_above}}},
                        {"reciprocal_condition", c.reciprocal_condition},
                        {"joint_refined", c.joint_refined},
                        {"warnings", c.warnings}};
  if (c.joint_refined) out["corner_rms_px"] = c.corner_rms_px;
  if (c.intrinsics_refined) out["camera"] = {{"K", c.K}, {"distortion", c.distortion}};
  if (!c.covariance.empty()) {
    out["covariance"] = c.covariance;
    out["covariance_parameters"] = "T_camera_image angle-axis x y z (rad), translation x y z (mm); row-major 6x6";
    out["std_dev"] = {{"rotation_deg", c.rotation_sd_deg}, {"translation_mm", c.translation_sd_mm}};
  } else {
    out["covariance"] = nullptr;
  }
  return out;
}

}  // namespace skinmap
