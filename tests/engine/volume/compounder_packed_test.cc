// NN mean packs each voxel's pixel count and sum into one 32-bit integer while a bound
// proves the count cannot pass 4095 (pixel_count_bound.h), and widens to float pairs
// before a frame that could. These tests check the bound against counted pixels, that
// the packed and widened results equal exact integer splatting, that a sweep which
// would overflow the packing is widened, and that the AVX-512 walk and finish (where
// the CPU has them) give what the portable ones give.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <vector>

#include <Eigen/Geometry>

#include "engine/volume/compounder.h"
#include "engine/volume/packed_runs.h"
#include "engine/volume/pixel_count_bound.h"
#include "engine/volume/row_runs.h"

namespace skinmap {
namespace {

std::uint32_t next_random(std::uint32_t& seed) {
  seed = seed * 1664525u + 1013904223u;
  return seed >> 8;
}

// Most pixels of a frame (in 32.32 fixed point, as the compounder walks it) that land
// in one voxel, over several random placements of the grid.
std::int64_t counted_most(const double step_x[3], const double step_y[3], int width, int height, std::uint32_t& seed) {
  std::int64_t sx[3], sy[3];
  for (int a = 0; a < 3; ++a) {
    sx[a] = to_run_fixed(step_x[a]);
    sy[a] = to_run_fixed(step_y[a]);
  }
  std::int64_t most = 0;
  for (int trial = 0; trial < 8; ++trial) {
    std::int64_t origin[3];
    for (int a = 0; a < 3; ++a) origin[a] = to_run_fixed(100.0 + (next_random(seed) & 0xffff) / 65536.0);
    std::map<std::int64_t, std::int64_t> count;
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        std::int64_t key = 0;
        for (int a = 0; a < 3; ++a) key = key * 4096 + run_cell(origin[a] + x * sx[a] + y * sy[a] + kRunOne / 2);
        most = std::max(most, ++count[key]);
      }
  }
  return most;
}

TEST(PixelCountBound, NeverBelowCountedPixelsPerVoxel) {
  std::uint32_t seed = 7;
  int tight = 0;
  for (int f = 0; f < 60; ++f) {
    // Pixels 0.2 to 0.9 voxel, frames turned anyhow.
    const double pixel = 0.2 + 0.7 * (next_random(seed) & 0xffff) / 65536.0;
    Eigen::Vector3d axis(1.0 + (next_random(seed) & 0xff), (next_random(seed) & 0xff) - 128.0,
                         (next_random(seed) & 0xff) - 128.0);
    const Eigen::Matrix3d r = Eigen::AngleAxisd((next_random(seed) & 0xffff) / 10000.0, axis.normalized()).matrix();
    const double step_x[3] = {pixel * r(0, 0), pixel * r(1, 0), pixel * r(2, 0)};
    const double step_y[3] = {pixel * r(0, 1), pixel * r(1, 1), pixel * r(2, 1)};
    const std::int64_t bound = most_pixels_per_voxel(step_x, step_y, 40, 40);
    const std::int64_t counted = counted_most(step_x, step_y, 40, 40, seed);
    EXPECT_GE(bound, counted) << "frame " << f << ", pixel " << pixel;
    EXPECT_LE(bound, 4 * counted + 4) << "frame " << f << ": a useless bound";
    tight += bound <= 2 * counted;
  }
  EXPECT_GE(tight, 30);
  // Square 0.425-voxel pixels facing an axis (0.2 mm voxels on PLUS's spine frames):
  // at most 3 x 3 pixels, which the bound finds exactly.
  const double ax[3] = {0.425, 0.0, 0.0}, ay[3] = {0.0, 0.425, 0.0};
  EXPECT_EQ(most_pixels_per_voxel(ax, ay, 820, 616), 9);
  std::uint32_t s = 1;
  EXPECT_EQ(counted_most(ax, ay, 30, 30, s), 9);
}

TEST(PixelCountBound, AddsOnlyWhereTheFrameReaches) {
  const int dims[3] = {64, 64, 64};
  PixelCountBound bound(dims);
  // A frame in the plane z = 10 voxels, and one far away in z = 50: different blocks.
  const double sx[3] = {0.5, 0.0, 0.0}, sy[3] = {0.0, 0.5, 0.0};
  const double near[3] = {0.0, 0.0, 10.0}, far[3] = {0.0, 0.0, 50.0};
  EXPECT_EQ(bound.add(near, sx, sy, 100, 100, 4), 4);
  EXPECT_EQ(bound.add(far, sx, sy, 100, 100, 4), 4);
  EXPECT_EQ(bound.add(near, sx, sy, 100, 100, 4), 8);
  // Off the grid: nothing added.
  const double outside[3] = {0.0, 0.0, -20.0};
  EXPECT_EQ(bound.add(outside, sx, sy, 100, 100, 1000), 8);
}

struct Stack {
  std::vector<Eigen::Matrix4d> poses;
  std::vector<std::vector<std::uint8_t>> pixels;
  VolumeGrid grid;
  int width = 60, height = 50;
};

// `frames` frames of `pixel` mm pixels, tilted a little and stepping `dz` mm, on a grid
// of `spacing` mm; pixels random, or all 255 (the largest sums).
Stack stack(int frames, double pixel, double spacing, double dz, bool full) {
  Stack s;
  std::uint32_t seed = 99;
  for (int f = 0; f < frames; ++f) {
    Eigen::Affine3d t = Eigen::Affine3d::Identity();
    t.translate(Eigen::Vector3d(0.3, 0.2, 0.6 + dz * f));
    t.rotate(Eigen::AngleAxisd(0.2 + 0.003 * f, Eigen::Vector3d(0.3, 1.0, 0.1).normalized()));
    t.scale(pixel);
    s.poses.push_back(t.matrix());
    std::vector<std::uint8_t> px(static_cast<std::size_t>(s.width) * s.height, 255);
    if (!full)
      for (std::uint8_t& p : px) p = static_cast<std::uint8_t>(next_random(seed));
    s.pixels.push_back(std::move(px));
  }
  s.grid.origin = Eigen::Vector3d::Zero();
  s.grid.spacing = Eigen::Vector3d::Constant(spacing);
  const int n = static_cast<int>(std::ceil(4.0 / spacing));
  s.grid.dims = {n, n, n};
  return s;
}

CompoundedVolume compound(const Stack& s, int threads) {
  ReconstructionOptions o;
  o.interpolation = Interpolation::kNearestNeighbor;
  o.compounding = Compounding::kMean;
  o.threads = threads;
  Compounder c(s.grid, o, s.width, s.height);
  for (std::size_t f = 0; f < s.poses.size(); ++f) c.add_frame(s.pixels[f].data(), s.poses[f]);
  return c.finish();
}

// Each pixel to its voxel by the compounder's fixed-point rule, summed in 64-bit
// integers; returns the largest count.
std::int64_t splat_exactly(const Stack& s, std::vector<std::int64_t>& sum, std::vector<std::int64_t>& count) {
  const VolumeGrid& g = s.grid;
  sum.assign(static_cast<std::size_t>(g.voxel_count()), 0);
  count.assign(sum.size(), 0);
  std::int64_t most = 0;
  for (std::size_t f = 0; f < s.poses.size(); ++f) {
    const Eigen::Matrix4d m = g.voxel_from_world() * s.poses[f];
    for (int y = 0; y < s.height; ++y)
      for (int x = 0; x < s.width; ++x) {
        int c[3];
        for (int a = 0; a < 3; ++a)
          c[a] = run_cell(to_run_fixed(m(a, 3)) + y * to_run_fixed(m(a, 1)) + x * to_run_fixed(m(a, 0)) + kRunOne / 2);
        if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= g.dims[0] || c[1] >= g.dims[1] || c[2] >= g.dims[2]) continue;
        const auto v = static_cast<std::size_t>(g.index(c[0], c[1], c[2]));
        sum[v] += s.pixels[f][static_cast<std::size_t>(y) * s.width + x];
        most = std::max(most, ++count[v]);
      }
  }
  return most;
}

