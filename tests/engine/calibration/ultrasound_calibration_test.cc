#include "engine/calibration/ultrasound_calibration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>

#include <opencv2/imgcodecs.hpp>

#include "engine/calibration/board_pose.h"
#include "engine/calibration/camera_calibration.h"
#include "engine/calibration/single_wall_measurement.h"
#include "engine/core/progress.h"
#include "engine/core/error.h"
#include "engine/geometry/rotation.h"
#include "engine/simulation/simulator.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;
const Eigen::Vector2d kSpacing(0.1, 0.1);
constexpr double kDepth = 15.0;

Rigid3 rig() { return sim::simulated_camera_from_image(sim::UltrasoundLook{}); }

// Views whose floor points lie exactly on the plane: the camera tilted up to
// `max_tilt_deg` in any direction over the pattern, at 22-29 mm.
std::vector<SingleWallView> exact_views(int count, double max_tilt_deg, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<SingleWallView> views;
  while (static_cast<int>(views.size()) < count) {
    const double tilt = deg_to_rad(max_tilt_deg) * uni(rng), dir = 2 * kPi * uni(rng), yaw = deg_to_rad(40) * (2 * uni(rng) - 1);
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(dir), std::sin(dir), 0)) *
                               Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())).toRotationMatrix();
    const Rigid3 camera_from_pattern = Rigid3::from_rotation_matrix(R, Eigen::Vector3d(0, 0, 22 + 7 * uni(rng)));
    SingleWallView v;
    v.name = std::to_string(views.size());
    v.pattern_from_camera = camera_from_pattern.inverse();
    const Rigid3 pattern_from_image = v.pattern_from_camera * rig();
    const Eigen::Matrix3d P = pattern_from_image.rotation_matrix();
    for (int c = 0; c < 300; c += 10) {
      const double range = (kDepth - (pattern_from_image * Eigen::Vector3d(c * 0.1, 0, 0)).z()) / P(2, 1);
      v.line_px.emplace_back(c, range / 0.1);
    }
    views.push_back(std::move(v));
  }
  return views;
}

TEST(UltrasoundCalibration, ExactFloorPointsGiveTheTransformBack) {
  UltrasoundCalibrationOptions o;
  const UltrasoundCalibration c = calibrate_single_wall(exact_views(12, 20.0, 1), kSpacing, kDepth, o);
  EXPECT_LT(rotation_distance_deg(c.camera_from_image, rig()), 1e-6);
  EXPECT_LT(translation_distance(c.camera_from_image, rig()), 1e-6);
  EXPECT_LT(c.rms_mm, 1e-6);
  EXPECT_EQ(c.views_used, 12);
  ASSERT_EQ(c.covariance.size(), 36u);
  EXPECT_GT(c.normal_spread_deg, 6.0);
}

TEST(UltrasoundCalibration, PosesThatOnlyTurnAboutTheFloorNormalAreReportedAsDegenerate) {
  const UltrasoundCalibration c = calibrate_single_wall(exact_views(12, 0.0, 2), kSpacing, kDepth, {});
  ASSERT_FALSE(c.warnings.empty());
  EXPECT_NE(c.warnings.front().find("too alike"), std::string::npos) << c.warnings.front();
  EXPECT_LT(c.normal_spread_deg, 1e-6);
  // The floor still fits: the unconstrained directions slide along it.
  EXPECT_LT(c.rms_mm, 1e-6);
}

// Views tilted in elevation to one side only leave the rotation about the transducer's
// axis entangled with the echo's depth bias: warned about, with the counts; the same
// number of views tilted both ways is not.
TEST(UltrasoundCalibration, ElevationalTiltsToOneSideOnlyAreWarnedAbout) {
  const auto elevation_deg = [](const SingleWallView& v) {
    return rad_to_deg(std::asin((v.pattern_from_camera * rig()).rotation_matrix()(2, 2)));
  };
  std::vector<SingleWallView> one_sided, both;
  for (const SingleWallView& v : exact_views(120, 30.0, 7)) {
    if (elevation_deg(v) > -2.0 && one_sided.size() < 30) one_sided.push_back(v);
    if (both.size() < 30) both.push_back(v);
  }
  ASSERT_EQ(one_sided.size(), 30u);
  const auto warns = [](const UltrasoundCalibration& c) {
    return std::any_of(c.warnings.begin(), c.warnings.end(),
                       [](const std::string& w) { return w.find("mostly one way") != std::string::npos; });
  };
  const UltrasoundCalibration lopsided = calibrate_single_wall(one_sided, kSpacing, kDepth, {});
  EXPECT_TRUE(warns(lopsided));
  EXPECT_EQ(lopsided.views_tilted_below, 0);
  EXPECT_GE(lopsided.views_tilted_above, 3);
  EXPECT_NEAR(lopsided.view_elevation_deg[0], elevation_deg(one_sided[0]), 1e-6);
  const UltrasoundCalibration balanced = calibrate_single_wall(both, kSpacing, kDepth, {});
  EXPECT_FALSE(warns(balanced)) << balanced.views_tilted_below << " below, " << balanced.views_tilted_above << " above";
  EXPECT_GE(std::min(balanced.views_tilted_below, balanced.views_tilted_above), 3);
  UltrasoundCalibrationOptions bad;
  bad.elevation_side_deg = -1.0;
  EXPECT_FALSE(bad.check().empty());
}

