#include "engine/volume/stick_fill.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <memory>
#include <thread>

#include "engine/volume/huge_pages.h"

namespace skinmap {
namespace {

// IGSIO's 13 stick directions (one of each opposite pair).
constexpr int kSticks[13][3] = {{1, 0, 0},  {0, 1, 0},  {0, 0, 1}, {1, 1, 0},  {1, 0, 1},  {0, 1, 1},  {1, -1, 0},
                                {1, 0, -1}, {0, 1, -1}, {1, 1, 1}, {-1, 1, 1}, {1, -1, 1}, {-1, -1, 1}};

// Extra memory per thread for the distance maps of one block.
constexpr std::size_t kBlockBudgetBytes = std::size_t{48} << 20;

struct Shape {
  int nx = 0, ny = 0, nz = 0;
  std::int64_t slice = 0;
};

// Distance to the nearest hit from each voxel of a row, one step (dx) along the row
// from the source row: 1 if the neighbour is hit, else its distance + 1, 0 when none
// within `cap` or the neighbour lies outside.
void step_row(const std::uint8_t* hit_src, const std::uint8_t* dist_src, std::uint8_t* out, int nx, int dx,
              std::uint8_t cap) {
  const int lo = dx < 0 ? 1 : 0;
  const int hi = dx > 0 ? nx - 1 : nx;
  if (lo > 0) out[0] = 0;
  if (hi < nx) out[nx - 1] = 0;
  const std::uint8_t* h = hit_src + dx;
  const std::uint8_t* d = dist_src + dx;
  for (int x = lo; x < hi; ++x) {
    const std::uint8_t p = d[x];
    out[x] = h[x] != 0 ? 1 : (p != 0 && p < cap ? static_cast<std::uint8_t>(p + 1) : 0);
  }
}

// The same along the row itself (direction (dx, 0, 0)): a sequential scan.
void scan_row(const std::uint8_t* h, std::uint8_t* out, int nx, int dx, std::uint8_t cap) {
  const auto next = [cap](std::uint8_t hit, std::uint8_t p) -> std::uint8_t {
    return hit != 0 ? 1 : (p != 0 && p < cap ? static_cast<std::uint8_t>(p + 1) : 0);
  };
  if (dx > 0) {
    out[nx - 1] = 0;
    for (int x = nx - 2; x >= 0; --x) out[x] = next(h[x + 1], out[x + 1]);
  } else {
    out[0] = 0;
    for (int x = 1; x < nx; ++x) out[x] = next(h[x - 1], out[x - 1]);
  }
}

// Distances along e = (ex, ey, ez) for the block's slices [z0, z1) into `out`
// ((z - z0) * slice + y * nx + x). Slices off the block use the two `roll` buffers.
void distances(const Shape& s, const std::uint8_t* hit, const int e[3], int z0, int z1, std::uint8_t cap,
               std::uint8_t* out, std::uint8_t* roll0, std::uint8_t* roll1, const std::uint8_t* zeros) {
  const int nx = s.nx, ny = s.ny, nz = s.nz;
  const std::int64_t S = s.slice;
  // Slice `dst` from the hit mask and distances of the source slice (z + ez): row y
  // from row y + ey.
  const auto from_slice = [&](const std::uint8_t* hit_src, const std::uint8_t* dist_src, std::uint8_t* dst) {
    for (int y = 0; y < ny; ++y) {
      const int yy = y + e[1];
      std::uint8_t* row = dst + static_cast<std::int64_t>(y) * nx;
      if (yy < 0 || yy >= ny) {
        std::memset(row, 0, static_cast<std::size_t>(nx));
      } else {
        step_row(hit_src + static_cast<std::int64_t>(yy) * nx, dist_src + static_cast<std::int64_t>(yy) * nx, row, nx,
                 e[0], cap);
      }
    }
  };
  if (e[2] != 0) {
    // Walk slices against ez, starting `cap` slices beyond the block: a distance is
    // at most cap, so what lies further cannot change the block's values.
    const int start = e[2] > 0 ? std::min(nz - 1, z1 - 1 + cap) : std::max(0, z0 - cap);
    const int stop = e[2] > 0 ? z0 - 1 : z1;
    const int dz = e[2] > 0 ? -1 : 1;
    const std::uint8_t* prev = zeros;
    bool use_roll0 = true;
    for (int z = start; z != stop; z += dz) {
      std::uint8_t* dst;
      if (z >= z0 && z < z1) {
        dst = out + (z - z0) * S;
      } else {
        dst = use_roll0 ? roll0 : roll1;
        use_roll0 = !use_roll0;
      }
      const int src = z + e[2];
      if (src < 0 || src >= nz) {
        std::memset(dst, 0, static_cast<std::size_t>(S));
      } else {
        from_slice(hit + src * S, prev, dst);
      }
      prev = dst;
    }
    return;
  }
  for (int z = z0; z < z1; ++z) {
    const std::uint8_t* h = hit + z * S;
    std::uint8_t* d = out + (z - z0) * S;
    if (e[1] == 0) {
      for (int y = 0; y < ny; ++y)
        scan_row(h + static_cast<std::int64_t>(y) * nx, d + static_cast<std::int64_t>(y) * nx, nx, e[0], cap);
      continue;
    }
    // Rows against ey, each from its already computed neighbour row.
    const int first = e[1] > 0 ? ny - 1 : 0;
    const int stop = e[1] > 0 ? -1 : ny;
    const int dy = e[1] > 0 ? -1 : 1;
    for (int y = first; y != stop; y += dy) {
      std::uint8_t* row = d + static_cast<std::int64_t>(y) * nx;
      const int yy = y + e[1];
      if (yy < 0 || yy >= ny) {
        std::memset(row, 0, static_cast<std::size_t>(nx));
      } else {
        step_row(h + static_cast<std::int64_t>(yy) * nx, d + static_cast<std::int64_t>(yy) * nx, row, nx, e[0], cap);
      }
    }
  }
}

// 0: axis, 1: face diagonal, 2: body diagonal (stick length 1, sqrt 2, sqrt 3).
constexpr int length_class[13] = {0, 0, 0, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2};

struct Workspace {
  // 26 distance maps of one block (forward, backward per stick); not zeroed, since
  // distances() writes every byte.
  std::unique_ptr<std::uint8_t[]> maps;
  std::size_t maps_size = 0;
  std::vector<std::uint8_t> shortest;  // per length class, the shortest valid stick
  std::vector<std::uint8_t> roll0, roll1;
};

// IGSIO's choice for one hole from its 13 sticks' end distances (0 = no end).
bool stick_value(const std::uint8_t* voxels, std::int64_t v, const std::uint8_t fwd[13], const std::uint8_t rvs[13],
                 const std::int64_t stride[13], const double* weight_of_total, int limit, int sticks_to_use,
                 std::uint8_t& value) {
  double weights[13];
  bool any = false;
  for (int s = 0; s < 13; ++s) {
    const int total = fwd[s] + rvs[s] + 1;
    const bool ok = fwd[s] != 0 && rvs[s] != 0 && total <= limit;
    weights[s] = ok ? weight_of_total[s * 256 + total] : 0.0;
    any |= ok;
  }
  if (!any) return false;
  int used = 0;
  double sum = 0.0, sum_w = 0.0;
  while (used < sticks_to_use) {
    double best = 0.0;
    for (double w : weights) best = std::max(best, w);
    if (best == 0.0) break;
    for (int s = 0; s < 13; ++s) {
      if (weights[s] != best) continue;
      // IGSIO's interpolation between the two ends, kept as is so PLUS configs give
      // PLUS's volumes.
      const double total = fwd[s] + rvs[s] + 1;
      const double weight_fwd = (rvs[s] + 1) / total;
      const double weight_rvs = 1.0 - weight_fwd;
      const int fwd_val = voxels[v + fwd[s] * stride[s]];
      const int rvs_val = voxels[v - rvs[s] * stride[s]];
      const auto stick = static_cast<std::uint8_t>(weight_rvs * rvs_val + weight_fwd * fwd_val);
      sum += stick * weights[s];
      sum_w += weights[s];
      ++used;
      weights[s] = 0.0;
    }
  }
  if (sum_w == 0.0) return false;
  value = static_cast<std::uint8_t>(sum / sum_w);
  return true;
}

// stick_value for sticks_to_use == 1, given the shortest valid stick per length class
// (255: none): only the tied best sticks are looked at. Weights of different classes
// never tie (their lengths are irrational multiples), so the best are exactly the
// sticks of the best class with the shortest total, averaged in IGSIO's order.
// `maps` points at this voxel in the first of the 26 maps, `map` apart.
bool best_sticks_value(const std::uint8_t* voxels, std::int64_t v, const std::uint8_t* maps, std::size_t map,
                       const std::int64_t stride[13], const double* weight_of_total, int shortest0, int shortest1,
                       int shortest2, std::uint8_t& value) {
  const int shortest[3] = {shortest0, shortest1, shortest2};
  constexpr int kFirst[3] = {0, 3, 9};  // first stick of each class
  int best_class = -1;
  double best = 0.0;
  for (int c = 0; c < 3; ++c) {
    if (shortest[c] == 255) continue;
    const double weight = weight_of_total[kFirst[c] * 256 + shortest[c]];
    if (weight > best) {
      best = weight;
      best_class = c;
    }
  }
  if (best_class < 0) return false;
  constexpr int kEnd[3] = {3, 9, 13};
  double sum = 0.0, sum_w = 0.0;
  for (int s = kFirst[best_class]; s < kEnd[best_class]; ++s) {
    const int fwd = maps[(2 * s) * map], rvs = maps[(2 * s + 1) * map];
    if (fwd == 0 || rvs == 0 || fwd + rvs + 1 != shortest[best_class]) continue;
    const double total = fwd + rvs + 1;
    const double weight_fwd = (rvs + 1) / total;
    const double weight_rvs = 1.0 - weight_fwd;
    const int fwd_val = voxels[v + fwd * stride[s]];
    const int rvs_val = voxels[v - rvs * stride[s]];
    const auto stick = static_cast<std::uint8_t>(weight_rvs * rvs_val + weight_fwd * fwd_val);
    sum += stick * best;
    sum_w += best;
  }
  if (sum_w == 0.0) return false;
  value = static_cast<std::uint8_t>(sum / sum_w);
  return true;
}

}  // namespace

std::int64_t fill_sticks(const VolumeGrid& grid, std::vector<std::uint8_t>& voxels,
                         const std::vector<std::uint8_t>& hit, const HoleFillOptions& o, int threads) {
  Shape s;
  s.nx = grid.dims[0];
  s.ny = grid.dims[1];
  s.nz = grid.dims[2];
  s.slice = static_cast<std::int64_t>(s.nx) * s.ny;
  const int limit = o.stick_length;
  const auto cap = static_cast<std::uint8_t>(limit - 1);
  std::int64_t stride[13];
  std::vector<double> weight_of_total(13 * 256, 0.0);
  for (int k = 0; k < 13; ++k) {
    stride[k] = kSticks[k][0] + static_cast<std::int64_t>(kSticks[k][1]) * s.nx + kSticks[k][2] * s.slice;
    const double length = std::sqrt(static_cast<double>(kSticks[k][0] * kSticks[k][0] + kSticks[k][1] * kSticks[k][1] +
                                                        kSticks[k][2] * kSticks[k][2]));
    for (int total = 1; total < 256; ++total)
      weight_of_total[static_cast<std::size_t>(k * 256 + total)] = 1.0 / (total * length);
  }
  const std::size_t per_slice = 26 * static_cast<std::size_t>(s.slice);
  const int block = static_cast<int>(std::clamp<std::size_t>(kBlockBudgetBytes / per_slice, 1, 16));
  const int blocks = (s.nz + block - 1) / block;
  const std::vector<std::uint8_t> zeros(static_cast<std::size_t>(s.slice), 0);
  std::atomic<int> next_block{0};
  const int workers = std::max(1, std::min(threads, blocks));
  std::vector<std::int64_t> counts(static_cast<std::size_t>(workers), 0);
  const auto work = [&](int t) {
    Workspace w;
    w.roll0.resize(static_cast<std::size_t>(s.slice));
    w.roll1.resize(static_cast<std::size_t>(s.slice));
    std::int64_t filled = 0;
    for (int b = next_block++; b < blocks; b = next_block++) {
      const int z0 = b * block, z1 = std::min(s.nz, z0 + block);
      const std::size_t map = static_cast<std::size_t>(z1 - z0) * static_cast<std::size_t>(s.slice);
      if (w.maps_size < 26 * map) {
        w.maps_size = 26 * static_cast<std::size_t>(block) * static_cast<std::size_t>(s.slice);
        w.maps.reset(new std::uint8_t[w.maps_size]);
        advise_huge_pages(w.maps.get(), w.maps_size);
      }
      for (int k = 0; k < 13; ++k) {
        const int forward[3] = {kSticks[k][0], kSticks[k][1], kSticks[k][2]};
        const int backward[3] = {-kSticks[k][0], -kSticks[k][1], -kSticks[k][2]};
        distances(s, hit.data(), forward, z0, z1, cap, w.maps.get() + (2 * k) * map, w.roll0.data(), w.roll1.data(),
                  zeros.data());
        distances(s, hit.data(), backward, z0, z1, cap, w.maps.get() + (2 * k + 1) * map, w.roll0.data(),
                  w.roll1.data(), zeros.data());
      }
      // Shortest valid stick per length class (axis, face and body diagonals), 255
      // when none: byte loops the compiler vectorises. The best stick overall is in
      // the class whose shortest one has the largest weight.
      if (w.shortest.size() < 3 * map) w.shortest.resize(3 * map);
      std::fill(w.shortest.begin(), w.shortest.begin() + static_cast<std::ptrdiff_t>(3 * map), std::uint8_t{255});
      for (int k = 0; k < 13; ++k) {
        const std::uint8_t* f = w.maps.get() + (2 * k) * map;
        const std::uint8_t* r = w.maps.get() + (2 * k + 1) * map;
        std::uint8_t* m = w.shortest.data() + static_cast<std::size_t>(length_class[k]) * map;
        if (limit <= 127) {
          // All in bytes (f + r + 1 <= 253 cannot wrap), so it vectorises.
          const auto l8 = static_cast<std::uint8_t>(limit);
          for (std::size_t i = 0; i < map; ++i) {
            const std::uint8_t fa = f[i], rb = r[i];
            const auto total = static_cast<std::uint8_t>(fa + rb + 1);
            const std::uint8_t t8 = (fa != 0 && rb != 0 && total <= l8) ? total : std::uint8_t{255};
            m[i] = m[i] < t8 ? m[i] : t8;
          }
        } else {
          for (std::size_t i = 0; i < map; ++i) {
            const int total = f[i] + r[i] + 1;
            const bool ok = f[i] != 0 && r[i] != 0 && total <= limit;
            // 255 means none; a stick of total 255 (limit 255 only) is kept as 254
            // and valued by stick_value, which does not use these minima.
            const auto t8 = static_cast<std::uint8_t>(ok ? std::min(total, 254) : 255);
            m[i] = std::min(m[i], t8);
          }
        }
      }
      const std::int64_t base = z0 * s.slice;
      const std::uint8_t* m0 = w.shortest.data();
      const std::uint8_t* m1 = m0 + map;
      const std::uint8_t* m2 = m1 + map;
      for (std::size_t i = 0; i < map; ++i) {
        if ((m0[i] & m1[i] & m2[i]) == 255) continue;
        const std::int64_t v = base + static_cast<std::int64_t>(i);
        if (hit[static_cast<std::size_t>(v)] != 0) continue;
        std::uint8_t value = 0;
        bool got = false;
        if (o.sticks_to_use == 1 && limit < 255) {
          got = best_sticks_value(voxels.data(), v, w.maps.get() + i, map, stride, weight_of_total.data(), m0[i], m1[i],
                                  m2[i], value);
        } else {
          std::uint8_t fwd[13], rvs[13];
          for (int k = 0; k < 13; ++k) {
            fwd[k] = w.maps[(2 * k) * map + i];
            rvs[k] = w.maps[(2 * k + 1) * map + i];
          }
          got = stick_value(voxels.data(), v, fwd, rvs, stride, weight_of_total.data(), limit, o.sticks_to_use, value);
        }
        if (got) {
          voxels[static_cast<std::size_t>(v)] = value;
          ++filled;
        }
      }
    }
    counts[static_cast<std::size_t>(t)] = filled;
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < workers; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& th : pool) th.join();
  std::int64_t filled = 0;
  for (std::int64_t c : counts) filled += c;
  return filled;
}

}  // namespace skinmap
