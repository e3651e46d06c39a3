// Single-wall ultrasound calibration on simulated recordings (issue 6, thesis 4.2.2):
// T_camera_image error against the simulator's true transform, over several recordings
// (seeds), with all 40 views and with random subsets of fewer, at the simulator's
// default tilt range (30 deg) and at 20 deg. Baseline in the same run: the six-unknown
// plane fit with the board poses held fixed (the thesis' formulation); ours adds the
// joint refinement of board poses. Both with the true intrinsics and with those of
// `calibrate camera` on the recording's own checkerboard views (a field-covering,
// tilted session, the simulator's default), whose errors against the true intrinsics
// are reported too. The sensitivity rows set one intrinsic at a time to calibrate
// camera's value (fx, fy fitted apart) with the others true: the single-wall solution
// follows fy/fx, not the common focal length, hence square pixels held by default.
// The error-budget rows swap one measurement for the truth (board poses, floor lines),
// which shows where the error comes from. Boards of 0.5 mm squares (the
// spec's example) are the same-run comparison for the simulator's default boards. The
// independent sample session's single-wall recording (../shared), when present, is
// calibrated against its ground truth.
//
// Usage: bench_us_calibration [--seeds N] [--subsets K] [--floor-sigma-mm S] [--tilt DEG] [--sensitivity 0|1]
//                             [--budget 0|1] [--square-mm MM] [--sample-session DIR] [--results DIR]
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <fstream>
#include <map>
#include <random>
#include <tuple>

#include <opencv2/imgcodecs.hpp>

#include "bench/harness/bench_report.h"
#include "engine/calibration/board_pose.h"
#include "engine/calibration/single_wall_measurement.h"
#include "engine/core/format.h"
#include "engine/geometry/rotation.h"
#include "engine/simulation/simulator.h"

