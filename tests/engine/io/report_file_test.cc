#include "engine/io/report_file.h"

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

TEST(ReportFile, RoundTripsFiguresAndKeepsExtraFields) {
  Report report;
  report.method = "slam";
  report.scale = "metric";
  report.marker_fit_residual_mm = 0.004;
  report.frames.push_back({0, true, 412, 170, 0.4126, 0.61, true});
  report.frames.push_back({1, false, 20, 3, 0.15, 0.0, false});
  report.stages = {{"features", 1.5}, {"bundle adjustment", 0.25}};
  report.extra["loop_closures"] = 2;
  testing::TempDir dir;
  write_report_file(dir / "report.json", report);
  const auto j = nlohmann::json::parse(testing::read_text_file(dir / "report.json"));
  EXPECT_EQ(j["frames_tracked"], 1);
  EXPECT_DOUBLE_EQ(j["total_seconds"].get<double>(), 1.75);
  const Report read = read_report_file(dir / "report.json");
  EXPECT_EQ(read.method, "slam");
  EXPECT_DOUBLE_EQ(*read.marker_fit_residual_mm, 0.004);
  ASSERT_EQ(read.frames.size(), 2u);
  EXPECT_EQ(read.frames[0].inliers, 170);
  EXPECT_TRUE(read.frames[0].keyframe);
  EXPECT_EQ(read.stages[1].stage, "bundle adjustment");
  EXPECT_EQ(read.extra["loop_closures"], 2);
}

TEST(ReportFile, MissingFieldIsNamed) {
  try {
    report_from_json(nlohmann::json::parse(R"({"method": "planar", "scale": "metric", "frames": [{"index": 0}], "stages": []})"));
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.location(), "report.json:/frames/0/tracked");
  }
}

}  // namespace
}  // namespace skinmap
