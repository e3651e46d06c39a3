// skinmap compound: a 3-D volume from tracked ultrasound frames, either a session
// bundle with poses.json or a PLUS sequence with its device-set config.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "engine/core/error.h"
#include "engine/io/poses_file.h"
#include "engine/io/session_bundle.h"
#include "engine/surface/surface.h"
#include "engine/io/session_write.h"
#include "engine/volume/leave_out.h"
#include "engine/volume/plus_config.h"
#include "engine/volume/plus_frame_source.h"
#include "engine/volume/reconstruct.h"
#include "engine/volume/session_frame_source.h"
#include "engine/volume/volume_writers.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

struct CompoundOptions {
  std::string session, poses, plus, plus_config, out, nrrd, coverage;
  double spacing = 0.0;
  std::string interpolation, compounding, fill;
  int stick_length = 0, sticks = 0, kernel = 0;
  double min_support = -1.0;
  int threads = 1;
  bool igsio = false;
  std::uint64_t max_memory_mb = 0;
  std::string vti, surface_stl, surface_vtp, seed_mm;
  double threshold = -1.0, smooth_mm = 0.0;
  int leave_out = 0;
  std::string validation_out;
};

// The leave-out report: per frame and summary; NaN (no comparable pixels) as null.
nlohmann::json leave_out_json(const LeaveOutResult& v, int every) {
  const auto number = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(); };
  nlohmann::json frames = nlohmann::json::array();
  for (const LeftOutFrame& f : v.frames)
    frames.push_back({{"frame", f.frame}, {"ncc", number(f.ncc)}, {"compared_pixels", f.compared_pixels}});
  return {{"every", every},
          {"frames_left_out", v.frames.size()},
          {"frames_compared", v.frames_compared},
          {"mean_ncc", number(v.mean_ncc)},
          {"min_ncc", number(v.min_ncc)},
          {"frames", frames}};
}

// "X,Y,Z" in mm; false when malformed.
bool parse_point(const std::string& text, Eigen::Vector3d& point) {
  char tail = 0;
  return std::sscanf(text.c_str(), "%lf,%lf,%lf%c", &point.x(), &point.y(), &point.z(), &tail) == 3 &&
         point.allFinite();
}

