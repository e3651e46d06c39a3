// skinmap calibrate camera DIR --out camera.json: intrinsics from a checkerboard recording.
// skinmap calibrate ultrasound DIR --camera camera.json --out probe.json: T_camera_image
// from a single-wall recording.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <map>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>

#include "engine/calibration/camera_calibration.h"
#include "engine/calibration/single_wall_measurement.h"
#include "engine/camera/camera_model.h"
#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/core/format.h"
#include "engine/core/json_fields.h"
#include "engine/geometry/rotation.h"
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

struct UltrasoundCalibrateOptions {
  std::string dir;
  std::string camera;
  std::string out;
  std::vector<double> spacing_mm;
  bool plane_only = false;
  UltrasoundCalibrationOptions calibration;
};

// DIR is a session or its calibration/ folder (shared/spec/cli.md); `name` is
// "checkerboard" or "single-wall".
fs::path find_calibration_folder(const fs::path& dir, const std::string& name = "checkerboard") {
  for (const fs::path& candidate : {dir, dir / "calibration"}) {
    std::error_code ec;
    if (fs::is_directory(candidate / name, ec) && fs::exists(candidate / (name + ".json"), ec)) {
      return candidate;
    }
  }
  throw Error(ErrorKind::kInvalidData, "find the " + name + " recording", dir.string(),
              "neither it nor its calibration/ folder holds " + name + "/ and " + name + ".json");
}

void read_board_fields(JsonFieldReader& reader, CheckerboardSpec& board) {
  if (auto corners = reader.numbers("inner_corners", Presence::kRequired, 2)) {
    board.inner_cols = static_cast<int>((*corners)[0]);
    board.inner_rows = static_cast<int>((*corners)[1]);
  }
  if (auto square = reader.number_in("square_mm", Presence::kRequired, 1e-3, 1000.0)) board.square_mm = *square;
}

CheckerboardSpec read_board(const fs::path& file) {
  ProblemList problems;
  const std::string location = "checkerboard.json";
  const auto document = parse_json_text(read_file_limited(file, 1 << 20), location, problems);
  CheckerboardSpec board;
  if (document) {
    JsonFieldReader reader(*document, location + ":", problems);
    read_board_fields(reader, board);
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
                     {"distortion_model", result.distortion_model}, {"aspect_ratio", result.aspect_ratio},
                     {"warnings", result.warnings}});
  } else {
    const int found = static_cast<int>(std::count_if(result.views.begin(), result.views.end(),
                                                     [](const CalibrationView& v) { return v.found; }));
    std::printf("%s: fx %.2f fy %.2f cx %.2f cy %.2f (sd %.2f %.2f %.2f %.2f), k1 %.4f k2 %.4f k3 %.4f, RMS %.3f px over %d of "
                "%zu views, coverage %.0f%%\ndistortion model: %s\naspect ratio: %s\n",
                options.out.c_str(), result.K[0], result.K[4], result.K[2], result.K[5], result.K_sd[0], result.K_sd[1],
                result.K_sd[2], result.K_sd[3], result.distortion[0], result.distortion[1], result.distortion[4],
                result.rms_px, found, result.views.size(), 100.0 * result.coverage, result.distortion_model.c_str(),
                result.aspect_ratio.c_str());
    for (const std::string& w : result.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  }
  return kExitOk;
}


struct SingleWallSetup {
  CheckerboardSpec board;
  double wall_depth_mm = 0.0;
};

SingleWallSetup read_single_wall_setup(const fs::path& file) {
  ProblemList problems;
  const std::string location = "single-wall.json";
  const auto document = parse_json_text(read_file_limited(file, 1 << 20), location, problems);
  SingleWallSetup setup;
  if (document) {
    JsonFieldReader reader(*document, location + ":", problems);
    if (const nlohmann::json* board = reader.object("checkerboard", Presence::kRequired)) {
      JsonFieldReader board_reader(*board, location + ":/checkerboard", problems);
      read_board_fields(board_reader, setup.board);
    }
    if (auto depth = reader.number_in("wall_depth_mm", Presence::kRequired, 0.1, 1000.0)) setup.wall_depth_mm = *depth;
  }
  if (problems.empty()) {
    if (const std::string bad = setup.board.check(); !bad.empty()) problems.add(location + ":/checkerboard", bad);
  }
  if (!problems.empty()) throw Error(ErrorKind::kInvalidData, "read single-wall.json", file.string(), problems.to_text());
  return setup;
}

