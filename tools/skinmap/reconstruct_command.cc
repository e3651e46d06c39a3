// skinmap reconstruct BUNDLE --out DIR [--method auto|planar|slam] [--fusion on|off]:
// probe poses for every frame, and the spec's outputs.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <thread>

#include "engine/core/error.h"
#include "engine/pipelines/reconstruction.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

struct ReconstructCommandOptions {
  std::string bundle;
  std::string out;
  std::string method = "auto";
  std::string fusion = "off";
  std::string probe_contact = "off";
  std::string grey = "Y";
  bool loop_closure = true;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  SessionReconstructionOptions reconstruction;
};

int run_reconstruct(ReconstructCommandOptions& options, const GlobalOptions& global) {
  TerminalProgress sink(choose_progress_style(global.json, global.quiet));
  CancelToken cancel;
  Progress progress(&sink, &cancel);
  options.reconstruction.fusion = options.fusion == "on";
  if (options.reconstruction.fusion && options.method == "planar") {
    throw Error(ErrorKind::kInvalidArgument, "reconstruct", "--fusion on",
                "pose fusion refines skin SLAM poses; use --method auto or slam with --fusion on");
  }
  options.reconstruction.method = options.method == "planar" ? ReconstructionMethod::kPlanar
                                  : options.method == "slam" ? ReconstructionMethod::kSlam
                                                             : ReconstructionMethod::kAuto;
  options.reconstruction.planar.features.grey = *grey_channel_from_string(options.grey);
  options.reconstruction.slam.features.grey = options.reconstruction.planar.features.grey;
  options.reconstruction.slam.features.clahe = options.reconstruction.planar.features.clahe;
  options.reconstruction.volume.threads = options.threads;
  options.reconstruction.slam.threads = options.threads;
  options.reconstruction.slam.loop_closure.enabled = options.loop_closure;
  options.reconstruction.slam.contact.enabled = options.probe_contact == "on";
  SessionBundle bundle = SessionBundle::open(options.bundle, {}, progress);
  const ReconstructionSummary summary = reconstruct_session(bundle, options.reconstruction, options.out, progress);
  const nlohmann::json* fusion = nullptr;
  if (auto it = summary.report.extra.find("fusion"); it != summary.report.extra.end() && it->value("enabled", false)) {
    fusion = &*it;
  }
  if (global.json) {
    nlohmann::json result = {{"type", "result"}, {"command", "reconstruct"}, {"out", options.out}, {"method", summary.method},
                             {"frames", summary.frames}, {"tracked", summary.tracked},
                             {"scale", summary.metric ? "metric" : "arbitrary"}};
    if (fusion) result["fused"] = (*fusion)["fused"];
    print_json_line(result);
  } else {
    const bool slam = summary.method == "slam";
    std::printf("%s: %zu of %zu frames tracked (%s method, %s scale); wrote poses.json, report.json%s%s\n",
                options.out.c_str(), summary.tracked, summary.frames, summary.method.c_str(),
                summary.metric ? "metric" : "arbitrary", summary.tracked > 0 ? ", volume.mha" : "",
                slam && summary.tracked > 0 ? ", skin_map.bin" : "");
    if (fusion) {
      const std::string skipped = (*fusion)["skipped"].get<std::string>();
      std::printf("pose fusion: %d frames fused, %d kept camera-only%s%s\n", (*fusion)["fused"].get<int>(),
                  (*fusion)["kept_camera_only"].get<int>(), skipped.empty() ? "" : "; skipped: ", skipped.c_str());
    }
  }
  return summary.tracked > 0 ? kExitOk : kExitFailure;
}

}  // namespace

