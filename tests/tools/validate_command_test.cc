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

using testing::run_skinmap;

TEST(SkinmapCli, HelpExitsZeroAndListsValidate) {
  const auto result = run_skinmap({"--help"});
  EXPECT_EQ(result.exit_code, 0);
  EXPECT_NE(result.out.find("validate"), std::string::npos) << result.out;
  const auto sub = run_skinmap({"validate", "--help"});
  EXPECT_EQ(sub.exit_code, 0);
  EXPECT_NE(sub.out.find("BUNDLE"), std::string::npos) << sub.out;
}

TEST(SkinmapCli, UsageErrorsExitTwo) {
  EXPECT_EQ(run_skinmap({}).exit_code, 2);
  EXPECT_EQ(run_skinmap({"no-such-command"}).exit_code, 2);
  const auto missing = run_skinmap({"validate"});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("BUNDLE"), std::string::npos) << missing.err;
  EXPECT_EQ(run_skinmap({"validate", "x", "--max-image-side", "0"}).exit_code, 2);
}

TEST(SkinmapCli, ValidBundleExitsZeroWithASummary) {
  testing::TempDir dir;
  testing::write_small_session(dir / "s", 3);
  const auto result = run_skinmap({"validate", (dir / "s").string()});
  EXPECT_EQ(result.exit_code, 0) << result.out << result.err;
  EXPECT_NE(result.out.find("valid session bundle: 3 frames, camera 64x48"), std::string::npos) << result.out;
  EXPECT_EQ(result.err, "") << "nothing on stderr when not a terminal";
}

TEST(SkinmapCli, ProblemsArePrintedOnePerLineAndExitOne) {
  testing::TempDir dir;
  testing::write_small_session(dir / "s", 3);
  auto doc = nlohmann::json::parse(testing::read_text_file(dir / "s/session.json"));
  doc["camera"]["K"][0] = "fx";
  doc["frames"][1]["t"] = -1;
  testing::write_text_file(dir / "s/session.json", doc.dump());
  std::filesystem::remove(dir / "s/ultrasound/000000.png");
  const auto result = run_skinmap({"validate", (dir / "s").string()});
  EXPECT_EQ(result.exit_code, 1);
  EXPECT_NE(result.out.find("session.json:/camera/K/0: expected a finite number, found a string\n"),
            std::string::npos) << result.out;
  EXPECT_NE(result.out.find("session.json:/frames/1/t: "), std::string::npos) << result.out;
  EXPECT_NE(result.err.find("problems"), std::string::npos) << result.err;
}

TEST(SkinmapCli, JsonModePrintsAResultLine) {
  testing::TempDir dir;
  testing::write_small_session(dir / "s", 2);
  testing::write_archive(dir / "s.zip", testing::ArchiveFormat::kZip, testing::entries_from_directory(dir / "s"));
  const auto result = run_skinmap({"--json", "validate", (dir / "s.zip").string()});
  EXPECT_EQ(result.exit_code, 0) << result.err;
  std::string last_line;
  std::istringstream lines(result.out);
  for (std::string line; std::getline(lines, line);) {
    const auto parsed = nlohmann::json::parse(line);  // every line is JSON
    EXPECT_TRUE(parsed.contains("type"));
    last_line = line;
  }
  const auto final_result = nlohmann::json::parse(last_line);
  EXPECT_EQ(final_result["type"], "result");
  EXPECT_EQ(final_result["ok"], true);
  EXPECT_EQ(final_result["frames"], 2);
}

TEST(SkinmapCli, ValidatesTheSharedSampleSession) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "sessions/plane-natural-linear");
  const auto result = run_skinmap({"validate", dir.string()});
  EXPECT_EQ(result.exit_code, 0) << result.out << result.err;
  EXPECT_NE(result.out.find("40 frames, camera 640x480, ultrasound 300x400, marker 3.00 mm, ground truth"),
            std::string::npos) << result.out;
}

}  // namespace
}  // namespace skinmap