// camera.json as `calibrate camera` writes it (or any session camera block).
CameraModel read_camera(const fs::path& file) {
  ProblemList problems;
  const std::string location = file.filename().string();
  const auto document = parse_json_text(read_file_limited(file, 1 << 20), location, problems);
  std::optional<double> width, height;
  std::optional<std::vector<double>> K, distortion;
  if (document) {
    JsonFieldReader reader(*document, location + ":", problems);
    width = reader.number_in("width", Presence::kRequired, 1, 100000);
    height = reader.number_in("height", Presence::kRequired, 1, 100000);
    K = reader.numbers("K", Presence::kRequired, 9);
    distortion = reader.numbers("distortion", Presence::kOptional, -1);
  }
  if (!problems.empty() || !width || !height || !K) {
    throw Error(ErrorKind::kInvalidData, "read the camera calibration", file.string(),
                problems.empty() ? "width, height and K are required" : problems.to_text());
  }
  return CameraModel::from_k(*K, distortion ? *distortion : std::vector<double>{}, static_cast<int>(*width),
                             static_cast<int>(*height), location);
}

// The ultrasound pixel spacing: given, or from the session.json next to calibration/.
Eigen::Vector2d find_spacing(const std::vector<double>& given, const fs::path& dir, const fs::path& folder) {
  if (!given.empty()) {
    if (given.size() != 2 || !(given[0] > 0 && given[1] > 0)) {
      throw Error(ErrorKind::kInvalidArgument, "calibrate ultrasound", "--spacing-mm", "need two positive numbers SX SY");
    }
    return {given[0], given[1]};
  }
  for (const fs::path& candidate : {dir / "session.json", folder.parent_path() / "session.json"}) {
    std::error_code ec;
    if (!fs::exists(candidate, ec)) continue;
    ProblemList problems;
    const auto document = parse_json_text(read_file_limited(candidate, 64 << 20), "session.json", problems);
    if (document && document->contains("ultrasound")) {
      JsonFieldReader reader((*document)["ultrasound"], "session.json:/ultrasound", problems);
      if (auto s = reader.numbers("spacing_mm", Presence::kRequired, 2); s && (*s)[0] > 0 && (*s)[1] > 0) {
        return {(*s)[0], (*s)[1]};
      }
    }
    throw Error(ErrorKind::kInvalidData, "read the ultrasound pixel spacing", candidate.string(),
                problems.empty() ? "ultrasound.spacing_mm must be two positive numbers" : problems.to_text());
  }
  throw Error(ErrorKind::kInvalidArgument, "calibrate ultrasound", "--spacing-mm",
              "single-wall.json has no pixel spacing and no session.json was found next to the recording; give "
              "--spacing-mm SX SY");
}

