// The skin surface of a simulated patient, in the world frame (mm).
//
// The skin lies near z = 0 and the body is on the +z side, so a probe looks along +z.
// Every surface has physical skin coordinates (u, v) in mm in which the skin texture is
// defined: plane (x, y); cylinder (a limb along world x) (x, arc length R*atan2(y, R-z));
// height field (x, y), i.e. the texture is draped vertically (slopes stay below ~0.1,
// so the stretch is under 0.5%).
// A Surface is an immutable value: concurrent use is safe.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace skinmap::sim {

enum class SurfaceType { kPlane, kCylinder, kCurved };

const char* to_string(SurfaceType type);
// Throws Error(kInvalidArgument) for an unknown name.
SurfaceType surface_type_from_string(const std::string& name);

class Surface {
 public:
  static Surface plane();
  // A limb of radius `radius_mm` whose axis runs along world x at z = radius (the top of
  // the limb touches z = 0 at y = 0).
  static Surface cylinder(double radius_mm);
  // A smooth height field z = h(x, y): a few long-wavelength undulations (40-90 mm)
  // of total amplitude about `amplitude_mm`, tabulated on [x0, x1] x [y0, y1].
  static Surface curved(double amplitude_mm, unsigned seed, double x0, double x1, double y0, double y1);

  SurfaceType type() const { return type_; }
  double radius_mm() const { return radius_; }

  // The first intersection of the ray o + t d (t > 0, d need not be unit) with the
  // skin, as t; nullopt when it misses.
  std::optional<double> intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const;
  // The skin point at skin coordinates (u, v).
  Eigen::Vector3d point(double u, double v) const;
  // Skin coordinates of a point on (or near) the skin.
  Eigen::Vector2d uv(const Eigen::Vector3d& p) const;
  // Unit normal pointing into the body at the skin point with coordinates (u, v).
  Eigen::Vector3d normal(double u, double v) const;
  // Unit tangent along +u at (u, v).
  Eigen::Vector3d tangent_u(double u, double v) const;
  // Depth of `p` below the skin, measured along the normal (negative above the skin).
  double depth_below(const Eigen::Vector3d& p) const;

  // The ground-truth description written to ground_truth.json.
  nlohmann::json to_json() const;

 private:
  double height(double x, double y) const;
  Eigen::Vector2d height_gradient(double x, double y) const;

  SurfaceType type_ = SurfaceType::kPlane;
  double radius_ = 0.0;
  // Height field: h tabulated on a regular grid (bilinear), plus its analytic terms
  // for the JSON description.
  struct Wave {
    double ax, ay, phase, amplitude;
  };
  std::vector<Wave> waves_;
  double grid_x0_ = 0, grid_y0_ = 0, grid_step_ = 0.5;
  int grid_nx_ = 0, grid_ny_ = 0;
  std::vector<float> grid_;  // row-major, ny rows of nx
};

}  // namespace skinmap::sim
