#include "engine/slam/marker_scale.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "engine/core/format.h"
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

// The observed pixel's offset from where the camera (R, t, K) sees `world`.
template <typename T>
void pixel_residual(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Matrix3d& K, const T* world,
                    const Eigen::Vector2d& observed, T* residual) {
  T cam[3];
  for (int r = 0; r < 3; ++r) cam[r] = T(R(r, 0)) * world[0] + T(R(r, 1)) * world[1] + T(R(r, 2)) * world[2] + T(t(r));
  const T x = cam[0] / cam[2], y = cam[1] / cam[2];
  residual[0] = T(K(0, 0)) * x + T(K(0, 1)) * y + T(K(0, 2)) - T(observed.x());
  residual[1] = T(K(1, 1)) * y + T(K(1, 2)) - T(observed.y());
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
    pixel_residual(R, t, K, world, observed, residual);
    return true;
  }

  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  Eigen::Matrix3d K;
  int corner;
  Eigen::Vector2d observed;
};

ceres::Solver::Summary solve_small(ceres::Problem& problem) {
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 50;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return summary;
}

// The standard error of log(side), which is the side's relative error, with the
// residual variance taken from the fit (corners' noise is not known beforehand).
double side_relative_error(ceres::Problem& problem, const double* log_side, const ceres::Solver::Summary& summary) {
  const int residuals = problem.NumResiduals();
  const int parameters = problem.NumParameters();
  if (residuals <= parameters) return std::numeric_limits<double>::infinity();
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  options.null_space_rank = -1;
  ceres::Covariance covariance(options);
  const std::vector<std::pair<const double*, const double*>> blocks = {{log_side, log_side}};
  double variance = 0.0;
  if (!covariance.Compute(blocks, &problem) || !covariance.GetCovarianceBlock(log_side, log_side, &variance)) {
    return std::numeric_limits<double>::infinity();
  }
  const double sigma_sq = 2.0 * summary.final_cost / static_cast<double>(residuals - parameters);
  return std::sqrt(std::max(variance * sigma_sq, 0.0));
}


// A square held on a plane: corner i at point + e1 * a + e2 * b, (a, b) the unit
// square's corner turned by `angle`, scaled by exp(log_side) and shifted by (cu, cv).
struct PlaneSquareCornerCost {
  PlaneSquareCornerCost(const Rigid3& camera_from_world, const Eigen::Matrix3d& camera_matrix, const Eigen::Vector3d& origin,
                        const Eigen::Vector3d& axis_u, const Eigen::Vector3d& axis_v, int corner_index,
                        const Eigen::Vector2d& observed_px)
      : R(camera_from_world.rotation_matrix()), t(camera_from_world.translation), K(camera_matrix), o(origin),
        e1(axis_u), e2(axis_v), corner(corner_index), observed(observed_px) {}

  template <typename T>
  bool operator()(const T* in_plane, const T* log_side, T* residual) const {
    const Eigen::Vector3d u = unit_corner(corner);
    const T side = ceres::exp(log_side[0]);
    const T c = ceres::cos(in_plane[2]), s = ceres::sin(in_plane[2]);
    const T a = in_plane[0] + side * (c * u.x() - s * u.y());
    const T b = in_plane[1] + side * (s * u.x() + c * u.y());
    T world[3];
    for (int k = 0; k < 3; ++k) world[k] = T(o(k)) + a * e1(k) + b * e2(k);
    pixel_residual(R, t, K, world, observed, residual);
    return true;
  }

  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  Eigen::Matrix3d K;
  Eigen::Vector3d o, e1, e2;
  int corner;
  Eigen::Vector2d observed;
};

}  // namespace