int run_ultrasound(const UltrasoundCalibrateOptions& options, const GlobalOptions& global) {
  const fs::path folder = find_calibration_folder(options.dir, "single-wall");
  const SingleWallSetup setup = read_single_wall_setup(folder / "single-wall.json");
  const CameraModel camera = read_camera(options.camera);
  const Eigen::Vector2d spacing = find_spacing(options.spacing_mm, options.dir, folder);
  const fs::path views_dir = folder / "single-wall";
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(views_dir / "camera")) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  ProblemList problems;
  for (const std::string& name : names) {
    check_image_file(views_dir, "camera/" + name, {ImageRole::kCamera, camera.width(), camera.height(), ""},
                     BundleLimits{}, true, problems);
    const std::string us = "ultrasound/" + fs::path(name).replace_extension(".png").string();
    check_image_file(views_dir, us, {ImageRole::kUltrasound, 0, 0, ""}, BundleLimits{}, true, problems);
  }
  if (!problems.empty()) throw Error(ErrorKind::kInvalidData, "read single-wall views", views_dir.string(), problems.to_text());
  if (names.empty()) throw Error(ErrorKind::kInvalidData, "read single-wall views", views_dir.string(), "no camera views");

  TerminalProgress sink(choose_progress_style(global.json, global.quiet));
  Progress progress(&sink, nullptr);
  progress.begin("measure views", static_cast<std::int64_t>(names.size()));
  std::vector<SingleWallMeasurement> measured;
  std::vector<SingleWallView> views;
  for (const std::string& name : names) {
    progress.check_cancelled();
    const cv::Mat cam = cv::imread((views_dir / "camera" / name).string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat us = cv::imread((views_dir / "ultrasound" / fs::path(name).replace_extension(".png")).string(),
                                  cv::IMREAD_GRAYSCALE);
    measured.push_back(measure_single_wall_view(name, cam, us, camera, setup.board, WallLineOptions{}));
    views.push_back(measured.back().view);
    progress.advance();
  }
  progress.end();
  progress.begin("calibrate", 0);
  UltrasoundCalibrationOptions calibration_options = options.calibration;
  calibration_options.joint = !options.plane_only;
  const UltrasoundCalibration result =
      calibrate_single_wall(views, spacing, setup.wall_depth_mm, calibration_options, &camera, &setup.board);
  progress.end();

  nlohmann::json out = ultrasound_calibration_to_json(result);
  out["wall_depth_mm"] = setup.wall_depth_mm;
  out["spacing_mm"] = {spacing.x(), spacing.y()};
  nlohmann::json view_list = nlohmann::json::array();
  std::vector<std::string> rejected;
  for (std::size_t v = 0; v < measured.size(); ++v) {
    nlohmann::json view = {{"name", measured[v].view.name}, {"usable", measured[v].usable}};
    if (measured[v].usable) {
      view["board_rms_px"] = measured[v].board_rms_px;
      view["line_coverage"] = measured[v].line.coverage;
      view["floor_rms_mm"] = result.view_rms_mm[v];
      view["elevation_deg"] = result.view_elevation_deg[v];
    } else {
      view["reason"] = measured[v].reason;
      rejected.push_back(measured[v].view.name + ": " + measured[v].reason + "; view skipped");
    }
    view_list.push_back(std::move(view));
  }
  out["views"] = std::move(view_list);
  for (const auto& w : out["warnings"]) rejected.push_back(w.get<std::string>());
  out["warnings"] = rejected;
  write_json_file(options.out, out);
  const Eigen::Vector3d aa = angle_axis_from_quaternion(result.camera_from_image.rotation);
  if (global.json) {
    print_json_line({{"type", "result"}, {"command", "calibrate ultrasound"}, {"out", options.out},
                     {"T_camera_image", out["T_camera_image"]}, {"residual_mm", result.rms_mm},
                     {"views_used", result.views_used}, {"warnings", out["warnings"]}});
  } else {
    const Eigen::Vector3d& t = result.camera_from_image.translation;
    const std::string sd = result.covariance.empty()
                               ? std::string("no covariance (singular)")
                               : "sd up to " + format_number(*std::max_element(result.rotation_sd_deg.begin(), result.rotation_sd_deg.end())) +
                                     " deg, " + format_number(*std::max_element(result.translation_sd_mm.begin(), result.translation_sd_mm.end())) + " mm";
    std::printf("%s: rotation %.3f deg about (%.3f %.3f %.3f), translation (%.3f %.3f %.3f) mm; floor residual RMS %.3f "
                "mm, max %.3f mm over %d of %zu views; %s\n",
                options.out.c_str(), rad_to_deg(aa.norm()), aa.norm() > 0 ? aa.x() / aa.norm() : 0.0,
                aa.norm() > 0 ? aa.y() / aa.norm() : 0.0, aa.norm() > 0 ? aa.z() / aa.norm() : 0.0, t.x(), t.y(), t.z(),
                result.rms_mm, result.max_mm, result.views_used, measured.size(), sd.c_str());
    for (const auto& w : out["warnings"]) std::fprintf(stderr, "warning: %s\n", w.get<std::string>().c_str());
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
  const std::map<std::string, AspectRatio> ratios = {
      {"auto", AspectRatio::kAuto}, {"free", AspectRatio::kFree}, {"fix", AspectRatio::kFixed}};
  camera->add_option("--aspect-ratio", camera_options->calibration.aspect_ratio,
                     "fx/fy: auto (fx = fy unless freeing them lowers the residual by over 3 sd), free, or fix "
                     "(fx = fy; default auto)")
      ->transform(CLI::CheckedTransformer(ratios, CLI::ignore_case));
  camera->add_flag_callback("--fix-aspect-ratio",
                            [camera_options] { camera_options->calibration.aspect_ratio = AspectRatio::kFixed; },
                            "Same as --aspect-ratio fix");
  camera->add_flag("--zero-tangential", camera_options->calibration.zero_tangential, "Constrain p1 = p2 = 0");
  const std::map<std::string, DistortionTerm> terms = {
      {"auto", DistortionTerm::kAuto}, {"fit", DistortionTerm::kFit}, {"fix", DistortionTerm::kFix}};
  camera->add_option("--k3", camera_options->calibration.k3,
                     "Radial term k3: auto (fitted only when the views reach the image edges and it is significant), "
                     "fit, or fix at 0 (default auto)")
      ->transform(CLI::CheckedTransformer(terms, CLI::ignore_case));
  camera->add_option("--k2", camera_options->calibration.k2,
                     "Radial term k2: auto (dropped only with k3 and when not significant), fit, or fix (default auto)")
      ->transform(CLI::CheckedTransformer(terms, CLI::ignore_case));
  camera->add_flag_callback("--fix-k3", [camera_options] { camera_options->calibration.k3 = DistortionTerm::kFix; },
                            "Same as --k3 fix");
  camera->add_option("--min-views", camera_options->calibration.min_views, "Fewest usable views accepted")
      ->capture_default_str();
  auto us_options = std::make_shared<UltrasoundCalibrateOptions>();
  CLI::App* ultrasound = calibrate->add_subcommand("ultrasound", "Probe calibration (T_camera_image) from a single-wall recording");
  ultrasound->footer(
      "DIR is a session or its calibration/ folder, holding single-wall/camera/*.png, single-wall/ultrasound/*.png\n"
      "(same names) and single-wall.json ({\"checkerboard\": {...}, \"wall_depth_mm\": d}). Each view's board pose\n"
      "comes from the checkerboard, its floor line from the ultrasound image (ambiguous images are skipped); then\n"
      "every floor point must lie wall_depth_mm below the pattern. probe.json holds T_camera_image (16 numbers,\n"
      "row-major), residual_mm (RMS) and residual_max_mm, the 6x6 covariance and std_dev, per-view figures and warnings.");
  ultrasound->add_option("DIR", us_options->dir, "Session folder or its calibration/ folder")->required();
  ultrasound->add_option("--camera", us_options->camera, "camera.json from `calibrate camera` (width, height, K, distortion)")
      ->required();
  ultrasound->add_option("--out", us_options->out, "Where to write probe.json")->required();
  ultrasound->add_option("--spacing-mm", us_options->spacing_mm,
                         "Ultrasound pixel spacing SX SY in mm (default: the session's ultrasound.spacing_mm)")
      ->expected(2);
  ultrasound->add_flag("--plane-only", us_options->plane_only,
                       "Only the six-unknown plane fit with the board poses held fixed (no joint refinement)");
  ultrasound->add_flag("--refine-intrinsics", us_options->calibration.refine_intrinsics,
                       "Also refine fx, fy, cx, cy, k1, k2 jointly (written under \"camera\")");
  ultrasound->add_option("--min-views", us_options->calibration.min_views, "Fewest usable views accepted")
      ->capture_default_str();
  return [camera, camera_options, ultrasound, us_options, &global] {
    if (camera->parsed()) return run_camera(*camera_options, global);
    if (ultrasound->parsed()) return run_ultrasound(*us_options, global);
    return static_cast<int>(kExitUsage);
  };
}

}  // namespace skinmap::cli