int run_compound(const CompoundOptions& o, const GlobalOptions& global) {
  const bool from_session = !o.session.empty();
  if (from_session == !o.plus.empty()) {
    std::fprintf(stderr, "skinmap compound: give either --session and --poses, or --plus and --plus-config\n");
    return kExitUsage;
  }
  if ((from_session && o.poses.empty()) || (!from_session && o.plus_config.empty())) {
    std::fprintf(stderr, "skinmap compound: %s\n", from_session ? "--session needs --poses" : "--plus needs --plus-config");
    return kExitUsage;
  }
  const bool want_surface = !o.surface_stl.empty() || !o.surface_vtp.empty();
  Eigen::Vector3d seed = Eigen::Vector3d::Zero();
  if (want_surface && o.threshold < 0) {
    std::fprintf(stderr, "skinmap compound: --surface-stl/--surface-vtp need --threshold\n");
    return kExitUsage;
  }
  if (!o.seed_mm.empty() && !parse_point(o.seed_mm, seed)) {
    std::fprintf(stderr, "skinmap compound: --seed-mm must be X,Y,Z in mm, got '%s'\n", o.seed_mm.c_str());
    return kExitUsage;
  }
  TerminalProgress sink(choose_progress_style(global.json, global.quiet));
  CancelToken cancel;
  Progress progress(&sink, &cancel);

  ReconstructionOptions options;
  std::optional<VolumeGrid> grid;
  std::optional<PlusReconstructionConfig> config;
  if (!from_session) {
    config = read_plus_config(o.plus_config);
    options = config->options;
    grid = config->grid;
  }
  // Command-line settings override the config's.
  if (o.spacing > 0) {
    options.spacing_mm = o.spacing;
    grid.reset();
  }
  if (!o.interpolation.empty())
    options.interpolation = o.interpolation == "linear" ? Interpolation::kLinear : Interpolation::kNearestNeighbor;
  if (!o.compounding.empty())
    options.compounding = o.compounding == "maximum" ? Compounding::kMaximum
                          : o.compounding == "latest" ? Compounding::kLatest
                                                      : Compounding::kMean;
  if (!o.fill.empty())
    options.fill.method = o.fill == "stick" ? HoleFillMethod::kStick
                          : o.fill == "box" ? HoleFillMethod::kBoxAverage
                                            : HoleFillMethod::kNone;
  if (o.stick_length > 0) options.fill.stick_length = o.stick_length;
  if (o.sticks > 0) options.fill.sticks_to_use = o.sticks;
  if (o.kernel > 0) options.fill.kernel_size = o.kernel;
  if (o.min_support >= 0) options.fill.min_support = o.min_support;
  options.threads = o.threads;
  options.arithmetic = o.igsio ? Arithmetic::kIgsioCompatible : Arithmetic::kExact;
  if (o.max_memory_mb > 0) options.max_memory_bytes = o.max_memory_mb << 20;
  if (const std::string bad = options.check(); !bad.empty()) {
    std::fprintf(stderr, "skinmap compound: invalid setting %s\n", bad.c_str());
    return kExitUsage;
  }

  if (o.leave_out == 1 || o.leave_out < 0) {
    std::fprintf(stderr, "skinmap compound: --validate-leave-out needs K >= 2 (every K-th frame is left out)\n");
    return kExitUsage;
  }
  if (!o.validation_out.empty() && o.leave_out == 0) {
    std::fprintf(stderr, "skinmap compound: --validation-out needs --validate-leave-out K\n");
    return kExitUsage;
  }
  ReconstructionResult result;
  std::optional<LeaveOutResult> validation;
  const auto run = [&](FrameSource& source) {
    if (o.leave_out == 0) {
      result = reconstruct(source, options, grid, progress);
      return;
    }
    LeaveOutOptions lo;
    lo.every = o.leave_out;
    validation = validate_leave_out(source, options, lo, grid, progress);
    result = std::move(validation->reconstruction);
  };
  if (from_session) {
    SessionBundle bundle = SessionBundle::open(o.session, BundleOptions{}, progress);
    const PosesFile poses = read_poses_file(o.poses);
    SessionFrameSource source(bundle, poses);
    run(source);
  } else {
    PlusFrameSource source(o.plus, config->image_to_probe);
    run(source);
  }
  nlohmann::json validation_json;
  if (validation) {
    validation_json = leave_out_json(*validation, o.leave_out);
    if (!o.validation_out.empty()) write_json_file(o.validation_out, validation_json);
  }
  const CompoundedVolume& c = result.compounded;
  write_volume(o.out, make_volume8(c.grid, c.voxels));
  if (!o.nrrd.empty()) write_volume_nrrd(o.nrrd, make_volume8(c.grid, c.voxels));
  if (!o.vti.empty()) write_volume_vti(o.vti, make_volume8(c.grid, c.voxels));
  SurfaceMeasures measures;
  if (want_surface) {
    SegmentationOptions so;
    so.threshold = o.threshold;
    so.smoothing_sigma_mm = o.smooth_mm;
    if (!o.seed_mm.empty()) so.seed_mm = seed;
    const Surface surface = extract_surface(segment(make_volume8(c.grid, c.voxels), so));
    if (!o.surface_stl.empty()) surface.write_stl(o.surface_stl);
    if (!o.surface_vtp.empty()) surface.write_vtp(o.surface_vtp);
    measures = surface.measure();
  }
  if (!o.coverage.empty()) {
    std::vector<std::uint8_t> cov(c.weight.size());
    for (std::size_t i = 0; i < cov.size(); ++i)
      cov[i] = static_cast<std::uint8_t>(std::min(255.0f, std::ceil(c.weight[i])));
    write_volume(o.coverage, make_volume8(c.grid, std::move(cov)));
  }
  const double filled_fraction = c.voxels.empty() ? 0.0 : double(c.voxels_hit + result.holes.filled) / double(c.voxels.size());
  if (global.json) {
    print_json_line({{"type", "result"},
                     {"command", "compound"},
                     {"out", o.out},
                     {"dims", {c.grid.dims[0], c.grid.dims[1], c.grid.dims[2]}},
                     {"origin", {c.grid.origin.x(), c.grid.origin.y(), c.grid.origin.z()}},
                     {"spacing_mm", c.grid.spacing.x()},
                     {"frames_used", result.frames_used},
                     {"frames_skipped", result.frames_skipped},
                     {"voxels_hit", c.voxels_hit},
                     {"holes_filled", result.holes.filled},
                     {"saturated_voxels", c.saturated_voxels},
                     {"accumulator_bytes", result.accumulator_bytes},
                     {"surface_volume_ml", want_surface ? nlohmann::json(measures.volume_ml) : nlohmann::json()},
                     {"surface_area_mm2", want_surface ? nlohmann::json(measures.area_mm2) : nlohmann::json()},
                     {"leave_out", validation_json}});
  } else {
    std::printf("%s: %dx%dx%d voxels at %.3g mm, origin (%.4f, %.4f, %.4f); %d frames (%d without pose); "
                "%.1f%% of voxels hit or filled (%lld filled)\n",
                o.out.c_str(), c.grid.dims[0], c.grid.dims[1], c.grid.dims[2], c.grid.spacing.x(), c.grid.origin.x(),
                c.grid.origin.y(), c.grid.origin.z(), result.frames_used, result.frames_skipped,
                100.0 * filled_fraction, static_cast<long long>(result.holes.filled));
    if (want_surface)
      std::printf("surface: %.4f ml, %.1f mm2, %lld triangles\n", measures.volume_ml, measures.area_mm2,
                  static_cast<long long>(measures.triangles));
    if (validation)
      std::printf("leave-out (every %d): %zu frames left out, %d compared, NCC mean %.4f, min %.4f\n", o.leave_out,
                  validation->frames.size(), validation->frames_compared, validation->mean_ncc, validation->min_ncc);
  }
  return kExitOk;
}

}  // namespace

