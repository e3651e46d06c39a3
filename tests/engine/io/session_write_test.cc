#include "engine/io/session_write.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "engine/core/error.h"
#include "engine/io/archive_write.h"
#include "engine/io/session_bundle.h"
#include "tests/support/sample_session.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;

TEST(SessionWriter, WrittenSessionReadsBackFieldForField) {
  testing::TempDir dir;
  const Session written = testing::write_small_session(dir / "s", 5);
  const BundleCheck check = validate_bundle(dir / "s", {}, Progress::none());
  ASSERT_TRUE(check.ok()) << check.problems.to_text();
  const Session& read = *check.session;
  EXPECT_EQ(read.session_id, written.session_id);
  EXPECT_EQ(read.acquired_at, written.acquired_at);
  EXPECT_EQ(read.camera.K, written.camera.K);
  EXPECT_EQ(read.camera.distortion, written.camera.distortion);
  EXPECT_EQ(read.ultrasound.T_camera_image, written.ultrasound.T_camera_image);
  ASSERT_EQ(read.frames.size(), 5u);
  EXPECT_DOUBLE_EQ(read.frames[4].t, 0.4);
  EXPECT_EQ(read.frames[4].camera_file, "camera/000004.png");
  EXPECT_NEAR(check.ground_truth->world_from_camera[4].translation.x(), 2.0, 1e-12);
}

TEST(SessionWriter, FramePixelsSurviveLosslessly) {
  testing::TempDir dir;
  SessionWriter writer(dir / "s", testing::small_session_header());
  cv::Mat camera(48, 64, CV_8UC3), us(50, 40, CV_8UC1);
  cv::randu(camera, 0, 255);
  cv::randu(us, 0, 255);
  writer.add_frame(0.0, camera, us);
  writer.finish();
  SessionBundle bundle = SessionBundle::open(dir / "s", {}, Progress::none());
  EXPECT_EQ(cv::norm(bundle.camera_frame(0), camera, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(bundle.ultrasound_frame(0), us, cv::NORM_INF), 0.0);
}

TEST(SessionWriter, RejectsFramesThatBreakTheHeader) {
  testing::TempDir dir;
  SessionWriter writer(dir / "s", testing::small_session_header());
  const cv::Mat camera(48, 64, CV_8UC3, cv::Scalar::all(0));
  EXPECT_THROW(writer.add_frame(0.0, cv::Mat(48, 63, CV_8UC3), cv::Mat(50, 40, CV_8UC1)), Error);
  EXPECT_THROW(writer.add_frame(0.0, camera, cv::Mat(50, 40, CV_8UC3)), Error);
  writer.add_frame(1.0, camera, cv::Mat(50, 40, CV_8UC1, cv::Scalar(0)));
  EXPECT_THROW(writer.add_frame(0.5, camera, cv::Mat(50, 40, CV_8UC1, cv::Scalar(0))), Error);
}

TEST(SessionWriter, UnfinishedSessionHasNoSessionJson) {
  testing::TempDir dir;
  {
    SessionWriter writer(dir / "s", testing::small_session_header());
    writer.add_frame(0.0, cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(0)), cv::Mat(50, 40, CV_8UC1, cv::Scalar(0)));
  }
  EXPECT_FALSE(fs::exists(dir / "s/session.json"));
  EXPECT_FALSE(validate_bundle(dir / "s", {}, Progress::none()).ok());
}

TEST(SessionWriter, RefusesToOverwriteAnExistingSession) {
  testing::TempDir dir;
  testing::write_small_session(dir / "s");
  EXPECT_THROW(SessionWriter(dir / "s", testing::small_session_header()), Error);
}

}  // namespace
}  // namespace skinmap

namespace skinmap {
namespace {

TEST(WriteBundleArchive, EveryFormatRoundTripsThroughValidation) {
  testing::TempDir dir;
  testing::write_small_session(dir / "s", 2);
  for (const char* name : {"s.tar", "s.tar.gz", "s.zip"}) {
    const auto archive = dir / name;
    write_bundle_archive(dir / "s", archive, archive_format_for(archive));
    const BundleCheck check = validate_bundle(archive, {}, Progress::none());
    EXPECT_TRUE(check.ok()) << name << ":\n" << check.problems.to_text();
    EXPECT_FALSE(std::filesystem::exists(archive.string() + ".partial"));
  }
  EXPECT_THROW(archive_format_for(dir / "s.rar"), Error);
}

TEST(WriteBundleArchive, RefusesLinks) {
  testing::TempDir dir;
  testing::write_small_session(dir / "s", 1);
  std::filesystem::create_symlink("/etc/passwd", dir / "s/extra");
  EXPECT_THROW(write_bundle_archive(dir / "s", dir / "s.tar", BundleArchiveFormat::kTar), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "s.tar"));
}

}  // namespace
}  // namespace skinmap
