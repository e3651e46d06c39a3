// Volume of the simulated phantom's 1.62 ml inclusion after compounding at the true
// poses (plane and curved skin, hand tremor included), against its analytic volume.
// The frames are the renderer's inclusion mask, so this measures the geometry of
// compounding and surface extraction; segmenting B-mode speckle is measured by
// bench_compound_phantom.
#include <gtest/gtest.h>

#include <cstdio>

#include "engine/surface/segmentation.h"
#include "engine/surface/surface.h"
#include "engine/volume/scene_frame_source.h"

namespace skinmap {
namespace {

double inclusion_volume_error(sim::SurfaceType surface, std::uint32_t seed) {
  sim::SimulationOptions o;
  o.surface = surface;
  o.marker = false;
  o.seed = seed;
  // A sweep along the inclusion (17 mm, centred on the path), frames 0.25 mm apart: the
  // caps lie across the frames, so their place is only known to within the frame
  // spacing (at 0.5 mm the error ranged -2.0%..+0.3% over patients). The image is cut
  // to 16 x 26 mm around the inclusion (11 mm wide, 12.5-23.5 mm deep) to render fast.
  o.path.length_mm = 32.0;
  o.path.fps = 20.0;
  o.path.first_baseline_mm = 0.25;
  o.ultrasound.width = 160;
  o.ultrasound.height = 260;
  const sim::SimulatedScene scene(o);
  SceneFrameSource source(scene, /*inclusion_mask=*/true);
  ReconstructionOptions r;
  r.spacing_mm = 0.25;
  r.interpolation = Interpolation::kLinear;
  r.fill.method = HoleFillMethod::kStick;  // 0.25 mm voxels between 0.5 mm frames
  r.threads = 2;
  const ReconstructionResult result = reconstruct(source, r, std::nullopt, Progress::none());
  const sim::CylinderInclusion& truth = scene.phantom().inclusion();
  SegmentationOptions so;
  so.threshold = 127.5;
  so.seed_mm = truth.center;
  const SurfaceMeasures m =
      extract_surface(segment(make_volume8(result.compounded.grid, result.compounded.voxels), so)).measure();
  const double error = m.volume_ml / truth.volume_ml() - 1.0;
  std::printf("%s, seed %u: %d frames, inclusion %.4f ml, measured %.4f ml (%+.2f%%), area %.1f mm2\n", to_string(surface), seed,
              result.frames_used, truth.volume_ml(), m.volume_ml, 100 * error, m.area_mm2);
  return error;
}

TEST(PhantomVolume, InclusionWithinOnePercentAtTruePoses) {
  for (std::uint32_t seed : {1u, 2u})
    for (sim::SurfaceType surface : {sim::SurfaceType::kPlane, sim::SurfaceType::kCurved})
      EXPECT_LT(std::fabs(inclusion_volume_error(surface, seed)), 0.01) << to_string(surface) << " seed " << seed;
}

}  // namespace
}  // namespace skinmap
