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

TEST(SkinmapCli, FeatureStudyPrintsOneRowPerChannelAndSetting) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  testing::TempDir dir;
  const auto result = testing::run_skinmap({"features", session.string(), "--channels", "Y,G", "--pairs", "2",
                                            "--pair-step", "10", "--plot", (dir / "p.png").string()});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  EXPECT_NE(result.out.find("| Y | on | 2 |"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("| G | off | 2 |"), std::string::npos) << result.out;
  EXPECT_TRUE(std::filesystem::exists(dir / "p.png"));
}

// The thesis matched with Lowe's ratio test alone; the study's matching can be set to
// that, or stricter, and a wrong value is refused by name.
TEST(SkinmapCli, FeatureStudyMatchingOptionsChangeTheCorrespondencesAndBadOnesAreRefused) {
  SKINMAP_REQUIRE_SHARED_DATA(session, "sessions/plane-natural-linear");
  testing::TempDir dir;
  auto matches = [&](const std::vector<std::string>& extra) {
    std::vector<std::string> args = {"features", session.string(), "--channels", "Y", "--clahe-only", "--pairs", "2",
                                     "--pair-step", "5", "--out-json", (dir / "rows.json").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    const auto result = testing::run_skinmap(args);
    EXPECT_EQ(result.exit_code, 0) << result.err;
    std::ifstream in(dir / "rows.json");
    return nlohmann::json::parse(in).at(0).at("matches_mean").get<double>();
  };
  const double lowe = matches({"--mutual", "off"}), both_ways = matches({}), strict = matches({"--ratio", "0.6"});
  const double weak = matches({"--contrast-threshold", "0.01"});
  std::printf("[ measure ] correspondences: ratio 0.8 alone %.1f, with the cross check %.1f, ratio 0.6 %.1f, "
              "contrast threshold 0.01 %.1f\n", lowe, both_ways, strict, weak);
  EXPECT_GE(lowe, both_ways);
  EXPECT_LT(strict, 0.8 * both_ways);
  EXPECT_GT(weak, both_ways) << "weaker extrema kept, more correspondences";
  EXPECT_EQ(testing::run_skinmap({"features", session.string(), "--contrast-threshold", "0"}).exit_code, 2);
  const auto bad = testing::run_skinmap({"features", session.string(), "--mutual", "maybe"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--mutual"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace skinmap
