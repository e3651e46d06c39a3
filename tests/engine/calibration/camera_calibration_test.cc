#include "engine/calibration/camera_calibration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "engine/core/error.h"
#include "engine/io/session_bundle.h"
#include "engine/simulation/simulator.h"
#include "tests/support/temp_dir.h"
#include "tests/support/shared_data.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;

// OpenCV's 13 left*.jpg views with its own published calibration (left_intrinsics.yml:
// fx = fy = 535.9157, cx = 342.2832, cy = 235.5708, k1 = -0.266373, RMS 0.3926 px).
TEST(CameraCalibration, ReproducesOpenCVsReferenceOnItsChessboardViews) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "chessboard");
  std::vector<cv::Mat> images;
  std::vector<std::string> names;
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    const std::string name = "left" + std::string(i < 10 ? "0" : "") + std::to_string(i) + ".jpg";
    images.push_back(cv::imread((dir / name).string(), cv::IMREAD_GRAYSCALE));
    names.push_back(name);
  }
  CameraCalibrationOptions options;
  options.aspect_ratio = AspectRatio::kFixed;  // the reference's flags = 2, k3 fitted
  options.k3 = DistortionTerm::kFit;
  const CameraCalibration c = calibrate_camera(images, names, {9, 6, 25.0}, options, Progress::none());
  std::printf("[ measure ] fx %.3f fy %.3f cx %.3f cy %.3f k1 %.4f rms %.4f coverage %.2f\n", c.K[0], c.K[4], c.K[2],
              c.K[5], c.distortion[0], c.rms_px, c.coverage);
  for (const auto& v : c.views) EXPECT_TRUE(v.found) << v.name;
  EXPECT_NEAR(c.K[0], 535.9157, 0.005 * 535.9157);
  EXPECT_NEAR(c.K[2], 342.2832, 2.0);
  EXPECT_NEAR(c.K[5], 235.5708, 2.0);
  EXPECT_NEAR(c.distortion[0], -0.266373, 0.02);
  EXPECT_LT(c.rms_px, 0.45);
  // Board 1 lies 0.3-0.6 m away: the board poses are metric (25 mm squares).
  EXPECT_GT(c.views[0].camera_from_board.translation.z(), 250.0);
  // Left to choose, the fit holds k3 (0.14 +- 0.12 here) and says why; fx barely moves.
  options.k3 = DistortionTerm::kAuto;
  const CameraCalibration chosen = calibrate_camera(images, names, {9, 6, 25.0}, options, Progress::none());
  std::printf("[ measure ] auto model: fx %.3f k1 %.4f k2 %.4f; %s\n", chosen.K[0], chosen.distortion[0],
              chosen.distortion[1], chosen.distortion_model.c_str());
  EXPECT_NE(chosen.distortion_model.find("k3 held at 0: the fitted"), std::string::npos) << chosen.distortion_model;
  EXPECT_NEAR(chosen.K[0], c.K[0], 2.0 * c.K_sd[0]);
}

TEST(CameraCalibration, RecoversTheTrueIntrinsicsOfASimulatedRecording) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  std::vector<cv::Mat> images;
  std::vector<std::string> names;
  for (int i = 0; i < 20; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "%06d.png", i);
    images.push_back(cv::imread((session / "calibration/checkerboard" / name).string(), cv::IMREAD_GRAYSCALE));
    names.push_back(name);
  }
  const CameraCalibration c = calibrate_camera(images, names, {9, 6, 0.5}, {}, Progress::none());
  std::printf("[ measure ] simulated: fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f rms %.3f (true 617 617 320 240 -0.05)\n",
              c.K[0], c.K[4], c.K[2], c.K[5], c.distortion[0], c.rms_px);
  for (const auto& w : c.warnings) std::printf("[ measure ]   warning: %s\n", w.c_str());
  EXPECT_NEAR(c.K[0], 617.0, 6.0);
  EXPECT_NEAR(c.K[4], 617.0, 6.0);
  EXPECT_NEAR(c.K[2], 320.0, 4.0);
  EXPECT_NEAR(c.K[5], 240.0, 4.0);
}

TEST(CameraCalibration, TooFewBoardsIsAClearError) {
  std::vector<cv::Mat> blank(5, cv::Mat(480, 640, CV_8U, cv::Scalar(128)));
  std::vector<std::string> names = {"a", "b", "c", "d", "e"};
  try {
    calibrate_camera(blank, names, {9, 6, 0.5}, {}, Progress::none());
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.reason(), "the board was found in 0 of 5 views; at least 4 are needed");
  }
  EXPECT_THROW(calibrate_camera(blank, names, {6, 6, 0.5}, {}, Progress::none()), Error);
}

}  // namespace
}  // namespace skinmap

