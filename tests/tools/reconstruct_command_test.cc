#include <gtest/gtest.h>

#include <fstream>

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

TEST(SkinmapCli, ReconstructSlamWritesTheSkinMapAndRelocalizeUsesIt) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  testing::TempDir dir;
  const auto built = testing::run_skinmap({"reconstruct", session.string(), "--out", (dir / "map").string()});
  ASSERT_EQ(built.exit_code, 0) << built.out << built.err;
  EXPECT_NE(built.out.find("slam method, metric scale"), std::string::npos) << built.out;
  const PosesFile poses = read_poses_file(dir / "map/poses.json");
  ASSERT_EQ(poses.frames.size(), 40u);
  EXPECT_EQ(poses.scale, PoseScale::kMetric);
  for (const auto& f : poses.frames) EXPECT_TRUE(f.tracked && f.world_from_image && f.world_from_camera);
  const Report report = read_report_file(dir / "map/report.json");
  EXPECT_EQ(report.method, "slam");
  ASSERT_TRUE(report.marker_fit_residual_mm);
  EXPECT_LT(*report.marker_fit_residual_mm, 0.05);
  EXPECT_TRUE(std::filesystem::exists(dir / "map/skin_map.bin"));
  EXPECT_TRUE(std::filesystem::exists(dir / "map/volume.mha"));

  // The same skin seen again: every frame is found in the map, where SLAM put it.
  const auto found = testing::run_skinmap({"--json", "relocalize", "--map", (dir / "map").string(), "--session",
                                           session.string(), "--out", (dir / "again").string()});
  ASSERT_EQ(found.exit_code, 0) << found.out << found.err;
  const PosesFile again = read_poses_file(dir / "again/poses.json");
  ASSERT_EQ(again.frames.size(), 40u);
  EXPECT_EQ(again.scale, PoseScale::kMetric);
  for (std::size_t i = 0; i < 40; ++i) {
    ASSERT_TRUE(again.frames[i].tracked) << i;
    EXPECT_LT(translation_distance(*again.frames[i].world_from_camera, *poses.frames[i].world_from_camera), 0.1) << i;
  }
  std::string last = found.out.substr(0, found.out.find_last_not_of('\n') + 1);
  last = last.substr(last.rfind('\n') + 1);
  const auto result = nlohmann::json::parse(last);
  EXPECT_EQ(result["type"], "result");
  EXPECT_GT(result["mean_precision"].get<double>(), 0.8);
}

std::string file_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The search's trees are seeded, so a second run writes the same poses to the byte; the
// thesis' plain SIFT search is still there, and a bad value is a usage error.
TEST(SkinmapCli, RelocalizeRepeatsToTheByteAndOffersThePlainSiftSearch) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  testing::TempDir dir;
  ASSERT_EQ(testing::run_skinmap({"reconstruct", session.string(), "--out", (dir / "map").string()}).exit_code, 0);
  auto relocalize = [&](const std::string& out, std::vector<std::string> extra) {
    std::vector<std::string> args = {"relocalize", "--map", (dir / "map").string(), "--session", session.string(),
                                     "--out", (dir / out).string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return testing::run_skinmap(args);
  };
  ASSERT_EQ(relocalize("a", {}).exit_code, 0);
  ASSERT_EQ(relocalize("b", {"--threads", "1"}).exit_code, 0);
  EXPECT_EQ(file_text(dir / "a/poses.json"), file_text(dir / "b/poses.json"));
  const auto plain = relocalize("plain", {"--descriptors", "sift", "--checks", "128"});
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_EQ(read_poses_file(dir / "plain/poses.json").frames.size(), 40u);
  // Without the covisibility vote every correspondence the descriptors accept is kept.
  ASSERT_EQ(relocalize("all", {"--no-covisibility-vote"}).exit_code, 0);
  const auto all_report = nlohmann::json::parse(file_text(dir / "all/report.json"));
  const auto& frames = all_report["retrieval"];
  ASSERT_EQ(frames.size(), 40u);
  for (const auto& f : frames) EXPECT_EQ(f["retrieved"], f["descriptor_matches"]) << f["index"];
  const auto bad = relocalize("bad", {"--descriptors", "orb"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--descriptors"), std::string::npos) << bad.err;
}

TEST(SkinmapCli, RelocalizeExplainsAMissingMap) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  testing::TempDir dir;
  const auto result = testing::run_skinmap(
      {"relocalize", "--map", (dir / "nothing").string(), "--session", session.string(), "--out", (dir / "o").string()});
  EXPECT_EQ(result.exit_code, 2);
  EXPECT_NE(result.err.find("skin_map.bin"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("skinmap reconstruct"), std::string::npos) << result.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "o/poses.json"));
}

