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

TEST(SkinmapCli, ReconstructPlanarWritesTheSpecOutputs) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  testing::TempDir dir;
  const auto result = testing::run_skinmap(
      {"reconstruct", session.string(), "--out", (dir / "out").string(), "--method", "planar"});
  ASSERT_EQ(result.exit_code, 0) << result.out << result.err;
  const PosesFile poses = read_poses_file(dir / "out/poses.json");
  EXPECT_EQ(poses.frames.size(), 40u);
  EXPECT_EQ(poses.scale, PoseScale::kMetric);
  for (const auto& f : poses.frames) EXPECT_TRUE(f.tracked && f.world_from_image);
  const Report report = read_report_file(dir / "out/report.json");
  EXPECT_EQ(report.method, "planar");
  EXPECT_EQ(report.frames.size(), 40u);
  const Volume8 volume = read_volume_mha(dir / "out/volume.mha");
  EXPECT_GT(volume.voxels.size(), 1000000u);
}

TEST(SkinmapCli, ReconstructRefusesWhatThisBuildCannotDoYet) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  testing::TempDir dir;
  const auto slam = testing::run_skinmap({"reconstruct", session.string(), "--out", (dir / "o").string(), "--method", "slam"});
  EXPECT_EQ(slam.exit_code, 2);
  EXPECT_NE(slam.err.find("--method planar"), std::string::npos) << slam.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "o/poses.json"));
}

}  // namespace
}  // namespace skinmap
