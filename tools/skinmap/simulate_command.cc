// skinmap simulate --out DIR [--seed N] [options]: a synthetic session with ground truth.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>

#include "engine/core/error.h"
#include "engine/simulation/simulator.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

struct SimulateArgs {
  std::string out;
  std::string surface = "plane";
  std::string texture = "natural";
  std::string path = "linear";
  sim::SimulationOptions options;
  bool no_marker = false;
  std::string preview;
  double board_square_mm = sim::CalibrationOptions{}.square_mm;
};

int run_simulate(SimulateArgs& a, const GlobalOptions& global) {
  sim::SimulationOptions o = a.options;
  try {
    o.surface = sim::surface_type_from_string(a.surface);
    o.path.type = sim::path_type_from_string(a.path);
  } catch (const Error& e) {
    std::fprintf(stderr, "skinmap simulate: %s\n", e.what());
    return kExitUsage;
  }
  if (a.texture == "natural") {
    o.texture.kind = sim::TextureKind::kNatural;
  } else if (a.texture == "artificial") {
    o.texture.kind = sim::TextureKind::kArtificial;
  } else {
    o.texture.kind = sim::TextureKind::kFile;
    o.texture.file = a.texture;
    if (!std::filesystem::is_regular_file(a.texture)) {
      std::fprintf(stderr, "skinmap simulate: --texture %s: not natural, artificial or an existing image file\n",
                   a.texture.c_str());
      return kExitUsage;
    }
  }
  o.marker = !a.no_marker;
  o.preview = a.preview;
  o.calibration_options.square_mm = o.calibration_options.wall_square_mm = a.board_square_mm;
  if (const std::string bad = o.check(); !bad.empty()) {
    std::fprintf(stderr, "skinmap simulate: invalid option: %s is out of range (see --help)\n", bad.c_str());
    return kExitUsage;
  }
  TerminalProgress sink(choose_progress_style(global.json, global.quiet));
  CancelToken cancel;
  Progress progress(&sink, &cancel);
  const sim::SimulationResult r = sim::simulate(o, a.out, progress);
  const double fps = r.frames / std::max(1e-9, r.seconds);
  if (global.json) {
    print_json_line({{"type", "result"}, {"command", "simulate"}, {"out", a.out}, {"frames", r.frames},
                     {"seconds", r.seconds}, {"frames_per_second", fps}, {"scene_mb", r.scene_bytes / 1048576.0},
                     {"preview", a.preview}});
  } else {
    std::printf("%s: %zu frames in %.1f s (%.1f frames/s), scene memory %.0f MB%s\n", a.out.c_str(), r.frames,
                r.seconds, fps, r.scene_bytes / 1048576.0, a.preview.empty() ? "" : (", preview " + a.preview).c_str());
  }
  return kExitOk;
}

}  // namespace