void expect_exact(const Stack& s, const CompoundedVolume& v) {
  std::vector<std::int64_t> sum, count;
  splat_exactly(s, sum, count);
  ASSERT_EQ(v.weight.size(), count.size());
  std::int64_t weight_differs = 0, grey_differs = 0, hit = 0;
  for (std::size_t i = 0; i < count.size(); ++i) {
    hit += count[i] > 0;
    weight_differs += v.weight[i] != static_cast<float>(count[i]);
    // The compounder's rounding of the float mean (sums here stay below 2^24, exact in float).
    const float w = static_cast<float>(count[i]);
    const float g = count[i] > 0 ? std::min(255.0f, static_cast<float>(sum[i]) / w) : 0.0f;
    grey_differs += v.voxels[i] != static_cast<std::uint8_t>(g + 0.5f);
  }
  EXPECT_EQ(weight_differs, 0);
  EXPECT_EQ(grey_differs, 0);
  EXPECT_EQ(v.voxels_hit, hit);
}

// The bound for one frame of the stack (all its frames are alike).
std::int64_t frame_bound(const Stack& s) {
  const Eigen::Matrix4d m = s.grid.voxel_from_world() * s.poses[0];
  const double sx[3] = {m(0, 0), m(1, 0), m(2, 0)}, sy[3] = {m(0, 1), m(1, 1), m(2, 1)};
  return most_pixels_per_voxel(sx, sy, s.width, s.height);
}