TEST(UltrasoundCalibration, TooFewViewsWithALineIsAnError) {
  std::vector<SingleWallView> views = exact_views(8, 20.0, 3);
  for (std::size_t i = 0; i < 4; ++i) views[i].line_px.clear();
  try {
    calibrate_single_wall(views, kSpacing, kDepth, {});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("4 of 8 views"), std::string::npos) << e.what();
  }
}

// The whole chain on simulated recordings of 40 views with varied tilt (up to 30 degrees):
// board poses from the images, floor lines, plane fit and joint refinement. Three
// recordings, the first the hardest of bench_us_calibration's 16 (0.42 deg there): the
// median meets the target, and every error lies within 4.5 of the solver's own sd (the
// covariance is optimistic on the worst recordings, by up to ~4x, as the bench shows).
TEST(UltrasoundCalibration, SimulatedRecordingsAreCalibratedToTheTargetInTheMedian) {
  std::vector<double> degs, mms;
  for (const unsigned seed : {11u, 12u, 13u}) {
    testing::TempDir dir;
    sim::CalibrationOptions o;
    o.checkerboard_views = 3;
    o.single_wall_views = 40;  // the thesis' count
    o.wall_max_tilt_deg = 30.0;
    o.wall_ambiguous_views = 1;
    const CameraModel camera = sim::simulated_camera();
    sim::write_calibration_recordings(dir.path(), camera, rig(), o, seed);
    CheckerboardSpec board;  // the tank stand's
    board.square_mm = o.wall_square_mm;
    std::vector<SingleWallView> views;
    int usable = 0;
    for (int i = 0; i < o.single_wall_views; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "%06d.png", i);
      const fs::path base = dir / "calibration/single-wall";
      const SingleWallMeasurement m = measure_single_wall_view(
          name, cv::imread((base / "camera" / name).string(), cv::IMREAD_GRAYSCALE),
          cv::imread((base / "ultrasound" / name).string(), cv::IMREAD_GRAYSCALE), camera, board, {});
      usable += m.usable ? 1 : 0;
      if (!m.usable) std::printf("[ measure ] seed %u view %d skipped: %s\n", seed, i, m.reason.c_str());
      views.push_back(m.view);
    }
    EXPECT_EQ(usable, 39) << "all but the ambiguous view";
    const UltrasoundCalibration c = calibrate_single_wall(views, kSpacing, kDepth, {}, &camera, &board);
    const double deg = rotation_distance_deg(c.camera_from_image, rig()), mm = translation_distance(c.camera_from_image, rig());
    const double sd_deg = *std::max_element(c.rotation_sd_deg.begin(), c.rotation_sd_deg.end());
    const double sd_mm = std::sqrt(c.covariance[21] + c.covariance[28] + c.covariance[35]);
    std::printf("[ measure ] seed %u: error %.3f deg %.3f mm (plane fit %.3f deg %.3f mm); sd %.3f deg %.3f mm; rms %.3f mm\n",
                seed, deg, mm, rotation_distance_deg(c.plane_fit_camera_from_image, rig()),
                translation_distance(c.plane_fit_camera_from_image, rig()), sd_deg, sd_mm, c.rms_mm);
    EXPECT_TRUE(c.joint_refined);
    EXPECT_LT(deg, 4.5 * sd_deg);
    EXPECT_LT(mm, 4.5 * sd_mm);
    EXPECT_LT(c.rms_mm, 0.1);
    degs.push_back(deg);
    mms.push_back(mm);

    if (seed == 11u) {  // a view's pose from its corners alone is the one measured from its image
      ASSERT_EQ(views[0].corners_px.size(), 54u);
      const std::optional<BoardPose> again = board_pose_from_corners(views[0].corners_px, camera, board);
      ASSERT_TRUE(again);
      EXPECT_LT(translation_distance(again->camera_from_board.inverse(), views[0].pattern_from_camera), 1e-9);
      EXPECT_THROW(board_pose_from_corners({Eigen::Vector2d(1, 1)}, camera, board), Error);
    }
  }
  std::sort(degs.begin(), degs.end());
  std::sort(mms.begin(), mms.end());
  EXPECT_LT(degs[1], 0.3);
  EXPECT_LT(mms[1], 0.3);
  EXPECT_LT(degs[2], 0.6);
}

