#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/support/temp_dir.h"
#include "tests/tools/run_command.h"

namespace skinmap {
namespace {

using testing::run_skinmap;

TEST(SkinmapSimulate, HelpStatesMemory) {
  const auto r = run_skinmap({"simulate", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("Memory"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--visit"), std::string::npos) << r.out;
  for (const char* realism : {"--gel-drift", "--gel-renewal-s", "--skin-motion-mm", "--focus-breathing-mm",
                              "--led-beam", "--scattering-mm", "--surface-reflectance", "--probe-moves-hairs",
                              "--threads", "--rolling-shutter-ms"}) {
    EXPECT_NE(r.out.find(realism), std::string::npos) << realism;
  }
}

TEST(SkinmapSimulate, WritesAValidSessionAndAPreview) {
  testing::TempDir dir;
  const auto r = run_skinmap({"simulate", "--out", (dir / "s").string(), "--frames", "3", "--length-mm", "6",
                              "--surface", "cylinder", "--texture", "artificial", "--preview",
                              (dir / "p.png").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("3 frames"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir / "p.png"));
  const auto v = run_skinmap({"validate", (dir / "s").string()});
  EXPECT_EQ(v.exit_code, 0) << v.out;
  const auto again = run_skinmap({"simulate", "--out", (dir / "s").string(), "--frames", "3", "--length-mm", "6"});
  EXPECT_NE(again.exit_code, 0) << "an existing session is not overwritten without --overwrite";
  EXPECT_FALSE(again.err.empty());
}

TEST(SkinmapSimulate, BadOptionsAreUsageErrors) {
  testing::TempDir dir;
  EXPECT_EQ(run_skinmap({"simulate"}).exit_code, 2);
  const auto tone = run_skinmap({"simulate", "--out", (dir / "s").string(), "--tone", "7"});
  EXPECT_EQ(tone.exit_code, 2);
  EXPECT_NE(tone.err.find("texture.tone"), std::string::npos) << tone.err;
  EXPECT_EQ(run_skinmap({"simulate", "--out", (dir / "s").string(), "--surface", "sphere"}).exit_code, 2);
  const auto drift = run_skinmap({"simulate", "--out", (dir / "s").string(), "--gel-drift", "1.5"});
  EXPECT_EQ(drift.exit_code, 2);
  EXPECT_NE(drift.err.find("camera.gel_drift"), std::string::npos) << drift.err;
  EXPECT_EQ(run_skinmap({"simulate", "--out", (dir / "s").string(), "--texture", "/no/such.png"}).exit_code, 2);
  const auto threads = run_skinmap({"simulate", "--out", (dir / "s").string(), "--threads", "-1"});
  EXPECT_EQ(threads.exit_code, 2);
  EXPECT_NE(threads.err.find("threads"), std::string::npos) << threads.err;
}

// The calibration kit's board size reaches both recordings' JSON; an impossible one is
// named.
TEST(SkinmapSimulate, BoardSquareSizeIsWrittenForBothCalibrationBoards) {
  testing::TempDir dir;
  const auto r = run_skinmap({"simulate", "--out", (dir / "s").string(), "--frames", "2", "--length-mm", "5", "--calibration",
                              "--board-square-mm", "0.75"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto intrinsics = nlohmann::json::parse(testing::read_text_file(dir / "s/calibration/checkerboard.json"));
  const auto wall = nlohmann::json::parse(testing::read_text_file(dir / "s/calibration/single-wall.json"));
  EXPECT_EQ(intrinsics["square_mm"], 0.75);
  EXPECT_EQ(wall["checkerboard"]["square_mm"], 0.75);
  EXPECT_EQ(intrinsics["inner_corners"], nlohmann::json({9, 6}));
  const auto bad = run_skinmap({"simulate", "--out", (dir / "t").string(), "--calibration", "--board-square-mm", "0.01"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("calibration_options.square_mm"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "t/session.json"));
}

TEST(SkinmapSimulate, JsonModePrintsAResult) {
  testing::TempDir dir;
  const auto r = run_skinmap({"--json", "simulate", "--out", (dir / "s").string(), "--frames", "2", "--length-mm", "5"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string last = r.out.substr(r.out.rfind('{'));
  const auto j = nlohmann::json::parse(last);
  EXPECT_EQ(j["type"], "result");
  EXPECT_EQ(j["frames"], 2);
}

}  // namespace
}  // namespace skinmap
