#include "engine/slam/marker_skin_surface.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

namespace skinmap {

namespace {

constexpr int kTerms = 6;  // w = a + b u + c v + d u^2 + e u v + f v^2
using Terms = Eigen::Matrix<double, kTerms, 1>;

// Monomials at (u, v) in units of `reach`, so the normal matrix is well scaled.
Terms monomials(double u, double v, double reach) {
  const double x = u / reach, y = v / reach;
  Terms m;
  m << 1.0, x, y, x * x, x * y, y * y;
  return m;
}

struct HeightField {
  Terms coefficients = Terms::Zero();
  Eigen::Matrix<double, kTerms, kTerms> covariance = Eigen::Matrix<double, kTerms, kTerms>::Zero();
  double reach = 1.0;
  int points = 0;
  bool curved = false;  // the quadratic terms were fitted
};

// Least squares in the frame (origin, e1, e2, n) with points beyond 3 robust sigma
// trimmed (three rounds); the quadratic terms only when the points hold them.
std::optional<HeightField> fit_height_field(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& origin,
                                            const Eigen::Vector3d& e1, const Eigen::Vector3d& e2,
                                            const Eigen::Vector3d& n, int min_points) {
  std::vector<Eigen::Vector3d> uvw;
  double reach = 0.0;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d d = p - origin;
    uvw.emplace_back(e1.dot(d), e2.dot(d), n.dot(d));
    reach = std::max(reach, std::hypot(uvw.back().x(), uvw.back().y()));
  }
  if (!(reach > 0.0)) return std::nullopt;
  std::vector<char> keep(uvw.size(), 1);
  HeightField field;
  field.reach = reach;
  for (int round = 0; round < 3; ++round) {
    Eigen::Matrix<double, kTerms, kTerms> normal = Eigen::Matrix<double, kTerms, kTerms>::Zero();
    Terms rhs = Terms::Zero();
    int count = 0;
    for (std::size_t i = 0; i < uvw.size(); ++i) {
      if (!keep[i]) continue;
      const Terms m = monomials(uvw[i].x(), uvw[i].y(), reach);
      normal += m * m.transpose();
      rhs += m * uvw[i].z();
      ++count;
    }
    if (count < min_points) return std::nullopt;
    // The curvature terms need points spread over the disc in both directions; a band
    // of points (a sweep's edge) leaves them free, and then the plane is all we know.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kTerms, kTerms>> spread(normal / count);
    const int terms = count >= 2 * min_points && spread.eigenvalues()(0) > 1e-4 ? kTerms : 3;
    const Eigen::MatrixXd n_used = normal.topLeftCorner(terms, terms);
    const Eigen::LDLT<Eigen::MatrixXd> solve(n_used);
    if (solve.info() != Eigen::Success) return std::nullopt;
    Terms c = Terms::Zero();
    c.head(terms) = solve.solve(rhs.head(terms));
    std::vector<double> residuals(uvw.size());
    std::vector<double> kept_residuals;
    double sum_sq = 0.0;
    for (std::size_t i = 0; i < uvw.size(); ++i) {
      residuals[i] = std::abs(uvw[i].z() - monomials(uvw[i].x(), uvw[i].y(), reach).dot(c));
      if (keep[i]) {
        kept_residuals.push_back(residuals[i]);
        sum_sq += residuals[i] * residuals[i];
      }
    }
    std::nth_element(kept_residuals.begin(), kept_residuals.begin() + static_cast<long>(kept_residuals.size() / 2),
                     kept_residuals.end());
    const double robust_sigma = 1.4826 * kept_residuals[kept_residuals.size() / 2];
    field.coefficients = c;
    field.points = count;
    field.curved = terms == kTerms;
    field.covariance.setZero();
    field.covariance.topLeftCorner(terms, terms) =
        sum_sq / std::max(1, count - terms) * solve.solve(Eigen::MatrixXd::Identity(terms, terms));
    bool changed = false;
    for (std::size_t i = 0; i < uvw.size(); ++i) {
      const char k = residuals[i] <= 3.0 * robust_sigma + 1e-12 ? 1 : 0;
      changed = changed || k != keep[i];
      keep[i] = k;
    }
    if (!changed) break;
  }
  return field;
}

}  // namespace

std::optional<MarkerSkinPlane> fit_skin_at_marker(const std::vector<Eigen::Vector3d>& points,
                                                  const std::vector<MarkerSighting>& sightings,
                                                  const Eigen::Matrix3d& K, int min_points) {
  const std::optional<MarkerSkinPlane> plane = fit_marker_skin_plane(points, min_points);
  if (!plane || sightings.empty()) return plane;
  const Eigen::Matrix3d K_inv = K.inverse();
  // Where the marker's centre rays meet a plane through `point` with `normal`, averaged.
  const auto marker_on = [&](const Eigen::Vector3d& point, const Eigen::Vector3d& normal) -> std::optional<Eigen::Vector3d> {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const MarkerSighting& s : sightings) {
      Eigen::Vector2d centre = Eigen::Vector2d::Zero();
      for (const Eigen::Vector2d& c : s.corners) centre += c / 4.0;
      const Rigid3 world_from_camera = s.camera_from_world.inverse();
      const Eigen::Vector3d ray = world_from_camera.rotate(K_inv * centre.homogeneous());
      const double along = normal.dot(ray);
      if (std::abs(along) < 1e-9) return std::nullopt;
      const double lambda = normal.dot(point - world_from_camera.translation) / along;
      if (!(lambda > 0.0)) return std::nullopt;
      sum += world_from_camera.translation + lambda * ray;
    }
    return sum / static_cast<double>(sightings.size());
  };
  const Eigen::Vector3d n = plane->normal.normalized();
  const Eigen::Vector3d e1 = n.unitOrthogonal();
  const Eigen::Vector3d e2 = n.cross(e1);
  const std::optional<Eigen::Vector3d> origin = marker_on(plane->point, n);
  if (!origin) return plane;
  const std::optional<HeightField> field = fit_height_field(points, *origin, e1, e2, n, min_points);
  if (!field) return plane;
  // The tangent plane at the marker, found again where the rays meet the last tangent
  // (the marker's place moves little as the plane tilts to the skin).
  MarkerSkinPlane out = *plane;
  out.points = field->points;
  Eigen::Vector3d at = *origin;
  for (int iteration = 0; iteration < 3; ++iteration) {
    const double u = e1.dot(at - *origin), v = e2.dot(at - *origin), r = field->reach;
    const Terms m = monomials(u, v, r);
    const Terms& c = field->coefficients;
    const double height = m.dot(c);
    const double du = (c(1) + 2.0 * c(3) * u / r + c(4) * v / r) / r;
    const double dv = (c(2) + c(4) * u / r + 2.0 * c(5) * v / r) / r;
    out.point = *origin + u * e1 + v * e2 + height * n;
    out.normal = (n - du * e1 - dv * e2).normalized();
    out.offset_sigma = std::sqrt(std::max(0.0, m.dot(field->covariance * m)));
    const std::optional<Eigen::Vector3d> next = marker_on(out.point, out.normal);
    if (!next) return plane;
    at = *next;
  }
  return out;
}

}  // namespace skinmap
