#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "engine/core/error.h"
#include "engine/volume/compounder.h"
#include "engine/volume/hole_filling.h"
#include "engine/volume/output_extent.h"
#include "engine/volume/plus_config.h"
#include "engine/volume/plus_frame_source.h"
#include "engine/volume/reconstruct.h"
#include "engine/volume/reslice.h"
#include "tests/support/shared_data.h"

namespace skinmap {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A sweep of parallel frames through a sphere of radius `r` mm centred at the origin:
// frame f lies in the plane z = z0 + f * dz, pixel (c, row) at x = c*px - half, y = row*px - half.
struct SphereSweep : FrameSource {
  int n = 100, frames = 0;
  double px = 0.1, r = 4.0, z0 = -5.0, dz = 0.1;
  int next = 0;
  int frame_count() const override { return frames; }
  int width() const override { return n; }
  int height() const override { return n; }
  std::optional<Eigen::Matrix4d> reference_from_pixel(int f) const override {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m(0, 0) = px;
    m(1, 1) = px;
    m(0, 3) = -0.5 * (n - 1) * px;
    m(1, 3) = -0.5 * (n - 1) * px;
    m(2, 3) = z0 + f * dz;
    return m;
  }
  bool read_next(std::vector<std::uint8_t>& pixels) override {
    if (next >= frames) return false;
    pixels.assign(static_cast<std::size_t>(n) * n, 20);
    const double z = z0 + next * dz;
    for (int row = 0; row < n; ++row)
      for (int c = 0; c < n; ++c) {
        const double x = c * px - 0.5 * (n - 1) * px, y = row * px - 0.5 * (n - 1) * px;
        if (x * x + y * y + z * z <= r * r) pixels[static_cast<std::size_t>(row) * n + c] = 200;
      }
    ++next;
    return true;
  }
};

ReconstructionResult sphere(Interpolation interpolation, int threads, double spacing) {
  SphereSweep s;
  s.frames = 101;
  ReconstructionOptions o;
  o.interpolation = interpolation;
  o.threads = threads;
  o.spacing_mm = spacing;
  return reconstruct(s, o, std::nullopt, Progress::none());
}

TEST(Compounder, SphereVolumeMatchesAnalytic) {
  for (Interpolation interp : {Interpolation::kNearestNeighbor, Interpolation::kLinear}) {
    const ReconstructionResult r = sphere(interp, 2, 0.1);
    std::int64_t inside = 0;
    for (std::uint8_t v : r.compounded.voxels) inside += v > 110;
    const double volume = inside * 1e-3;
    const double truth = 4.0 / 3.0 * kPi * 64.0;
    EXPECT_NEAR(volume / truth, 1.0, 0.01) << to_string(interp);
    EXPECT_EQ(r.compounded.saturated_voxels, 0);
  }
}

TEST(Compounder, ByteIdenticalForAnyThreadCount) {
  for (Interpolation interp : {Interpolation::kNearestNeighbor, Interpolation::kLinear}) {
    const ReconstructionResult one = sphere(interp, 1, 0.13);
    for (int t : {2, 3, 7}) {
      const ReconstructionResult many = sphere(interp, t, 0.13);
      EXPECT_EQ(one.compounded.voxels, many.compounded.voxels) << t << " threads";
      EXPECT_EQ(one.compounded.weight, many.compounded.weight) << t << " threads";
    }
  }
}

TEST(Compounder, RealSequenceIdenticalOnOneAndTwoThreads) {
  SKINMAP_REQUIRE_SHARED_DATA(plus, "plus");
  for (const char* config : {"PlusDeviceSet_VolumeReconstructionOnly_SonixRP_TRUS_D70mm_LN_MEAN.xml",
                             "PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml"}) {
    // Both arithmetics: IGSIO-compatible LN_MEAN once differed in one voxel between 1
    // and 2 threads (fixed-point positions beyond the slab margin).
    for (Arithmetic arithmetic : {Arithmetic::kExact, Arithmetic::kIgsioCompatible}) {
      std::vector<std::uint8_t> first;
      for (int threads : {1, 2}) {
        PlusReconstructionConfig c = read_plus_config(plus / "configs" / config);
        c.options.threads = threads;
        c.options.arithmetic = arithmetic;
        PlusFrameSource source(plus / "sequences/SpinePhantomFreehand.igs.mha", c.image_to_probe);
        const ReconstructionResult r = reconstruct(source, c.options, c.grid, Progress::none());
        if (threads == 1) {
          first = r.compounded.voxels;
        } else {
          std::int64_t differ = 0;
          for (std::size_t v = 0; v < first.size(); ++v) differ += first[v] != r.compounded.voxels[v];
          EXPECT_EQ(differ, 0) << config << (arithmetic == Arithmetic::kExact ? " exact" : " igsio");
        }
      }
    }
  }
}

TEST(Compounder, MeanDoesNotSaturate) {
  // 2000 frames through the same voxels: a 16-bit accumulator of 256 per pixel would
  // overflow after 255; ours keeps the exact mean and full weight.
  VolumeGrid g;
  g.dims = {4, 4, 1};
  ReconstructionOptions o;
  Compounder c(g, o, 4, 4);
  std::vector<std::uint8_t> px(16);
  for (int f = 0; f < 2000; ++f) {
    std::fill(px.begin(), px.end(), static_cast<std::uint8_t>(f % 2 ? 100 : 50));
    c.add_frame(px.data(), Eigen::Matrix4d::Identity());
  }
  const CompoundedVolume v = c.finish();
  EXPECT_EQ(v.voxels[5], 75);
  EXPECT_FLOAT_EQ(v.weight[5], 2000.0f);
}

TEST(Compounder, MemoryIsStatedAndBounded) {
  // A 110 mm sweep of a 40 x 40 mm probe at 0.1 mm: 1100 x 400 x 400 voxels.
  VolumeGrid g;
  g.dims = {1100, 400, 400};
  g.spacing = Eigen::Vector3d::Constant(0.1);
  EXPECT_LT(Compounder::memory_bytes(g), std::uint64_t{2} << 30);
  g.dims = {4000, 4000, 4000};
  ReconstructionOptions o;
  try {
    Compounder c(g, o, 10, 10);
    FAIL() << "expected a limit error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kLimitExceeded);
    EXPECT_NE(std::string(e.what()).find("4000x4000x4000"), std::string::npos) << e.what();
  }
}

TEST(OutputExtent, FollowsIgsioRule) {
  // One frame, identity pose, 10 x 6 pixels, clip x 2..(2+4) y 1..(1+3): inclusive ends.
  ClipRectangle clip{2, 1, 4, 3};
  const VolumeGrid g = output_extent_from_frames({Eigen::Matrix4d::Identity()}, 10, 6, clip, 0.5);
  EXPECT_DOUBLE_EQ(g.origin.x(), 2.0);
  EXPECT_DOUBLE_EQ(g.origin.y(), 1.0);
  EXPECT_EQ(g.dims[0], 9);
  EXPECT_EQ(g.dims[1], 7);
  EXPECT_EQ(g.dims[2], 1);
}

TEST(ClipMask, FanSelectsSector) {
  FanMask fan;
  fan.enabled = true;
  fan.angle_left_deg = -30;
  fan.angle_right_deg = 30;
  fan.origin_x = 50;
  fan.origin_y = 0;
  fan.radius_start = 10;
  fan.radius_stop = 80;
  const ClipMask m = make_clip_mask(101, 100, {}, fan);
  EXPECT_TRUE(m.contains(50, 40));
  EXPECT_FALSE(m.contains(50, 5));   // inside the start radius
  EXPECT_FALSE(m.contains(50, 90));  // beyond the stop radius
  EXPECT_FALSE(m.contains(5, 40));   // outside the angle
  EXPECT_TRUE(m.contains(60, 40));
}

TEST(Reslice, RecoversKnownVolume) {
  Volume8 v;
  v.dims = {20, 20, 20};
  v.spacing = {0.5, 0.5, 0.5};
  v.offset = {1.0, 2.0, 3.0};
  v.voxels.resize(8000);
  for (int k = 0; k < 20; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 20; ++i) v.voxels[static_cast<std::size_t>((k * 20 + j) * 20 + i)] = static_cast<std::uint8_t>(10 * i + k);
  // Plane z = 3 + 2.25 mm (k = 4.5), columns along x in 0.25 mm steps: value 10 i + 4.5.
  const ReslicePlane p = plane_from_normal({1.0 + 4.75, 2.0 + 4.75, 3.0 + 2.25}, {0, 0, 1}, {1, 0, 0}, 0.25, 20, 20);
  const ResliceOutput out = reslice(v, p);
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 20; ++c) {
      const double x = p.origin.x() + c * 0.25 - 1.0;
      const double expected = 10.0 * x / 0.5 + 4.5;
      ASSERT_EQ(out.valid.at<std::uint8_t>(r, c), 255);
      EXPECT_NEAR(out.image.at<std::uint8_t>(r, c), expected, 0.51) << r << "," << c;
    }
  EXPECT_THROW(plane_from_normal({0, 0, 0}, {0, 0, 1}, {0, 0, 2}, 1, 4, 4), Error);
}