namespace skinmap {
namespace {

// Our own simulator's checkerboard recording (only the checkerboard views are used).
CameraCalibration calibrate_simulated_recording(bool cover_field, DistortionTerm k3, unsigned seed,
                                                const CameraModel& camera = sim::simulated_camera(),
                                                double square_mm = sim::CalibrationOptions{}.square_mm) {
  testing::TempDir dir;
  sim::CalibrationOptions recording;
  recording.checkerboard_cover_field = cover_field;
  recording.square_mm = square_mm;
  recording.single_wall_views = 3;
  sim::write_calibration_recordings(dir.path(), camera, sim::simulated_camera_from_image(sim::UltrasoundLook{}), recording,
                                    seed);
  std::vector<cv::Mat> images;
  std::vector<std::string> names;
  for (int i = 0; i < recording.checkerboard_views; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "%06d.png", i);
    images.push_back(cv::imread((dir / "calibration/checkerboard" / name).string(), cv::IMREAD_GRAYSCALE));
    names.push_back(name);
  }
  CameraCalibrationOptions options;
  options.k3 = k3;
  const CameraCalibration c = calibrate_camera(images, names, {9, 6, square_mm}, options, Progress::none());
  std::printf("[ measure ] %s recording, seed %u: fx %.2f fy %.2f cx %.2f cy %.2f (sd %.2f %.2f %.2f %.2f) k1 %.4f k2 %.4f "
              "k3 %.4f rms %.3f coverage %.2f; %s\n",
              cover_field ? "field-covering" : "central", seed, c.K[0], c.K[4], c.K[2], c.K[5], c.K_sd[0], c.K_sd[1],
              c.K_sd[2], c.K_sd[3], c.distortion[0], c.distortion[1], c.distortion[4], c.rms_px, c.coverage,
              c.distortion_model.c_str());
  std::printf("[ measure ]   %s\n", c.aspect_ratio.c_str());
  return c;
}

bool warns_about_coverage(const CameraCalibration& c) {
  return std::any_of(c.warnings.begin(), c.warnings.end(),
                     [](const std::string& w) { return w.find("cover") != std::string::npos; });
}

// A session recorded as a clinic is told (board across the field, tilted): the focal
// length within 0.3% (fx 617), inside 3 of its reported sd, and the simulator's lens
// (k1 = -0.05 only) found without higher terms.
TEST(CameraCalibration, AFieldCoveringRecordingGivesTheFocalLengthWithinAThirdOfAPercent) {
  const CameraModel truth = sim::simulated_camera();
  for (const unsigned seed : {1u, 2u}) {
    const CameraCalibration c = calibrate_simulated_recording(true, DistortionTerm::kAuto, seed);
    EXPECT_NEAR(c.K[0], truth.fx(), 0.003 * truth.fx());
    EXPECT_NEAR(c.K[4], truth.fy(), 0.003 * truth.fy());
    EXPECT_LT(std::abs(c.K[0] - truth.fx()), 3.0 * c.K_sd[0]);
    EXPECT_NEAR(c.K[2], truth.cx(), 3.0);
    EXPECT_NEAR(c.K[5], truth.cy(), 3.0);
    EXPECT_NEAR(c.distortion[0], -0.05, 0.005);
    EXPECT_EQ(c.distortion[4], 0.0);
    EXPECT_LT(c.rms_px, 0.1);
    EXPECT_FALSE(warns_about_coverage(c));
  }
}

// The simulator's pixels are square: fx = fy is held, with the test's figure in the
// output. A sensor with pixels 1% taller than wide is not forced square.
TEST(CameraCalibration, HoldsSquarePixelsUnlessTheDataShowOtherwise) {
  const CameraCalibration square = calibrate_simulated_recording(true, DistortionTerm::kAuto, 1);
  EXPECT_TRUE(square.square_pixels);
  EXPECT_EQ(square.K[0], square.K[4]);
  EXPECT_NE(square.aspect_ratio.find("fx = fy held: the free fit's fy/fx"), std::string::npos) << square.aspect_ratio;
  EXPECT_NEAR(square.K[0], 617.0, 0.002 * 617.0);
  const CameraModel tall = CameraModel::from_k({617.0, 0.0, 320.0, 0.0, 623.17, 240.0, 0.0, 0.0, 1.0}, {-0.05, 0.0, 0.0, 0.0, 0.0},
                                               640, 480);
  const CameraCalibration c = calibrate_simulated_recording(true, DistortionTerm::kAuto, 1, tall);
  EXPECT_FALSE(c.square_pixels);
  EXPECT_NE(c.aspect_ratio.find("fx, fy free"), std::string::npos) << c.aspect_ratio;
  EXPECT_NEAR(c.K[4] / c.K[0], 623.17 / 617.0, 0.001);
}

// A hurried recording of a small board (0.5 mm squares) near the image centre: warned
// about, and k3, which ~35% coverage cannot separate from the focal length, held at 0
// with the reason in the output.
TEST(CameraCalibration, ACentralRecordingIsWarnedAboutAndHoldsK3AtZero) {
  const CameraModel camera = sim::simulated_camera();
  const CameraCalibration c = calibrate_simulated_recording(false, DistortionTerm::kAuto, 1, camera, 0.5);
  EXPECT_TRUE(warns_about_coverage(c));
  EXPECT_EQ(c.distortion[4], 0.0);
  EXPECT_NE(c.distortion_model.find("k3 held at 0: the views cover"), std::string::npos) << c.distortion_model;
  EXPECT_NEAR(c.K[0], 617.0, 0.01 * 617.0);
  // Fitting k3 anyway on the same views: the distortion terms' uncertainty explodes.
  const CameraCalibration forced = calibrate_simulated_recording(false, DistortionTerm::kFit, 1, camera, 0.5);
  EXPECT_NE(forced.distortion[4], 0.0);
  EXPECT_GT(forced.distortion_sd[0], 2.0 * c.distortion_sd[0]);
  EXPECT_EQ(forced.distortion_model.find("held"), std::string::npos) << forced.distortion_model;
}

}  // namespace
}  // namespace skinmap