// The tank stand's board (single-wall.json names it) at 1 mm squares against one at the
// intrinsics board's 0.5 mm: each view's pose from its corners is several times more
// certain, which is what the 40-view calibration's rotation error follows
// (bench_us_calibration's error budget: with true board poses it falls to ~0.1 deg).
TEST(UltrasoundCalibration, TheStandsLargerBoardPosesEachViewMoreCertainly) {
  const CameraModel camera = sim::simulated_camera();
  std::map<double, double> mean_deg;
  for (const double square : {0.5, 1.0}) {
    testing::TempDir dir;
    sim::CalibrationOptions o;
    o.checkerboard_views = 3;
    o.single_wall_views = 12;
    o.wall_square_mm = square;
    const nlohmann::json truth = sim::write_calibration_recordings(dir.path(), camera, rig(), o, 5);
    std::ifstream in(dir / "calibration/single-wall.json");
    const nlohmann::json setup = nlohmann::json::parse(in);
    EXPECT_DOUBLE_EQ(setup["checkerboard"]["square_mm"].get<double>(), square);
    CheckerboardSpec stand;
    stand.square_mm = square;
    double sum = 0.0;
    for (int i = 0; i < o.single_wall_views; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "%06d.png", i);
      const cv::Mat image = cv::imread((dir / "calibration/single-wall/camera" / name).string(), cv::IMREAD_GRAYSCALE);
      const std::optional<BoardPose> pose = find_board_pose(image, camera, stand, nullptr);
      ASSERT_TRUE(pose) << "view " << i << ", " << square << " mm squares";
      const Rigid3 real =
          Rigid3::from_row_major16(truth["single_wall_T_pattern_camera"][static_cast<std::size_t>(i)].get<std::vector<double>>());
      sum += rotation_distance_deg(pose->camera_from_board.inverse(), real);
    }
    mean_deg[square] = sum / o.single_wall_views;
    std::printf("[ measure ] stand board of %.1f mm squares: board pose error %.3f deg (mean of %d views)\n", square,
                mean_deg[square], o.single_wall_views);
  }
  EXPECT_LT(mean_deg[1.0], 0.06);
  EXPECT_LT(mean_deg[1.0], 0.5 * mean_deg[0.5]);
}

// The whole chain on one simulated recording: `calibrate camera` on its checkerboard
// views, then the single-wall views measured and solved with those intrinsics. With
// fx = fy held (the data do not support a different ratio) the target holds; the
// same views re-posed under the free fit's fy/fx show why it matters.
TEST(UltrasoundCalibration, CalibratedIntrinsicsReachTheTargetWithSquarePixelsHeld) {
  testing::TempDir dir;
  sim::CalibrationOptions o;
  sim::write_calibration_recordings(dir.path(), sim::simulated_camera(), rig(), o, 3);
  std::vector<cv::Mat> boards;
  std::vector<std::string> names;
  const auto name6 = [](int i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    return std::string(name);
  };
  for (int i = 0; i < o.checkerboard_views; ++i) {
    boards.push_back(cv::imread((dir / "calibration/checkerboard" / name6(i)).string(), cv::IMREAD_GRAYSCALE));
    names.push_back(name6(i));
  }
  const CheckerboardSpec board;  // the intrinsics recording's
  CheckerboardSpec stand;
  stand.square_mm = o.wall_square_mm;
  const auto solve_with = [&](AspectRatio aspect) {
    CameraCalibrationOptions options;
    options.aspect_ratio = aspect;
    const CameraCalibration k = calibrate_camera(boards, names, board, options, Progress::none());
    const CameraModel camera = CameraModel::from_k(std::vector<double>(k.K.begin(), k.K.end()),
                                                   std::vector<double>(k.distortion.begin(), k.distortion.end()), k.width, k.height);
    std::vector<SingleWallView> views;
    for (int i = 0; i < o.single_wall_views; ++i) {
      const fs::path base = dir / "calibration/single-wall";
      views.push_back(measure_single_wall_view(name6(i), cv::imread((base / "camera" / name6(i)).string(), cv::IMREAD_GRAYSCALE),
                                               cv::imread((base / "ultrasound" / name6(i)).string(), cv::IMREAD_GRAYSCALE),
                                               camera, stand, {})
                          .view);
    }
    const UltrasoundCalibration c = calibrate_single_wall(views, kSpacing, kDepth, {}, &camera, &stand);
    const double deg = rotation_distance_deg(c.camera_from_image, rig()), mm = translation_distance(c.camera_from_image, rig());
    std::printf("[ measure ] %s: fx %.2f fy %.2f cx %.2f cy %.2f; error %.3f deg %.3f mm; %s\n",
                aspect == AspectRatio::kAuto ? "auto" : "free", k.K[0], k.K[4], k.K[2], k.K[5], deg, mm, k.aspect_ratio.c_str());
    return std::make_pair(deg, mm);
  };
  const auto [deg, mm] = solve_with(AspectRatio::kAuto);
  EXPECT_LT(deg, 0.3);
  EXPECT_LT(mm, 0.3);
  const auto [free_deg, free_mm] = solve_with(AspectRatio::kFree);
  EXPECT_GT(free_deg, deg);
}

}  // namespace
}  // namespace skinmap
