// skinmap: the command line of shared/spec/cli.md. Each subcommand lives in its own
// *_command.cc; this file only parses and maps outcomes to exit codes.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <map>

#include <opencv2/core/utils/logger.hpp>

#include "engine/core/error.h"
#include "engine/core/log.h"
#include "tools/skinmap/command.h"

int main(int argc, char** argv) {
  using namespace skinmap::cli;
  // Our validators report image problems themselves; OpenCV's own warnings would only
  // repeat them in another voice.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);

  CLI::App app{"SkinMap: camera-based ultrasound probe localization, 3D compounding and realignment"};
  app.set_version_flag("--version", "skinmap 0.1.0");
  app.require_subcommand(0, 1);
  GlobalOptions global;
  app.add_flag("--json", global.json, "Progress and the result as JSON lines on stdout");
  app.add_flag("-q,--quiet", global.quiet, "No progress bar");
  std::string log_level = "warning";
  app.add_option("--log-level", log_level, "debug, info, warning or error")
      ->check(CLI::IsMember({"debug", "info", "warning", "error"}))
      ->capture_default_str();

  std::map<std::string, CommandRunner> runners;
  runners["validate"] = add_validate_command(app, global);
  runners["simulate"] = add_simulate_command(app, global);
  runners["calibrate"] = add_calibrate_command(app, global);
  runners["reconstruct"] = add_reconstruct_command(app, global);
  runners["features"] = add_features_command(app, global);
  runners["compound"] = add_compound_command(app, global);
  runners["reslice"] = add_reslice_command(app, global);
  runners["relocalize"] = add_relocalize_command(app, global);
  runners["serve"] = add_serve_command(app, global);
  runners["clinic"] = add_clinic_command(app, global);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "skinmap: %s (see skinmap --help)\n", e.what());
    return kExitUsage;
  }
  const std::map<std::string, skinmap::LogLevel> levels = {{"debug", skinmap::LogLevel::kDebug},
                                                           {"info", skinmap::LogLevel::kInfo},
                                                           {"warning", skinmap::LogLevel::kWarning},
                                                           {"error", skinmap::LogLevel::kError}};
  skinmap::set_log_level(levels.at(log_level));
  if (global.json) skinmap::set_log_sink(skinmap::json_stderr_sink());

  const auto chosen = app.get_subcommands();
  if (chosen.empty()) {
    std::fprintf(stderr, "%s", app.help().c_str());
    return kExitUsage;
  }
  try {
    return runners.at(chosen.front()->get_name())();
  } catch (const skinmap::Error& e) {
    std::fprintf(stderr, "skinmap %s: %s\n", chosen.front()->get_name().c_str(), e.what());
    return e.kind() == skinmap::ErrorKind::kInvalidArgument ? kExitUsage : kExitFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinmap %s: unexpected error: %s\n", chosen.front()->get_name().c_str(), e.what());
    return kExitFailure;
  }
}