CommandRunner add_compound_command(CLI::App& app, const GlobalOptions& global) {
  auto o = std::make_shared<CompoundOptions>();
  CLI::App* cmd = app.add_subcommand("compound", "Compound tracked ultrasound frames into a 3-D volume");
  cmd->footer(
      "Inputs: --session BUNDLE --poses poses.json, or --plus SEQUENCE.igs.mha --plus-config CONFIG.xml\n"
      "(image-to-probe calibration and reconstruction settings from the PLUS config; options given\n"
      "here override them). Output: .mha or .nrrd by extension. The result is identical for any\n"
      "--threads. Exit code 0: written; 1: bad input; 2: usage.");
  cmd->add_option("--session", o->session, "Session folder or archive");
  cmd->add_option("--poses", o->poses, "poses.json with T_world_image per frame");
  cmd->add_option("--plus", o->plus, "PLUS sequence metafile (.igs.mha)");
  cmd->add_option("--plus-config", o->plus_config, "PLUS device-set configuration (.xml)");
  cmd->add_option("--out", o->out, "Output volume (.mha or .nrrd)")->required();
  cmd->add_option("--nrrd", o->nrrd, "Also write the volume as NRRD (3D Slicer)");
  cmd->add_option("--coverage", o->coverage, "Write the weight channel (ceil, max 255) as a volume");
  cmd->add_option("--spacing", o->spacing, "Isotropic voxel size in mm (default: config, else pixel size)");
  cmd->add_option("--interpolation", o->interpolation, "nearest or linear")->check(CLI::IsMember({"nearest", "linear"}));
  cmd->add_option("--compounding", o->compounding, "mean, maximum or latest")
      ->check(CLI::IsMember({"mean", "maximum", "latest"}));
  cmd->add_option("--fill", o->fill, "Hole filling: none, stick or box")->check(CLI::IsMember({"none", "stick", "box"}));
  cmd->add_option("--stick-length", o->stick_length, "stick: longest stick in voxels (default 9)");
  cmd->add_option("--sticks", o->sticks, "stick: number of best sticks averaged (default 1)");
  cmd->add_option("--kernel", o->kernel, "box: odd kernel side in voxels (default 3)");
  cmd->add_option("--min-support", o->min_support, "box: fraction of the kernel that must be hit (default 0)");
  cmd->add_option("--threads", o->threads, "Worker threads (result does not depend on it)")->capture_default_str();
  cmd->add_flag("--igsio-arithmetic", o->igsio,
                "Reproduce IGSIO's rounding and 16-bit accumulator (for comparing with PLUS reference volumes)");
  cmd->add_option("--max-memory-mb", o->max_memory_mb, "Fail rather than use more accumulator memory (default 2048)");
  cmd->add_option("--vti", o->vti, "Also write the volume as VTK image data (.vti)");
  cmd->add_option("--surface-stl", o->surface_stl, "Segment (--threshold, --seed-mm) and write the surface as STL");
  cmd->add_option("--surface-vtp", o->surface_vtp, "Segment and write the surface as VTK PolyData (.vtp)");
  cmd->add_option("--threshold", o->threshold, "Segmentation: grey level of the structure's boundary (0-255)");
  cmd->add_option("--seed-mm", o->seed_mm, "Segmentation: X,Y,Z (mm, volume frame) inside the structure to grow from");
  cmd->add_option("--smooth-mm", o->smooth_mm, "Segmentation: Gaussian sigma in mm before thresholding (default 0)");
  cmd->add_option("--validate-leave-out", o->leave_out,
                  "Leave frames K-1, 2K-1, ... out, reslice the volume at their poses and report the normalized "
                  "cross-correlation with them (thesis 6.3.4); --out gets the volume without them");
  cmd->add_option("--validation-out", o->validation_out, "Write the leave-out report (per frame NCC) as JSON");
  return [o, &global] { return run_compound(*o, global); };
}

}  // namespace skinmap::cli