// A short simulated lower-leg sweep: fusion refines the SLAM poses, keeps every frame,
// and reports each fused pose's uncertainty and the fusion's own figures.
TEST(SkinmapCli, ReconstructWithFusionReportsFusedPosesAndTheirUncertainty) {
  testing::TempDir dir;
  const auto simulated = testing::run_skinmap({"simulate", "--out", (dir / "s").string(), "--surface", "cylinder",
                                               "--length-mm", "14", "--seed", "3"});
  ASSERT_EQ(simulated.exit_code, 0) << simulated.out << simulated.err;
  const auto fused = testing::run_skinmap(
      {"--json", "reconstruct", (dir / "s").string(), "--out", (dir / "o").string(), "--fusion", "on"});
  ASSERT_EQ(fused.exit_code, 0) << fused.out << fused.err;
  std::string last = fused.out.substr(0, fused.out.find_last_not_of('\n') + 1);
  last = last.substr(last.rfind('\n') + 1);
  const auto result = nlohmann::json::parse(last);
  ASSERT_TRUE(result.contains("fused")) << last;
  const PosesFile poses = read_poses_file(dir / "o/poses.json");
  EXPECT_EQ(poses.scale, PoseScale::kMetric);
  std::size_t tracked = 0;
  for (const auto& f : poses.frames) tracked += f.tracked ? 1 : 0;
  EXPECT_EQ(result["tracked"].get<std::size_t>(), tracked);
  const nlohmann::json report = nlohmann::json::parse(std::ifstream(dir / "o/report.json"));
  const nlohmann::json& fusion = report["fusion"];
  ASSERT_TRUE(fusion["enabled"].get<bool>()) << fusion.dump();
  EXPECT_EQ(fusion["skipped"], "");
  EXPECT_EQ(fusion["fused"], result["fused"]);
  EXPECT_GT(fusion["fused"].get<int>(), 0) << fusion.dump();
  EXPECT_EQ(fusion["fused"].get<std::size_t>() + fusion["kept_camera_only"].get<std::size_t>(), tracked);
  EXPECT_GT(fusion["ultrasound_grey"].get<double>(), 0.5);
  EXPECT_GT(fusion["prior_translation_mm"].get<double>(), 0.0);
  int fused_entries = 0;
  for (const auto& u : report["pose_uncertainty"]) {
    ASSERT_TRUE(u.contains("fused"));
    fused_entries += u["fused"].get<bool>() ? 1 : 0;
    EXPECT_GT(u["translation_mm"].get<double>(), 0.0);
    EXPECT_LT(u["translation_mm"].get<double>(), 1.0);
  }
  EXPECT_EQ(fused_entries, fusion["fused"].get<int>());
  // Planar tracking has no map to fuse against: a clear refusal, nothing written.
  const auto planar = testing::run_skinmap({"reconstruct", (dir / "s").string(), "--out", (dir / "p").string(),
                                            "--method", "planar", "--fusion", "on"});
  EXPECT_EQ(planar.exit_code, 2);
  EXPECT_NE(planar.err.find("--method auto or slam"), std::string::npos) << planar.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "p/poses.json"));
}

// With a marker and a probe calibration, the face is held on the skin it slid over: the
// sites' depths agree better afterwards, and the report says so; a bad value is refused.
TEST(SkinmapCli, ReconstructWithProbeContactHoldsTheFaceOnTheMappedSkin) {
  testing::TempDir dir;
  const auto simulated =
      testing::run_skinmap({"simulate", "--out", (dir / "s").string(), "--length-mm", "50", "--seed", "5"});
  ASSERT_EQ(simulated.exit_code, 0) << simulated.out << simulated.err;
  const auto held = testing::run_skinmap(
      {"reconstruct", (dir / "s").string(), "--out", (dir / "o").string(), "--probe-contact", "on"});
  ASSERT_EQ(held.exit_code, 0) << held.out << held.err;
  const nlohmann::json report = nlohmann::json::parse(std::ifstream(dir / "o/report.json"));
  const nlohmann::json& contact = report["probe_contact"];
  ASSERT_TRUE(contact["applied"].get<bool>()) << contact.dump();
  EXPECT_GE(contact["sites"].get<int>(), 5);
  EXPECT_LT(contact["spread_after_mm"].get<double>(), contact["spread_before_mm"].get<double>());
  // The simulator presses the face 0.4 +- 0.2 mm in; the estimate also takes up the
  // drift that offsets every site alike (1.56 mm on this session).
  EXPECT_GT(contact["depth_mm"].get<double>(), -0.5);
  EXPECT_LT(contact["depth_mm"].get<double>(), 2.5);
  EXPECT_NEAR(contact["rescale"].get<double>(), 1.0, 0.02);
  const auto bad = testing::run_skinmap(
      {"reconstruct", (dir / "s").string(), "--out", (dir / "b").string(), "--probe-contact", "maybe"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--probe-contact"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace skinmap