namespace {

using namespace skinmap;
namespace fs = std::filesystem;

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::string name6(int i) {
  char name[32];
  std::snprintf(name, sizeof name, "%06d.png", i);
  return name;
}

// The row (px) at which the true floor crosses `column` of the image at this pose.
double true_floor_row(const Rigid3& pattern_from_image, double depth, double column, double spacing) {
  const double cos_beam = std::max(0.3, pattern_from_image.rotation_matrix()(2, 1));
  return (depth - (pattern_from_image * Eigen::Vector3d(column * spacing, 0, 0)).z()) / cos_beam / spacing;
}

// Mean absolute row error of the extracted floor points against the true floor.
double line_error_px(const WallLine& line, const Rigid3& pattern_from_image, double depth, double spacing) {
  double sum = 0.0;
  for (const Eigen::Vector2d& p : line.points) sum += std::abs(p.y() - true_floor_row(pattern_from_image, depth, p.x(), spacing));
  return line.points.empty() ? 0.0 : sum / static_cast<double>(line.points.size());
}

// The independent sample session's single-wall recording (the intrinsics and pixel
// spacing of its session.json, those it was rendered with) calibrated against its
// ground truth. Skipped, and said so, when ../shared is absent.
void sample_session_rows(const fs::path& session, const UltrasoundCalibrationOptions& calibration_options,
                         bench::BenchReport& report) {
  const fs::path truth_file = session / "ground_truth.json";
  if (!fs::exists(truth_file)) {
    std::printf("sample session %s not found: its rows are skipped\n", session.string().c_str());
    return;
  }
  std::ifstream in(truth_file);
  const nlohmann::json truth = nlohmann::json::parse(in)["calibration"];
  std::ifstream setup_in(session / "calibration/single-wall.json");
  const nlohmann::json setup = nlohmann::json::parse(setup_in);
  std::ifstream session_in(session / "session.json");
  const nlohmann::json session_json = nlohmann::json::parse(session_in);
  const nlohmann::json& camera_block = session_json["camera"];
  const std::vector<double> spacing_mm = session_json["ultrasound"]["spacing_mm"].get<std::vector<double>>();
  const Eigen::Vector2d spacing(spacing_mm.at(0), spacing_mm.at(1));
  const CameraModel camera = CameraModel::from_k(camera_block["K"].get<std::vector<double>>(),
                                                 camera_block["distortion"].get<std::vector<double>>(),
                                                 camera_block["width"].get<int>(), camera_block["height"].get<int>());
  CheckerboardSpec board;
  board.inner_cols = setup["checkerboard"]["inner_corners"][0].get<int>();
  board.inner_rows = setup["checkerboard"]["inner_corners"][1].get<int>();
  board.square_mm = setup["checkerboard"]["square_mm"].get<double>();
  const double depth = setup["wall_depth_mm"].get<double>();
  const Rigid3 true_image = Rigid3::from_row_major16(truth["T_camera_image"].get<std::vector<double>>());
  const std::size_t views = truth["single_wall_T_pattern_camera"].size();
  const WallLineOptions line_options;
  std::vector<SingleWallView> measured;
  double signed_row_error = 0.0;
  int points = 0;
  for (std::size_t i = 0; i < views; ++i) {
    const std::string name = name6(static_cast<int>(i));
    const SingleWallMeasurement m = measure_single_wall_view(
        name, cv::imread((session / "calibration/single-wall/camera" / name).string(), cv::IMREAD_GRAYSCALE),
        cv::imread((session / "calibration/single-wall/ultrasound" / name).string(), cv::IMREAD_GRAYSCALE),
        camera, board, line_options);
    if (!m.usable) continue;
    const Rigid3 pattern_from_image =
        Rigid3::from_row_major16(truth["single_wall_T_pattern_camera"][i].get<std::vector<double>>()) * true_image;
    for (const Eigen::Vector2d& p : m.line.points) {
      signed_row_error += p.y() - true_floor_row(pattern_from_image, depth, p.x(), spacing.y());
      ++points;
    }
    measured.push_back(m.view);
  }
  const UltrasoundCalibration c = calibrate_single_wall(measured, spacing, depth, calibration_options, &camera, &board);
  const std::string label = "sample session, " + std::to_string(measured.size()) + " views, true intrinsics";
  const double deg = rotation_distance_deg(c.camera_from_image, true_image), mm = translation_distance(c.camera_from_image, true_image);
  std::printf("%s: %.3f deg %.3f mm; floor rows %+.3f px from the truth on average\n", label.c_str(), deg, mm,
              points ? signed_row_error / points : 0.0);
  report.add({label + ": rotation error", deg, "deg", "", "against the session's ground truth"});
  report.add({label + ": translation error", mm, "mm", "", ""});
  report.add({label + ": mean signed floor row error", points ? signed_row_error / points : 0.0, "px", "",
              "positive: read deeper than the true floor"});
}

struct Samples {
  std::vector<double> deg, mm, plane_deg, plane_mm, sd_deg, sd_mm, seconds;
  int warned = 0;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double maximum(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }

}  // namespace

int main(int argc, char** argv) {
  int seeds = 8, subsets = 4;
  bool sensitivity_on = true, budget_on = true;
  std::vector<double> tilts = {30.0, 20.0};
  // Both boards' squares (intrinsics recording and tank stand): the simulator's default,
  // and 0.5 mm (the spec's example and the sample sessions') as the same-run comparison.
  const double default_square_mm = sim::CalibrationOptions{}.wall_square_mm;
  std::vector<double> square_sizes = {default_square_mm, 0.5};
  fs::path sample_session = fs::path(SKINMAP_SOURCE_DIR) / ".." / "shared" / "data" / "sessions" / "plane-natural-linear";
  UltrasoundCalibrationOptions calibration_options;
  fs::path results = bench::default_results_dir();
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--seeds") == 0) seeds = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--subsets") == 0) subsets = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--results") == 0) results = argv[i + 1];
    else if (std::strcmp(argv[i], "--tilt") == 0) tilts = {std::atof(argv[i + 1])};
    else if (std::strcmp(argv[i], "--sensitivity") == 0) sensitivity_on = std::atoi(argv[i + 1]) != 0;
    else if (std::strcmp(argv[i], "--square-mm") == 0) square_sizes = {std::atof(argv[i + 1])};
    else if (std::strcmp(argv[i], "--sample-session") == 0) sample_session = argv[i + 1];
    else if (std::strcmp(argv[i], "--budget") == 0) budget_on = std::atoi(argv[i + 1]) != 0;
    else if (std::strcmp(argv[i], "--floor-sigma-mm") == 0) calibration_options.floor_sigma_mm = std::atof(argv[i + 1]);
  }
  if (seeds < 1 || subsets < 1 || square_sizes.empty() || !(square_sizes.front() > 0)) {
    std::fprintf(stderr, "bench_us_calibration: --seeds, --subsets and --square-mm must be positive\n");
    return 2;
  }
  bench::BenchReport report(
      "us_calibration",
      "Single-wall ultrasound calibration (thesis 4.2.2) on simulated recordings (speckle, reverberation, shadowed "
      "floor segments): T_camera_image rotation/translation error against the true transform, median and max over "
      "recordings (seeds) and random view subsets. Baseline: the six-unknown plane fit with board poses held fixed "
      "(thesis formulation), same views; ours: plus the joint refinement of board poses. Error budget: one "
      "measurement swapped for the truth. Rows naming boards of 0.5 mm squares: both boards (intrinsics and tank stand) at the "
      "spec example's size, against the simulator's default boards. Sample session rows: the independent "
      "sample session's own recording against its ground truth.");
  report.set_parameter("board_square_mm_default", default_square_mm);
  report.set_parameter("seeds", seeds);
  report.set_parameter("subsets_per_seed", subsets);
  report.set_parameter("floor_sigma_mm", calibration_options.floor_sigma_mm);
  const CameraModel true_camera = sim::simulated_camera();
  const Rigid3 true_image = sim::simulated_camera_from_image(sim::UltrasoundLook{});
  const Eigen::Vector2d spacing(0.1, 0.1);
  const int views = sim::CalibrationOptions{}.single_wall_views;
  const std::vector<int> counts = {views, 20, 10, 6};

  sample_session_rows(sample_session, calibration_options, report);
  std::vector<std::pair<double, double>> configurations;  // tilt, squares of both boards
  for (const double square_mm : square_sizes) {
    for (const double tilt : tilts) {
      if (square_mm == default_square_mm || tilt == tilts.front()) configurations.emplace_back(tilt, square_mm);
    }
  }
  for (const auto& [tilt, square_mm] : configurations) {
    CheckerboardSpec board;  // the intrinsics recording's and the stand's
    board.square_mm = square_mm;
    const CheckerboardSpec& stand = board;
    std::map<std::string, Samples> samples;
    // Sensitivity: the true intrinsics with one of them set to calibrate camera's value.
    std::map<std::string, Samples> sensitivity;
    std::map<std::string, Samples> budget;  // 40 views, true intrinsics, one measurement swapped for the truth
    double line_err = 0.0, board_deg = 0.0, board_mm = 0.0, measure_s = 0.0;
    // |error| of calibrate camera's fx fy cx cy k1 k2 against the simulator's, its
    // reported fx sd, all averaged over recordings.
    std::array<double, 6> intrinsic_err{};
    double fx_sd = 0.0;
    int measured_views = 0, usable_views = 0;
    for (int seed = 1; seed <= seeds; ++seed) {
      char pattern[] = "/tmp/skinmap-bench-XXXXXX";
      const fs::path work = ::mkdtemp(pattern);
      sim::CalibrationOptions co;
      co.wall_max_tilt_deg = tilt;
      co.square_mm = co.wall_square_mm = square_mm;
      const nlohmann::json gt = sim::write_calibration_recordings(work, true_camera, true_image, co, static_cast<unsigned>(seed));
      const fs::path folder = work / "calibration";
      std::vector<cv::Mat> boards;
      std::vector<std::string> names;
      for (int i = 0; i < co.checkerboard_views; ++i) {
        boards.push_back(cv::imread((folder / "checkerboard" / name6(i)).string(), cv::IMREAD_GRAYSCALE));
        names.push_back(name6(i));
      }
      const CameraCalibration intrinsics = calibrate_camera(boards, names, board, {}, Progress::none());
      const std::array<double, 6> estimate = {intrinsics.K[0], intrinsics.K[4], intrinsics.K[2], intrinsics.K[5],
                                              intrinsics.distortion[0], intrinsics.distortion[1]};
      const std::array<double, 6> truth = {true_camera.fx(), true_camera.fy(), true_camera.cx(), true_camera.cy(),
                                           true_camera.distortion()[0], true_camera.distortion()[1]};
      for (std::size_t k = 0; k < estimate.size(); ++k) intrinsic_err[k] += std::abs(estimate[k] - truth[k]) / seeds;
      fx_sd += intrinsics.K_sd[0] / seeds;
      std::printf("  tilt %.0f seed %d: calibrate camera fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f k2 %.4f, coverage %.2f, %s; %s\n",
                  tilt, seed, estimate[0], estimate[1], estimate[2], estimate[3], estimate[4], estimate[5],
                  intrinsics.coverage, intrinsics.distortion_model.c_str(), intrinsics.aspect_ratio.c_str());
      const CameraModel calibrated = CameraModel::from_k(std::vector<double>(intrinsics.K.begin(), intrinsics.K.end()),
                                                         std::vector<double>(intrinsics.distortion.begin(), intrinsics.distortion.end()),
                                                         intrinsics.width, intrinsics.height);
      for (const bool true_intrinsics : {true, false}) {
        const CameraModel& camera = true_intrinsics ? true_camera : calibrated;
        std::vector<SingleWallView> measured;
        std::vector<Rigid3> real_poses;  // the simulator's pattern_from_camera of each usable view
        for (int i = 0; i < views; ++i) {
          const double start = now_s();
          const SingleWallMeasurement m = measure_single_wall_view(
              name6(i), cv::imread((folder / "single-wall/camera" / name6(i)).string(), cv::IMREAD_GRAYSCALE),
              cv::imread((folder / "single-wall/ultrasound" / name6(i)).string(), cv::IMREAD_GRAYSCALE), camera, stand, {});
          if (true_intrinsics) {
            measure_s += now_s() - start;
            ++measured_views;
            if (m.usable) {
              const Rigid3 real = Rigid3::from_row_major16(gt["single_wall_T_pattern_camera"][static_cast<std::size_t>(i)].get<std::vector<double>>());
              ++usable_views;
              line_err += line_error_px(m.line, real * true_image, co.wall_depth_mm, spacing.y());
              board_deg += rotation_distance_deg(m.view.pattern_from_camera, real);
              board_mm += translation_distance(m.view.pattern_from_camera, real);
            }
          }
          if (m.usable) {
            measured.push_back(m.view);
            real_poses.push_back(Rigid3::from_row_major16(
                gt["single_wall_T_pattern_camera"][static_cast<std::size_t>(i)].get<std::vector<double>>()));
          }
        }
        if (true_intrinsics && budget_on) {
          // Error budget: which measurement's noise the 40-view error comes from. Each
          // variant swaps one measurement for the simulator's truth.
          const auto true_lines = [&](std::vector<SingleWallView> v) {
            for (std::size_t k = 0; k < v.size(); ++k) {
              for (Eigen::Vector2d& p : v[k].line_px) {
                p.y() = true_floor_row(real_poses[k] * true_image, co.wall_depth_mm, p.x(), spacing.y());
              }
            }
            return v;
          };
          const auto true_poses = [&](std::vector<SingleWallView> v) {
            for (std::size_t k = 0; k < v.size(); ++k) v[k].pattern_from_camera = real_poses[k];
            return v;
          };
          UltrasoundCalibrationOptions plane_only = calibration_options;
          plane_only.joint = false;
          const std::vector<std::tuple<std::string, std::vector<SingleWallView>, bool>> variants = {
              {"measured, plane fit", measured, false},
              {"true board poses, plane fit", true_poses(measured), false},
              {"true floor lines, plane fit", true_lines(measured), false},
              {"true floor lines, joint", true_lines(measured), true},
              {"both true, plane fit", true_lines(true_poses(measured)), false}};
          for (const auto& [name, v, joint] : variants) {
            const UltrasoundCalibration c =
                calibrate_single_wall(v, spacing, co.wall_depth_mm, joint ? calibration_options : plane_only, &camera, &stand);
            const Eigen::AngleAxisd e(c.camera_from_image.rotation * true_image.rotation.inverse());
            const Eigen::Vector3d axis_deg = e.angle() * e.axis() * 180.0 / M_PI;
            std::printf("  budget seed %d %-28s %.3f deg (camera x y z %+.3f %+.3f %+.3f) %.3f mm\n", seed, name.c_str(),
                        rotation_distance_deg(c.camera_from_image, true_image), axis_deg.x(), axis_deg.y(), axis_deg.z(),
                        translation_distance(c.camera_from_image, true_image));
            budget[name].deg.push_back(rotation_distance_deg(c.camera_from_image, true_image));
            budget[name].mm.push_back(translation_distance(c.camera_from_image, true_image));
          }
        }
        if (true_intrinsics && sensitivity_on) {
          // The true intrinsics with some set to those of calibrate camera with fx, fy
          // fitted apart (before square pixels were held), the views re-posed from their
          // corners: which intrinsic's error the single-wall solution is sensitive to.
          CameraCalibrationOptions free_aspect;
          free_aspect.aspect_ratio = AspectRatio::kFree;
          const CameraCalibration fitted = calibrate_camera(boards, names, board, free_aspect, Progress::none());
          using Edit = std::function<void(std::array<double, 9>&, std::array<double, 5>&)>;
          const std::array<double, 9> fk = fitted.K;
          const std::array<double, 5> fd = fitted.distortion;
          const double mean_f = 0.5 * (fk[0] + fk[4]);
          const std::vector<std::pair<std::string, Edit>> variants = {
              {"fx", [&](auto& k, auto&) { k[0] = fk[0]; }},
              {"fy", [&](auto& k, auto&) { k[4] = fk[4]; }},
              {"fx and fy at their mean", [&](auto& k, auto&) { k[0] = k[4] = mean_f; }},
              {"fy/fx only", [&](auto& k, auto&) { k[0] *= fk[0] / mean_f, k[4] *= fk[4] / mean_f; }},
              {"cx", [&](auto& k, auto&) { k[2] = fk[2]; }},
              {"cy", [&](auto& k, auto&) { k[5] = fk[5]; }},
              {"k1", [&](auto&, auto& d) { d[0] = fd[0]; }},
              {"all", [&](auto& k, auto& d) { k = fk, d = fd; }}};
          for (const auto& [name, edit] : variants) {
            std::array<double, 9> k = true_camera.k_row_major9();
            std::array<double, 5> d = true_camera.distortion();
            edit(k, d);
            const CameraModel perturbed = CameraModel::from_k(std::vector<double>(k.begin(), k.end()),
                                                              std::vector<double>(d.begin(), d.end()), true_camera.width(),
                                                              true_camera.height());
            std::vector<SingleWallView> reposed = measured;
            for (SingleWallView& v : reposed) {
              if (const auto pose = board_pose_from_corners(v.corners_px, perturbed, stand)) {
                v.pattern_from_camera = pose->camera_from_board.inverse();
              }
            }
            const UltrasoundCalibration c =
                calibrate_single_wall(reposed, spacing, co.wall_depth_mm, calibration_options, &perturbed, &stand);
            Samples& out = sensitivity[name];
            out.deg.push_back(rotation_distance_deg(c.camera_from_image, true_image));
            out.mm.push_back(translation_distance(c.camera_from_image, true_image));
          }
        }
        std::mt19937 rng(static_cast<unsigned>(seed));
        for (const int n : counts) {
          for (int s = 0; s < (n == views ? 1 : subsets); ++s) {
            std::vector<SingleWallView> subset = measured;
            if (n != views) {
              std::shuffle(subset.begin(), subset.end(), rng);
              subset.resize(std::min<std::size_t>(subset.size(), static_cast<std::size_t>(n)));
            }
            Samples& out = samples[std::string(true_intrinsics ? "true" : "calibrated") + " intrinsics, " +
                                   std::to_string(n) + " views"];
            try {
              const double start = now_s();
              const UltrasoundCalibration c = calibrate_single_wall(subset, spacing, co.wall_depth_mm, calibration_options, &camera, &stand);
              out.seconds.push_back(now_s() - start);
              out.deg.push_back(rotation_distance_deg(c.camera_from_image, true_image));
              out.mm.push_back(translation_distance(c.camera_from_image, true_image));
              out.plane_deg.push_back(rotation_distance_deg(c.plane_fit_camera_from_image, true_image));
              out.plane_mm.push_back(translation_distance(c.plane_fit_camera_from_image, true_image));
              out.sd_deg.push_back(c.covariance.empty() ? 1e3 : maximum({c.rotation_sd_deg.begin(), c.rotation_sd_deg.end()}));
              out.sd_mm.push_back(c.covariance.empty() ? 1e3 : maximum({c.translation_sd_mm.begin(), c.translation_sd_mm.end()}));
              out.warned += c.warnings.empty() ? 0 : 1;
              if (n == views) {
                const Eigen::AngleAxisd e(c.camera_from_image.rotation * true_image.rotation.inverse());
                const Eigen::Vector3d axis_deg = e.angle() * e.axis() * 180.0 / M_PI;
                std::printf("  tilt %.0f seed %d %s: %.3f deg (camera x y z %+.3f %+.3f %+.3f) %.3f mm, sd %.3f %.3f %.3f deg "
                            "%.3f %.3f %.3f mm, spread %.1f deg%s\n",
                            tilt, seed, true_intrinsics ? "true" : "calibrated", out.deg.back(), axis_deg.x(), axis_deg.y(),
                            axis_deg.z(), out.mm.back(), c.rotation_sd_deg[0], c.rotation_sd_deg[1], c.rotation_sd_deg[2],
                            c.translation_sd_mm[0], c.translation_sd_mm[1], c.translation_sd_mm[2], c.normal_spread_deg,
                            c.warnings.empty() ? "" : (", warned: " + c.warnings.front()).c_str());
              }
            } catch (const std::exception& e) {
              std::printf("  tilt %.0f seed %d, %d views: %s\n", tilt, seed, n, e.what());
            }
          }
        }
      }
      fs::remove_all(work);
    }
    std::string prefix = "tilt " + std::to_string(static_cast<int>(tilt)) + " deg";
    if (square_mm != default_square_mm) prefix += ", boards of " + format_number(square_mm) + " mm squares";
    for (const auto& [name, s] : sensitivity) {
      const std::string label = prefix + ", 40 views, sensitivity: true intrinsics but " + name + " as fitted with fx, fy free";
      std::printf("%s: rotation median %.3f max %.3f deg, translation median %.3f max %.3f mm\n", label.c_str(), median(s.deg),
                  maximum(s.deg), median(s.mm), maximum(s.mm));
      report.add({label + ": rotation error, median", median(s.deg), "deg", "", "views re-posed from their corners"});
      report.add({label + ": translation error, median", median(s.mm), "mm", "", ""});
    }
    for (const auto& [name, s] : budget) {
      const std::string label = prefix + ", 40 views, true intrinsics, error budget: " + name;
      std::printf("%s: rotation median %.3f max %.3f deg, translation median %.3f max %.3f mm\n", label.c_str(), median(s.deg),
                  maximum(s.deg), median(s.mm), maximum(s.mm));
      report.add({label + ": rotation error, median", median(s.deg), "deg", "", "one measurement swapped for the truth"});
      report.add({label + ": rotation error, max", maximum(s.deg), "deg", "", ""});
      report.add({label + ": translation error, median", median(s.mm), "mm", "", ""});
    }
    std::printf("%s: %d of %d views usable; floor line error %.3f px; board pose error %.3f deg %.3f mm; |fx error| %.2f px "
                "(reported sd %.2f); %.1f ms per view measured\n",
                prefix.c_str(), usable_views, measured_views, line_err / usable_views, board_deg / usable_views,
                board_mm / usable_views, intrinsic_err[0], fx_sd, 1e3 * measure_s / measured_views);
    report.add({prefix + ": usable views", static_cast<double>(usable_views), "views", "", "of " + std::to_string(measured_views)});
    report.add({prefix + ": floor line error", line_err / usable_views, "px", "", "mean absolute row error, 0.1 mm pixels"});
    report.add({prefix + ": board pose rotation error", board_deg / usable_views, "deg", "", "mean over views, true intrinsics"});
    report.add({prefix + ": board pose translation error", board_mm / usable_views, "mm", "", ""});
    report.add({prefix + ": calibrate camera |fx error|", intrinsic_err[0], "px", "", "mean over recordings, true fx 617"});
    report.add({prefix + ": calibrate camera reported fx sd", fx_sd, "px", "", "mean over recordings"});
    report.add({prefix + ": calibrate camera |fy error|", intrinsic_err[1], "px", "", "true 617"});
    report.add({prefix + ": calibrate camera |cx error|", intrinsic_err[2], "px", "", "true 320"});
    report.add({prefix + ": calibrate camera |cy error|", intrinsic_err[3], "px", "", "true 240"});
    report.add({prefix + ": calibrate camera |k1 error|", intrinsic_err[4], "", "", "true -0.05"});
    report.add({prefix + ": calibrate camera |k2 error|", intrinsic_err[5], "", "", "true 0"});
    report.add({prefix + ": measuring a view", measure_s / measured_views, "s", "", "board pose and floor line"});
    for (const bool true_intrinsics : {true, false}) {
      for (const int n : counts) {
        const std::string key = std::string(true_intrinsics ? "true" : "calibrated") + " intrinsics, " + std::to_string(n) + " views";
        const Samples& s = samples[key];
        if (s.deg.empty()) continue;
        const std::string label = prefix + ", " + key;
        std::printf("%-48s rotation median %.3f max %.3f deg, translation median %.3f max %.3f mm | plane fit %.3f/%.3f deg "
                    "%.3f/%.3f mm | sd %.3f deg %.3f mm | %d of %zu warned | %.1f ms\n",
                    label.c_str(), median(s.deg), maximum(s.deg), median(s.mm), maximum(s.mm), median(s.plane_deg),
                    maximum(s.plane_deg), median(s.plane_mm), maximum(s.plane_mm), median(s.sd_deg), median(s.sd_mm), s.warned,
                    s.deg.size(), 1e3 * median(s.seconds));
        const std::string runs = std::to_string(s.deg.size()) + " runs";
        report.add({label + ": plane fit (baseline) rotation error, median", median(s.plane_deg), "deg", "", runs});
        report.add_with_ratio({label + ": rotation error, median", median(s.deg), "deg",
                               label + ": plane fit (baseline) rotation error, median", ""});
        report.add({label + ": rotation error, max", maximum(s.deg), "deg", "", ""});
        report.add({label + ": plane fit (baseline) translation error, median", median(s.plane_mm), "mm", "", ""});
        report.add_with_ratio({label + ": translation error, median", median(s.mm), "mm",
                               label + ": plane fit (baseline) translation error, median", ""});
        report.add({label + ": translation error, max", maximum(s.mm), "mm", "", ""});
        report.add({label + ": predicted largest sd, median", median(s.sd_deg), "deg", "", "from the covariance"});
        report.add({label + ": predicted largest translation sd, median", median(s.sd_mm), "mm", "", ""});
        report.add({label + ": runs with a warning", static_cast<double>(s.warned), "runs", "", "of " + runs});
        report.add({label + ": solve time, median", median(s.seconds), "s", "", "plane fit, covariance and joint refinement"});
      }
    }
  }
  report.write(results);
  return 0;
}
