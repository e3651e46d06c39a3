#include "engine/slam/surface_consistency.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "engine/slam/keypoint_grid.h"

namespace skinmap {

std::string SurfaceConsistencyOptions::check() const {
  if (!(radius_px > 0.0)) return "radius_px must be positive";
  if (min_neighbours < 3) return "min_neighbours must be at least 3";
  if (!(max_relative_depth > 0.0)) return "max_relative_depth must be positive";
  return {};
}

namespace {

// Least-squares depth = a + b du + c dv over `members` (offsets from `centre`).
bool fit_plane(const std::vector<Eigen::Vector2d>& pixels, const std::vector<double>& depths,
               const std::vector<int>& members, const Eigen::Vector2d& centre, Eigen::Vector3d* plane) {
  if (members.size() < 3) return false;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int m : members) {
    const Eigen::Vector2d d = pixels[static_cast<std::size_t>(m)] - centre;
    const Eigen::Vector3d row(1.0, d.x(), d.y());
    A += row * row.transpose();
    b += row * depths[static_cast<std::size_t>(m)];
  }
  // A tiny ridge on the slopes keeps collinear neighbourhoods solvable (flat fit).
  A(1, 1) += 1e-6;
  A(2, 2) += 1e-6;
  *plane = A.ldlt().solve(b);
  return plane->allFinite();
}

double plane_depth(const Eigen::Vector3d& plane, const Eigen::Vector2d& offset) {
  return plane.x() + plane.y() * offset.x() + plane.z() * offset.y();
}

}  // namespace

std::vector<bool> consistent_with_local_surface(const DepthSamples& references, const DepthSamples& candidates,
                                                const SurfaceConsistencyOptions& options) {
  DepthSamples all = references;
  all.pixels.insert(all.pixels.end(), candidates.pixels.begin(), candidates.pixels.end());
  all.depths.insert(all.depths.end(), candidates.depths.begin(), candidates.depths.end());
  const std::size_t first_candidate = references.pixels.size();
  std::vector<bool> consistent(candidates.pixels.size(), true);
  if (all.pixels.empty()) return consistent;
  const KeypointGrid grid(all.pixels, options.radius_px);
  const double r2 = options.radius_px * options.radius_px;
  std::vector<int> near, kept;
  for (std::size_t c = 0; c < candidates.pixels.size(); ++c) {
    const std::size_t self = first_candidate + c;
    const Eigen::Vector2d& centre = all.pixels[self];
    near.clear();
    grid.for_each_near(centre, options.radius_px, [&](int i) {
      if (static_cast<std::size_t>(i) != self && (all.pixels[static_cast<std::size_t>(i)] - centre).squaredNorm() <= r2) {
        near.push_back(i);
      }
    });
    if (static_cast<int>(near.size()) < options.min_neighbours) continue;
    Eigen::Vector3d plane;
    if (!fit_plane(all.pixels, all.depths, near, centre, &plane)) continue;
    // Trim twice: first to the closer 60% (a ghost layer biases the first fit, but the
    // majority stays closest), then to the tolerance.
    const auto residual = [&](int i) {
      return std::abs(all.depths[static_cast<std::size_t>(i)] -
                      plane_depth(plane, all.pixels[static_cast<std::size_t>(i)] - centre));
    };
    std::sort(near.begin(), near.end(), [&](int x, int y) { return residual(x) < residual(y); });
    near.resize(std::max<std::size_t>(static_cast<std::size_t>(options.min_neighbours), near.size() * 6 / 10));
    if (!fit_plane(all.pixels, all.depths, near, centre, &plane)) continue;
    const double tolerance = options.max_relative_depth * std::abs(plane.x());
    kept.clear();
    for (int i : near) {
      if (residual(i) <= tolerance) kept.push_back(i);
    }
    if (static_cast<int>(kept.size()) >= options.min_neighbours) fit_plane(all.pixels, all.depths, kept, centre, &plane);
    consistent[c] = std::abs(candidates.depths[c] - plane.x()) <= options.max_relative_depth * std::abs(plane.x());
  }
  return consistent;
}

}  // namespace skinmap
