// skinmap reslice and skinmap compound --validate-leave-out through the real binary.
#include <gtest/gtest.h>

#include <cstring>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engine/core/progress.h"
#include "engine/io/metaimage.h"
#include "engine/io/poses_file.h"
#include "engine/io/session_bundle.h"
#include "tests/support/temp_dir.h"
#include "tests/tools/run_command.h"

namespace skinmap {
namespace {

using testing::run_skinmap;

// 40 x 30 x 20 voxels of 0.5 mm at (10, 20, 30) mm holding 3i + 2j: a trilinear
// reslice of a linear ramp is exact.
std::filesystem::path write_ramp(const testing::TempDir& dir) {
  Volume8 v;
  v.dims = {40, 30, 20};
  v.spacing = {0.5, 0.5, 0.5};
  v.offset = {10, 20, 30};
  v.voxels.resize(40 * 30 * 20);
  for (int k = 0; k < 20; ++k)
    for (int j = 0; j < 30; ++j)
      for (int i = 0; i < 40; ++i)
        v.voxels[static_cast<std::size_t>((k * 30 + j) * 40 + i)] = static_cast<std::uint8_t>(3 * i + 2 * j);
  const auto path = dir / "ramp.mha";
  write_volume_mha(path, v, true);
  return path;
}

TEST(SkinmapReslice, PlaneThroughRampGivesRampInPngAndRaw) {
  testing::TempDir dir;
  const auto volume = write_ramp(dir);
  // Centre at voxel (20, 15, 10); 21 x 11 pixels of 0.5 mm, columns along x, rows along
  // normal x in-plane = y: pixel (c, r) samples voxel (10 + c, 10 + r, 10).
  const std::vector<std::string> plane = {"--point", "20,27.5,35", "--normal", "0,0,1",  "--in-plane",
                                          "1,0,0",   "--pixel-mm", "0.5",      "--size", "21x11"};
  std::vector<std::string> args = {"--json",   "reslice",
                                   "--volume", volume.string(),
                                   "--out",    (dir / "s.png").string(),
                                   "--mask",   (dir / "m.png").string()};
  args.insert(args.end(), plane.begin(), plane.end());
  const auto r = run_skinmap(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto result = nlohmann::json::parse(r.out.substr(r.out.rfind("{\"")));
  EXPECT_EQ(result["width"], 21);
  EXPECT_EQ(result["height"], 11);
  EXPECT_DOUBLE_EQ(result["inside_fraction"].get<double>(), 1.0);
  const cv::Mat png = cv::imread((dir / "s.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(png.type(), CV_8UC1);
  ASSERT_EQ(png.cols, 21);
  for (int row = 0; row < 11; ++row)
    for (int c = 0; c < 21; ++c)
      EXPECT_EQ(png.at<std::uint8_t>(row, c), 3 * (10 + c) + 2 * (10 + row)) << row << "," << c;

  // Half a voxel off the lattice in x: raw floats hold the interpolated half steps.
  args = {"reslice", "--volume",      volume.string(), "--out",  (dir / "s.raw").string(),
          "--point", "20.25,27.5,35", "--normal",      "0,0,1",  "--in-plane",
          "1,0,0",   "--pixel-mm",    "0.5",           "--size", "21x11"};
  ASSERT_EQ(run_skinmap(args).exit_code, 0);
  const std::string raw = testing::read_text_file(dir / "s.raw");
  ASSERT_EQ(raw.size(), 21u * 11u * sizeof(float));
  float first = 0, last = 0;
  std::memcpy(&first, raw.data(), sizeof(float));
  std::memcpy(&last, raw.data() + raw.size() - sizeof(float), sizeof(float));
  EXPECT_NEAR(first, 3 * 10.5 + 2 * 10, 1e-4);
  EXPECT_NEAR(last, 3 * 30.5 + 2 * 20, 1e-4);
}

TEST(SkinmapReslice, UsageAndInputErrors) {
  testing::TempDir dir;
  const auto volume = write_ramp(dir).string();
  const auto out = (dir / "o.png").string();
  // No plane, both kinds of plane, a bad vector, a bad size, a bad extension.
  EXPECT_EQ(run_skinmap({"reslice", "--volume", volume, "--out", out}).exit_code, 2);
  EXPECT_EQ(run_skinmap({"reslice", "--volume", volume, "--out", out, "--point", "0,0,0", "--normal", "0,0,1",
                         "--in-plane", "1,0,0", "--frame", "2"})
                .exit_code,
            2);
  const auto bad = run_skinmap(
      {"reslice", "--volume", volume, "--out", out, "--point", "0,0", "--normal", "0,0,1", "--in-plane", "1,0,0"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--point"), std::string::npos) << bad.err;
  EXPECT_EQ(run_skinmap({"reslice", "--volume", volume, "--out", out, "--point", "0,0,0", "--normal", "0,0,1",
                         "--in-plane", "1,0,0", "--size", "20"})
                .exit_code,
            2);
  EXPECT_EQ(run_skinmap({"reslice", "--volume", volume, "--out", (dir / "o.jpg").string(), "--point", "0,0,0",
                         "--normal", "0,0,1", "--in-plane", "1,0,0"})
                .exit_code,
            2);
  // In-plane direction along the normal.
  const auto parallel = run_skinmap(
      {"reslice", "--volume", volume, "--out", out, "--point", "0,0,0", "--normal", "0,0,1", "--in-plane", "0,0,3"});
  EXPECT_EQ(parallel.exit_code, 2);
  EXPECT_NE(parallel.err.find("parallel"), std::string::npos) << parallel.err;
  // A missing volume is bad input.
  const auto missing = run_skinmap({"reslice", "--volume", (dir / "none.mha").string(), "--out", out, "--point",
                                    "0,0,0", "--normal", "0,0,1", "--in-plane", "1,0,0"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("none.mha"), std::string::npos) << missing.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

// A simulated session with its true poses: compound with every third frame left out
// (the leave-out report), then reslice the volume at a left-out frame's pose.
TEST(SkinmapReslice, LeaveOutValidationAndFramePlane) {
  testing::TempDir dir;
  const auto session = dir / "s";
  ASSERT_EQ(run_skinmap({"simulate", "--out", session.string(), "--frames", "12", "--length-mm", "6", "--fps", "20",
                         "--baseline-mm", "0.25", "--no-marker"})
                .exit_code,
            0);
  {
    SessionBundle bundle = SessionBundle::open(session, BundleOptions{}, Progress::none());
    ASSERT_TRUE(bundle.ground_truth().has_value());
    const GroundTruth& truth = *bundle.ground_truth();
    ASSERT_EQ(truth.world_from_image.size(), bundle.frame_count());
    PosesFile poses;
    poses.scale = PoseScale::kMetric;
    for (std::size_t i = 0; i < bundle.frame_count(); ++i) {
      FramePose p;
      p.index = i;
      p.t = bundle.session().frames[i].t;
      p.tracked = true;
      p.world_from_camera = truth.world_from_camera[i];
      p.world_from_image = truth.world_from_image[i];
      poses.frames.push_back(p);
    }
    write_poses_file(dir / "poses.json", poses);
  }
  const auto r =
      run_skinmap({"--json", "compound", "--session", session.string(), "--poses", (dir / "poses.json").string(),
                   "--out", (dir / "v.mha").string(), "--spacing", "0.2", "--interpolation", "linear",
                   "--validate-leave-out", "3", "--validation-out", (dir / "leave_out.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto report = nlohmann::json::parse(testing::read_text_file(dir / "leave_out.json"));
  EXPECT_EQ(report["every"], 3);
  EXPECT_EQ(report["frames_left_out"], 4);  // frames 2, 5, 8, 11
  ASSERT_EQ(report["frames"].size(), 4u);
  EXPECT_EQ(report["frames"][0]["frame"], 2);
  EXPECT_GT(report["mean_ncc"].get<double>(), 0.7) << report.dump();
  EXPECT_LE(report["min_ncc"].get<double>(), report["mean_ncc"].get<double>());
  EXPECT_NE(r.out.find("\"leave_out\":{"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"frames_used\":8"), std::string::npos) << r.out;

  const auto s =
      run_skinmap({"--json", "reslice", "--volume", (dir / "v.mha").string(), "--session", session.string(), "--poses",
                   (dir / "poses.json").string(), "--frame", "5", "--out", (dir / "f5.png").string()});
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const cv::Mat png = cv::imread((dir / "f5.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(png.cols, 300);
  EXPECT_EQ(png.rows, 400);
  EXPECT_GT(cv::mean(png)[0], 5.0);
  const auto beyond =
      run_skinmap({"reslice", "--volume", (dir / "v.mha").string(), "--session", session.string(), "--poses",
                   (dir / "poses.json").string(), "--frame", "12", "--out", (dir / "f12.png").string()});
  EXPECT_EQ(beyond.exit_code, 1);
  EXPECT_NE(beyond.err.find("12 frames"), std::string::npos) << beyond.err;
  // K = 1 would leave everything out.
  EXPECT_EQ(run_skinmap({"compound", "--session", session.string(), "--poses", (dir / "poses.json").string(), "--out",
                         (dir / "w.mha").string(), "--validate-leave-out", "1"})
                .exit_code,
            2);
}

}  // namespace
}  // namespace skinmap
