// The PLUS regression suite as our peer check: SpinePhantomFreehand reconstructed with
// PLUS's four configs, compared with PLUS's reference volumes (../shared/data/plus).
//
// PLUS's own tolerance is a max abs difference of 2 (IGSIO VolRecComparisonThreshold).
// kIgsioCompatible arithmetic reproduces IGSIO's rounding; kExact (our default) differs
// systematically in MEAN modes (IGSIO rounds its running mean to uint8 after every
// pixel and saturates its 16-bit buffer), so its bounds are looser and stated per case.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "engine/volume/plus_config.h"
#include "engine/volume/plus_frame_source.h"
#include "engine/volume/reconstruct.h"
#include "tests/support/shared_data.h"

namespace skinmap {
namespace {

struct Agreement {
  double within2 = 0.0;  // fraction of voxels with |ours - reference| <= 2
  int max_diff = 0;
  double origin_error = 0.0;
  bool same_dims = false;
};

Agreement compare(const CompoundedVolume& ours, const Volume8& ref) {
  Agreement a;
  a.same_dims = ours.grid.dims == ref.dims;
  for (int i = 0; i < 3; ++i) a.origin_error = std::max(a.origin_error, std::fabs(ours.grid.origin[i] - ref.offset[i]));
  if (!a.same_dims) return a;
  std::int64_t ok = 0;
  for (std::size_t v = 0; v < ref.voxels.size(); ++v) {
    const int d = std::abs(int(ours.voxels[v]) - int(ref.voxels[v]));
    ok += d <= 2;
    a.max_diff = std::max(a.max_diff, d);
  }
  a.within2 = double(ok) / double(ref.voxels.size());
  return a;
}

ReconstructionResult run_sequence(const std::filesystem::path& plus, const std::string& sequence,
                                  const std::string& config, Arithmetic arithmetic, int threads) {
  PlusReconstructionConfig c = read_plus_config(plus / "configs" / config);
  c.options.arithmetic = arithmetic;
  c.options.threads = threads;
  PlusFrameSource source(plus / "sequences" / sequence, c.image_to_probe);
  return reconstruct(source, c.options, c.grid, Progress::none());
}

CompoundedVolume run(const std::filesystem::path& plus, const std::string& config, Arithmetic arithmetic,
                     int threads) {
  return run_sequence(plus, "SpinePhantomFreehand.igs.mha", config, arithmetic, threads).compounded;
}

// Agreement over the grid both volumes share from a common origin (the reference may be
// a row longer or shorter: older PLUS versions rounded the extent's far end otherwise).
Agreement compare_common(const CompoundedVolume& ours, const Volume8& ref) {
  Agreement a;
  for (int i = 0; i < 3; ++i) a.origin_error = std::max(a.origin_error, std::fabs(ours.grid.origin[i] - ref.offset[i]));
  const auto& d = ours.grid.dims;
  const int nx = std::min(d[0], ref.dims[0]), ny = std::min(d[1], ref.dims[1]), nz = std::min(d[2], ref.dims[2]);
  std::int64_t ok = 0, n = 0;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        const std::size_t o = (static_cast<std::size_t>(z) * d[1] + y) * d[0] + x;
        const std::size_t r = (static_cast<std::size_t>(z) * ref.dims[1] + y) * ref.dims[0] + x;
        const int diff = std::abs(int(ours.voxels[o]) - int(ref.voxels[r]));
        ok += diff <= 2;
        ++n;
        a.max_diff = std::max(a.max_diff, diff);
      }
  a.within2 = n > 0 ? double(ok) / double(n) : 0.0;
  return a;
}

struct Case {
  const char* config;
  const char* reference;
  double min_within2_igsio;  // what kIgsioCompatible achieves, with margin
  double min_within2_exact;  // what kExact achieves, with margin
};

class PlusPeerCheck : public ::testing::TestWithParam<Case> {};

TEST_P(PlusPeerCheck, MatchesReferenceVolume) {
  SKINMAP_REQUIRE_SHARED_DATA(plus, "plus");
  const Case& c = GetParam();
  const Volume8 ref = read_volume_mha(plus / "reference_volumes" / c.reference);
  for (Arithmetic arithmetic : {Arithmetic::kIgsioCompatible, Arithmetic::kExact}) {
    const CompoundedVolume ours = run(plus, c.config, arithmetic, 2);
    const Agreement a = compare(ours, ref);
    std::printf("%-60s %-6s within2 %.5f max %3d origin err %.2e dims %s hit %lld saturated %lld\n", c.config,
                arithmetic == Arithmetic::kExact ? "exact" : "igsio", a.within2, a.max_diff, a.origin_error,
                a.same_dims ? "same" : "DIFFER", static_cast<long long>(ours.voxels_hit),
                static_cast<long long>(ours.saturated_voxels));
    EXPECT_TRUE(a.same_dims);
    EXPECT_LT(a.origin_error, 1e-3);
    EXPECT_GE(a.within2, arithmetic == Arithmetic::kExact ? c.min_within2_exact : c.min_within2_igsio);
    // PLUS's own acceptance: no voxel off by more than 2.
    if (arithmetic == Arithmetic::kIgsioCompatible) {
      EXPECT_LE(a.max_diff, 2);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Spine, PlusPeerCheck,
    // kIgsioCompatible reproduces all four references byte for byte (within2 1.00000,
    // max 0); 0.99999 leaves ~7 voxels of margin. The kExact bounds sit just below
    // what it measures (0.99348, 0.91092, 0.82088, 0.99532).
    ::testing::Values(
        Case{"PlusDeviceSet_VolumeReconstructionOnly_SonixRP_TRUS_D70mm_NN_LATE.xml",
             "vtkVolumeReconstructorTestNNLATEvolumeRef.mha", 0.99999, 0.99},
        Case{"PlusDeviceSet_VolumeReconstructionOnly_SonixRP_TRUS_D70mm_LN_MEAN.xml",
             "vtkVolumeReconstructorTestLNMEANvolumeRef.mha", 0.99999, 0.90},
        Case{"PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_NN_MEAN.xml",
             "vtkVolumeReconstructorTestNNMEANvolumeRef.mha", 0.99999, 0.81},
        Case{"PlusDeviceSet_VolumeReconstructionOnly_SpinePhantom_LN_MAXI.xml",
             "vtkVolumeReconstructorTestLNMAXIvolumeRef.mha", 0.99999, 0.99}));

// The N-wire sequence with its own config (LINEAR, MEAN, clip, no hole filling), against
// the sample output an older PLUS wrote for it (PROVENANCE.md): same origin, the y extent
// one voxel longer here (105 vs 104), and on the shared grid IGSIO's arithmetic agrees
// within 2 on 99.95% of voxels (our exact default 98.90%).
TEST(PlusPeerCheck, ReconstructsTheNwireSequenceAsPlusSampleOutputDoes) {
  SKINMAP_REQUIRE_SHARED_DATA(plus, "plus");
  const Volume8 ref = read_volume_mha(plus / "reference_volumes/NwirePhantomFreehandReconstructed.mha");
  const std::string config = "PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml";
  const ReconstructionResult r =
      run_sequence(plus, "NwirePhantomFreehand.igs.mha", config, Arithmetic::kIgsioCompatible, 2);
  const Agreement a = compare_common(r.compounded, ref);
  const auto& d = r.compounded.grid.dims;
  std::printf("[ measure ] N-wire: %dx%dx%d (reference %dx%dx%d), %d frames, within2 %.5f max %d, origin err %.1e\n",
              d[0], d[1], d[2], ref.dims[0], ref.dims[1], ref.dims[2], r.frames_used, a.within2, a.max_diff,
              a.origin_error);
  EXPECT_EQ(r.frames_used, 97);
  EXPECT_LT(a.origin_error, 1e-3);
  for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(d[i] - ref.dims[i]), 1) << "axis " << i;
  EXPECT_GE(a.within2, 0.999);
}

// The bone sequence (in-vivo-like, L14 probe) from its calibration alone: PLUS has no
// reference volume for it, so what is checked is that every frame is placed, the volume
// is not empty, and it is the same for any thread count on real data.
TEST(PlusPeerCheck, ReconstructsTheBoneSequenceTheSameOnAnyThreadCount) {
  SKINMAP_REQUIRE_SHARED_DATA(plus, "plus");
  const ReconstructionResult one =
      run_sequence(plus, "BoneUltrasound_L14.igs.mha", "BoneUltrasound_L14_config.xml", Arithmetic::kExact, 1);
  const ReconstructionResult two =
      run_sequence(plus, "BoneUltrasound_L14.igs.mha", "BoneUltrasound_L14_config.xml", Arithmetic::kExact, 2);
  const auto& d = one.compounded.grid.dims;
  const double hit = double(one.compounded.voxels_hit) / (double(d[0]) * d[1] * d[2]);
  std::printf("[ measure ] bone: %dx%dx%d voxels, %d frames, %.1f%% hit\n", d[0], d[1], d[2], one.frames_used,
              100.0 * hit);
  EXPECT_EQ(one.frames_used, 21);
  EXPECT_EQ(one.frames_skipped, 0);
  EXPECT_GT(hit, 0.05);
  EXPECT_EQ(one.compounded.grid.dims, two.compounded.grid.dims);
  EXPECT_TRUE(one.compounded.voxels == two.compounded.voxels);
  EXPECT_TRUE(one.compounded.weight == two.compounded.weight);
}

}  // namespace
}  // namespace skinmap
