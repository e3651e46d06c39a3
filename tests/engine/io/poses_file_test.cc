#include "engine/io/poses_file.h"

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/geometry/rotation.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

TEST(PosesFile, RoundTripsTrackedAndUntrackedFrames) {
  PosesFile poses;
  poses.scale = PoseScale::kMetric;
  Rigid3 camera = Rigid3::from_rotation_matrix(rotation_from_angle_axis(Eigen::Vector3d(0.1, -0.2, 0.3)),
                                               Eigen::Vector3d(1.5, -2.0, 27.5));
  Rigid3 image = camera * Rigid3::from_rotation_matrix(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 40));
  poses.frames.push_back({0, 0.0, true, camera, image});
  poses.frames.push_back({1, 0.1, false, std::nullopt, std::nullopt});
  testing::TempDir dir;
  write_poses_file(dir / "poses.json", poses);
  const auto j = nlohmann::json::parse(testing::read_text_file(dir / "poses.json"));
  EXPECT_EQ(j["scale"], "metric");
  EXPECT_FALSE(j["frames"][1].contains("T_world_camera"));
  const PosesFile read = read_poses_file(dir / "poses.json");
  ASSERT_EQ(read.frames.size(), 2u);
  EXPECT_LT(translation_distance(*read.frames[0].world_from_camera, camera), 1e-12);
  EXPECT_LT(rotation_distance_deg(*read.frames[0].world_from_image, image), 1e-9);
  EXPECT_FALSE(read.frames[1].tracked);
}

TEST(PosesFile, ReadingReportsEveryBrokenFrame) {
  const auto doc = nlohmann::json::parse(R"({"scale": "huge", "frames": [
      {"index": 0, "t": 0, "tracked": true, "T_world_camera": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]},
      {"index": 5, "t": 0.1, "tracked": false, "T_world_camera": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}]})");
  ProblemList problems;
  EXPECT_FALSE(poses_from_json(doc, problems));
  EXPECT_TRUE(problems.has_problem_at("poses.json:/scale"));
  EXPECT_TRUE(problems.has_problem_at("poses.json:/frames/0/T_world_image"));
  EXPECT_TRUE(problems.has_problem_at("poses.json:/frames/1/index"));
  EXPECT_TRUE(problems.has_problem_at("poses.json:/frames/1/tracked"));
}

}  // namespace
}  // namespace skinmap
