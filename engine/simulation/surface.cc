#include "engine/simulation/surface.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "engine/core/error.h"

namespace skinmap::sim {

const char* to_string(SurfaceType type) {
  switch (type) {
    case SurfaceType::kPlane: return "plane";
    case SurfaceType::kCylinder: return "cylinder";
    case SurfaceType::kCurved: return "curved";
  }
  return "plane";
}

SurfaceType surface_type_from_string(const std::string& name) {
  if (name == "plane") return SurfaceType::kPlane;
  if (name == "cylinder") return SurfaceType::kCylinder;
  if (name == "curved") return SurfaceType::kCurved;
  throw Error(ErrorKind::kInvalidArgument, "choose the skin surface", "--surface",
              "'" + name + "' is not one of plane, cylinder, curved");
}

Surface Surface::plane() { return Surface{}; }

Surface Surface::cylinder(double radius_mm) {
  if (!(radius_mm > 5.0)) {
    throw Error(ErrorKind::kInvalidArgument, "make a cylinder surface", "radius_mm",
                "the radius must exceed 5 mm");
  }
  Surface s;
  s.type_ = SurfaceType::kCylinder;
  s.radius_ = radius_mm;
  return s;
}

Surface Surface::curved(double amplitude_mm, unsigned seed, double x0, double x1, double y0, double y1) {
  Surface s;
  s.type_ = SurfaceType::kCurved;
  std::mt19937 rng(seed ^ 0x5u);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < 3; ++i) {
    const double wavelength = 40.0 + 50.0 * uni(rng);
    const double angle = 2.0 * pi * uni(rng);
    const double k = 2.0 * pi / wavelength;
    s.waves_.push_back({k * std::cos(angle), k * std::sin(angle), 2.0 * pi * uni(rng), amplitude_mm / 3.0});
  }
  s.grid_step_ = 0.5;
  s.grid_x0_ = x0 - 2.0;
  s.grid_y0_ = y0 - 2.0;
  s.grid_nx_ = static_cast<int>(std::ceil((x1 - x0 + 4.0) / s.grid_step_)) + 1;
  s.grid_ny_ = static_cast<int>(std::ceil((y1 - y0 + 4.0) / s.grid_step_)) + 1;
  s.grid_.resize(static_cast<std::size_t>(s.grid_nx_) * static_cast<std::size_t>(s.grid_ny_));
  double h00 = 0.0;
  for (const Wave& w : s.waves_) h00 += w.amplitude * std::sin(w.phase);
  for (int j = 0; j < s.grid_ny_; ++j) {
    for (int i = 0; i < s.grid_nx_; ++i) {
      const double x = s.grid_x0_ + i * s.grid_step_, y = s.grid_y0_ + j * s.grid_step_;
      double h = -h00;  // the skin passes through the origin, like the other surfaces
      for (const Wave& w : s.waves_) h += w.amplitude * std::sin(w.ax * x + w.ay * y + w.phase);
      s.grid_[static_cast<std::size_t>(j) * static_cast<std::size_t>(s.grid_nx_) + static_cast<std::size_t>(i)] =
          static_cast<float>(h);
    }
  }
  return s;
}

double Surface::height(double x, double y) const {
  if (type_ == SurfaceType::kPlane) return 0.0;
  if (type_ == SurfaceType::kCylinder) {
    const double yy = std::min(std::abs(y), radius_);
    return radius_ - std::sqrt(radius_ * radius_ - yy * yy);
  }
  const double fx = std::clamp((x - grid_x0_) / grid_step_, 0.0, grid_nx_ - 1.001);
  const double fy = std::clamp((y - grid_y0_) / grid_step_, 0.0, grid_ny_ - 1.001);
  const int i = static_cast<int>(fx), j = static_cast<int>(fy);
  const double a = fx - i, b = fy - j;
  const std::size_t nx = static_cast<std::size_t>(grid_nx_);
  const float* r0 = &grid_[static_cast<std::size_t>(j) * nx + static_cast<std::size_t>(i)];
  const float* r1 = r0 + nx;
  return (1 - b) * ((1 - a) * r0[0] + a * r0[1]) + b * ((1 - a) * r1[0] + a * r1[1]);
}

Eigen::Vector2d Surface::height_gradient(double x, double y) const {
  if (type_ != SurfaceType::kCurved) return Eigen::Vector2d::Zero();
  // Analytic gradient: smoother than differentiating the bilinear table.
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  for (const Wave& w : waves_) {
    const double c = w.amplitude * std::cos(w.ax * x + w.ay * y + w.phase);
    g += Eigen::Vector2d(w.ax * c, w.ay * c);
  }
  return g;
}

