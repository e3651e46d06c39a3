// Sessions with one video per stream instead of per-frame files.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "engine/io/session_bundle.h"
#include "engine/io/session_write.h"
#include "tests/support/sample_session.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;

// Writes an MJPG video whose frame i is filled with grey level 40*i (so frames are
// recognisable after lossy coding).
bool write_video(const fs::path& path, int frames, cv::Size size) {
  cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, size);
  if (!writer.isOpened()) return false;
  for (int i = 0; i < frames; ++i) writer.write(cv::Mat(size, CV_8UC3, cv::Scalar::all(40 * i)));
  return true;
}

class SessionVideoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::write_small_session(dir_ / "s", 4);
    ASSERT_TRUE(write_video(dir_ / "s/camera.avi", 4, {64, 48})) << "OpenCV's FFmpeg backend cannot write MJPG";
    ASSERT_TRUE(write_video(dir_ / "s/ultrasound.avi", 4, {40, 50}));
    auto doc = nlohmann::json::parse(testing::read_text_file(dir_ / "s/session.json"));
    doc["camera_video"] = "camera.avi";
    doc["ultrasound_video"] = "ultrasound.avi";
    for (auto& frame : doc["frames"]) {
      frame.erase("camera");
      frame.erase("ultrasound");
    }
    doc_ = doc;
    save();
  }
  void save() { testing::write_text_file(dir_ / "s/session.json", doc_.dump()); }

  testing::TempDir dir_;
  nlohmann::json doc_;
};

TEST_F(SessionVideoTest, VideoSessionValidatesAndServesFramesInAnyOrder) {
  SessionBundle bundle = SessionBundle::open(dir_ / "s", {}, Progress::none());
  const cv::Mat third = bundle.camera_frame(3);
  const cv::Mat first = bundle.camera_frame(1);  // backwards: the reader reopens
  ASSERT_EQ(third.size(), cv::Size(64, 48));
  EXPECT_NEAR(cv::mean(third)[0], 120.0, 3.0);
  EXPECT_NEAR(cv::mean(first)[0], 40.0, 3.0);
  const cv::Mat us = bundle.ultrasound_frame(2);
  EXPECT_EQ(us.type(), CV_8UC1);
  EXPECT_NEAR(cv::mean(us)[0], 80.0, 3.0);
}

TEST_F(SessionVideoTest, FrameCountMismatchIsNamed) {
  doc_["frames"].push_back({{"t", 1.0}});
  save();
  const BundleCheck check = validate_bundle(dir_ / "s", {}, Progress::none());
  ASSERT_FALSE(check.ok());
  EXPECT_TRUE(check.problems.has_problem_at("camera.avi")) << check.problems.to_text();
  EXPECT_NE(check.problems.to_text().find("has 4 decodable frames, but session.json:/frames lists 5"),
            std::string::npos);
}

TEST_F(SessionVideoTest, FramesMustNotNameFilesWhenAVideoIsGiven) {
  doc_["frames"][0]["camera"] = "camera/000000.png";
  save();
  const BundleCheck check = validate_bundle(dir_ / "s", {}, Progress::none());
  EXPECT_TRUE(check.problems.has_problem_at("session.json:/frames/0/camera")) << check.problems.to_text();
}

TEST_F(SessionVideoTest, UnreadableVideoIsNamed) {
  testing::write_text_file(dir_ / "s/camera.avi", "not a video at all");
  const BundleCheck check = validate_bundle(dir_ / "s", {}, Progress::none());
  EXPECT_TRUE(check.problems.has_problem_at("camera.avi")) << check.problems.to_text();
}

}  // namespace
}  // namespace skinmap
