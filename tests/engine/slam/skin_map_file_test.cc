#include "engine/slam/skin_map_file.h"

#include <fstream>

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

CameraModel rig_camera() {
  return CameraModel::from_k({617, 0, 320, 0, 617, 240, 0, 0, 1}, {-0.05, 0, 0, 0, 0}, 640, 480);
}

SkinMap small_map() {
  SkinMap map;
  for (int k = 0; k < 3; ++k) {
    Keyframe frame;
    frame.frame_index = static_cast<std::size_t>(10 * k);
    frame.camera_from_world.translation = Eigen::Vector3d(k * 1.5, 0.1 * k, 0.0);
    frame.camera_from_world.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitY()));
    for (int i = 0; i < 20; ++i) {
      frame.features.keypoints.emplace_back(10.5f * i, 7.25f * k, 3.0f + i, 45.0f, 0.02f, 257);
      frame.features.undistorted.emplace_back(10.5 * i + 0.01, 7.25 * k - 0.02);
      cv::Mat d(1, 128, CV_32F);
      for (int j = 0; j < 128; ++j) d.at<float>(j) = static_cast<float>((i * 7 + j * 3 + k) % 256);
      frame.features.descriptors.push_back(d);
    }
    map.add_keyframe(std::move(frame));
  }
  for (int p = 0; p < 15; ++p) {
    const int index = map.add_point(Eigen::Vector3d(p * 0.5, -p * 0.25, 27.5 + 0.01 * p));
    map.add_observation(index, 0, p);
    map.add_observation(index, 1 + p % 2, p + 1);
  }
  map.invalidate_point(4);
  return map;
}

TEST(SkinMapFile, RoundTripsEveryField) {
  testing::TempDir dir;
  const SkinMap map = small_map();
  write_skin_map(dir / "skin_map.bin", map, rig_camera(), true);
  const SavedSkinMap saved = read_skin_map(dir / "skin_map.bin");
  EXPECT_TRUE(saved.metric);
  EXPECT_DOUBLE_EQ(saved.camera.fx(), 617.0);
  EXPECT_DOUBLE_EQ(saved.camera.distortion()[0], -0.05);
  ASSERT_EQ(saved.map.keyframe_count(), 3);
  ASSERT_EQ(saved.map.point_count(), 15);
  EXPECT_EQ(saved.map.valid_point_count(), 14u);
  for (int k = 0; k < 3; ++k) {
    const Keyframe& a = map.keyframe(k);
    const Keyframe& b = saved.map.keyframe(k);
    EXPECT_EQ(a.frame_index, b.frame_index);
    EXPECT_LT(translation_distance(a.camera_from_world, b.camera_from_world), 1e-12);
    EXPECT_EQ(a.point_of_keypoint, b.point_of_keypoint);
    EXPECT_EQ(cv::norm(a.features.descriptors, b.features.descriptors, cv::NORM_INF), 0.0);
    EXPECT_EQ(a.features.keypoints[5].octave, b.features.keypoints[5].octave);
    EXPECT_EQ(a.features.undistorted[5], b.features.undistorted[5]);
  }
  for (int p = 0; p < 15; ++p) {
    EXPECT_EQ(map.point(p).valid, saved.map.point(p).valid);
    EXPECT_EQ(map.point(p).position, saved.map.point(p).position);
    EXPECT_EQ(map.point(p).observations.size(), saved.map.point(p).observations.size());
  }
}

TEST(SkinMapFile, NamesCorruptionTruncationAndVersion) {
  const std::vector<unsigned char> good = encode_skin_map(small_map(), rig_camera(), false);
  auto expect_error = [](const std::vector<unsigned char>& bytes, const std::string& needle) {
    try {
      decode_skin_map(bytes, "map.bin");
      ADD_FAILURE() << "accepted a bad map, expected: " << needle;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kInvalidData);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  std::vector<unsigned char> flipped = good;
  flipped[flipped.size() / 2] ^= 0x40;
  expect_error(flipped, "checksum");
  expect_error(std::vector<unsigned char>(good.begin(), good.begin() + 100), "checksum");
  std::vector<unsigned char> future = good;
  future[8] = 2;
  expect_error(future, "version 2 is not supported");
  std::vector<unsigned char> other(good.size(), 0);
  expect_error(other, "magic");
}

}  // namespace
}  // namespace skinmap
