// Volume error of the simulated phantom's 1.62 ml inclusion after compounding at the
// true poses, on plane and curved skin (issue 7; the thesis measured +2.65% and +6.30%
// at its own poses). Two figures per surface: from the renderer's inclusion mask (the
// geometry of compounding and surface extraction alone) and from the B-mode frames
// (hypoechoic inclusion in speckle: inverted, smoothed by sigma 0.3 mm, thresholded
// half-way between the mean grey inside the inclusion's core and in a shell around it,
// grown from its centre). The baseline is the same pipeline at 0.5 mm voxels.
//
// The sigma was chosen on patient seed 1 (with frames 0.5 mm apart and a 24 mm sweep)
// after trying 1.0 mm (-6.1% plane, -7.0% curved: smoothing shrinks the body), 0.5 mm
// (-1.4%, -2.1%) and 0.3 mm (-0.4%, -0.9%); seed 2 is a patient it was not chosen on.
//
// Usage: bench_compound_phantom [--results DIR]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "bench/harness/bench_report.h"
#include "bench/harness/timing.h"
#include "engine/surface/segmentation.h"
#include "engine/surface/surface.h"
#include "engine/volume/scene_frame_source.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;

struct Measured {
  double mask_error = 0.0, bmode_error = 0.0, threshold = 0.0;
  int frames = 0;
};

ReconstructionResult compound(const sim::SimulatedScene& scene, bool mask, double spacing) {
  SceneFrameSource source(scene, mask);
  ReconstructionOptions r;
  r.spacing_mm = spacing;
  r.interpolation = Interpolation::kLinear;
  r.fill.method = HoleFillMethod::kStick;
  r.threads = 2;
  return reconstruct(source, r, std::nullopt, Progress::none());
}

Measured measure(const sim::SimulatedScene& scene, double spacing) {
  const sim::CylinderInclusion& truth = scene.phantom().inclusion();
  Measured out;
  {
    const ReconstructionResult r = compound(scene, true, spacing);
    out.frames = r.frames_used;
    SegmentationOptions so;
    so.threshold = 127.5;
    so.seed_mm = truth.center;
    const SurfaceMeasures m =
        extract_surface(segment(make_volume8(r.compounded.grid, r.compounded.voxels), so)).measure();
    out.mask_error = m.volume_ml / truth.volume_ml() - 1.0;
  }
  const ReconstructionResult r = compound(scene, false, spacing);
  const CompoundedVolume& c = r.compounded;
  // Inverted so the inclusion is bright; voxels without data count as tissue.
  std::vector<std::uint8_t> inverted(c.voxels.size());
  double core = 0, shell = 0;
  std::int64_t n_core = 0, n_shell = 0;
  const Eigen::Matrix4d world = c.grid.world_from_voxel();
  for (int k = 0; k < c.grid.dims[2]; ++k)
    for (int j = 0; j < c.grid.dims[1]; ++j)
      for (int i = 0; i < c.grid.dims[0]; ++i) {
        const auto v = static_cast<std::size_t>(c.grid.index(i, j, k));
        const bool data = c.weight[v] > 0 || c.voxels[v] != 0;
        inverted[v] = data ? static_cast<std::uint8_t>(255 - c.voxels[v]) : 0;
        const Eigen::Vector3d p = (world * Eigen::Vector4d(i, j, k, 1)).head<3>() - truth.center;
        const double along = p.dot(truth.axis), across = (p - along * truth.axis).norm();
        if (!data || std::fabs(along) > 0.4 * truth.length_mm) continue;
        if (across < 0.6 * truth.radius_mm) {
          core += inverted[v];
          ++n_core;
        } else if (across > 1.3 * truth.radius_mm && across < 1.8 * truth.radius_mm) {
          shell += inverted[v];
          ++n_shell;
        }
      }
  out.threshold = 0.5 * (core / std::max<std::int64_t>(1, n_core) + shell / std::max<std::int64_t>(1, n_shell));
  SegmentationOptions so;
  so.threshold = out.threshold;
  so.seed_mm = truth.center;
  so.smoothing_sigma_mm = 0.3;
  const SurfaceMeasures m = extract_surface(segment(make_volume8(c.grid, std::move(inverted)), so)).measure();
  out.bmode_error = m.volume_ml / truth.volume_ml() - 1.0;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path results = bench::default_results_dir();
  for (int i = 1; i + 1 < argc; i += 2)
    if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
  bench::BenchReport report(
      "compound_phantom",
      "Volume error of the simulated 1.62 ml inclusion compounded at true poses (linear "
      "splatting, STICK filling), from the inclusion mask and from B-mode; plane and curved skin.");
  report.set_parameter("frame_spacing_mm", 0.25);
  report.set_parameter("image", "160x260 at 0.1 mm");
  report.set_parameter("sweep_mm", 32.0);
  for (const std::uint32_t seed : {1u, 2u}) {
    for (sim::SurfaceType surface : {sim::SurfaceType::kPlane, sim::SurfaceType::kCurved}) {
      sim::SimulationOptions o;
      o.seed = seed;
      o.surface = surface;
      o.marker = false;
      o.path.length_mm = 32.0;
      o.path.fps = 20.0;  // frames 0.25 mm apart: the caps lie across the frames
      o.path.first_baseline_mm = 0.25;
      o.ultrasound.width = 160;  // 16 x 26 mm around the inclusion
      o.ultrasound.height = 260;
      const sim::SimulatedScene scene(o);
      const std::string name = std::string(to_string(surface)) + ", seed " + std::to_string(seed);
      const Measured coarse = measure(scene, 0.5);
      Measured fine;
      const auto t = bench::time_runs(1, [&] { fine = measure(scene, 0.25); });
      char note[160];
      std::snprintf(note, sizeof note, "%d frames; target <= 1%% at true poses; thesis %s at its poses", fine.frames,
                    surface == sim::SurfaceType::kPlane ? "+2.65%" : "+6.30%");
      report.add({name + ": mask, 0.5 mm voxels (baseline)", 100 * coarse.mask_error, "%", "", "volume error"});
      report.add({name + ": mask, 0.25 mm voxels", 100 * fine.mask_error, "%", "", note});
      std::snprintf(note, sizeof note, "threshold %.1f (inverted grey), sigma 0.3 mm", coarse.threshold);
      report.add({name + ": B-mode, 0.5 mm voxels (baseline)", 100 * coarse.bmode_error, "%", "", note});
      std::snprintf(note, sizeof note, "threshold %.1f (inverted grey), sigma 0.3 mm; %.1f s for both 0.25 mm runs",
                    fine.threshold, t.median_s);
      report.add({name + ": B-mode, 0.25 mm voxels", 100 * fine.bmode_error, "%", "", note});
    }
  }
  report.write(results);
  std::printf("%s\n", report.to_json()["figures"].dump(1).c_str());
  return 0;
}
