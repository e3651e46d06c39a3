#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "engine/io/metaimage.h"
#include "engine/io/poses_file.h"
#include "engine/io/report_file.h"
#include "tests/support/archive_builder.h"
#include "tests/support/sample_session.h"
#include "tests/support/shared_data.h"
#include "tests/support/temp_dir.h"
#include "tests/tools/run_command.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;

TEST(SkinmapCli, CalibrateCameraWritesACameraBlock) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  testing::TempDir dir;
  const auto result = testing::run_skinmap(
      {"calibrate", "camera", session.string(), "--out", (dir / "camera.json").string()});
  ASSERT_EQ(result.exit_code, 0) << result.out << result.err;
  const auto camera = nlohmann::json::parse(testing::read_text_file(dir / "camera.json"));
  EXPECT_EQ(camera["width"], 640);
  EXPECT_EQ(camera["K"].size(), 9u);
  EXPECT_NEAR(camera["K"][0].get<double>(), 617.0, 6.0);
  EXPECT_LT(camera["rms_px"].get<double>(), 0.5);
  EXPECT_NE(result.err.find("view left out"), std::string::npos) << "the bad view is reported: " << result.err;
}

TEST(SkinmapCli, CalibrateCameraWithoutARecordingNamesWhatIsMissing) {
  testing::TempDir dir;
  const auto result = testing::run_skinmap({"calibrate", "camera", dir.path().string(), "--out", (dir / "c.json").string()});
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.err.find("checkerboard.json"), std::string::npos) << result.err;
  EXPECT_EQ(testing::run_skinmap({"calibrate"}).exit_code, 2);
}

