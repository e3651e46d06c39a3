// skinmap calibrate camera DIR --out camera.json: intrinsics from a checkerboard recording.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>

#include "engine/calibration/camera_calibration.h"
#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/core/json_fields.h"
#include "engine/io/session_parse.h"
#include "engine/io/session_validate.h"
#include "engine/io/session_write.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

namespace fs = std::filesystem;

struct CameraCalibrateOptions {
  std::string dir;
  std::string out;
  CameraCalibrationOptions calibration;
};

// DIR is a session or its calibration/ folder (shared/spec/cli.md).
fs::path find_calibration_folder(const fs::path& dir) {
  for (const fs::path& candidate : {dir, dir / "calibration"}) {
    std::error_code ec;
    if (fs::is_directory(candidate / "checkerboard", ec) && fs::exists(candidate / "checkerboard.json", ec)) {
      return candidate;
    }
  }
  throw Error(ErrorKind::kInvalidData, "find the checkerboard recording", dir.string(),
              "neither it nor its calibration/ folder holds checkerboard/ and checkerboard.json");
}

CheckerboardSpec read_board(const fs::path& file) {
  ProblemList problems;
  const std::string location = "checkerboard.json";
  const auto document = parse_json_text(read_file_limited(file, 1 << 20), location, problems);
  CheckerboardSpec board;
  if (document) {
    JsonFieldReader reader(*document, location + ":", problems);
    if (auto corners = reader.numbers("inner_corners", Presence::kRequired, 2)) {
      board.inner_cols = static_cast<int>((*corners)[0]);
      board.inner_rows = static_cast<int>((*corners)[1]);
    }
    if (auto square = reader.number_in("square_mm", Presence::kRequired, 1e-3, 1000.0)) board.square_mm = *square;
  }
  if (problems.empty()) {
    if (const std::string bad = board.check(); !bad.empty()) problems.add(location, bad);
  }
  if (!problems.empty()) throw Error(ErrorKind::kInvalidData, "read checkerboard.json", file.string(), problems.to_text());
  return board;
}

int run_camera(const CameraCalibrateOptions& options, const GlobalOptions& global) {
  const fs::path folder = find_calibration_folder(options.dir);
  const CheckerboardSpec board = read_board(folder / "checkerboard.json");
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder / "checkerboard")) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  ProblemList problems;
  std::vector<cv::Mat> images;
  for (const std::string& name : names) {
    const std::string relative = "checkerboard/" + name;
    check_image_file(folder, relative, {ImageRole::kCamera, 0, 0, ""}, BundleLimits{}, true, problems);
    images.push_back(cv::imread((folder / relative).string(), cv::IMREAD_GRAYSCALE));
  }
  if (!problems.empty()) throw Error(ErrorKind::kInvalidData, "read checkerboard views", folder.string(), problems.to_text());
  if (images.empty()) throw Error(ErrorKind::kInvalidData, "read checkerboard views", folder.string(), "no PNG or JPEG views");

  TerminalProgress sink(choose_progress_style(global.json, global.quiet));
  Progress progress(&sink, nullptr);
  const CameraCalibration result = calibrate_camera(images, names, board, options.calibration, progress);
  write_json_file(options.out, calibration_to_json(result));
  if (global.json) {
    print_json_line({{"type", "result"}, {"command", "calibrate camera"}, {"out", options.out},
                     {"rms_px", result.rms_px}, {"K", result.K}, {"distortion", result.distortion},
                     {"warnings", result.warnings}});
  } else {
    const int found = static_cast<int>(std::count_if(result.views.begin(), result.views.end(),
                                                     [](const CalibrationView& v) { return v.found; }));
    std::printf("%s: fx %.2f fy %.2f cx %.2f cy %.2f, k1 %.4f k2 %.4f, RMS %.3f px over %d of %zu views, coverage %.0f%%\n",
                options.out.c_str(), result.K[0], result.K[4], result.K[2], result.K[5], result.distortion[0],
                result.distortion[1], result.rms_px, found, result.views.size(), 100.0 * result.coverage);
    for (const std::string& w : result.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  }
  return kExitOk;
}

}  // namespace

CommandRunner add_calibrate_command(CLI::App& app, const GlobalOptions& global) {
  CLI::App* calibrate = app.add_subcommand("calibrate", "Calibrate the camera or the probe from recordings");
  calibrate->require_subcommand(1);
  auto camera_options = std::make_shared<CameraCalibrateOptions>();
  CLI::App* camera = calibrate->add_subcommand("camera", "Camera intrinsics from a checkerboard recording");
  camera->footer(
      "DIR is a session or its calibration/ folder, holding checkerboard/*.png|jpg and checkerboard.json\n"
      "({\"inner_corners\": [9, 6], \"square_mm\": 0.5}). The output's width, height, K and distortion\n"
      "are a session's camera block; rms_px, coverage, per-view errors and warnings come with them.");
  camera->add_option("DIR", camera_options->dir, "Session folder or its calibration/ folder")->required();
  camera->add_option("--out", camera_options->out, "Where to write camera.json")->required();
  camera->add_flag("--fix-aspect-ratio", camera_options->calibration.fix_aspect_ratio, "Constrain fx = fy");
  camera->add_flag("--zero-tangential", camera_options->calibration.zero_tangential, "Constrain p1 = p2 = 0");
  camera->add_flag("--fix-k3", camera_options->calibration.fix_k3, "Constrain k3 = 0 (few or central views)");
  camera->add_option("--min-views", camera_options->calibration.min_views, "Fewest usable views accepted")
      ->capture_default_str();
  return [camera, camera_options, &global] {
    if (camera->parsed()) return run_camera(*camera_options, global);
    return static_cast<int>(kExitUsage);
  };
}

}  // namespace skinmap::cli