namespace {

struct SingleFit {
  MarkerSquareFit fit;
  std::vector<double> view_rms_px;
};

void measure_views(const std::vector<Rigid3>& poses, const std::vector<std::array<Eigen::Vector2d, 4>>& corners,
                   const Eigen::Matrix3d& K, const std::array<Eigen::Vector3d, 4>& square, SingleFit& single) {
  double reproj_sq = 0.0;
  single.fit.mean_depth = 0.0;
  for (const Rigid3& pose : poses) single.fit.mean_depth += (pose * single.fit.centre).z() / static_cast<double>(poses.size());
  for (std::size_t v = 0; v < corners.size(); ++v) {
    double view_sq = 0.0;
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector3d h = K * (poses[v] * square[static_cast<std::size_t>(c)]);
      view_sq += (h.head<2>() / h.z() - corners[v][static_cast<std::size_t>(c)]).squaredNorm();
    }
    reproj_sq += view_sq;
    single.view_rms_px.push_back(std::sqrt(view_sq / 4.0));
  }
  single.fit.reprojection_rms_px = std::sqrt(reproj_sq / (4.0 * static_cast<double>(corners.size())));
}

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
  const ceres::Solver::Summary summary = solve_small(problem);
  fit.side = std::exp(log_side);
  fit.side_relative_error = side_relative_error(problem, &log_side, summary);
  double angle_axis_rotation[9];
  ceres::AngleAxisToRotationMatrix(square_pose, angle_axis_rotation);  // column-major
  const Eigen::Map<const Eigen::Matrix3d> R(angle_axis_rotation);
  fit.centre = Eigen::Vector3d(square_pose[3], square_pose[4], square_pose[5]);
  fit.normal = R.col(2);
  double tri_sq = 0.0;
  std::array<Eigen::Vector3d, 4> square;
  for (int c = 0; c < 4; ++c) {
    square[static_cast<std::size_t>(c)] = R * (unit_corner(c) * fit.side) + fit.centre;
    tri_sq += (square[static_cast<std::size_t>(c)] - triangulated.col(c)).squaredNorm();
  }
  fit.triangulation_residual = std::sqrt(tri_sq / 4.0);
  SingleFit single{fit, {}};
  measure_views(poses, corners, K, square, single);
  return single;
}