CommandRunner add_simulate_command(CLI::App& app, const GlobalOptions& global) {
  auto a = std::make_shared<SimulateArgs>();
  sim::SimulationOptions& o = a->options;
  CLI::App* cmd = app.add_subcommand("simulate", "Write a synthetic scan session with ground_truth.json");
  cmd->footer(
      "Deterministic for a seed. --seed fixes the patient (skin, marker, phantom); --visit K\n"
      "rescans the same patient (keep --surface, --texture, --length-mm) with another path\n"
      "start, heading, exposure, lighting, gel and noise, in the same world frame.\n"
      "Realism between frames (a real probe never sees the same skin twice the same way):\n"
      "the gel drifts over the skin (--gel-drift) and its film re-forms (--gel-renewal-s),\n"
      "the tissue moves (--skin-motion-mm), the focus breathes and with it the image scale\n"
      "(--focus-breathing-mm), the LED's beam moves with the probe (--led-beam); light\n"
      "scatters under the skin (--scattering-mm) and the stratum corneum veils the pigment\n"
      "(--surface-reflectance). Set any to 0 to switch it off. --probe-moves-hairs: hairs under\n"
      "the transducer face (8 mm x image width, plus 1.5 mm of gel pushed ahead) are dragged\n"
      "with it and left lying straight along its travel, in skin coordinates; the camera sees\n"
      "them moved where it passes over skin the transducer has crossed (off by default).\n"
      "Memory: the skin texture mip pyramid covers only the skin this visit's camera sees\n"
      "(the skin is defined by position, so visits still agree), about 8 bytes per texel:\n"
      "(length + 36 mm) x 34 mm / texel^2 for a linear path, ~20 MB at the default 80 mm\n"
      "and 0.04 mm; plus the phantom's two speckle tiles, a fixed 28 MB whatever the\n"
      "length; plus the gel's periodic slope tile (6 MB); plus ~8 MB per rendering thread\n"
      "and 1 MB per frame in flight (at most --threads + 1 frames are rendered ahead of the\n"
      "one being written). Building the texture needs about 10x its pyramid transiently.\n"
      "Speed: frames are rendered in parallel on --threads threads and written in order;\n"
      "the files do not depend on the thread count.\n"
      "Exit code 0: written; 1: failure; 2: usage.");
  cmd->add_option("--out", a->out, "Output session folder")->required();
  cmd->add_flag("--overwrite", o.overwrite, "Replace a session already in --out");
  cmd->add_option("--seed", o.seed, "Patient seed")->capture_default_str();
  cmd->add_option("--visit", o.visit, "Visit number (1 = first scan)")->capture_default_str();
  cmd->add_option("--surface", a->surface, "plane, cylinder (a limb) or curved")->capture_default_str();
  cmd->add_option("--radius-mm", o.cylinder_radius_mm, "Cylinder radius (30-50 for a limb)")->capture_default_str();
  cmd->add_option("--curve-mm", o.curved_amplitude_mm, "Height undulation of the curved surface")->capture_default_str();
  cmd->add_option("--texture", a->texture, "natural, artificial (binary tattoo) or an image FILE")->capture_default_str();
  cmd->add_option("--texture-size-mm", o.texture.file_width_mm, "Physical width of a texture FILE")->capture_default_str();
  cmd->add_option("--tone", o.texture.tone, "Skin tone 1 (light) .. 4 (dark)")->capture_default_str();
  cmd->add_option("--hairs", o.texture.hairs_per_cm2, "Hairs per cm^2 (0: none)")->capture_default_str();
  cmd->add_flag("--probe-moves-hairs", o.texture.probe_moves_hairs,
                "Hairs touched by the transducer face are dragged flat along its travel (natural skin)");
  cmd->add_option("--texel-mm", o.texture.texel_mm, "Texture resolution")->capture_default_str();
  cmd->add_option("--path", a->path, "linear, tilt, rotation, freehand or loop (once round a circle of the length)")->capture_default_str();
  cmd->add_option("--frames", o.path.frames, "Number of frames (0: from --length-mm)")->capture_default_str();
  cmd->add_option("--length-mm", o.path.length_mm, "Scan length (60-120 in the thesis)")->capture_default_str();
  cmd->add_option("--speed", o.path.speed_mm_s, "Probe speed, mm/s")->capture_default_str();
  cmd->add_option("--fps", o.path.fps, "Frame rate")->capture_default_str();
  cmd->add_option("--baseline-mm", o.path.first_baseline_mm, "Travel between frames 0 and 1")->capture_default_str();
  cmd->add_option("--tilt-deg", o.path.tilt_deg, "Tilt amplitude of the tilt path")->capture_default_str();
  cmd->add_option("--rotation-deg", o.path.rotation_deg, "Yaw amplitude of the rotation path")->capture_default_str();
  cmd->add_option("--tremor-mm", o.path.tremor_mm, "Hand tremor amplitude")->capture_default_str();
  cmd->add_option("--exposure", o.camera.exposure_level, "Exposure level 1..4 (x2 per level)")->capture_default_str();
  cmd->add_option("--aperture-mm", o.camera.aperture_mm, "Lens aperture (defocus blur)")->capture_default_str();
  cmd->add_option("--gel-drift", o.camera.gel_drift, "Gel drift over the skin, fraction of the probe's speed")
      ->capture_default_str();
  cmd->add_option("--gel-renewal-s", o.camera.gel_renewal_s, "Time over which the gel film's ripples re-form")
      ->capture_default_str();
  cmd->add_option("--skin-motion-mm", o.camera.skin_motion_mm, "RMS tissue motion (pulse, breathing)")
      ->capture_default_str();
  cmd->add_option("--focus-breathing-mm", o.camera.focus_breathing_mm, "Focus hunting amplitude (0: fixed focus)")
      ->capture_default_str();
  cmd->add_option("--rolling-shutter-ms", o.camera.rolling_shutter_ms,
                  "Sensor row readout time, top to bottom (0: global shutter)")
      ->capture_default_str();
  cmd->add_option("--led-beam", o.camera.led_beam_exponent, "LED beam cos^m exponent (0: uniform)")
      ->capture_default_str();
  cmd->add_option("--scattering-mm", o.texture.scattering_mm, "Subsurface diffusion length of red light")
      ->capture_default_str();
  cmd->add_option("--surface-reflectance", o.texture.surface_reflectance, "Stratum corneum back-scatter")
      ->capture_default_str();
  cmd->add_option("--gain-db", o.ultrasound.gain_db, "Ultrasound gain")->capture_default_str();
  cmd->add_option("--threads", o.threads, "Frames rendered at once (0: all hardware threads); output is the same")
      ->capture_default_str();
  cmd->add_flag("--calibration", o.calibration, "Also write calibration/ checkerboard and single-wall recordings");
  cmd->add_option("--board-square-mm", a->board_square_mm,
                  "Square side of both calibration boards, 9x6 inner corners (intrinsics and tank stand)")
      ->capture_default_str();
  cmd->add_flag("--no-marker", a->no_marker, "No scale marker (the session then has arbitrary scale)");
  cmd->add_option("--marker-mm", o.marker_size_mm, "Side of the marker's square")->capture_default_str();
  cmd->add_option("--preview", a->preview, "Write a contact sheet PNG (raw, CLAHE, ultrasound)");
  return [a, &global] { return run_simulate(*a, global); };
}

}  // namespace skinmap::cli