TEST(CompounderPacked, SparseSweepStaysPackedAndExact) {
  // 0.08 mm pixels on a 0.2 mm grid (few pixels per voxel per frame, as PLUS's spine
  // frames at 0.2 mm); frames 0.1 mm apart, so a voxel sees a few of them.
  const Stack s = stack(40, 0.08, 0.2, 0.1, false);
  ASSERT_LE(frame_bound(s), 15);
  const CompoundedVolume one = compound(s, 1);
  EXPECT_EQ(one.accumulator_bytes_per_voxel, 4);
  expect_exact(s, one);
  for (int threads : {2, 3}) {
    const CompoundedVolume v = compound(s, threads);
    EXPECT_EQ(v.accumulator_bytes_per_voxel, 4);
    EXPECT_EQ(v.voxels, one.voxels) << threads << " threads";
    EXPECT_EQ(v.weight, one.weight) << threads << " threads";
  }
}

TEST(CompounderPacked, WidensBeforeCountsCouldOverflow) {
  // The sparse sweep's pixels and grid, but 700 nearly coincident frames of 255: it
  // starts packed, and voxels reach counts past the packing's 4095 and sums past its
  // 20 bits, so the compounder must widen to floats in time.
  const Stack s = stack(700, 0.08, 0.2, 0.00001, true);
  ASSERT_LE(frame_bound(s), 15);
  Stack first = s;
  first.poses.resize(1);
  EXPECT_EQ(compound(first, 1).accumulator_bytes_per_voxel, 4);
  std::vector<std::int64_t> sum, count;
  const std::int64_t most = splat_exactly(s, sum, count);
  ASSERT_GT(most, 4095) << "the sweep must overflow a packed count";
  const CompoundedVolume one = compound(s, 1);
  EXPECT_EQ(one.accumulator_bytes_per_voxel, 8);
  expect_exact(s, one);
  const CompoundedVolume two = compound(s, 2);
  EXPECT_EQ(two.voxels, one.voxels);
  EXPECT_EQ(two.weight, one.weight);
}

TEST(CompounderPacked, CoarseGridsUseFloatsFromTheStart) {
  // 0.05 mm pixels on a 1 mm grid: hundreds of pixels per voxel per frame.
  const Stack s = stack(3, 0.05, 1.0, 0.1, false);
  ASSERT_GT(frame_bound(s), 15);
  const CompoundedVolume v = compound(s, 1);
  EXPECT_EQ(v.accumulator_bytes_per_voxel, 8);
  expect_exact(s, v);
}

