#include "engine/volume/hole_filling.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <thread>

#include "engine/core/error.h"

namespace skinmap {
namespace {

// IGSIO's 13 stick directions (one of each opposite pair).
constexpr int kSticks[13][3] = {{1, 0, 0},  {0, 1, 0},  {0, 0, 1},  {1, 1, 0},  {1, 0, 1},
                                {0, 1, 1},  {1, -1, 0}, {1, 0, -1}, {0, 1, -1}, {1, 1, 1},
                                {-1, 1, 1}, {1, -1, 1}, {-1, -1, 1}};

template <class Body>
void for_z_slabs(int nz, int threads, const Body& body) {
  threads = std::max(1, std::min(threads, nz));
  if (threads == 1) {
    body(0, nz);
    return;
  }
  std::vector<std::thread> workers;
  for (int t = 1; t < threads; ++t)
    workers.emplace_back([&, t] { body(nz * t / threads, nz * (t + 1) / threads); });
  body(0, nz / threads);
  for (std::thread& w : workers) w.join();
}

// 1 where some hit voxel lies within `radius` (Chebyshev) of the voxel: separable
// running counts along x, y and z.
std::vector<std::uint8_t> near_hit(const VolumeGrid& g, const std::vector<std::uint8_t>& hit, int radius,
                                   int threads) {
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  const std::int64_t nxy = static_cast<std::int64_t>(nx) * ny;
  std::vector<std::uint8_t> a(hit.size()), b(hit.size());
  auto pass = [&](const std::vector<std::uint8_t>& in, std::vector<std::uint8_t>& out, int axis) {
    const int n = g.dims[axis];
    const std::int64_t stride = axis == 0 ? 1 : axis == 1 ? nx : nxy;
    // Lines along `axis`, split across threads by z (or y for the z pass).
    const int outer = axis == 2 ? ny : nz;
    for_z_slabs(outer, threads, [&](int o0, int o1) {
      std::vector<int> line(static_cast<std::size_t>(n));
      for (int o = o0; o < o1; ++o) {
        const int inner_count = axis == 0 ? ny : nx;
        for (int q = 0; q < inner_count; ++q) {
          std::int64_t base;
          if (axis == 0) base = o * nxy + static_cast<std::int64_t>(q) * nx;
          else if (axis == 1) base = o * nxy + q;
          else base = static_cast<std::int64_t>(o) * nx + q;
          int count = 0;
          for (int i = 0; i < std::min(radius, n); ++i) count += in[static_cast<std::size_t>(base + i * stride)] != 0;
          for (int i = 0; i < n; ++i) {
            if (i + radius < n) count += in[static_cast<std::size_t>(base + (i + radius) * stride)] != 0;
            if (i - radius - 1 >= 0) count -= in[static_cast<std::size_t>(base + (i - radius - 1) * stride)] != 0;
            out[static_cast<std::size_t>(base + i * stride)] = count > 0;
          }
        }
      }
    });
  };
  pass(hit, a, 0);
  pass(a, b, 1);
  pass(b, a, 2);
  return a;
}

void fill_sticks(const VolumeGrid& g, const std::vector<std::uint8_t>& in, std::vector<std::uint8_t>& out,
                 const std::vector<std::uint8_t>& hit, const HoleFillOptions& o, int threads,
                 std::int64_t& filled) {
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  const std::int64_t nxy = static_cast<std::int64_t>(nx) * ny;
  const int limit = o.stick_length;
  // Both ends lie at most limit - 2 steps away (they and the hole span <= limit voxels).
  const std::vector<std::uint8_t> candidates = near_hit(g, hit, std::max(1, limit - 2), threads);
  std::vector<std::int64_t> counts(static_cast<std::size_t>(std::max(1, threads)), 0);
  std::int64_t stride[13];
  double length[13];
  for (int s = 0; s < 13; ++s) {
    stride[s] = kSticks[s][0] + static_cast<std::int64_t>(kSticks[s][1]) * nx + kSticks[s][2] * nxy;
    length[s] = std::sqrt(static_cast<double>(kSticks[s][0] * kSticks[s][0] + kSticks[s][1] * kSticks[s][1] +
                                              kSticks[s][2] * kSticks[s][2]));
  }
  int slab_index = 0;
  std::vector<std::pair<int, int>> slabs;
  const int t_count = std::max(1, std::min(threads, nz));
  for (int t = 0; t < t_count; ++t) slabs.emplace_back(nz * t / t_count, nz * (t + 1) / t_count);
  (void)slab_index;
  auto work = [&](int z0, int z1, std::int64_t& count) {
    for (int z = z0; z < z1; ++z) {
      for (int y = 0; y < ny; ++y) {
        for (int x = 0; x < nx; ++x) {
          const std::int64_t v = z * nxy + static_cast<std::int64_t>(y) * nx + x;
          if (hit[static_cast<std::size_t>(v)] || !candidates[static_cast<std::size_t>(v)]) continue;
          double weights[13];
          int values[13];
          for (int s = 0; s < 13; ++s) {
            weights[s] = 0.0;
            const int dx = kSticks[s][0], dy = kSticks[s][1], dz = kSticks[s][2];
            int fwd = 0, fwd_val = 0;
            for (int j = 1; j + 1 <= limit; ++j) {
              const int xx = x + j * dx, yy = y + j * dy, zz = z + j * dz;
              if (xx < 0 || xx >= nx || yy < 0 || yy >= ny || zz < 0 || zz >= nz) break;
              const std::int64_t w = v + j * stride[s];
              if (hit[static_cast<std::size_t>(w)]) {
                fwd = j;
                fwd_val = in[static_cast<std::size_t>(w)];
                break;
              }
            }
            if (fwd == 0) continue;
            int rvs = 0, rvs_val = 0;
            for (int j = 1; j + fwd + 1 <= limit; ++j) {
              const int xx = x - j * dx, yy = y - j * dy, zz = z - j * dz;
              if (xx < 0 || xx >= nx || yy < 0 || yy >= ny || zz < 0 || zz >= nz) break;
              const std::int64_t w = v - j * stride[s];
              if (hit[static_cast<std::size_t>(w)]) {
                rvs = j;
                rvs_val = in[static_cast<std::size_t>(w)];
                break;
              }
            }
            if (rvs == 0) continue;
            // IGSIO's weighting, kept as is so PLUS configs give PLUS's volumes.
            const double total = fwd + rvs + 1;
            const double weight_fwd = (rvs + 1) / total;
            const double weight_rvs = 1.0 - weight_fwd;
            weights[s] = 1.0 / (total * length[s]);
            values[s] = static_cast<std::uint8_t>(weight_rvs * rvs_val + weight_fwd * fwd_val);
          }
          int used = 0;
          double sum = 0.0, sum_w = 0.0;
          while (used < o.sticks_to_use) {
            double best = 0.0;
            for (double w : weights) best = std::max(best, w);
            if (best == 0.0) break;
            for (int s = 0; s < 13; ++s) {
              if (weights[s] == best) {
                sum += values[s] * weights[s];
                sum_w += weights[s];
                ++used;
                weights[s] = 0.0;
              }
            }
          }
          if (sum_w != 0.0) {
            out[static_cast<std::size_t>(v)] = static_cast<std::uint8_t>(sum / sum_w);
            ++count;
          }
        }
      }
    }
  };
  if (slabs.size() == 1) {
    work(0, nz, counts[0]);
  } else {
    std::vector<std::thread> workers;
    for (std::size_t t = 1; t < slabs.size(); ++t)
      workers.emplace_back([&, t] { work(slabs[t].first, slabs[t].second, counts[t]); });
    work(slabs[0].first, slabs[0].second, counts[0]);
    for (std::thread& w : workers) w.join();
  }
  for (std::int64_t c : counts) filled += c;
}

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
  const std::vector<std::uint8_t> input = voxels;
  if (options.method == HoleFillMethod::kStick) {
    fill_sticks(grid, input, voxels, hit, options, threads, result.filled);
  } else {
    fill_box(grid, input, voxels, hit, options, threads, result.filled);
  }
  progress.advance();
  progress.end();
  return result;
}

}  // namespace skinmap
