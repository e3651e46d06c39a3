#include "engine/volume/leave_out.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "engine/volume/scene_frame_source.h"

namespace skinmap {
namespace {

TEST(NormalizedCrossCorrelation, OneForSameMinusOneForInverted) {
  std::vector<float> a = {1, 5, 3, 9, 2};
  std::vector<std::uint8_t> same = {1, 5, 3, 9, 2}, inverted = {9, 5, 7, 1, 8}, mask(5, 1);
  EXPECT_NEAR(normalized_cross_correlation(a, same, mask), 1.0, 1e-12);
  EXPECT_NEAR(normalized_cross_correlation(a, inverted, mask), -1.0, 1e-12);
  mask = {1, 0, 0, 0, 0};
  EXPECT_TRUE(std::isnan(normalized_cross_correlation(a, same, mask)));
}

// The left-out frames' poses moved `shift_mm` along their normal: the reslices then
// cut the volume elsewhere, as a tracking error would.
struct ShiftedLeftOut : FrameSource {
  FrameSource& inner;
  int every;
  double shift_mm;
  ShiftedLeftOut(FrameSource& s, int k, double mm) : inner(s), every(k), shift_mm(mm) {}
  int frame_count() const override { return inner.frame_count(); }
  int width() const override { return inner.width(); }
  int height() const override { return inner.height(); }
  std::optional<Eigen::Matrix4d> reference_from_pixel(int f) const override {
    auto m = inner.reference_from_pixel(f);
    if (m && (f + 1) % every == 0) {
      const Eigen::Vector3d n = m->block<3, 1>(0, 0).cross(m->block<3, 1>(0, 1)).normalized();
      m->block<3, 1>(0, 3) += shift_mm * n;
    }
    return m;
  }
  bool read_next(std::vector<std::uint8_t>& pixels) override { return inner.read_next(pixels); }
};

// A short simulated sweep (frames 0.25 mm apart, true poses): reslices at the left-out
// frames resemble the real frames, and much less so when the poses are 1.5 mm off.
TEST(LeaveOut, ReslicesAtLeftOutFramesCorrelateWithThem) {
  sim::SimulationOptions o;
  o.path.length_mm = 8.0;
  o.path.fps = 20.0;
  o.path.first_baseline_mm = 0.25;
  o.marker = false;
  const sim::SimulatedScene scene(o);
  ReconstructionOptions r;
  r.spacing_mm = 0.2;
  r.interpolation = Interpolation::kLinear;
  r.threads = 2;
  LeaveOutOptions lo;
  lo.every = 4;
  double mean_ncc[2] = {0, 0};
  for (int shifted = 0; shifted < 2; ++shifted) {
    SceneFrameSource scene_source(scene);
    ShiftedLeftOut source(scene_source, lo.every, shifted ? 1.5 : 0.0);
    const LeaveOutResult v = validate_leave_out(source, r, lo, std::nullopt, Progress::none());
    std::printf("shift %.1f mm: %d frames, %zu left out, %d compared, NCC mean %.3f min %.3f\n", shifted ? 1.5 : 0.0,
                source.frame_count(), v.frames.size(), v.frames_compared, v.mean_ncc, v.min_ncc);
    ASSERT_EQ(static_cast<int>(v.frames.size()), source.frame_count() / lo.every);
    EXPECT_EQ(v.reconstruction.frames_used, source.frame_count() - source.frame_count() / lo.every);
    mean_ncc[shifted] = v.mean_ncc;
    if (shifted) continue;  // shifted planes may leave the swept volume
    EXPECT_EQ(v.frames_compared, static_cast<int>(v.frames.size()));
    for (const LeftOutFrame& f : v.frames) {
      EXPECT_EQ((f.frame + 1) % lo.every, 0);
      // Hand tremor tilts frames, so parts of a left-out plane lie between data voxels.
      EXPECT_GT(f.compared_pixels, 300 * 400 / 5) << f.frame;
      EXPECT_GE(f.ncc, v.min_ncc);
    }
  }
  EXPECT_GT(mean_ncc[0], 0.75);
  // Speckle fixed in 3D decorrelates within ~1 mm; the tissue layers still agree.
  EXPECT_LT(mean_ncc[1], mean_ncc[0] - 0.2);
}

}  // namespace
}  // namespace skinmap
