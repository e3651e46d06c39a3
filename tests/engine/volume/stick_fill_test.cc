// The distance-map STICK filling against IGSIO's per-voxel search, written out here
// the straightforward way: same filled voxels, same values, for several settings and
// thread counts.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "engine/volume/hole_filling.h"

namespace skinmap {
namespace {

constexpr int kSticks[13][3] = {{1, 0, 0},  {0, 1, 0},  {0, 0, 1}, {1, 1, 0},  {1, 0, 1},  {0, 1, 1},  {1, -1, 0},
                                {1, 0, -1}, {0, 1, -1}, {1, 1, 1}, {-1, 1, 1}, {1, -1, 1}, {-1, -1, 1}};

// IGSIO's search: walk each stick outwards from the hole until a hit voxel.
std::vector<std::uint8_t> search_sticks(const VolumeGrid& g, const std::vector<std::uint8_t>& in,
                                        const std::vector<std::uint8_t>& hit, int limit, int sticks_to_use) {
  std::vector<std::uint8_t> out = in;
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  const auto inside = [&](int x, int y, int z) { return x >= 0 && x < nx && y >= 0 && y < ny && z >= 0 && z < nz; };
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        if (hit[static_cast<std::size_t>(g.index(x, y, z))]) continue;
        double weights[13];
        int values[13];
        for (int s = 0; s < 13; ++s) {
          weights[s] = 0.0;
          const int dx = kSticks[s][0], dy = kSticks[s][1], dz = kSticks[s][2];
          int fwd = 0, fwd_val = 0, rvs = 0, rvs_val = 0;
          for (int j = 1; j + 1 <= limit && inside(x + j * dx, y + j * dy, z + j * dz); ++j) {
            const auto w = static_cast<std::size_t>(g.index(x + j * dx, y + j * dy, z + j * dz));
            if (hit[w]) {
              fwd = j;
              fwd_val = in[w];
              break;
            }
          }
          if (fwd == 0) continue;
          for (int j = 1; j + fwd + 1 <= limit && inside(x - j * dx, y - j * dy, z - j * dz); ++j) {
            const auto w = static_cast<std::size_t>(g.index(x - j * dx, y - j * dy, z - j * dz));
            if (hit[w]) {
              rvs = j;
              rvs_val = in[w];
              break;
            }
          }
          if (rvs == 0) continue;
          const double total = fwd + rvs + 1;
          const double weight_fwd = (rvs + 1) / total;
          weights[s] = 1.0 / (total * std::sqrt(double(dx * dx + dy * dy + dz * dz)));
          values[s] = static_cast<std::uint8_t>((1.0 - weight_fwd) * rvs_val + weight_fwd * fwd_val);
        }
        int used = 0;
        double sum = 0.0, sum_w = 0.0;
        while (used < sticks_to_use) {
          double best = 0.0;
          for (double w : weights) best = std::max(best, w);
          if (best == 0.0) break;
          for (int s = 0; s < 13; ++s)
            if (weights[s] == best) {
              sum += values[s] * weights[s];
              sum_w += weights[s];
              ++used;
              weights[s] = 0.0;
            }
        }
        if (sum_w != 0.0) out[static_cast<std::size_t>(g.index(x, y, z))] = static_cast<std::uint8_t>(sum / sum_w);
      }
  return out;
}

TEST(StickFill, SameAsIgsioSearchForAnySettingAndThreadCount) {
  VolumeGrid g;
  g.dims = {37, 29, 41};
  const auto n = static_cast<std::size_t>(g.voxel_count());
  std::mt19937 rng(7);
  std::vector<std::uint8_t> voxels(n, 0), hit(n, 0);
  // Sparse hits, denser in a slab, so holes see every kind of stick (and none).
  for (std::size_t v = 0; v < n; ++v) {
    const int z = static_cast<int>(v / (37 * 29));
    const double p = z > 10 && z < 25 ? 0.12 : 0.02;
    if (std::uniform_real_distribution<double>(0, 1)(rng) < p) {
      hit[v] = 1;
      voxels[v] = static_cast<std::uint8_t>(rng() % 256);
    }
  }
  for (const auto& [limit, sticks] :
       std::vector<std::pair<int, int>>{{9, 1}, {9, 3}, {5, 2}, {3, 1}, {20, 13}, {255, 1}}) {
    const std::vector<std::uint8_t> expected = search_sticks(g, voxels, hit, limit, sticks);
    std::int64_t expected_filled = 0;
    for (std::size_t v = 0; v < n; ++v) expected_filled += !hit[v] && expected[v] != voxels[v];
    for (int threads : {1, 2, 3}) {
      std::vector<std::uint8_t> ours = voxels;
      HoleFillOptions o;
      o.method = HoleFillMethod::kStick;
      o.stick_length = limit;
      o.sticks_to_use = sticks;
      const HoleFillResult r = fill_holes(g, ours, hit, o, threads, Progress::none());
      EXPECT_EQ(ours, expected) << "limit " << limit << " sticks " << sticks << " threads " << threads;
      // Filled holes can keep the value 0, so the count is at least the changed ones.
      EXPECT_GE(r.filled, expected_filled);
      EXPECT_GT(r.filled, 0);
      EXPECT_LT(r.filled, r.holes);
    }
  }
}

}  // namespace
}  // namespace skinmap
