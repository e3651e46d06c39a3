#include "engine/simulation/phantom.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/core.hpp>

#include "engine/core/error.h"
#include "engine/simulation/surface.h"

namespace skinmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Voxel of the speckle tiles (mm) along world x (elevational for the default sweep),
// y (lateral) and z (axial), and the resolution cell's sigma in voxels.
constexpr double kVoxel[3] = {0.25, 0.15, 0.10};
constexpr double kSigmaVox[3] = {0.45 / 0.25, 0.22 / 0.15, 0.12 / 0.10};

nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

bool CylinderInclusion::inside(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - center;
  const double along = d.dot(axis);
  if (std::abs(along) > length_mm / 2) return false;
  return (d - along * axis).squaredNorm() <= radius_mm * radius_mm;
}

double CylinderInclusion::volume_ml() const { return kPi * radius_mm * radius_mm * length_mm / 1000.0; }

nlohmann::json CylinderInclusion::to_json() const {
  return {{"type", "cylinder"}, {"center_mm", vec(center)}, {"axis", vec(axis)},
          {"radius_mm", radius_mm}, {"length_mm", length_mm}, {"volume_ml", volume_ml()}};
}

double Vessel::distance(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - point;
  return (d - d.dot(axis) * axis).norm();
}

nlohmann::json Vessel::to_json() const {
  return {{"type", "tube"}, {"point_mm", vec(point)}, {"axis", vec(axis)}, {"radius_mm", radius_mm},
          {"echo", "anechoic"}};
}

std::string PhantomOptions::check() const {
  if (!(inclusion_diameter_mm > 0.5 && inclusion_diameter_mm < 30)) return "inclusion_diameter_mm";
  if (!(inclusion_length_mm > 0.5 && inclusion_length_mm < 100)) return "inclusion_length_mm";
  if (!(inclusion_depth_mm > inclusion_diameter_mm / 2 + 1 && inclusion_depth_mm < 38)) return "inclusion_depth_mm";
  if (!(vessel_radius_mm > 0.2 && vessel_radius_mm < 10)) return "vessel_radius_mm";
  if (!(vessel_depth_mm > vessel_radius_mm + 1 && vessel_depth_mm < 40)) return "vessel_depth_mm";
  if (!std::isfinite(vessel_lateral_mm)) return "vessel_lateral_mm";
  return "";
}

Phantom::Tile Phantom::make_tile(int n, unsigned seed) {
  Tile t;
  t.n = n;
  const std::size_t total = static_cast<std::size_t>(n) * static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
  std::vector<std::complex<float>> field(total), tmp(total);
  {
    cv::RNG rng(0xABCDEFull ^ seed);
    cv::Mat view(1, static_cast<int>(total * 2), CV_32F, reinterpret_cast<float*>(field.data()));
    rng.fill(view, cv::RNG::NORMAL, 0.0, 1.0);
  }
  // Separable circular Gaussian filter along x, then y, then z.
  const std::size_t strides[3] = {1, static_cast<std::size_t>(n), static_cast<std::size_t>(n) * static_cast<std::size_t>(n)};
  for (int axis = 0; axis < 3; ++axis) {
    const double sigma = kSigmaVox[axis];
    const int radius = static_cast<int>(std::ceil(3 * sigma));
    std::vector<float> k(static_cast<std::size_t>(2 * radius + 1));
    double sum = 0;
    for (int i = -radius; i <= radius; ++i) sum += k[static_cast<std::size_t>(i + radius)] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)));
    for (float& v : k) v = static_cast<float>(v / sum);
    const std::size_t stride = strides[axis];
    cv::parallel_for_(cv::Range(0, n * n), [&](const cv::Range& lines) {
      // One periodic line at a time, padded by its own wrap-around, so the filter's
      // inner loop is a plain dot product.
      std::vector<std::complex<float>> line_in(static_cast<std::size_t>(n + 2 * radius));
      for (int line = lines.start; line < lines.end; ++line) {
        // Line `line` enumerates the two other coordinates.
        const int a = line % n, b = line / n;
        std::size_t base = 0;
        if (axis == 0) base = static_cast<std::size_t>(a) * strides[1] + static_cast<std::size_t>(b) * strides[2];
        if (axis == 1) base = static_cast<std::size_t>(a) * strides[0] + static_cast<std::size_t>(b) * strides[2];
        if (axis == 2) base = static_cast<std::size_t>(a) * strides[0] + static_cast<std::size_t>(b) * strides[1];
        for (int i = -radius; i < n + radius; ++i) {
          line_in[static_cast<std::size_t>(i + radius)] = field[base + static_cast<std::size_t>((i + n) % n) * stride];
        }
        for (int i = 0; i < n; ++i) {
          const std::complex<float>* in = &line_in[static_cast<std::size_t>(i)];
          float re = 0.0f, im = 0.0f;
          for (int j = 0; j <= 2 * radius; ++j) {
            re += k[static_cast<std::size_t>(j)] * in[j].real();
            im += k[static_cast<std::size_t>(j)] * in[j].imag();
          }
          // The last pass (along z) writes each line where the stored layout wants it.
          const std::size_t to = axis == 2 ? (static_cast<std::size_t>(a) * static_cast<std::size_t>(n) +
                                              static_cast<std::size_t>(b)) * static_cast<std::size_t>(n) +
                                                 static_cast<std::size_t>(i)
                                           : base + static_cast<std::size_t>(i) * stride;
          tmp[to] = {re, im};
        }
      }
    });
    field.swap(tmp);
  }
  // Now stored with z (axial, down an image column) fastest: a renderer walking down
  // scan lines then reads memory sequentially instead of one 128 KB plane apart per pixel.
  double power = 0;
  for (const auto& v : field) power += std::norm(v);
  const float scale = static_cast<float>(1.0 / std::sqrt(power / static_cast<double>(total)));
  for (auto& v : field) v *= scale;
  t.data = std::move(field);
  return t;
}

