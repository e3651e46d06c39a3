#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "engine/core/error.h"
#include "engine/surface/segmentation.h"
#include "engine/surface/surface.h"
#include "engine/volume/reconstruct.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadius = 5.5, kLength = 17.0;  // the 1.62 ml cylinder (11 x 17 mm)

// A sweep of parallel frames (planes z = const, 0.1 mm pixels and 0.1 mm apart) through
// a cylinder whose axis is the y axis, centred at the origin: the circle is cut across
// the frames and the flat caps lie within them, so both kinds of edge are compounded.
// `second` adds a second, separate bright block at x > 8 mm for region growing.
struct CylinderSweep : FrameSource {
  int w = 200, h = 220, frames = 151;
  double px = 0.1, z0 = -7.5;
  bool second = false;
  int next = 0;
  int frame_count() const override { return frames; }
  int width() const override { return w; }
  int height() const override { return h; }
  std::optional<Eigen::Matrix4d> reference_from_pixel(int f) const override {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m(0, 0) = px;
    m(1, 1) = px;
    m(0, 3) = -7.0;
    m(1, 3) = -0.5 * (h - 1) * px;
    m(2, 3) = z0 + f * px;
    return m;
  }
  bool read_next(std::vector<std::uint8_t>& pixels) override {
    if (next >= frames) return false;
    pixels.assign(static_cast<std::size_t>(w) * h, 20);
    const double z = z0 + next * px;
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) {
        const double x = -7.0 + c * px, y = -0.5 * (h - 1) * px + r * px;
        const bool in_cylinder = x * x + z * z <= kRadius * kRadius && std::fabs(y) <= 0.5 * kLength;
        const bool in_block = second && x > 8.0 && x < 11.0 && std::fabs(y) < 3.0 && std::fabs(z) < 3.0;
        if (in_cylinder || in_block) pixels[static_cast<std::size_t>(r) * w + c] = 200;
      }
    ++next;
    return true;
  }
};

Volume8 compounded_cylinder(bool second = false) {
  CylinderSweep sweep;
  sweep.second = second;
  ReconstructionOptions o;
  o.interpolation = Interpolation::kLinear;
  o.spacing_mm = 0.25;
  o.threads = 2;
  const ReconstructionResult r = reconstruct(sweep, o, std::nullopt, Progress::none());
  return make_volume8(r.compounded.grid, r.compounded.voxels);
}

const double kTrueVolumeMl = kPi * kRadius * kRadius * kLength * 1e-3;
const double kTrueAreaMm2 = 2 * kPi * kRadius * kLength + 2 * kPi * kRadius * kRadius;

TEST(Surface, CompoundedCylinderVolumeAndArea) {
  const Volume8 v = compounded_cylinder();
  for (double sigma : {0.0, 0.3}) {
    SegmentationOptions o;
    o.threshold = 110;  // half-way between background 20 and cylinder 200
    o.seed_mm = Eigen::Vector3d::Zero();
    o.smoothing_sigma_mm = sigma;
    const Segmentation s = segment(v, o);
    const SurfaceMeasures m = extract_surface(s).measure();
    std::printf("sigma %.1f mm: volume %.4f ml (truth %.4f, %+.2f%%), area %.1f mm2 (truth %.1f, %+.2f%%), "
                "voxel volume %.4f ml, %lld triangles\n",
                sigma, m.volume_ml, kTrueVolumeMl, 100 * (m.volume_ml / kTrueVolumeMl - 1), m.area_mm2, kTrueAreaMm2,
                100 * (m.area_mm2 / kTrueAreaMm2 - 1), s.voxel_volume_ml(), static_cast<long long>(m.triangles));
    // Smoothing shrinks a convex body (by ~1% at 0.3 mm for this one): the 1% target
    // holds unsmoothed.
    EXPECT_NEAR(m.volume_ml / kTrueVolumeMl, 1.0, sigma == 0.0 ? 0.01 : 0.02) << sigma;
    // Flying edges cuts the caps' rims a little and smoothing rounds them.
    EXPECT_NEAR(m.area_mm2 / kTrueAreaMm2, 1.0, sigma == 0.0 ? 0.02 : 0.04) << sigma;
    EXPECT_NEAR(s.voxel_volume_ml() / kTrueVolumeMl, 1.0, 0.03) << sigma;
  }
}

