#include "engine/simulation/scale_marker.h"

#include <cmath>

#include "engine/simulation/surface.h"

namespace skinmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::array<Eigen::Vector2d, 4> square(const Eigen::Vector2d& centre_marker, double side, const ScaleMarker& m) {
  const double a = m.rotation_deg * kPi / 180.0;
  const Eigen::Vector2d ex(std::cos(a), std::sin(a)), ey(-std::sin(a), std::cos(a));
  const double h = side / 2;
  const Eigen::Vector2d offsets[4] = {{-h, -h}, {h, -h}, {h, h}, {-h, h}};
  std::array<Eigen::Vector2d, 4> out;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d p = centre_marker + offsets[i];
    out[static_cast<std::size_t>(i)] = m.center_uv + p.x() * ex + p.y() * ey;
  }
  return out;
}

}  // namespace

std::array<Eigen::Vector2d, 4> ScaleMarker::corners_uv() const { return square({0, 0}, size_mm, *this); }

std::vector<std::array<Eigen::Vector2d, 4>> ScaleMarker::squares_uv() const {
  std::vector<std::array<Eigen::Vector2d, 4>> out{corners_uv()};
  const double o = satellite_offset_mm;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(-o, -o), Eigen::Vector2d(o, -o), Eigen::Vector2d(o, o),
                                  Eigen::Vector2d(-o, o)}) {
    out.push_back(square(c, satellite_mm, *this));
  }
  return out;
}

bool ScaleMarker::inside(double u, double v) const {
  const double a = rotation_deg * kPi / 180.0;
  const double du = u - center_uv.x(), dv = v - center_uv.y();
  const double x = std::cos(a) * du + std::sin(a) * dv;
  const double y = -std::sin(a) * du + std::cos(a) * dv;
  if (std::abs(x) <= size_mm / 2 && std::abs(y) <= size_mm / 2) return true;
  const double o = satellite_offset_mm, h = satellite_mm / 2;
  return std::abs(std::abs(x) - o) <= h && std::abs(std::abs(y) - o) <= h;
}

nlohmann::json ScaleMarker::to_json(const Surface& surface) const {
  const Eigen::Vector3d c = surface.point(center_uv.x(), center_uv.y());
  const Eigen::Vector3d n = surface.normal(center_uv.x(), center_uv.y());
  nlohmann::json corners = nlohmann::json::array();
  for (const Eigen::Vector2d& q : corners_uv()) {
    const Eigen::Vector3d p = surface.point(q.x(), q.y());
    corners.push_back({p.x(), p.y(), p.z()});
  }
  return {{"type", "square"},
          {"size_mm", size_mm},
          {"center_mm", {c.x(), c.y(), c.z()}},
          {"normal_into_body", {n.x(), n.y(), n.z()}},
          {"skin_uv_mm", {center_uv.x(), center_uv.y()}},
          {"rotation_deg", rotation_deg},
          {"corners_mm", corners},
          {"satellites", {{"size_mm", satellite_mm}, {"centres_offset_mm", satellite_offset_mm},
                          {"layout", "centres at (+-offset, +-offset) in the marker frame"}}}};
}

}  // namespace skinmap::sim