std::complex<float> Phantom::Tile::sample(double fx, double fy, double fz) const {
  // Wrapping by floor in floating point: integer modulo per axis cost more than the
  // rest of the interpolation.
  const double period = n, inv = 1.0 / n;
  // (cvFloor: std::floor is a library call without SSE4.1, six of them per sample.)
  auto wrap = [&](double v, std::size_t& i0, std::size_t& i1) {
    const double w = v - period * cvFloor(v * inv);
    std::size_t i = static_cast<std::size_t>(w);
    if (i >= static_cast<std::size_t>(n)) i = 0;  // w == period after rounding
    i0 = i;
    i1 = i + 1 == static_cast<std::size_t>(n) ? 0 : i + 1;
    return static_cast<float>(w - static_cast<double>(static_cast<std::size_t>(w)));
  };
  std::size_t x0, x1, y0, y1, z0, z1;
  const float ax = wrap(fx, x0, x1), ay = wrap(fy, y0, y1), az = wrap(fz, z0, z1);
  const std::size_t nn = static_cast<std::size_t>(n);
  auto at = [&](std::size_t x, std::size_t y, std::size_t z) { return data[(x * nn + y) * nn + z]; };
  const std::complex<float> c00 = at(x0, y0, z0) * (1 - ax) + at(x1, y0, z0) * ax;
  const std::complex<float> c10 = at(x0, y1, z0) * (1 - ax) + at(x1, y1, z0) * ax;
  const std::complex<float> c01 = at(x0, y0, z1) * (1 - ax) + at(x1, y0, z1) * ax;
  const std::complex<float> c11 = at(x0, y1, z1) * (1 - ax) + at(x1, y1, z1) * ax;
  return (c00 * (1 - ay) + c10 * ay) * (1 - az) + (c01 * (1 - ay) + c11 * ay) * az;
}

Phantom::Phantom(const Surface& surface, const PhantomOptions& options, Eigen::Vector2d inclusion_uv, unsigned seed)
    : surface_(surface) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "build the phantom", bad, "the value is out of range");
  }
  std::mt19937 rng(seed * 7919u + 3u);
  std::uniform_real_distribution<double> uni(0.0, 2.0 * kPi);
  for (double& p : phase_) p = uni(rng);
  const double u = inclusion_uv.x(), v = inclusion_uv.y();
  const Eigen::Vector3d n = surface.normal(u, v);
  inclusion_.center = surface.point(u, v) + n * options.inclusion_depth_mm;
  inclusion_.axis = surface.tangent_u(u, v);
  inclusion_.radius_mm = options.inclusion_diameter_mm / 2;
  inclusion_.length_mm = options.inclusion_length_mm;
  const Eigen::Vector3d side = n.cross(inclusion_.axis);
  vessel_.point = surface.point(u, v) + n * options.vessel_depth_mm + side * options.vessel_lateral_mm;
  vessel_.axis = (inclusion_.axis + 0.04 * side + 0.02 * n).normalized();
  vessel_.radius_mm = options.vessel_radius_mm;
  a_ = make_tile(128, seed);
  b_ = make_tile(112, seed + 1);
}

