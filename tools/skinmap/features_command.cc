// skinmap features SESSION: the thesis' feature-quality study on a session.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "engine/core/error.h"
#include "engine/features/feature_study.h"
#include "engine/io/session_bundle.h"
#include "engine/io/session_write.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

struct FeaturesCommandOptions {
  std::string bundle;
  std::string channels = "Y,I,Q,R,G,B,H,S,V";
  bool clahe_only = false;
  std::string json_out;
  std::string plot;
  std::string mutual = "on";
  FeatureStudyOptions study;
};

int run_features(FeaturesCommandOptions& options, const GlobalOptions& global) {
  options.study.channels.clear();
  std::stringstream list(options.channels);
  for (std::string name; std::getline(list, name, ',');) {
    const auto channel = grey_channel_from_string(name);
    if (!channel) throw Error(ErrorKind::kInvalidArgument, "parse --channels", name, "not one of Y I Q R G B H S V");
    options.study.channels.push_back(*channel);
  }
  options.study.with_and_without_clahe = !options.clahe_only;
  options.study.matching.mutual = options.mutual == "on";
  TerminalProgress sink(choose_progress_style(global.json, global.quiet));
  CancelToken cancel;
  Progress progress(&sink, &cancel);
  SessionBundle bundle = SessionBundle::open(options.bundle, {}, progress);
  BundleCameraFrames frames(bundle);
  const auto rows = run_feature_study(frames, camera_model(bundle.session()), options.study, progress);
  if (!options.json_out.empty()) write_json_file(options.json_out, feature_study_to_json(rows));
  if (!options.plot.empty()) write_png(options.plot, feature_study_plot(rows));
  if (global.json) {
    print_json_line({{"type", "result"}, {"command", "features"}, {"rows", feature_study_to_json(rows)}});
  } else {
    std::printf("%s", feature_study_table(rows).c_str());
  }
  return kExitOk;
}

}  // namespace

CommandRunner add_features_command(CLI::App& app, const GlobalOptions& global) {
  auto options = std::make_shared<FeaturesCommandOptions>();
  CLI::App* cmd = app.add_subcommand("features", "Feature-quality study: SIFT correspondences and inliers per channel");
  cmd->footer(
      "Over frame pairs PAIR_STEP frames apart: SIFT correspondences (ratio test), five-point RANSAC\n"
      "inliers at the threshold (2 px as in the thesis) and the inlier ratio, mean +- std, per grey\n"
      "channel, with and without CLAHE. Prints a markdown table.");
  cmd->add_option("BUNDLE", options->bundle, "Session folder, or a .tar, .tar.gz or .zip of one")->required();
  cmd->add_option("--channels", options->channels, "Comma-separated grey channels")->capture_default_str();
  cmd->add_flag("--clahe-only", options->clahe_only, "Skip the runs without CLAHE");
  cmd->add_option("--pair-step", options->study.pair_step, "Frames between the frames of a pair")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--pairs", options->study.max_pairs, "Most pairs")->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--threshold-px", options->study.ransac.threshold_px, "RANSAC inlier threshold")->capture_default_str();
  cmd->add_option("--ratio", options->study.matching.ratio, "Lowe's ratio test: best below RATIO x second best")
      ->check(CLI::Range(0.1, 1.0))
      ->capture_default_str();
  cmd->add_option("--mutual", options->mutual, "Also require the match to be best both ways")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  cmd->add_option("--contrast-threshold", options->study.features.sift.contrast_threshold,
                  "SIFT's contrast threshold, OpenCV's scale (lower keeps weaker extrema)")
      ->check(CLI::Range(1e-4, 0.99))
      ->capture_default_str();
  cmd->add_option("--out-json", options->json_out, "Also write the rows as JSON");
  cmd->add_option("--plot", options->plot, "Also write bar charts as PNG");
  return [options, &global] { return run_features(*options, global); };
}

}  // namespace skinmap::cli
