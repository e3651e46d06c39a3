#include "engine/volume/hole_filling.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <thread>

#include "engine/core/error.h"
#include "engine/volume/stick_fill.h"

namespace skinmap {
namespace {

void fill_box(const VolumeGrid& g, const std::vector<std::uint8_t>& in, std::vector<std::uint8_t>& out,
              const std::vector<std::uint8_t>& hit, const HoleFillOptions& o, int threads, std::int64_t& filled) {
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  const std::size_t slice = static_cast<std::size_t>(nx) * ny;
  const int r = o.kernel_size / 2;
  const double box = static_cast<double>(o.kernel_size) * o.kernel_size * o.kernel_size;
  std::vector<std::int64_t> counts(static_cast<std::size_t>(std::max(1, threads)), 0);
  const int t_count = std::max(1, std::min(threads, nz));
  // 2-D box sums of one slice: (sum of hit values, number of hits).
  auto slice_sums = [&](int z, std::vector<std::int32_t>& sv, std::vector<std::int32_t>& sc,
                        std::vector<std::int32_t>& tv, std::vector<std::int32_t>& tc) {
    const std::size_t base = static_cast<std::size_t>(z) * slice;
    for (int y = 0; y < ny; ++y) {
      std::int32_t acc_v = 0, acc_c = 0;
      const std::size_t row = base + static_cast<std::size_t>(y) * nx;
      for (int x = 0; x < std::min(r, nx); ++x) {
        acc_v += hit[row + x] ? in[row + x] : 0;
        acc_c += hit[row + x] != 0;
      }
      for (int x = 0; x < nx; ++x) {
        if (x + r < nx) {
          acc_v += hit[row + x + r] ? in[row + x + r] : 0;
          acc_c += hit[row + x + r] != 0;
        }
        if (x - r - 1 >= 0) {
          acc_v -= hit[row + x - r - 1] ? in[row + x - r - 1] : 0;
          acc_c -= hit[row + x - r - 1] != 0;
        }
        tv[static_cast<std::size_t>(y) * nx + x] = acc_v;
        tc[static_cast<std::size_t>(y) * nx + x] = acc_c;
      }
    }
    std::fill(sv.begin(), sv.end(), 0);
    std::fill(sc.begin(), sc.end(), 0);
    for (int y = 0; y < ny; ++y)
      for (int yy = std::max(0, y - r); yy <= std::min(ny - 1, y + r); ++yy)
        for (int x = 0; x < nx; ++x) {
          sv[static_cast<std::size_t>(y) * nx + x] += tv[static_cast<std::size_t>(yy) * nx + x];
          sc[static_cast<std::size_t>(y) * nx + x] += tc[static_cast<std::size_t>(yy) * nx + x];
        }
  };
  auto work = [&](int z0, int z1, std::int64_t& count) {
    const int window = 2 * r + 1;
    std::vector<std::vector<std::int32_t>> ring_v(static_cast<std::size_t>(window), std::vector<std::int32_t>(slice));
    std::vector<std::vector<std::int32_t>> ring_c(static_cast<std::size_t>(window), std::vector<std::int32_t>(slice));
    std::vector<std::int32_t> tv(slice), tc(slice), zv(slice, 0), zc(slice, 0);
    // ring slot of slice z: z mod window; zv/zc hold the sums over [z - r, z + r].
    for (int z = z0 - r; z <= z0 + r; ++z) {
      if (z < 0 || z >= nz) continue;
      auto& sv = ring_v[static_cast<std::size_t>(z % window)];
      auto& sc = ring_c[static_cast<std::size_t>(z % window)];
      slice_sums(z, sv, sc, tv, tc);
      for (std::size_t i = 0; i < slice; ++i) {
        zv[i] += sv[i];
        zc[i] += sc[i];
      }
    }
    for (int z = z0; z < z1; ++z) {
      if (z > z0) {
        const int drop = z - r - 1, add = z + r;
        if (drop >= 0) {
          const auto& sv = ring_v[static_cast<std::size_t>(drop % window)];
          const auto& sc = ring_c[static_cast<std::size_t>(drop % window)];
          for (std::size_t i = 0; i < slice; ++i) {
            zv[i] -= sv[i];
            zc[i] -= sc[i];
          }
        }
        if (add < nz) {
          auto& sv = ring_v[static_cast<std::size_t>(add % window)];
          auto& sc = ring_c[static_cast<std::size_t>(add % window)];
          slice_sums(add, sv, sc, tv, tc);
          for (std::size_t i = 0; i < slice; ++i) {
            zv[i] += sv[i];
            zc[i] += sc[i];
          }
        }
      }
      const std::size_t base = static_cast<std::size_t>(z) * slice;
      for (std::size_t i = 0; i < slice; ++i) {
        if (hit[base + i] || zc[i] == 0) continue;
        if (zc[i] / box <= o.min_support) continue;
        out[base + i] = static_cast<std::uint8_t>((zv[i] + zc[i] / 2) / zc[i]);
        ++count;
      }
    }
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < t_count; ++t)
    workers.emplace_back([&, t] { work(nz * t / t_count, nz * (t + 1) / t_count, counts[static_cast<std::size_t>(t)]); });
  work(0, nz / t_count, counts[0]);
  for (std::thread& w : workers) w.join();
  for (std::int64_t c : counts) filled += c;
}

}  // namespace

std::vector<std::uint8_t> hit_mask(const std::vector<float>& weight) {
  std::vector<std::uint8_t> m(weight.size());
  for (std::size_t i = 0; i < weight.size(); ++i) m[i] = weight[i] > 0.0f;
  return m;
}

HoleFillResult fill_holes(const VolumeGrid& grid, std::vector<std::uint8_t>& voxels,
                          const std::vector<std::uint8_t>& hit, const HoleFillOptions& options, int threads,
                          Progress& progress) {
  const auto n = static_cast<std::size_t>(grid.voxel_count());
  if (voxels.size() != n || hit.size() != n)
    throw Error(ErrorKind::kInvalidArgument, "fill holes", "voxels",
                "volume and hit mask must both have " + std::to_string(n) + " voxels");
  HoleFillResult result;
  for (std::uint8_t h : hit) result.holes += h == 0;
  if (options.method == HoleFillMethod::kNone || result.holes == 0) return result;
  progress.begin("fill holes", 1);
  progress.check_cancelled();
  if (options.method == HoleFillMethod::kStick) {
    // Reads only hit voxels, which filling never writes: no copy of the volume.
    result.filled = fill_sticks(grid, voxels, hit, options, threads);
  } else {
    const std::vector<std::uint8_t> input = voxels;
    fill_box(grid, input, voxels, hit, options, threads, result.filled);
  }
  progress.advance();
  progress.end();
  return result;
}

}  // namespace skinmap