TEST(Surface, RegionGrowingKeepsOnlyTheSeededStructure) {
  const Volume8 v = compounded_cylinder(true);
  SegmentationOptions o;
  o.threshold = 110;
  const double all = extract_surface(segment(v, o)).measure().volume_ml;
  o.seed_mm = Eigen::Vector3d::Zero();
  const double cylinder = extract_surface(segment(v, o)).measure().volume_ml;
  o.seed_mm = Eigen::Vector3d(9.5, 0.0, 0.0);
  const double block = extract_surface(segment(v, o)).measure().volume_ml;
  EXPECT_NEAR(cylinder / kTrueVolumeMl, 1.0, 0.01);
  // The block's edges and corners are rounded off by the contour: within 10%.
  EXPECT_NEAR(block, 3.0 * 6.0 * 6.0 * 1e-3, 0.011);
  EXPECT_NEAR(all, cylinder + block, 1e-6);
  o.seed_mm = Eigen::Vector3d(0.0, 9.5, 0.0);  // background beyond the cap
  EXPECT_THROW(segment(v, o), Error);
  o.seed_mm = Eigen::Vector3d(100.0, 0.0, 0.0);
  EXPECT_THROW(segment(v, o), Error);
}

TEST(Surface, FilesAreWrittenAndReadBack) {
  const Volume8 v = compounded_cylinder();
  SegmentationOptions o;
  o.threshold = 110;
  const Surface surface = extract_surface(segment(v, o));
  const SurfaceMeasures m = surface.measure();
  testing::TempDir dir;
  surface.write_stl(dir / "c.stl");
  surface.write_vtp(dir / "c.vtp");
  for (const char* name : {"c.stl", "c.vtp"}) {
    const SurfaceMeasures back = read_surface(dir / name).measure();
    // The STL reader merges points and drops the zero-area triangles flying edges makes.
    if (std::string(name) == "c.vtp") {
      EXPECT_EQ(back.triangles, m.triangles);
    }
    EXPECT_GT(back.triangles, m.triangles * 8 / 10) << name;
    // STL stores single-precision coordinates.
    EXPECT_NEAR(back.volume_ml, m.volume_ml, 1e-5 * m.volume_ml) << name;
    EXPECT_NEAR(back.area_mm2, m.area_mm2, 1e-5 * m.area_mm2) << name;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "c.stl.partial"));
  write_volume_vti(dir / "v.vti", v);
  const Volume8 back = read_volume_vti(dir / "v.vti");
  EXPECT_EQ(back.dims, v.dims);
  EXPECT_EQ(back.voxels, v.voxels);
  for (int a = 0; a < 3; ++a) {
    EXPECT_DOUBLE_EQ(back.spacing[static_cast<std::size_t>(a)], v.spacing[static_cast<std::size_t>(a)]);
    EXPECT_NEAR(back.offset[static_cast<std::size_t>(a)], v.offset[static_cast<std::size_t>(a)], 1e-9);
  }
  EXPECT_THROW(read_surface(dir / "missing.stl"), Error);
  EXPECT_THROW(read_volume_vti(dir / "missing.vti"), Error);
  EXPECT_THROW(surface.write_stl(dir / "no/such/dir/c.stl"), Error);
}

TEST(Surface, EmptySegmentationHasNoSurface) {
  Volume8 v;
  v.dims = {4, 4, 4};
  v.voxels.assign(64, 10);
  SegmentationOptions o;
  o.threshold = 100;
  EXPECT_THROW(extract_surface(segment(v, o)), Error);
}

}  // namespace
}  // namespace skinmap
