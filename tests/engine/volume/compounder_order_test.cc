// The Compounder buffers exact-mean splats and applies them behind the walk; with runs
// this short (0.11 mm pixels on a 0.25 mm grid) NN also finds its runs pixel by pixel
// on rows clipped to each thread's box. These tests check that this changes no bit
// against splatting straight into the accumulators in frame, row, run order (the
// unbuffered compounder's order), on an oblique sweep that leaves the grid on several
// faces (so edge runs and clipped pixels are exercised) on 1, 2 and 3 threads.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "engine/volume/compounder.h"
#include "engine/volume/row_runs.h"

namespace skinmap {
namespace {

constexpr int kWidth = 150;
constexpr int kHeight = 110;

struct Sweep {
  std::vector<Eigen::Matrix4d> poses;
  std::vector<std::vector<std::uint8_t>> pixels;
  VolumeGrid grid;
};

// Frames of 0.11 mm pixels turned about an oblique axis, stepping 0.13 mm and tilting
// a little more each frame; a 0.25 mm grid that cuts the sweep off on its faces.
Sweep oblique_sweep() {
  Sweep s;
  std::uint32_t seed = 12345;
  for (int f = 0; f < 36; ++f) {
    Eigen::Affine3d t = Eigen::Affine3d::Identity();
    t.translate(Eigen::Vector3d(-1.0, -2.0, 0.13 * f));
    t.rotate(Eigen::AngleAxisd(0.35 + 0.01 * f, Eigen::Vector3d(0.4, -0.7, 0.2).normalized()));
    t.scale(0.11);
    s.poses.push_back(t.matrix());
    std::vector<std::uint8_t> px(static_cast<std::size_t>(kWidth) * kHeight);
    for (std::uint8_t& p : px) {
      seed = seed * 1664525u + 1013904223u;
      p = static_cast<std::uint8_t>(seed >> 24);
    }
    s.pixels.push_back(std::move(px));
  }
  s.grid.origin = Eigen::Vector3d(0.0, -1.5, 1.0);
  s.grid.spacing = Eigen::Vector3d::Constant(0.25);
  s.grid.dims = {44, 40, 30};
  return s;
}

CompoundedVolume compound(const Sweep& s, Interpolation interpolation, int threads) {
  ReconstructionOptions o;
  o.interpolation = interpolation;
  o.compounding = Compounding::kMean;
  o.threads = threads;
  Compounder c(s.grid, o, kWidth, kHeight);
  for (std::size_t f = 0; f < s.poses.size(); ++f) c.add_frame(s.pixels[f].data(), s.poses[f]);
  return c.finish();
}

// Straight into (value, weight) per voxel, in frame, row, run order, with the
// Compounder's rules: 32.32 fixed-point positions, NN by rounding, linear runs summed in
// pixel order then added to the 8 corners, pixels of runs at the grid's edge one by one
// and dropped unless all their neighbours are in the grid.
void direct_splat(const Sweep& s, bool linear, std::vector<float>& value, std::vector<float>& weight) {
  const VolumeGrid& g = s.grid;
  value.assign(static_cast<std::size_t>(g.voxel_count()), 0.0f);
  weight.assign(value.size(), 0.0f);
  const auto inside = [&](int i, int j, int k) {
    return i >= 0 && j >= 0 && k >= 0 && i < g.dims[0] && j < g.dims[1] && k < g.dims[2];
  };
  const auto add = [&](int i, int j, int k, float v, float w) {
    const auto at = static_cast<std::size_t>(g.index(i, j, k));
    value[at] += v;
    weight[at] += w;
  };
  std::vector<std::uint64_t> bits;
  for (std::size_t f = 0; f < s.poses.size(); ++f) {
    const Eigen::Matrix4d m = g.voxel_from_world() * s.poses[f];
    const std::uint8_t* px = s.pixels[f].data();
    for (int y = 0; y < kHeight; ++y) {
      RowLine line;
      for (int a = 0; a < 3; ++a) {
        line.origin[a] = to_run_fixed(m(a, 3)) + y * to_run_fixed(m(a, 1)) + (linear ? 0 : kRunOne / 2);
        line.step[a] = to_run_fixed(m(a, 0));
        line.inverse_step[a] = line.step[a] == 0 ? 0.0 : 1.0 / std::abs(static_cast<double>(line.step[a]));
      }
      const std::uint8_t* row = px + static_cast<std::size_t>(y) * kWidth;
      for_each_run(line, 0, kWidth - 1, bits, [&](int b, int e, const int* c) {
        if (!linear) {
          if (!inside(c[0], c[1], c[2])) return;
          for (int x = b; x < e; ++x) add(c[0], c[1], c[2], row[x], 1.0f);
          return;
        }
        if (inside(c[0], c[1], c[2]) && inside(c[0] + 1, c[1] + 1, c[2] + 1)) {
          float sv[8] = {}, sw[8] = {};
          for (int x = b; x < e; ++x) {
            const float fx = run_fraction(line.at(0, x)), fy = run_fraction(line.at(1, x)),
                        fz = run_fraction(line.at(2, x));
            const float wx[2] = {1.0f - fx, fx}, wy[2] = {1.0f - fy, fy}, wz[2] = {1.0f - fz, fz};
            for (int k = 0; k < 8; ++k) {
              const float w = wx[k >> 2] * wy[(k >> 1) & 1] * wz[k & 1];
              sv[k] += w * static_cast<float>(row[x]);
              sw[k] += w;
            }
          }
          for (int k = 0; k < 8; ++k) add(c[0] + (k >> 2), c[1] + ((k >> 1) & 1), c[2] + (k & 1), sv[k], sw[k]);
          return;
        }
        for (int x = b; x < e; ++x) {
          const std::int64_t q[3] = {line.at(0, x), line.at(1, x), line.at(2, x)};
          const float fr[3] = {run_fraction(q[0]), run_fraction(q[1]), run_fraction(q[2])};
          const int lo[3] = {run_cell(q[0]), run_cell(q[1]), run_cell(q[2])};
          const int hi[3] = {lo[0] + (fr[0] != 0.0f), lo[1] + (fr[1] != 0.0f), lo[2] + (fr[2] != 0.0f)};
          if (!inside(lo[0], lo[1], lo[2]) || !inside(hi[0], hi[1], hi[2])) continue;
          for (int k = 0; k < 8; ++k) {
            const int d[3] = {k >> 2, (k >> 1) & 1, k & 1};
            float w = 1.0f;
            for (int a = 0; a < 3; ++a) w *= d[a] ? fr[a] : 1.0f - fr[a];
            if (w == 0.0f) continue;
            add(d[0] ? hi[0] : lo[0], d[1] ? hi[1] : lo[1], d[2] ? hi[2] : lo[2], w * static_cast<float>(row[x]), w);
          }
        }
      });
    }
  }
}

void expect_same_as_direct(Interpolation interpolation) {
  const Sweep s = oblique_sweep();
  std::vector<float> value, weight;
  direct_splat(s, interpolation == Interpolation::kLinear, value, weight);
  std::int64_t hit = 0, clipped_frames = 0;
  for (float w : weight) hit += w > 0.0f;
  // The sweep must really leave the grid, or the edge paths go untested.
  for (const Eigen::Matrix4d& pose : s.poses) {
    const Eigen::Matrix4d m = s.grid.voxel_from_world() * pose;
    const Eigen::Vector4d far = m * Eigen::Vector4d(kWidth - 1, kHeight - 1, 0, 1);
    clipped_frames += far.x() < 0 || far.y() < 0 || far.z() < 0 || far.x() >= s.grid.dims[0] ||
                      far.y() >= s.grid.dims[1] || far.z() >= s.grid.dims[2];
  }
  ASSERT_GT(hit, s.grid.voxel_count() / 4);
  ASSERT_GT(clipped_frames, 10);
  for (int threads : {1, 2, 3}) {
    const CompoundedVolume v = compound(s, interpolation, threads);
    ASSERT_EQ(v.weight.size(), weight.size());
    std::int64_t weight_differs = 0, value_differs = 0;
    for (std::size_t i = 0; i < weight.size(); ++i) {
      weight_differs += v.weight[i] != weight[i];
      if (weight[i] <= 0.0f) {
        value_differs += v.voxels[i] != 0;
        continue;
      }
      const float g = std::min(255.0f, std::max(0.0f, value[i] / weight[i]));
      value_differs += v.voxels[i] != static_cast<std::uint8_t>(g + 0.5f);
    }
    EXPECT_EQ(weight_differs, 0) << threads << " threads";
    EXPECT_EQ(value_differs, 0) << threads << " threads";
    EXPECT_EQ(v.voxels_hit, hit) << threads << " threads";
  }
}

TEST(CompounderOrder, NearestMeanBitIdenticalToDirectSplatting) { expect_same_as_direct(Interpolation::kNearestNeighbor); }

TEST(CompounderOrder, LinearMeanBitIdenticalToDirectSplatting) { expect_same_as_direct(Interpolation::kLinear); }

}  // namespace
}  // namespace skinmap