std::size_t Phantom::bytes() const { return (a_.data.size() + b_.data.size()) * sizeof(std::complex<float>); }

double Phantom::wave(double x, double y, int which) const {
  const double* ph = &phase_[2 * which];
  return 0.6 * std::sin(x / 9.0 + ph[0]) + 0.4 * std::sin(y / 6.0 + 0.4 * x / 13.0 + ph[1]);
}

std::complex<float> Phantom::speckle(const Eigen::Vector3d& p) const {
  const double fx = p.x() / kVoxel[0], fy = p.y() / kVoxel[1], fz = p.z() / kVoxel[2];
  return (a_.sample(fx, fy, fz) + b_.sample(fx + 37.3, fy + 11.7, fz + 5.1)) * 0.70710678f;
}

Phantom::Layers Phantom::layers(double x, double y) const {
  Layers l;
  l.dermis = 1.3 + 0.25 * wave(x, y, 0);
  l.fat_bottom = l.dermis + 5.5 + 1.6 * wave(x, y, 1);
  l.septum1 = l.dermis + 0.35 * (l.fat_bottom - l.dermis) + 0.8 * wave(y, x, 2);
  l.septum2 = l.dermis + 0.7 * (l.fat_bottom - l.dermis) + 0.6 * wave(x + 20, y, 3);
  l.muscle_phase = 0.5 * std::sin(x / 7.0 + phase_[6]) + 0.3 * std::sin(y / 5.0);
  return l;
}

void Phantom::tissue(const Eigen::Vector3d& p, double depth, const Layers& l, float& echo, float& atten) const {
  if (depth < 0) {  // coupling gel
    echo = 0.02f;
    atten = 0.002f;
    return;
  }
  atten = 0.375f;  // 0.5 dB/cm/MHz at 7.5 MHz
  if (inclusion_.inside(p)) {
    echo = 0.2f;
    atten = 0.25f;
    return;
  }
  const double dv = vessel_.distance(p);
  if (dv < vessel_.radius_mm) {
    // Fluid attenuates far less than tissue: the posterior enhancement under the vessel.
    echo = 0.01f;
    atten = 0.02f;
    return;
  }
  if (dv < vessel_.radius_mm + 0.35) {
    echo = 2.2f;  // vessel wall
  } else if (depth < 0.15) {
    echo = 3.0f;  // skin entry echo
  } else if (depth < l.dermis) {
    echo = 1.5f;
  } else if (depth < l.fat_bottom) {
    // Fat lobules are hypoechoic; connective septa run roughly parallel to the skin.
    const double a = (depth - l.septum1) / 0.12, b = (depth - l.septum2) / 0.12;
    double septa = 0.0;
    if (a * a < 30.0) septa += std::exp(-a * a);
    if (b * b < 30.0) septa += std::exp(-b * b);
    echo = static_cast<float>(0.45 + 1.6 * septa);
  } else if (depth < l.fat_bottom + 0.45) {
    echo = 2.6f;  // fascia
  } else {
    // Muscle: fascicles as bright striations nearly parallel to the skin.
    const double s = (depth - l.fat_bottom + l.muscle_phase) / 1.1;
    const double c = 0.5 + 0.5 * std::cos(2.0 * kPi * s);
    const double c2 = c * c;
    echo = static_cast<float>(0.85 + 0.9 * c2 * c2 * c2);
  }
}

float Phantom::echogenicity(const Eigen::Vector3d& p, double depth) const {
  float echo = 0.0f, atten = 0.0f;
  tissue(p, depth, layers(p.x(), p.y()), echo, atten);
  return echo;
}

float Phantom::attenuation_db_per_mm(const Eigen::Vector3d& p, double depth) const {
  float echo = 0.0f, atten = 0.0f;
  tissue(p, depth, layers(p.x(), p.y()), echo, atten);
  return atten;
}

}  // namespace skinmap::sim