// Rotation (deg) and translation (mm) between two T_camera_image in spec form.
std::pair<double, double> transform_error(const nlohmann::json& a, const nlohmann::json& b) {
  double trace = 0.0, t2 = 0.0;
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) trace += a[4 * k + i].get<double>() * b[4 * k + i].get<double>();
    t2 += std::pow(a[4 * i + 3].get<double>() - b[4 * i + 3].get<double>(), 2);
  }
  return {std::acos(std::clamp((trace - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / 3.14159265358979, std::sqrt(t2)};
}

TEST(SkinmapCli, CalibrateUltrasoundRecoversTheSimulatedProbeTransform) {
  testing::TempDir dir;
  const fs::path session = dir / "s";
  ASSERT_EQ(testing::run_skinmap({"simulate", "--out", session.string(), "--calibration", "--frames", "2",
                                  "--length-mm", "10", "--seed", "2"}).exit_code, 0);
  ASSERT_EQ(testing::run_skinmap({"calibrate", "camera", session.string(), "--out", (dir / "camera.json").string()}).exit_code, 0);
  const auto result = testing::run_skinmap({"calibrate", "ultrasound", session.string(), "--camera",
                                            (dir / "camera.json").string(), "--out", (dir / "probe.json").string()});
  ASSERT_EQ(result.exit_code, 0) << result.out << result.err;
  const auto probe = nlohmann::json::parse(testing::read_text_file(dir / "probe.json"));
  const auto truth = nlohmann::json::parse(testing::read_text_file(session / "session.json"))["ultrasound"]["T_camera_image"];
  ASSERT_EQ(probe["T_camera_image"].size(), 16u);
  ASSERT_EQ(probe["covariance"].size(), 36u);
  ASSERT_EQ(probe["views"].size(), 40u);
  const auto [deg, mm] = transform_error(probe["T_camera_image"], truth);
  std::printf("[ measure ] calibrate ultrasound: %.3f deg, %.3f mm from the truth; residual %.4f mm RMS, %.4f max\n", deg, mm,
              probe["residual_mm"].get<double>(), probe["residual_max_mm"].get<double>());
  // Measured 0.057 deg and 0.081 mm with intrinsics from `calibrate camera` on the
  // field-covering recording, both boards of 1 mm squares (0.224 deg, 0.205 mm with the
  // 0.5 mm boards used before; 0.52 deg, 0.34 mm when its fx was 613 for 617).
  EXPECT_LT(deg, 1.0);
  EXPECT_LT(mm, 0.6);
  EXPECT_LT(probe["residual_mm"].get<double>(), 0.1);
  EXPECT_GT(probe["std_dev"]["rotation_deg"][0].get<double>(), 0.0);
  // Elevational tilts both ways on this recording: counted, per view, and not warned about.
  EXPECT_GE(probe["views_tilted_in_elevation"]["below"].get<int>(), 3);
  EXPECT_GE(probe["views_tilted_in_elevation"]["above"].get<int>(), 3);
  EXPECT_TRUE(probe["views"][0].contains("elevation_deg"));
  EXPECT_EQ(probe["warnings"].dump().find("mostly one way"), std::string::npos) << probe["warnings"].dump();
}

TEST(SkinmapCli, CalibrateUltrasoundOnTheSharedSessionIsCloseToItsCalibration) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  testing::TempDir dir;
  ASSERT_EQ(testing::run_skinmap({"calibrate", "camera", session.string(), "--out", (dir / "camera.json").string()}).exit_code, 0);
  const auto result = testing::run_skinmap({"--json", "calibrate", "ultrasound", (session / "calibration").string(),
                                            "--camera", (dir / "camera.json").string(), "--out", (dir / "probe.json").string()});
  ASSERT_EQ(result.exit_code, 0) << result.out << result.err;
  EXPECT_NE(result.out.find("\"command\":\"calibrate ultrasound\""), std::string::npos) << result.out;
  const auto probe = nlohmann::json::parse(testing::read_text_file(dir / "probe.json"));
  const auto truth = nlohmann::json::parse(testing::read_text_file(session / "session.json"))["ultrasound"]["T_camera_image"];
  const auto [deg, mm] = transform_error(probe["T_camera_image"], truth);
  std::printf("[ measure ] shared session: %.3f deg, %.3f mm from session.json; %d views used\n", deg, mm,
              probe["views_used"].get<int>());
  EXPECT_EQ(probe["views_used"], 30);
  EXPECT_EQ(probe["spacing_mm"][0], 0.1) << "taken from the session.json beside calibration/";
  EXPECT_LT(deg, 0.5);  // measured 0.16 deg, 0.42 mm (30 views, tilt up to 20 deg)
  EXPECT_LT(mm, 0.6);
}

TEST(SkinmapCli, CalibrateUltrasoundNamesWhatIsMissing) {
  testing::TempDir dir;
  const auto none = testing::run_skinmap({"calibrate", "ultrasound", dir.path().string(), "--camera", "c.json", "--out",
                                          (dir / "p.json").string()});
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.err.find("single-wall.json"), std::string::npos) << none.err;
  EXPECT_EQ(testing::run_skinmap({"calibrate", "ultrasound", dir.path().string(), "--out", "p.json"}).exit_code, 2)
      << "--camera is required";

  // A bare calibration folder: no session.json to take the pixel spacing from.
  testing::write_text_file(dir / "single-wall.json", R"({"checkerboard": {"inner_corners": [9, 6], "square_mm": 0.5}, "wall_depth_mm": 15})");
  fs::create_directories(dir / "single-wall/camera");
  testing::write_text_file(dir / "camera.json", R"({"width": 640, "height": 480, "K": [617, 0, 320, 0, 617, 240, 0, 0, 1]})");
  const auto no_spacing = testing::run_skinmap({"calibrate", "ultrasound", dir.path().string(), "--camera",
                                                (dir / "camera.json").string(), "--out", (dir / "p.json").string()});
  EXPECT_EQ(no_spacing.exit_code, 2) << "a missing option is a usage error";
  EXPECT_NE(no_spacing.err.find("--spacing-mm"), std::string::npos) << no_spacing.err;
  EXPECT_FALSE(fs::exists(dir / "p.json"));
}

}  // namespace
}  // namespace skinmap
