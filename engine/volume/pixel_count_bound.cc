#include "engine/volume/pixel_count_bound.h"

#include <algorithm>
#include <cmath>

namespace skinmap {
namespace {

// Integers in a closed interval of this length, at most; the slack absorbs rounding of
// lengths that are whole numbers exactly.
std::int64_t integers_within(double length) { return static_cast<std::int64_t>(std::floor(length * (1.0 + 1e-9) + 1e-9)) + 1; }

}  // namespace

std::int64_t most_pixels_per_voxel(const double step_x[3], const double step_y[3], int width, int height) {
  std::int64_t best = static_cast<std::int64_t>(width) * height;
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) {
      // Slabs a and b (each one voxel wide) meet in the parallelogram spanned by e1 and
      // e2 in pixel coordinates (the columns of the inverse of their 2x2 steps).
      const double det = step_x[a] * step_y[b] - step_y[a] * step_x[b];
      if (!(std::fabs(det) > 1e-12)) continue;
      const double e1x = step_y[b] / det, e1y = -step_x[b] / det;
      const double e2x = -step_y[a] / det, e2y = step_x[a] / det;
      const double area = 1.0 / std::fabs(det);
      // Pixels = integer rows crossed times the most pixels on one row (a parallelogram's
      // longest chord along x is its area over its taller edge's height), either way round.
      const double tall_y = std::max(std::fabs(e1y), std::fabs(e2y));
      const double wide_x = std::max(std::fabs(e1x), std::fabs(e2x));
      const std::int64_t by_rows = std::min<std::int64_t>(height, integers_within(std::fabs(e1y) + std::fabs(e2y))) *
                                   std::min<std::int64_t>(width, integers_within(area / tall_y));
      const std::int64_t by_columns = std::min<std::int64_t>(width, integers_within(std::fabs(e1x) + std::fabs(e2x))) *
                                      std::min<std::int64_t>(height, integers_within(area / wide_x));
      best = std::min(best, std::min(by_rows, by_columns));
    }
  return best;
}

PixelCountBound::PixelCountBound(const int dims[3]) {
  std::size_t n = 1;
  for (int a = 0; a < 3; ++a) {
    dims_[a] = dims[a];
    blocks_[a] = (dims[a] + kBlock - 1) / kBlock;
    n *= static_cast<std::size_t>(blocks_[a]);
  }
  totals_.assign(n, 0);
}

std::int64_t PixelCountBound::add(const double origin[3], const double step_x[3], const double step_y[3], int width,
                                  int height, std::int64_t pixels_per_voxel) {
  // Voxel c takes positions in [c - 0.5, c + 0.5); the margin covers the difference
  // between these double positions and the compounder's fixed-point ones.
  constexpr double kMargin = 0.01;
  const double span_x = width - 1, span_y = height - 1;
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    const double p[4] = {origin[a], origin[a] + span_x * step_x[a], origin[a] + span_y * step_y[a],
                         origin[a] + span_x * step_x[a] + span_y * step_y[a]};
    const double pmin = std::min(std::min(p[0], p[1]), std::min(p[2], p[3]));
    const double pmax = std::max(std::max(p[0], p[1]), std::max(p[2], p[3]));
    const double first = std::ceil(pmin - 0.5 - kMargin), last = std::floor(pmax + 0.5 + kMargin);
    if (!(last >= 0.0) || !(first <= dims_[a] - 1.0)) return most_;  // off the grid (or not finite)
    lo[a] = static_cast<int>(std::max(0.0, first));
    hi[a] = static_cast<int>(std::min(dims_[a] - 1.0, last));
  }
  const double normal[3] = {step_x[1] * step_y[2] - step_x[2] * step_y[1], step_x[2] * step_y[0] - step_x[0] * step_y[2],
                            step_x[0] * step_y[1] - step_x[1] * step_y[0]};
  int k = 0;
  for (int a = 1; a < 3; ++a)
    if (std::fabs(normal[a]) > std::fabs(normal[k])) k = a;
  const int i = (k + 1) % 3, j = (k + 2) % 3;
  const std::size_t stride[3] = {1, static_cast<std::size_t>(blocks_[0]),
                                 static_cast<std::size_t>(blocks_[0]) * static_cast<std::size_t>(blocks_[1])};
  const bool flat = !(std::fabs(normal[k]) > 1e-12);  // degenerate frame: its whole box
  // The plane's k coordinate at (x_i, x_j) is alpha - beta * x_i - gamma * x_j.
  const double alpha = flat ? 0.0 : (normal[0] * origin[0] + normal[1] * origin[1] + normal[2] * origin[2]) / normal[k];
  const double beta = flat ? 0.0 : normal[i] / normal[k], gamma = flat ? 0.0 : normal[j] / normal[k];
  // floor and ceil without libm calls (baseline x86-64 has no rounding instruction),
  // on values clamped near the grid first.
  const auto clamp_k = [&](double v) { return std::min(static_cast<double>(dims_[k]) + 1.0, std::max(-2.0, v)); };
  const auto floor_int = [](double v) {
    const int t = static_cast<int>(v);
    return t - (v < t ? 1 : 0);
  };
  // A block column's span of voxel positions along one axis, times the plane's slope.
  const auto slope_range = [&](int axis, int block, double slope, double& low, double& high) {
    const double p0 = std::max(lo[axis], block * kBlock) - 0.5 - kMargin;
    const double p1 = std::min(hi[axis], block * kBlock + kBlock - 1) + 0.5 + kMargin;
    low = std::min(slope * p0, slope * p1);
    high = std::max(slope * p0, slope * p1);
  };
  const int bj_first = lo[j] / kBlock, bj_last = hi[j] / kBlock;
  double j_low[64], j_high[64];  // per block along j (dims of up to 512 blocks go in rounds)
  for (int bi = lo[i] / kBlock; bi <= hi[i] / kBlock; ++bi) {
    double i_low = 0.0, i_high = 0.0;
    slope_range(i, bi, beta, i_low, i_high);
    for (int bj0 = bj_first; bj0 <= bj_last; bj0 += 64) {
      const int count = std::min(64, bj_last - bj0 + 1);
      for (int b = 0; b < count; ++b) slope_range(j, bj0 + b, gamma, j_low[b], j_high[b]);
      for (int b = 0; b < count; ++b) {
        int first = lo[k], last = hi[k];
        if (!flat) {
          const double kmin = alpha - i_high - j_high[b], kmax = alpha - i_low - j_low[b];
          // Voxels c with c - 0.5 <= k < c + 0.5 for some k in [kmin, kmax].
          first = std::max(first, -floor_int(-clamp_k(kmin - 0.5 - kMargin)));
          last = std::min(last, floor_int(clamp_k(kmax + 0.5 + kMargin)));
        }
        if (first > last) continue;
        std::int64_t* t = totals_.data() + static_cast<std::size_t>(bi) * stride[i] +
                          static_cast<std::size_t>(bj0 + b) * stride[j];
        for (int bk = first / kBlock; bk <= last / kBlock; ++bk) {
          std::int64_t& total = t[static_cast<std::size_t>(bk) * stride[k]];
          total += pixels_per_voxel;
          most_ = std::max(most_, total);
        }
      }
    }
  }
  return most_;
}

}  // namespace skinmap