std::optional<SingleFit> fit_once_on_plane(const std::vector<MarkerSighting>& sightings, const Eigen::Matrix3d& K,
                                           double min_parallax_deg, const MarkerSkinPlane& plane) {
  if (sightings.size() < 2) return std::nullopt;
  std::vector<std::array<Eigen::Vector2d, 4>> corners;
  std::vector<Rigid3> poses;
  for (const MarkerSighting& s : sightings) {
    corners.push_back(corners.empty() ? s.corners : aligned(s.corners, corners.back()));
    poses.push_back(s.camera_from_world);
  }
  const Eigen::Vector3d n = plane.normal.normalized();
  Eigen::Vector3d e1 = n.unitOrthogonal();
  Eigen::Vector3d e2 = n.cross(e1);
  // Each corner's rays met with the plane, averaged over the views, in plane coordinates.
  const Eigen::Matrix3d K_inv = K.inverse();
  std::array<Eigen::Vector2d, 4> in_plane;
  double depth_sum = 0.0;
  for (int c = 0; c < 4; ++c) {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (std::size_t v = 0; v < poses.size(); ++v) {
      const Rigid3 world_from_camera = poses[v].inverse();
      const Eigen::Vector3d origin = world_from_camera.translation;
      const Eigen::Vector3d ray = world_from_camera.rotate(K_inv * corners[v][static_cast<std::size_t>(c)].homogeneous());
      const double along = n.dot(ray);
      if (std::abs(along) < 1e-9) return std::nullopt;
      const double lambda = n.dot(plane.point - origin) / along;
      if (!(lambda > 0.0)) return std::nullopt;
      const Eigen::Vector3d hit = origin + lambda * ray;
      sum += Eigen::Vector2d(e1.dot(hit - plane.point), e2.dot(hit - plane.point));
      depth_sum += (poses[v] * hit).z();
    }
    in_plane[static_cast<std::size_t>(c)] = sum / static_cast<double>(poses.size());
  }
  const double depth = depth_sum / (4.0 * static_cast<double>(poses.size()));
  // The unit square's corners run clockwise in the image; flip the plane's second axis
  // when the hits run the other way round in (e1, e2).
  double area2 = 0.0;
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector2d& p = in_plane[static_cast<std::size_t>(c)];
    const Eigen::Vector2d& q = in_plane[static_cast<std::size_t>((c + 1) % 4)];
    area2 += p.x() * q.y() - p.y() * q.x();
  }
  if (area2 < 0.0) {
    e2 = -e2;
    for (Eigen::Vector2d& p : in_plane) p.y() = -p.y();
  }
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : in_plane) centre += p / 4.0;
  double side0 = 0.0, angle_x = 0.0, angle_y = 0.0;
  for (int c = 0; c < 4; ++c) {
    side0 += (in_plane[static_cast<std::size_t>((c + 1) % 4)] - in_plane[static_cast<std::size_t>(c)]).norm() / 4.0;
    const Eigen::Vector3d u = unit_corner(c);
    const Eigen::Vector2d d = in_plane[static_cast<std::size_t>(c)] - centre;
    const double turn = std::atan2(d.y(), d.x()) - std::atan2(u.y(), u.x());
    angle_x += std::cos(turn);
    angle_y += std::sin(turn);
  }
  if (!(side0 > 0.0) || !std::isfinite(side0)) return std::nullopt;

  MarkerSquareFit fit;
  fit.views = static_cast<int>(sightings.size());
  fit.on_skin_plane = true;
  const Eigen::Vector3d centre_world = plane.point + e1 * centre.x() + e2 * centre.y();
  for (std::size_t a = 0; a < poses.size(); ++a) {
    for (std::size_t b = a + 1; b < poses.size(); ++b) {
      fit.max_parallax_deg = std::max(fit.max_parallax_deg, parallax_deg(poses[a], poses[b], centre_world));
    }
  }
  if (fit.max_parallax_deg < min_parallax_deg) return std::nullopt;

  double params[3] = {centre.x(), centre.y(), std::atan2(angle_y, angle_x)};
  double log_side = std::log(side0);
  ceres::Problem problem;
  for (std::size_t v = 0; v < corners.size(); ++v) {
    for (int c = 0; c < 4; ++c) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PlaneSquareCornerCost, 2, 3, 1>(new PlaneSquareCornerCost(
                                   poses[v], K, plane.point, e1, e2, c, corners[v][static_cast<std::size_t>(c)])),
                               new ceres::HuberLoss(1.0), params, &log_side);
    }
  }
  const ceres::Solver::Summary summary = solve_small(problem);
  fit.side = std::exp(log_side);
  // The side scales with the plane's depth, so the plane's own uncertainty adds in.
  const double from_corners = side_relative_error(problem, &log_side, summary);
  const double from_plane = depth > 0.0 ? plane.offset_sigma / depth : std::numeric_limits<double>::infinity();
  fit.side_relative_error = std::hypot(from_corners, from_plane);
  fit.normal = n;
  fit.centre = plane.point + e1 * params[0] + e2 * params[1];
  std::array<Eigen::Vector3d, 4> square;
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector3d u = unit_corner(c);
    const double co = std::cos(params[2]), si = std::sin(params[2]);
    square[static_cast<std::size_t>(c)] = fit.centre + e1 * (fit.side * (co * u.x() - si * u.y())) +
                                          e2 * (fit.side * (si * u.x() + co * u.y()));
  }
  fit.triangulation_residual = 0.0;  // on the plane by construction
  SingleFit single{fit, {}};
  measure_views(poses, corners, K, square, single);
  return single;
}

}  // namespace

std::string MarkerFitOptions::check() const {
  if (!(min_parallax_deg >= 0.0)) return "min_parallax_deg must be >= 0";
  if (!(max_view_rms_px > 0.0)) return "max_view_rms_px must be positive";
  if (!(max_rms_px > 0.0)) return "max_rms_px must be positive";
  if (!(max_side_relative_error > 0.0)) return "max_side_relative_error must be positive";
  if (!(skin_radius_sides >= 0.0 && skin_radius_sides <= 20.0)) return "skin_radius_sides must be in [0, 20]";
  return {};
}