CommandRunner add_reconstruct_command(CLI::App& app, const GlobalOptions& global) {
  auto options = std::make_shared<ReconstructCommandOptions>();
  CLI::App* cmd = app.add_subcommand("reconstruct", "Probe poses for every frame of a session, and the outputs");
  cmd->footer(
      "Writes DIR/poses.json (one entry per input frame; tracked: false where a frame could not be\n"
      "localised) and DIR/report.json (per-frame matches, inliers, errors, stage times).\n"
      "Skin SLAM (auto, slam) also writes DIR/skin_map.bin for `skinmap relocalize`; planar assumes\n"
      "near-planar skin. The scale is metric when the session has a marker block and the marker is\n"
      "found in views with enough parallax, arbitrary otherwise.\n"
      "--fusion on refines each SLAM pose with a constant-velocity prior and the regularity of\n"
      "consecutive ultrasound images (thesis 2.3; metric sessions only); a pose is kept camera-only\n"
      "where the fused one would leave the camera's covariance. report.json then has a fusion block.");
  cmd->add_option("BUNDLE", options->bundle, "Session folder, or a .tar, .tar.gz or .zip of one")->required();
  cmd->add_option("--out", options->out, "Output folder")->required();
  cmd->add_option("--method", options->method, "auto, planar or slam")
      ->check(CLI::IsMember({"auto", "planar", "slam"}))
      ->capture_default_str();
  cmd->add_option("--fusion", options->fusion, "Bayesian pose fusion: on or off")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  cmd->add_option("--fusion-prior-mm", options->reconstruction.fusion_options.prior_translation_mm,
                  "Fusion: 1-sigma of the frame-to-frame change of translation, mm (0: measured on the session)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--fusion-prior-deg", options->reconstruction.fusion_options.prior_rotation_deg,
                  "Fusion: 1-sigma of the frame-to-frame change of rotation, deg (0: measured)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--fusion-us-grey", options->reconstruction.fusion_options.ultrasound_grey,
                  "Fusion: scale of the ultrasound intensity differences, grey levels (0: measured)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--grey", options->grey, "Grey channel for features: Y I Q R G B H S V")
      ->check([](const std::string& v) { return grey_channel_from_string(v) ? "" : "unknown channel " + v; })
      ->capture_default_str();
  cmd->add_option("--clahe-clip", options->reconstruction.planar.features.clahe.clip_limit, "CLAHE clip limit")
      ->capture_default_str();
  cmd->add_option("--min-inliers", options->reconstruction.planar.min_inliers,
                  "Planar: fewest homography inliers for a tracked frame")
      ->capture_default_str();
  cmd->add_option("--probe-contact", options->probe_contact,
                  "Skin SLAM with a marker: a last global adjustment holding the transducer face on the mapped skin "
                  "(report.json's probe_contact block): on or off")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  cmd->add_flag("!--no-loop-closure", options->loop_closure, "Skin SLAM without loop closure (the thesis' scheme)");
  cmd->add_option("--threads", options->threads, "Feature, bundle adjustment and compounding threads (the volume does not depend on it)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_flag("!--no-reanchor", options->reconstruction.planar.reanchor,
                "Use the marker only where tracking starts (the thesis' scheme)");
  cmd->add_option("--slam-stream", options->reconstruction.slam.stream,
                  "Skin SLAM's frame features: klt (SIFT on keyframes, Lucas-Kanade between, on a thread of its own) "
                  "or sift (SIFT on every frame)")
      ->transform(CLI::CheckedTransformer(std::map<std::string, FrameStreamKind>{
          {"sift", FrameStreamKind::kSiftEveryFrame}, {"klt", FrameStreamKind::kTrackedKeyframes}}))
      ->default_str(to_string(SlamOptions{}.stream));
  cmd->add_option("--front-end", options->reconstruction.planar.front_end,
                  "Planar: sift (SIFT every frame, the default) or klt (SIFT keyframes, Lucas-Kanade between)")
      ->transform(CLI::CheckedTransformer(
          std::map<std::string, PlanarFrontEnd>{{"sift", PlanarFrontEnd::kSift}, {"klt", PlanarFrontEnd::kKlt}}));
  return [options, &global] { return run_reconstruct(*options, global); };
}

}  // namespace skinmap::cli
