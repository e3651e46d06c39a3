// The tissue under the simulated skin, in the world frame: layers that follow the
// surface (epidermis/dermis, subcutaneous fat with septa, fascia, striated muscle), a
// hypoechoic cylindrical inclusion of known volume (thesis 5.2: 11 mm x 17 mm,
// 1.62 ml), an anechoic vessel, and fully developed speckle fixed in 3D.
//
// Speckle: the sum of two periodic tiles of complex Gaussian scatterer fields
// low-pass filtered by the resolution cell (axial 0.12, lateral 0.22, elevational
// 0.45 mm sigma). The sum of independent circular Gaussian fields is one, so the
// envelope is Rayleigh; the tiles' periods (128 and 112 voxels) repeat jointly only
// after 896 voxels (224 mm along x), far beyond a scan. Memory is these two tiles
// (about 28 MB) whatever the scanned length; layers and objects are analytic.
// Immutable after construction: concurrent sampling is safe.
#pragma once

#include <complex>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace skinmap::sim {

class Surface;

struct CylinderInclusion {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // unit
  double radius_mm = 5.5;
  double length_mm = 17.0;
  bool inside(const Eigen::Vector3d& p) const;
  double volume_ml() const;
  nlohmann::json to_json() const;
};

struct Vessel {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // unit
  double radius_mm = 2.5;
  double distance(const Eigen::Vector3d& p) const;  // to the axis
  nlohmann::json to_json() const;
};

struct PhantomOptions {
  double inclusion_diameter_mm = 11.0;
  double inclusion_length_mm = 17.0;
  double inclusion_depth_mm = 18.0;   // of its axis below the skin
  double vessel_radius_mm = 2.5;
  double vessel_depth_mm = 30.0;
  double vessel_lateral_mm = 8.5;     // beside the inclusion, so the two never overlap
  std::string check() const;          // first bad field, or ""
};

class Phantom {
 public:
  // The inclusion's centre lies under skin point `inclusion_uv`, its axis along the
  // skin's u direction there; the vessel runs nearly parallel beside it.
  Phantom(const Surface& surface, const PhantomOptions& options, Eigen::Vector2d inclusion_uv, unsigned seed);

  const CylinderInclusion& inclusion() const { return inclusion_; }
  const Vessel& vessel() const { return vessel_; }
  const Surface& surface() const { return surface_; }

  // The depths of the layer boundaries under skin point (x, y): smooth over millimetres,
  // so a renderer may evaluate them sparsely and interpolate.
  struct Layers {
    double dermis = 0, fat_bottom = 0, septum1 = 0, septum2 = 0, muscle_phase = 0;
  };
  Layers layers(double x, double y) const;
  // Backscatter amplitude (1 = muscle) and one-way attenuation (dB/mm) of the tissue at
  // `p`, `depth` mm below the skin, with the layers under it.
  void tissue(const Eigen::Vector3d& p, double depth, const Layers& layers, float& echo, float& atten_db_mm) const;
  // Backscatter amplitude (1 = muscle) of the tissue at `p`, `depth` mm below the skin.
  float echogenicity(const Eigen::Vector3d& p, double depth) const;
  // One-way attenuation in dB/mm at `p` (fluid attenuates far less than tissue, which
  // gives the posterior enhancement under the vessel).
  float attenuation_db_per_mm(const Eigen::Vector3d& p, double depth) const;
  // Complex speckle with E|s|^2 = 1, fixed in the world.
  std::complex<float> speckle(const Eigen::Vector3d& p) const;

  std::size_t bytes() const;

 private:
  struct Tile {
    int n = 0;
    std::vector<std::complex<float>> data;  // n^3, z fastest
    std::complex<float> sample(double fx, double fy, double fz) const;
  };
  static Tile make_tile(int n, unsigned seed);
  double wave(double x, double y, int which) const;

  const Surface& surface_;
  CylinderInclusion inclusion_;
  Vessel vessel_;
  Tile a_, b_;
  double phase_[8] = {};
};

}  // namespace skinmap::sim