std::optional<MarkerSquareFit> fit_marker_square(const std::vector<MarkerSighting>& sightings,
                                                 const Eigen::Matrix3d& K, const MarkerFitOptions& options,
                                                 std::string* why_refused, const MarkerSkinPlane* skin_plane) {
  const auto refuse = [&](const std::string& why) -> std::optional<MarkerSquareFit> {
    if (why_refused) *why_refused = why;
    return std::nullopt;
  };
  std::vector<MarkerSighting> kept = sightings;
  std::string dropped;
  while (kept.size() >= 2) {
    const auto single = skin_plane ? fit_once_on_plane(kept, K, options.min_parallax_deg, *skin_plane)
                                   : fit_once(kept, K, options.min_parallax_deg);
    if (!single) {
      return refuse(std::to_string(kept.size()) + " views" + dropped +
                    " give no triangulation with " + format_number(options.min_parallax_deg) + " deg of parallax");
    }
    const auto worst = std::max_element(single->view_rms_px.begin(), single->view_rms_px.end());
    if (*worst <= options.max_view_rms_px) {
      if (single->fit.reprojection_rms_px > options.max_rms_px) {
        return refuse(std::to_string(kept.size()) + " views" + dropped + " disagree by " +
                      format_number(single->fit.reprojection_rms_px) + " px RMS (limit " +
                      format_number(options.max_rms_px) + ")");
      }
      if (!(single->fit.side_relative_error <= options.max_side_relative_error)) {
        return refuse(std::to_string(kept.size()) + " views" + dropped + " leave the side uncertain by " +
                      format_number(100.0 * single->fit.side_relative_error) + "% (limit " +
                      format_number(100.0 * options.max_side_relative_error) + "%)");
      }
      return single->fit;
    }
    dropped = " (after dropping " + std::to_string(sightings.size() - kept.size() + 1) +
              " reprojecting worse than " + format_number(options.max_view_rms_px) + " px)";
    kept.erase(kept.begin() + (worst - single->view_rms_px.begin()));
  }
  return refuse(std::to_string(sightings.size()) + " sightings, fewer than 2 consistent views" + dropped);
}

std::optional<MarkerSkinPlane> fit_marker_skin_plane(const std::vector<Eigen::Vector3d>& points, int min_points) {
  std::vector<Eigen::Vector3d> kept = points;
  MarkerSkinPlane plane;
  bool spans_plane = false;
  for (int round = 0; round < 3; ++round) {
    if (static_cast<int>(kept.size()) < std::max(min_points, 3)) return std::nullopt;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& p : kept) mean += p / static_cast<double>(kept.size());
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d& p : kept) scatter += (p - mean) * (p - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
    // Points along a line (or one point) leave the plane's tilt free (judged once the
    // outliers, which thicken the layer, are gone).
    const Eigen::Vector3d spread = eigen.eigenvalues();
    spans_plane = spread(1) > 1e-4 * spread(2) && spread(1) > 25.0 * std::max(spread(0), 0.0);
    plane.point = mean;
    plane.normal = eigen.eigenvectors().col(0);
    std::vector<double> distances;
    for (const Eigen::Vector3d& p : kept) distances.push_back(std::abs(plane.normal.dot(p - mean)));
    std::vector<double> sorted = distances;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    const double robust_sigma = 1.4826 * sorted[sorted.size() / 2];
    std::vector<Eigen::Vector3d> inliers;
    double sum_sq = 0.0;
    for (std::size_t i = 0; i < kept.size(); ++i) {
      if (distances[i] <= 3.0 * robust_sigma + 1e-12) {
        inliers.push_back(kept[i]);
        sum_sq += distances[i] * distances[i];
      }
    }
    plane.points = static_cast<int>(inliers.size());
    plane.offset_sigma = std::sqrt(sum_sq / std::max<double>(1.0, static_cast<double>(inliers.size()) - 3.0)) /
                         std::sqrt(static_cast<double>(std::max<std::size_t>(inliers.size(), 1)));
    if (inliers.size() == kept.size()) break;
    kept = std::move(inliers);
  }
  if (plane.points < min_points || !spans_plane) return std::nullopt;
  return plane;
}

}  // namespace skinmap
