// Memory of freehand compounding at a spacing the established toolkits run out of
// memory at (issue 7: "a 110 mm sweep at 0.1 mm must reconstruct within 2 GB"): a
// simulated 110 mm linear sweep (30 x 40 mm images at 0.1 mm, frames 0.5 mm apart) is
// compounded at 0.1 mm, frames rendered as they are read (streamed, never held), NN
// mean, linear mean, and linear mean with STICK hole filling. Each case's peak resident
// memory is measured on its own (the kernel's high-water mark is reset between cases),
// against the process's resident memory before compounding (the baseline: the scene).
//
// Usage: bench_compound_memory [--length-mm L] [--spacing-mm S] [--results DIR]
#include <cstdio>
#include <cstring>
#include <fstream>

#include "bench/harness/bench_report.h"
#include "bench/harness/timing.h"
#include "engine/volume/compounder.h"
#include "engine/volume/scene_frame_source.h"

namespace {

using namespace skinmap;

// Resets VmHWM to the current resident size, so the next peak is one case's own.
void reset_peak_rss() { std::ofstream("/proc/self/clear_refs") << "5"; }

struct Case {
  const char* name;
  Interpolation interpolation;
  HoleFillMethod fill;
};

}  // namespace

int main(int argc, char** argv) {
  double length_mm = 110.0;
  double spacing_mm = 0.1;
  std::filesystem::path results = bench::default_results_dir();
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--length-mm") == 0) length_mm = std::atof(argv[i + 1]);
    else if (std::strcmp(argv[i], "--spacing-mm") == 0) spacing_mm = std::atof(argv[i + 1]);
    else if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
  }
  sim::SimulationOptions o;
  o.path.length_mm = length_mm;
  const sim::SimulatedScene scene(o);
  bench::BenchReport report("compound_memory",
                            "Peak resident memory compounding a simulated linear sweep at fine spacing (issue 7 target: "
                            "a 110 mm sweep at 0.1 mm within 2 GB), frames streamed; each case's own peak against the "
                            "process before compounding (the simulated scene).");
  report.set_parameter("length_mm", length_mm);
  report.set_parameter("spacing_mm", spacing_mm);
  report.set_parameter("frames", scene.frame_count());
  report.set_parameter("image", std::to_string(o.ultrasound.width) + "x" + std::to_string(o.ultrasound.height));
  reset_peak_rss();
  const double before = bench::peak_rss_mib();
  report.add({"resident before compounding (baseline)", before, "MiB", "", "the simulated scene, nothing compounded"});
  const Case cases[] = {{"NN mean", Interpolation::kNearestNeighbor, HoleFillMethod::kNone},
                        {"linear mean", Interpolation::kLinear, HoleFillMethod::kNone},
                        {"linear mean + STICK", Interpolation::kLinear, HoleFillMethod::kStick}};
  for (const Case& c : cases) {
    ReconstructionOptions options;
    options.spacing_mm = spacing_mm;
    options.interpolation = c.interpolation;
    options.fill.method = c.fill;
    options.threads = 2;
    reset_peak_rss();
    SceneFrameSource source(scene);
    ReconstructionResult r;
    const auto t = bench::time_runs(1, [&] { r = reconstruct(source, options, std::nullopt, Progress::none()); });
    const double peak = bench::peak_rss_mib();
    const auto& d = r.compounded.grid.dims;
    const double voxels = double(d[0]) * d[1] * d[2];
    char note[256];
    std::snprintf(note, sizeof note, "%dx%dx%d voxels (%.0f M), %d frames, %.1f s on 2 threads; target <= 2048 MiB",
                  d[0], d[1], d[2], voxels / 1e6, r.frames_used, t.median_s);
    std::printf("%s: %s, peak %.0f MiB\n", c.name, note, peak);
    report.add({std::string(c.name) + ": peak resident", peak, "MiB", "resident before compounding (baseline)", note});
    report.add({std::string(c.name) + ": stated accumulator memory",
                double(Compounder::memory_bytes(r.compounded.grid)) / (1 << 20), "MiB", "",
                "Compounder::memory_bytes, checked against --max-memory-mb before compounding"});
    report.add({std::string(c.name) + ": accumulator bytes per voxel", double(r.compounded.accumulator_bytes_per_voxel),
                "B", "", "4: NN mean's packed (count, sum); 8: float pairs"});
  }
  report.write(results);
  return 0;
}
