#include "engine/surface/segmentation.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "engine/core/error.h"

namespace skinmap {
namespace {

// One separable Gaussian pass along `axis`, edges replicated.
void blur_axis(std::vector<float>& data, const std::array<int, 3>& dims, int axis, const std::vector<float>& kernel) {
  const int r = static_cast<int>(kernel.size() / 2);
  const int n = dims[static_cast<std::size_t>(axis)];
  const std::int64_t stride = axis == 0 ? 1 : axis == 1 ? dims[0] : std::int64_t{dims[0]} * dims[1];
  const int outer_a = axis == 0 ? 1 : 0, outer_b = axis == 2 ? 1 : 2;
  std::vector<float> line(static_cast<std::size_t>(n));
  for (int b = 0; b < dims[static_cast<std::size_t>(outer_b)]; ++b)
    for (int a = 0; a < dims[static_cast<std::size_t>(outer_a)]; ++a) {
      int ijk[3] = {0, 0, 0};
      ijk[outer_a] = a;
      ijk[outer_b] = b;
      const std::int64_t base = (std::int64_t{ijk[2]} * dims[1] + ijk[1]) * dims[0] + ijk[0];
      for (int i = 0; i < n; ++i) line[static_cast<std::size_t>(i)] = data[static_cast<std::size_t>(base + i * stride)];
      for (int i = 0; i < n; ++i) {
        float sum = 0.0f;
        for (int t = -r; t <= r; ++t)
          sum += kernel[static_cast<std::size_t>(t + r)] * line[static_cast<std::size_t>(std::clamp(i + t, 0, n - 1))];
        data[static_cast<std::size_t>(base + i * stride)] = sum;
      }
    }
}

}  // namespace

double Segmentation::voxel_volume_ml() const {
  return static_cast<double>(inside_voxels) * grid.spacing.prod() * 1e-3;
}

Segmentation segment(const Volume8& volume, const SegmentationOptions& options) {
  const std::int64_t n = std::int64_t{volume.dims[0]} * volume.dims[1] * volume.dims[2];
  if (n <= 0 || static_cast<std::size_t>(n) != volume.voxels.size())
    throw Error(ErrorKind::kInvalidArgument, "segment a volume", "volume", "it has no voxels or a size mismatch");
  if (!(options.smoothing_sigma_mm >= 0.0))
    throw Error(ErrorKind::kInvalidArgument, "segment a volume", "smoothing", "sigma must be >= 0 mm");
  Segmentation s;
  s.grid = grid_of(volume);
  s.iso = static_cast<float>(options.threshold);
  s.field.assign(volume.voxels.begin(), volume.voxels.end());
  if (options.smoothing_sigma_mm > 0.0) {
    for (int axis = 0; axis < 3; ++axis) {
      const double sigma = options.smoothing_sigma_mm / s.grid.spacing[axis];
      const int r = std::max(1, static_cast<int>(std::ceil(3.0 * sigma)));
      std::vector<float> kernel(static_cast<std::size_t>(2 * r + 1));
      double total = 0.0;
      for (int t = -r; t <= r; ++t) total += std::exp(-0.5 * t * t / (sigma * sigma));
      for (int t = -r; t <= r; ++t)
        kernel[static_cast<std::size_t>(t + r)] = static_cast<float>(std::exp(-0.5 * t * t / (sigma * sigma)) / total);
      blur_axis(s.field, volume.dims, axis, kernel);
    }
  }
  s.mask.assign(static_cast<std::size_t>(n), 0);
  if (!options.seed_mm) {
    for (std::size_t v = 0; v < s.field.size(); ++v) s.mask[v] = s.field[v] >= s.iso;
  } else {
    const Eigen::Vector4d p = s.grid.voxel_from_world() * options.seed_mm->homogeneous();
    int seed[3];
    for (int a = 0; a < 3; ++a) {
      seed[a] = static_cast<int>(std::lround(p[a]));
      if (seed[a] < 0 || seed[a] >= volume.dims[static_cast<std::size_t>(a)])
        throw Error(ErrorKind::kInvalidArgument, "segment a volume", "seed",
                    "the seed point lies outside the volume's grid");
    }
    const std::int64_t start = s.grid.index(seed[0], seed[1], seed[2]);
    if (s.field[static_cast<std::size_t>(start)] < s.iso)
      throw Error(ErrorKind::kInvalidArgument, "segment a volume", "seed",
                  "its (smoothed) grey value " + std::to_string(s.field[static_cast<std::size_t>(start)]) +
                      " is below the threshold " + std::to_string(options.threshold));
    // Flood fill over 6-neighbours with an explicit stack: a recursive fill would
    // overflow the call stack on a region of millions of voxels.
    std::vector<std::int64_t> stack{start};
    s.mask[static_cast<std::size_t>(start)] = 1;
    const int nx = volume.dims[0], ny = volume.dims[1], nz = volume.dims[2];
    const std::int64_t nxy = std::int64_t{nx} * ny;
    while (!stack.empty()) {
      const std::int64_t v = stack.back();
      stack.pop_back();
      const int k = static_cast<int>(v / nxy), j = static_cast<int>((v % nxy) / nx), i = static_cast<int>(v % nx);
      const std::int64_t next[6] = {i > 0 ? v - 1 : -1,        i + 1 < nx ? v + 1 : -1,
                                    j > 0 ? v - nx : -1,       j + 1 < ny ? v + nx : -1,
                                    k > 0 ? v - nxy : -1,      k + 1 < nz ? v + nxy : -1};
      for (std::int64_t w : next) {
        if (w < 0 || s.mask[static_cast<std::size_t>(w)] || s.field[static_cast<std::size_t>(w)] < s.iso) continue;
        s.mask[static_cast<std::size_t>(w)] = 1;
        stack.push_back(w);
      }
    }
    const float below = std::nextafter(s.iso, -1e30f);
    for (std::size_t v = 0; v < s.field.size(); ++v)
      if (!s.mask[v]) s.field[v] = std::min(s.field[v], below);
  }
  for (std::uint8_t m : s.mask) s.inside_voxels += m;
  return s;
}

}  // namespace skinmap