std::vector<std::uint8_t> random_row(int n, std::uint32_t& seed) {
  std::vector<std::uint8_t> row(static_cast<std::size_t>(n));
  for (std::uint8_t& p : row) p = static_cast<std::uint8_t>(next_random(seed));
  return row;
}

TEST(PackedRuns, Avx512WalkEqualsPortableWalk) {
  const PackedRowWalk fast = packed_row_walk_avx512();
  if (fast == nullptr) GTEST_SKIP() << "this CPU has no AVX-512";
  std::uint32_t seed = 3;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + static_cast<int>(next_random(seed) % 300);
    const std::vector<std::uint8_t> pixels = random_row(n, seed);
    PackedRow r;
    r.pixels = pixels.data();
    r.count = n;
    r.nx = 200;
    r.nxy = 200 * 150;
    // Up to 0.3 voxel per pixel on each axis, either way, from voxel ~100 (inside the grid).
    for (int a = 0; a < 3; ++a) {
      const std::int64_t step = (static_cast<std::int64_t>(next_random(seed)) * (kRunOne / 10 * 3)) >> 24;
      r.step[a] = (next_random(seed) & 1) ? step : -step;
      r.q[a] = 100 * kRunOne + (static_cast<std::int64_t>(next_random(seed)) << 8);
    }
    std::vector<std::uint32_t> v1(static_cast<std::size_t>(n) + 16), s1(v1.size()), v2(v1.size()), s2(v1.size());
    std::uint32_t run1 = 12345, run2 = 12345;
    const std::size_t k1 = walk_packed_row_scalar(r, v1.data(), s1.data(), run1);
    const std::size_t k2 = fast(r, v2.data(), s2.data(), run2);
    ASSERT_EQ(k1, k2) << "trial " << trial;
    EXPECT_EQ(run1, run2);
    ASSERT_GT(k1, 0u);
    EXPECT_EQ(run1 - 12345, static_cast<std::uint32_t>(n) * kPackedPixel + [&] {
      std::uint32_t total = 0;
      for (std::uint8_t p : pixels) total += p;
      return total;
    }());
    for (std::size_t i = 0; i < k1; ++i) {
      EXPECT_EQ(v1[i], v2[i]) << "trial " << trial << " run " << i;
      EXPECT_EQ(s1[i], s2[i]) << "trial " << trial << " run " << i;
    }
  }
}

TEST(PackedRuns, FinishEqualsFloatPairs) {
  std::uint32_t seed = 5;
  const std::size_t n = 1000;
  std::vector<float> packed(n), scalar_packed;
  std::vector<std::uint32_t> count(n), sum(n);
  for (std::size_t v = 0; v < n; ++v) {
    count[v] = v % 7 == 0 ? 0 : next_random(seed) % 4096;
    sum[v] = count[v] == 0 ? 0 : next_random(seed) % (255 * count[v] + 1);
    const std::uint32_t p = count[v] << kPackedCountShift | sum[v];
    std::memcpy(&packed[v], &p, sizeof p);
  }
  scalar_packed = packed;
  std::vector<std::uint8_t> grey(n), scalar_grey(n);
  const std::int64_t hit = finish_packed_voxels(packed.data(), grey.data(), n);
  EXPECT_EQ(finish_packed_voxels_scalar(scalar_packed.data(), scalar_grey.data(), n), hit);
  EXPECT_EQ(grey, scalar_grey);
  std::int64_t expected_hit = 0;
  for (std::size_t v = 0; v < n; ++v) {
    expected_hit += count[v] > 0;
    const float w = static_cast<float>(count[v]);
    EXPECT_EQ(packed[v], w);
    const float g = w > 0.0f ? std::min(255.0f, static_cast<float>(sum[v]) / w) : 0.0f;
    EXPECT_EQ(grey[v], static_cast<std::uint8_t>(g + 0.5f)) << v;
  }
  EXPECT_EQ(hit, expected_hit);
}

}  // namespace
}  // namespace skinmap
