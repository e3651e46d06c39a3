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

}  // namespace
}  // namespace skinmap