TEST(HoleFilling, FillsWithinKernelLeavesFarVoxelsEmpty) {
  VolumeGrid g;
  g.dims = {40, 10, 10};
  std::vector<std::uint8_t> voxels(4000, 0), hit(4000, 0);
  // Data on x-planes 0, 4, 8, ..., 16 (values 100 + x); nothing beyond x = 16.
  for (int k = 0; k < 10; ++k)
    for (int j = 0; j < 10; ++j)
      for (int i = 0; i <= 16; i += 4) {
        const auto v = static_cast<std::size_t>(g.index(i, j, k));
        voxels[v] = static_cast<std::uint8_t>(100 + i);
        hit[v] = 1;
      }
  for (HoleFillMethod method : {HoleFillMethod::kStick, HoleFillMethod::kBoxAverage}) {
    std::vector<std::uint8_t> filled = voxels;
    HoleFillOptions o;
    o.method = method;
    o.stick_length = 9;
    o.kernel_size = 9;
    o.min_support = 0.05;
    const HoleFillResult r = fill_holes(g, filled, hit, o, 2, Progress::none());
    EXPECT_GT(r.filled, 0);
    // Between the planes: filled, with a value between its neighbours.
    const std::uint8_t mid = filled[static_cast<std::size_t>(g.index(2, 5, 5))];
    EXPECT_GE(mid, 100);
    EXPECT_LE(mid, 104);
    // Far from any data: still empty.
    EXPECT_EQ(filled[static_cast<std::size_t>(g.index(35, 5, 5))], 0) << to_string(method);
    // Same result on one thread.
    std::vector<std::uint8_t> single = voxels;
    fill_holes(g, single, hit, o, 1, Progress::none());
    EXPECT_EQ(single, filled);
  }
}

}  // namespace
}  // namespace skinmap
