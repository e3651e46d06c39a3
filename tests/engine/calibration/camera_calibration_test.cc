#include "engine/calibration/camera_calibration.h"

#include <gtest/gtest.h>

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
  options.fix_aspect_ratio = true;  // the reference's flags = 2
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

// Our own simulator's checkerboard recording, against the K it rendered with.
TEST(CameraCalibration, RecoversTheSimulatorsIntrinsicsAndWarnsAboutCoverage) {
  testing::TempDir dir;
  sim::SimulationOptions options;
  options.path.frames = 3;
  options.path.length_mm = 20.0;
  options.calibration = true;
  sim::simulate(options, dir / "s", Progress::none());
  std::vector<cv::Mat> images;
  std::vector<std::string> names;
  for (int i = 0; i < 20; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "%06d.png", i);
    const cv::Mat image = cv::imread((dir / "s/calibration/checkerboard" / name).string(), cv::IMREAD_GRAYSCALE);
    if (image.empty()) continue;
    images.push_back(image);
    names.push_back(name);
  }
  ASSERT_GE(images.size(), 10u);
  const CameraCalibration c = calibrate_camera(images, names, {9, 6, 0.5}, {}, Progress::none());
  const CameraModel truth = sim::simulated_camera();
  std::printf("[ measure ] simulator recording: fx %.2f fy %.2f cx %.2f cy %.2f rms %.3f coverage %.2f (true %.0f %.0f %.0f %.0f)\n",
              c.K[0], c.K[4], c.K[2], c.K[5], c.rms_px, c.coverage, truth.fx(), truth.fy(), truth.cx(), truth.cy());
  EXPECT_NEAR(c.K[0], truth.fx(), 0.02 * truth.fx());
  EXPECT_NEAR(c.K[4], truth.fy(), 0.02 * truth.fy());
  EXPECT_NEAR(c.K[2], truth.cx(), 3.0);
  EXPECT_NEAR(c.K[5], truth.cy(), 3.0);
  EXPECT_LT(c.rms_px, 0.3);
  // A 4.5 x 3 mm board seen from 27 mm never reaches the image corners: say so.
  bool coverage_warning = false;
  for (const auto& w : c.warnings) coverage_warning = coverage_warning || w.find("cover") != std::string::npos;
  EXPECT_TRUE(coverage_warning);
}

}  // namespace
}  // namespace skinmap
