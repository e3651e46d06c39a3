// skinmap relocalize --map DIR --session BUNDLE --out DIR2: the frames of a later
// session localised in the world frame of an earlier skin map.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <thread>

#include "engine/pipelines/relocalization.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

struct RelocalizeCommandOptions {
  std::string map;
  std::string session;
  std::string out;
  std::string criterion = "distinct";
  std::string descriptors = "rootsift";
  RelocalizationOptions relocalization;
};

int run_relocalize(RelocalizeCommandOptions& options, const GlobalOptions& global) {
  TerminalProgress sink(choose_progress_style(global.json, global.quiet));
  CancelToken cancel;
  Progress progress(&sink, &cancel);
  options.relocalization.retrieval.criterion =
      options.criterion == "thesis" ? RetrievalCriterion::kThesis : RetrievalCriterion::kDistinctPointRatio;
  options.relocalization.retrieval.root_sift = options.descriptors == "rootsift";
  SessionBundle bundle = SessionBundle::open(options.session, {}, progress);
  const RelocalizationSummary summary =
      relocalize_session(bundle, options.map, options.relocalization, options.out, progress);
  if (global.json) {
    print_json_line({{"type", "result"}, {"command", "relocalize"}, {"out", options.out},
                     {"frames", summary.frames}, {"tracked", summary.tracked}, {"by_retrieval", summary.retrieved},
                     {"mean_precision", summary.mean_precision}, {"mean_recall", summary.mean_recall},
                     {"scale", summary.metric ? "metric" : "arbitrary"}});
  } else {
    std::printf("%s: %zu of %zu frames localised in the map (%zu by retrieval alone; precision %.3f, recall %.3f); "
                "wrote poses.json, report.json\n",
                options.out.c_str(), summary.tracked, summary.frames, summary.retrieved, summary.mean_precision,
                summary.mean_recall);
  }
  return summary.tracked > 0 ? kExitOk : kExitFailure;
}

}  // namespace

CommandRunner add_relocalize_command(CLI::App& app, const GlobalOptions& global) {
  auto options = std::make_shared<RelocalizeCommandOptions>();
  options->relocalization.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  CLI::App* cmd = app.add_subcommand("relocalize", "Localise a later session in an earlier skin map");
  cmd->footer(
      "Reads MAP/skin_map.bin (written by `skinmap reconstruct`), writes OUT/poses.json in the map's world\n"
      "frame and OUT/report.json with, per frame, the precision and recall of the correspondences\n"
      "retrieved from the map (thesis table 6.2). Exit code 1 when no frame could be localised.");
  cmd->add_option("--map", options->map, "Output folder of the earlier reconstruction")->required();
  cmd->add_option("--session", options->session, "The later session: a folder, or a .tar, .tar.gz or .zip")->required();
  cmd->add_option("--out", options->out, "Output folder")->required();
  cmd->add_option("--criterion", options->criterion,
                  "Descriptor acceptance: distinct (ratio to the nearest other point) or thesis (2.18-2.19)")
      ->check(CLI::IsMember({"distinct", "thesis"}))
      ->capture_default_str();
  cmd->add_option("--ratio", options->relocalization.retrieval.ratio, "Ratio for the distinct criterion")
      ->capture_default_str();
  cmd->add_option("--descriptors", options->descriptors,
                  "Descriptor space of the search: rootsift (Hellinger distance) or sift (plain, as the thesis)")
      ->check(CLI::IsMember({"rootsift", "sift"}))
      ->capture_default_str();
  cmd->add_option("--checks", options->relocalization.retrieval.checks,
                  "kd-tree leaves visited per query (more: nearer exact neighbours, slower)")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  cmd->add_flag("!--no-covisibility-vote", options->relocalization.retrieval.vote.enabled,
                "Keep every correspondence the descriptors accept, not only those on skin seen from the best-voted "
                "keyframe's neighbourhood");
  cmd->add_flag("!--no-tracking", options->relocalization.track_between_frames,
                "Only retrieval: leave frames it cannot place untracked");
  cmd->add_option("--threads", options->relocalization.threads, "Feature extraction threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  return [options, &global] { return run_relocalize(*options, global); };
}

}  // namespace skinmap::cli
