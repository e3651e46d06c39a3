// Planar tracking on simulated planar skin (issue 4, thesis 6.3.2): translation and
// rotation error of every ultrasound image pose relative to the first image, and the
// drift per 10 mm of travel, for linear, tilt and rotation sweeps. Baseline in the
// same run: the thesis' scheme (marker only where tracking starts, no re-anchoring).
//
// Usage: bench_planar [--length-mm L] [--seed N] [--results DIR]
//   diagnostics: [--path linear|tilt|rotation (only that sweep)] [--per-frame 1 (each frame's
//   error and marker use on stderr)]
#include <cstdio>
#include <cstring>

#include "bench/harness/bench_report.h"
#include "engine/planar/planar_tracker.h"
#include "engine/simulation/scene_camera_frames.h"
#include "engine/simulation/simulator.h"

namespace {

using namespace skinmap;
using namespace skinmap::sim;

struct Errors {
  double mean_mm = 0, max_mm = 0, mean_deg = 0, max_deg = 0, drift_per_10mm = 0, travel_mm = 0;
  int tracked = 0;
};

Errors evaluate(const PlanarTrackingResult& result, const SimulatedScene& scene, bool per_frame) {
  Errors e;
  const Rigid3& image = scene.camera_from_image();
  std::size_t first = 0;
  while (first < result.frames.size() && !result.frames[first].tracked) ++first;
  if (first == result.frames.size()) return e;
  const Rigid3 est0 = result.frames[first].world_from_camera * image, true0 = scene.world_from_image(first);
  double last_error = 0.0;
  for (std::size_t i = first; i < result.frames.size(); ++i) {
    if (!result.frames[i].tracked) continue;
    const Rigid3 est = est0.inverse() * (result.frames[i].world_from_camera * image);
    const Rigid3 real = true0.inverse() * scene.world_from_image(i);
    const double mm = translation_distance(est, real), deg = rotation_distance_deg(est, real);
    e.mean_mm += mm;
    e.mean_deg += deg;
    e.max_mm = std::max(e.max_mm, mm);
    e.max_deg = std::max(e.max_deg, deg);
    last_error = mm;
    if (per_frame) {
      const PlanarFrameResult& f = result.frames[i];
      std::fprintf(stderr, "  frame %3zu  %.3f mm %.3f deg  inliers %4d / %4d  %s\n", i, mm, deg, f.inliers, f.matches,
                   f.marker_anchored ? "marker" : "");
    }
    ++e.tracked;
    if (i > first) {
      e.travel_mm += (scene.world_from_camera(i).translation - scene.world_from_camera(i - 1).translation).norm();
    }
  }
  e.mean_mm /= e.tracked;
  e.mean_deg /= e.tracked;
  e.drift_per_10mm = e.travel_mm > 0 ? 10.0 * last_error / e.travel_mm : 0.0;
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  double length_mm = 60.0;
  std::uint32_t seed = 7;
  std::filesystem::path results = bench::default_results_dir();
  std::string only_path;
  bool per_frame = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--length-mm") == 0) length_mm = std::atof(argv[i + 1]);
    else if (std::strcmp(argv[i], "--seed") == 0) seed = static_cast<std::uint32_t>(std::atoi(argv[i + 1]));
    else if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
    else if (std::strcmp(argv[i], "--path") == 0) only_path = argv[i + 1];
    else if (std::strcmp(argv[i], "--per-frame") == 0) per_frame = std::atoi(argv[i + 1]) != 0;
  }
  bench::BenchReport report("planar_tracking",
                            "Planar tracking on simulated planar natural skin with the 3 mm marker: image pose errors "
                            "relative to the first ultrasound image against ground truth, and drift (final error per 10 mm "
                            "of camera travel). Baseline: the thesis' scheme without re-anchoring, same frames.");
  report.set_parameter("length_mm", length_mm);
  report.set_parameter("seed", seed);
  for (const PathType path : {PathType::kLinear, PathType::kTilt, PathType::kRotation}) {
    SimulationOptions options;
    options.seed = seed;
    options.path.type = path;
    options.path.length_mm = length_mm;
    const std::string name = to_string(path);
    if (!only_path.empty() && name != only_path) continue;
    const SimulatedScene scene(options);
    for (const bool reanchor : {false, true}) {
      SceneCameraFrames frames(scene);
      PlanarTrackerOptions tracker;
      tracker.marker_size_mm = options.marker_size_mm;
      tracker.reanchor = reanchor;
      const PlanarTrackingResult result = track_planar(frames, scene.camera(), tracker, Progress::none());
      const Errors e = evaluate(result, scene, per_frame);
      const std::string label = name + (reanchor ? " (ours, re-anchored)" : " (thesis scheme, baseline)");
      const std::string baseline = reanchor ? name + " (thesis scheme, baseline): mean translation error" : "";
      report.add({label + ": frames tracked", static_cast<double>(e.tracked), "frames", "",
                  "of " + std::to_string(result.frames.size())});
      report.add({label + ": mean translation error", e.mean_mm, "mm", baseline, ""});
      report.add({label + ": max translation error", e.max_mm, "mm", "", ""});
      report.add({label + ": mean rotation error", e.mean_deg, "deg", "", ""});
      report.add({label + ": max rotation error", e.max_deg, "deg", "", ""});
      report.add({label + ": drift per 10 mm", e.drift_per_10mm, "mm", "", ""});
      std::printf("%-34s tracked %3d/%zu  mean %.3f max %.3f mm  mean %.3f max %.3f deg  drift %.3f mm/10mm (travel %.1f mm)\n",
                  label.c_str(), e.tracked, result.frames.size(), e.mean_mm, e.max_mm, e.mean_deg, e.max_deg,
                  e.drift_per_10mm, e.travel_mm);
      std::fflush(stdout);
    }
  }
  report.write(results);
  return 0;
}
