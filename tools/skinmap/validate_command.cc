// skinmap validate BUNDLE: every problem of a session bundle, one per line.
#include <CLI/CLI.hpp>

#include <cstdio>

#include "engine/core/error.h"
#include "engine/io/session_bundle.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

struct ValidateOptions {
  std::string bundle;
  bool headers_only = false;
  std::string scratch_dir;
  BundleLimits limits;
  std::uint64_t max_total_mb = 0;
  std::uint64_t max_entry_mb = 0;
};

std::string summary_line(const BundleCheck& check) {
  const Session& s = *check.session;
  std::string line = std::to_string(s.frames.size()) + " frames, camera " + std::to_string(s.camera.width) + "x" +
                     std::to_string(s.camera.height) + (s.camera_video.empty() ? "" : " (video)") + ", ultrasound " +
                     std::to_string(s.ultrasound.width) + "x" + std::to_string(s.ultrasound.height) +
                     (s.ultrasound_video.empty() ? "" : " (video)");
  line += s.marker ? ", marker " + std::to_string(s.marker->size_mm).substr(0, 4) + " mm" : ", no marker (arbitrary scale)";
  if (check.ground_truth) line += ", ground truth";
  return line;
}

int run_validate(const ValidateOptions& options, const GlobalOptions& global) {
  BundleOptions bundle_options;
  bundle_options.limits = options.limits;
  if (options.max_total_mb > 0) bundle_options.limits.max_total_bytes = options.max_total_mb << 20;
  if (options.max_entry_mb > 0) bundle_options.limits.max_entry_bytes = options.max_entry_mb << 20;
  bundle_options.decode_images = !options.headers_only;
  bundle_options.scratch_dir = options.scratch_dir;
  if (const std::string bad = bundle_options.limits.check(); !bad.empty()) {
    std::fprintf(stderr, "skinmap validate: invalid limit: %s\n", bad.c_str());
    return kExitUsage;
  }
  TerminalProgress sink(choose_progress_style(global.json, global.quiet));
  CancelToken cancel;
  Progress progress(&sink, &cancel);
  const BundleCheck check = validate_bundle(options.bundle, bundle_options, progress);

  if (global.json) {
    nlohmann::json problems = nlohmann::json::array();
    for (const Problem& p : check.problems) problems.push_back({{"location", p.location}, {"message", p.message}});
    nlohmann::json result = {{"type", "result"}, {"command", "validate"}, {"bundle", options.bundle},
                             {"ok", check.ok()}, {"problems", problems}};
    if (check.session) result["frames"] = check.session->frames.size();
    print_json_line(result);
  } else if (check.ok()) {
    std::printf("%s: valid session bundle: %s\n", options.bundle.c_str(), summary_line(check).c_str());
  } else {
    for (const Problem& p : check.problems) std::printf("%s\n", p.to_string().c_str());
    std::fprintf(stderr, "skinmap validate: %s has %zu problem%s\n", options.bundle.c_str(), check.problems.size(),
                 check.problems.size() == 1 ? "" : "s");
  }
  return check.ok() ? kExitOk : kExitFailure;
}

}  // namespace

CommandRunner add_validate_command(CLI::App& app, const GlobalOptions& global) {
  auto options = std::make_shared<ValidateOptions>();
  CLI::App* cmd = app.add_subcommand("validate", "Check a session bundle against the session format (v1)");
  cmd->footer(
      "Prints every problem, one per line, as LOCATION: MESSAGE (a file inside the bundle or\n"
      "a JSON path like session.json:/camera/K/0). Exit code 0: valid; 1: problems; 2: usage.");
  cmd->add_option("BUNDLE", options->bundle, "Session folder, or a .tar, .tar.gz or .zip of one")->required();
  cmd->add_flag("--headers-only", options->headers_only, "Check image headers without decoding every frame");
  cmd->add_option("--scratch", options->scratch_dir, "Folder for extracting archives (default: system temp)");
  cmd->add_option("--max-entries", options->limits.max_entries, "Most archive entries accepted")
      ->capture_default_str();
  cmd->add_option("--max-total-mb", options->max_total_mb, "Most uncompressed MiB accepted (default 16384)");
  cmd->add_option("--max-entry-mb", options->max_entry_mb, "Most MiB for one file (default 4096)");
  cmd->add_option("--max-image-side", options->limits.max_image_side, "Longest image side accepted")
      ->capture_default_str();
  cmd->add_option("--max-image-pixels", options->limits.max_image_pixels, "Most pixels in one image accepted")
      ->capture_default_str();
  cmd->add_option("--max-frames", options->limits.max_frames, "Most frames accepted")->capture_default_str();
  return [options, &global] { return run_validate(*options, global); };
}

}  // namespace skinmap::cli
