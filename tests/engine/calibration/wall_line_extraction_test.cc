#include "engine/calibration/wall_line_extraction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/simulation/calibration_recordings.h"
#include "engine/simulation/simulator.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

// Speckle-like noise, a floor echo at `row` and a weaker echo deeper.
cv::Mat two_echo_image(double row, double second_row, double second_strength, unsigned seed) {
  cv::Mat img(400, 300, CV_8U);
  std::mt19937 rng(seed);
  std::exponential_distribution<double> speckle(1.0);
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      const double floor = 200.0 * std::exp(-0.5 * std::pow((r - row - 0.05 * c) / 2.5, 2));
      const double echo = second_strength * std::exp(-0.5 * std::pow((r - second_row - 0.1 * c) / 3.0, 2));
      img.at<std::uint8_t>(r, c) = cv::saturate_cast<std::uint8_t>(floor + echo + 20.0 * speckle(rng));
    }
  }
  return img;
}

TEST(WallLineExtraction, PicksTheFloorNotItsWeakerReverberation) {
  const cv::Mat img = two_echo_image(120.0, 240.0, 80.0, 1);
  const WallLine line = extract_wall_line(img, {});
  ASSERT_TRUE(line.found) << line.reason;
  EXPECT_NEAR(line.intercept_px, 120.0, 0.5);
  EXPECT_NEAR(line.slope, 0.05, 0.005);
  EXPECT_GT(line.coverage, 0.95);
}

TEST(WallLineExtraction, RejectsTwoLinesOfSimilarStrength) {
  const WallLine line = extract_wall_line(two_echo_image(120.0, 240.0, 190.0, 2), {});
  EXPECT_FALSE(line.found);
  EXPECT_NE(line.reason.find("ambiguous"), std::string::npos) << line.reason;
}

TEST(WallLineExtraction, FindsNothingInSpeckleAlone) {
  const WallLine line = extract_wall_line(two_echo_image(-100.0, -100.0, 0.0, 3), {});
  EXPECT_FALSE(line.found);
  EXPECT_FALSE(line.reason.empty());
}

// The simulator's single-wall images: speckle, ring-down, reverberation at twice the
// range, a shadowed quarter of the floor in some views, one view with a second line.
TEST(WallLineExtraction, FollowsTheSimulatedFloorAndRejectsTheAmbiguousView) {
  testing::TempDir dir;
  sim::CalibrationOptions o;
  o.checkerboard_views = 3;
  o.single_wall_views = 8;
  o.wall_ambiguous_views = 1;
  o.wall_dropout_fraction = 0.5;
  const Rigid3 camera_from_image = sim::simulated_camera_from_image(sim::UltrasoundLook{});
  const nlohmann::json truth = sim::write_calibration_recordings(dir.path(), sim::simulated_camera(), camera_from_image, o, 4);
  const std::vector<int> dropout = truth["single_wall_dropout_views"].get<std::vector<int>>();
  ASSERT_FALSE(dropout.empty());
  int shadowed_found = 0;
  for (int i = 0; i < o.single_wall_views; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.png", i);
    const cv::Mat us = cv::imread((dir / "calibration/single-wall/ultrasound" / name).string(), cv::IMREAD_GRAYSCALE);
    const WallLine line = extract_wall_line(us, {});
    if (i == o.single_wall_views - 1) {
      EXPECT_FALSE(line.found) << "view " << i << " has two equally bright lines";
      continue;
    }
    ASSERT_TRUE(line.found) << "view " << i << ": " << line.reason;
    const Rigid3 pattern_from_image =
        Rigid3::from_row_major16(truth["single_wall_T_pattern_camera"][static_cast<std::size_t>(i)].get<std::vector<double>>()) *
        camera_from_image;
    const double cos_beam = pattern_from_image.rotation_matrix()(2, 1);
    double error = 0.0;
    for (const Eigen::Vector2d& p : line.points) {
      const double range = (o.wall_depth_mm - (pattern_from_image * Eigen::Vector3d(p.x() * 0.1, 0, 0)).z()) / cos_beam;
      error += std::abs(p.y() - range / 0.1);
    }
    error /= static_cast<double>(line.points.size());
    std::printf("[ measure ] view %d: mean row error %.3f px, coverage %.2f\n", i, error, line.coverage);
    EXPECT_LT(error, 1.0) << "view " << i;  // 0.1 mm
    if (std::find(dropout.begin(), dropout.end(), i) != dropout.end()) {
      EXPECT_LT(line.coverage, 0.85) << "the shadowed quarter is not part of the line";
      ++shadowed_found;
    }
  }
  EXPECT_GT(shadowed_found, 0);
}

TEST(WallLineExtraction, BadOptionsAndImagesAreNamed) {
  WallLineOptions o;
  o.column_step = 0;
  EXPECT_NE(o.check().find("column_step"), std::string::npos);
  EXPECT_THROW(extract_wall_line(cv::Mat(10, 10, CV_8UC3), {}), std::exception);
}

}  // namespace
}  // namespace skinmap