std::optional<double> Surface::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
  switch (type_) {
    case SurfaceType::kPlane: {
      if (std::abs(d.z()) < 1e-12) return std::nullopt;
      const double t = -o.z() / d.z();
      if (t <= 0) return std::nullopt;
      return t;
    }
    case SurfaceType::kCylinder: {
      // |(y, z - R)|^2 = R^2, the near (outer) root.
      const double oy = o.y(), oz = o.z() - radius_;
      const double a = d.y() * d.y() + d.z() * d.z();
      const double b = 2.0 * (oy * d.y() + oz * d.z());
      const double c = oy * oy + oz * oz - radius_ * radius_;
      const double disc = b * b - 4 * a * c;
      if (a < 1e-12 || disc < 0) return std::nullopt;
      const double t = (-b - std::sqrt(disc)) / (2 * a);
      if (t <= 0) return std::nullopt;
      return t;
    }
    case SurfaceType::kCurved: {
      // Newton on f(t) = z(t) - h(x(t), y(t)), starting from the plane z = h(o).
      if (std::abs(d.z()) < 1e-9) return std::nullopt;
      double t = (height(o.x(), o.y()) - o.z()) / d.z();
      for (int it = 0; it < 8; ++it) {
        const Eigen::Vector3d p = o + t * d;
        const double f = p.z() - height(p.x(), p.y());
        const Eigen::Vector2d g = height_gradient(p.x(), p.y());
        const double df = d.z() - g.x() * d.x() - g.y() * d.y();
        if (std::abs(df) < 1e-9) return std::nullopt;
        const double step = f / df;
        t -= step;
        if (std::abs(step) < 1e-6) break;
      }
      if (t <= 0) return std::nullopt;
      return t;
    }
  }
  return std::nullopt;
}

Eigen::Vector3d Surface::point(double u, double v) const {
  if (type_ == SurfaceType::kCylinder) {
    const double phi = v / radius_;
    return {u, radius_ * std::sin(phi), radius_ - radius_ * std::cos(phi)};
  }
  return {u, v, height(u, v)};
}

Eigen::Vector2d Surface::uv(const Eigen::Vector3d& p) const {
  if (type_ == SurfaceType::kCylinder) return {p.x(), radius_ * std::atan2(p.y(), radius_ - p.z())};
  return {p.x(), p.y()};
}

Eigen::Vector3d Surface::normal(double u, double v) const {
  if (type_ == SurfaceType::kCylinder) {
    const double phi = v / radius_;
    return {0.0, -std::sin(phi), std::cos(phi)};
  }
  const Eigen::Vector2d g = height_gradient(u, v);
  return Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
}

Eigen::Vector3d Surface::tangent_u(double u, double v) const {
  const Eigen::Vector2d g = height_gradient(u, v);
  return Eigen::Vector3d(1.0, 0.0, g.x()).normalized();
}

double Surface::depth_below(const Eigen::Vector3d& p) const {
  switch (type_) {
    case SurfaceType::kPlane: return p.z();
    case SurfaceType::kCylinder: return radius_ - std::hypot(p.y(), p.z() - radius_);
    case SurfaceType::kCurved: {
      const Eigen::Vector2d g = height_gradient(p.x(), p.y());
      return (p.z() - height(p.x(), p.y())) / std::sqrt(1.0 + g.squaredNorm());
    }
  }
  return p.z();
}

nlohmann::json Surface::to_json() const {
  switch (type_) {
    case SurfaceType::kPlane:
      return {{"type", "plane"}, {"z_mm", 0.0}, {"normal_into_body", {0, 0, 1}}, {"texture_coords", "(x, y)"}};
    case SurfaceType::kCylinder:
      return {{"type", "cylinder"}, {"axis", {1, 0, 0}}, {"axis_point_mm", {0, 0, radius_}},
              {"radius_mm", radius_}, {"texture_coords", "(x, arc length R*atan2(y, R-z))"}};
    case SurfaceType::kCurved: {
      nlohmann::json waves = nlohmann::json::array();
      double h00 = 0.0;
      for (const Wave& w : waves_) {
        waves.push_back({{"k_per_mm", {w.ax, w.ay}}, {"phase", w.phase}, {"amplitude_mm", w.amplitude}});
        h00 += w.amplitude * std::sin(w.phase);
      }
      return {{"type", "curved"},
              {"height", "z = sum_i a_i sin(kx_i x + ky_i y + phase_i) - offset_mm"},
              {"offset_mm", h00},
              {"waves", waves},
              {"texture_coords", "(x, y)"}};
    }
  }
  return {};
}

}  // namespace skinmap::sim
