#include <gtest/gtest.h>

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

}  // namespace
}  // namespace skinmap
