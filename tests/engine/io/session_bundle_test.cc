// The malformed-bundle corpus: each test starts from a valid session, breaks one thing,
// and checks that validation names exactly what and where.
#include "engine/io/session_bundle.h"

#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engine/core/error.h"
#include "engine/io/session_write.h"
#include "tests/support/archive_builder.h"
#include "tests/support/sample_session.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;
using testing::ArchiveEntry;
using testing::ArchiveFormat;
using testing::TempDir;

class SessionBundleTest : public ::testing::Test {
 protected:
  void SetUp() override { testing::write_small_session(bundle()); }

  fs::path bundle() const { return dir_ / "session"; }

  void edit_json(const std::function<void(nlohmann::json&)>& edit) {
    auto doc = nlohmann::json::parse(testing::read_text_file(bundle() / "session.json"));
    edit(doc);
    testing::write_text_file(bundle() / "session.json", doc.dump(1));
  }

  BundleCheck check(const fs::path& path, BundleOptions options = {}) {
    return validate_bundle(path, options, Progress::none());
  }
  BundleCheck check() { return check(bundle()); }

  // The one problem at `location`, failing the test when there is not exactly one.
  static std::string problem_at(const BundleCheck& result, const std::string& location) {
    std::string found;
    int count = 0;
    for (const Problem& p : result.problems) {
      if (p.location == location) {
        found = p.message;
        ++count;
      }
    }
    EXPECT_EQ(count, 1) << "problems:\n" << result.problems.to_text();
    return found;
  }

  TempDir dir_;
};

TEST_F(SessionBundleTest, ValidSessionFolderHasNoProblems) {
  const BundleCheck result = check();
  EXPECT_TRUE(result.ok()) << result.problems.to_text();
  ASSERT_TRUE(result.session);
  EXPECT_EQ(result.session->frames.size(), 3u);
  ASSERT_TRUE(result.ground_truth);
  EXPECT_EQ(result.ground_truth->world_from_camera.size(), 3u);
}

TEST_F(SessionBundleTest, OpenedBundleServesFramesOfTheDeclaredSize) {
  SessionBundle opened = SessionBundle::open(bundle(), {}, Progress::none());
  ASSERT_EQ(opened.frame_count(), 3u);
  const cv::Mat camera = opened.camera_frame(2);
  const cv::Mat ultrasound = opened.ultrasound_frame(0);
  EXPECT_EQ(camera.cols, 64);
  EXPECT_EQ(camera.type(), CV_8UC3);
  EXPECT_EQ(ultrasound.rows, 50);
  EXPECT_EQ(ultrasound.type(), CV_8UC1);
  EXPECT_THROW(opened.camera_frame(3), Error);
}

TEST_F(SessionBundleTest, OpenThrowsListingEveryProblem) {
  edit_json([](nlohmann::json& j) {
    j["camera"]["K"][0] = -1.0;
    j["frames"][1]["t"] = -5.0;
  });
  fs::remove(bundle() / "ultrasound/000002.png");
  try {
    SessionBundle::open(bundle(), {}, Progress::none());
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidData);
    const std::string what = e.what();
    EXPECT_NE(what.find("session.json:/camera/K/0"), std::string::npos) << what;
    EXPECT_NE(what.find("session.json:/frames/1/t"), std::string::npos) << what;
  }
}

TEST_F(SessionBundleTest, EveryArchiveFormatReadsLikeTheFolder) {
  const auto entries = testing::entries_from_directory(bundle());
  for (const auto& [format, name] : {std::pair{ArchiveFormat::kTar, "s.tar"}, std::pair{ArchiveFormat::kTarGz, "s.tar.gz"},
                                     std::pair{ArchiveFormat::kZip, "s.zip"}}) {
    testing::write_archive(dir_ / name, format, entries);
    const BundleCheck result = check(dir_ / name);
    EXPECT_TRUE(result.ok()) << name << ":\n" << result.problems.to_text();
    ASSERT_TRUE(result.session) << name;
    EXPECT_EQ(result.session->frames.size(), 3u);
  }
}

TEST_F(SessionBundleTest, ArchiveWithOneTopFolderIsAccepted) {
  testing::write_archive(dir_ / "wrapped.tar.gz", ArchiveFormat::kTarGz,
                         testing::entries_from_directory(bundle(), "scan-0042/"));
  const BundleCheck result = check(dir_ / "wrapped.tar.gz");
  EXPECT_TRUE(result.ok()) << result.problems.to_text();
}

TEST_F(SessionBundleTest, ExtractedFilesAreRemovedWithTheCheck) {
  testing::write_archive(dir_ / "s.tar", ArchiveFormat::kTar, testing::entries_from_directory(bundle()));
  fs::path root;
  {
    const BundleCheck result = check(dir_ / "s.tar");
    root = result.root;
    EXPECT_TRUE(fs::exists(root / "session.json"));
  }
  EXPECT_FALSE(fs::exists(root));
}

TEST_F(SessionBundleTest, MissingSessionJson) {
  fs::remove(bundle() / "session.json");
  EXPECT_EQ(problem_at(check(), "session.json"), "missing: a bundle must hold session.json at its top level");
}

TEST_F(SessionBundleTest, SessionJsonSyntaxErrorGivesLineAndColumn) {
  testing::write_text_file(bundle() / "session.json", "{\n  \"format\": \"skinmap-session\",\n  \"version\": 1,,\n}");
  const std::string message = problem_at(check(), "session.json");
  EXPECT_EQ(message.rfind("not valid JSON at line 3, column 16", 0), 0u) << message;
}

TEST_F(SessionBundleTest, WrongFormatAndVersion) {
  edit_json([](nlohmann::json& j) {
    j["format"] = "other";
    j["version"] = 2;
  });
  const BundleCheck result = check();
  EXPECT_EQ(problem_at(result, "session.json:/format"), "expected \"skinmap-session\", found \"other\"");
  EXPECT_EQ(problem_at(result, "session.json:/version"), "unsupported version 2; this build reads version 1");
}

TEST_F(SessionBundleTest, MissingAndMistypedCameraFields) {
  edit_json([](nlohmann::json& j) {
    j["camera"].erase("K");
    j["camera"]["width"] = "64";
    j["camera"]["distortion"] = {0.1, 0.2, 0.3};
  });
  const BundleCheck result = check();
  EXPECT_EQ(problem_at(result, "session.json:/camera/K"), "required field is missing");
  EXPECT_EQ(problem_at(result, "session.json:/camera/width"), "expected an integer, found a string");
  EXPECT_NE(problem_at(result, "session.json:/camera/distortion").find("5"), std::string::npos);
}

TEST_F(SessionBundleTest, ImplausibleIntrinsicsAreNamedPerElement) {
  edit_json([](nlohmann::json& j) {
    j["camera"]["K"] = {60.0, 0.0, 500.0, 0.0, 60.0, 24.0, 0.0, 1.0, 1.0};
  });
  const BundleCheck result = check();
  EXPECT_TRUE(result.problems.has_problem_at("session.json:/camera/K/2")) << result.problems.to_text();
  EXPECT_TRUE(result.problems.has_problem_at("session.json:/camera/K/7")) << result.problems.to_text();
}

TEST_F(SessionBundleTest, NonRigidProbeCalibrationIsRejected) {
  edit_json([](nlohmann::json& j) {
    j["ultrasound"]["T_camera_image"] = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1};
  });
  const std::string message = problem_at(check(), "session.json:/ultrasound/T_camera_image");
  EXPECT_EQ(message.rfind("expected a rigid transform", 0), 0u) << message;
}

TEST_F(SessionBundleTest, MirroredProbeCalibrationIsRejected) {
  edit_json([](nlohmann::json& j) {
    j["ultrasound"]["T_camera_image"] = {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  });
  EXPECT_EQ(problem_at(check(), "session.json:/ultrasound/T_camera_image").rfind("expected a rigid transform", 0), 0u);
}

TEST_F(SessionBundleTest, NonPositiveSpacing) {
  edit_json([](nlohmann::json& j) { j["ultrasound"]["spacing_mm"] = {0.1, -0.1}; });
  EXPECT_EQ(problem_at(check(), "session.json:/ultrasound/spacing_mm/1").rfind("expected a pixel spacing in (0, 10] mm", 0), 0u);
}

TEST_F(SessionBundleTest, DecreasingTimestamps) {
  edit_json([](nlohmann::json& j) { j["frames"][2]["t"] = 0.05; });
  EXPECT_EQ(problem_at(check(), "session.json:/frames/2/t"),
            "timestamps must not decrease: 0.050000 s follows 0.100000 s");
}

TEST_F(SessionBundleTest, UnknownMarkerTypeAndBadDate) {
  edit_json([](nlohmann::json& j) {
    j["marker"]["type"] = "circle";
    j["acquired_at"] = "13/12/2026";
  });
  const BundleCheck result = check();
  EXPECT_NE(problem_at(result, "session.json:/marker/type").find("\"circle\""), std::string::npos);
  EXPECT_NE(problem_at(result, "session.json:/acquired_at").find("ISO 8601"), std::string::npos);
}

TEST_F(SessionBundleTest, HostileFileNamesInSessionJson) {
  edit_json([](nlohmann::json& j) {
    j["frames"][0]["camera"] = "../../etc/passwd";
    j["frames"][1]["ultrasound"] = "/etc/shadow";
  });
  const BundleCheck result = check();
  EXPECT_NE(problem_at(result, "session.json:/frames/0/camera").find("contains '..'"), std::string::npos);
  EXPECT_NE(problem_at(result, "session.json:/frames/1/ultrasound").find("is absolute"), std::string::npos);
}

TEST_F(SessionBundleTest, MissingFrameFile) {
  fs::remove(bundle() / "camera/000001.png");
  EXPECT_EQ(problem_at(check(), "camera/000001.png"), "missing: no such file in the bundle");
}

TEST_F(SessionBundleTest, SymlinkOutOfTheFolderIsRefused) {
  testing::write_text_file(dir_ / "secret.png", "not yours");
  fs::remove(bundle() / "camera/000000.png");
  fs::create_symlink(dir_ / "secret.png", bundle() / "camera/000000.png");
  EXPECT_EQ(problem_at(check(), "camera/000000.png"), "refused: it is a link that resolves outside the bundle");
}

TEST_F(SessionBundleTest, WrongImageSizeNamesTheDeclaringField) {
  cv::imwrite((bundle() / "camera/000001.png").string(), cv::Mat(40, 30, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_EQ(problem_at(check(), "camera/000001.png"),
            "is 30x40, but session.json:/camera width/height declares 64x48");
}

TEST_F(SessionBundleTest, ColourUltrasoundFrameIsRejected) {
  cv::imwrite((bundle() / "ultrasound/000001.png").string(), cv::Mat(50, 40, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_EQ(problem_at(check(), "ultrasound/000001.png"),
            "expected an 8-bit grey PNG for an ultrasound frame, found a PNG with 3 channels");
}

TEST_F(SessionBundleTest, SixteenBitCameraFrameIsRejected) {
  cv::imwrite((bundle() / "camera/000001.png").string(), cv::Mat(48, 64, CV_16UC1, cv::Scalar(1000)));
  EXPECT_EQ(problem_at(check(), "camera/000001.png"), "expected 8 bits per sample, found 16");
}

TEST_F(SessionBundleTest, TruncatedPngIsReportedAsCorrupt) {
  const std::string bytes = testing::read_text_file(bundle() / "camera/000002.png");
  testing::write_text_file(bundle() / "camera/000002.png", bytes.substr(0, bytes.size() / 2));
  EXPECT_EQ(problem_at(check(), "camera/000002.png"), "cannot be decoded: the image data is corrupt or truncated");
}

TEST_F(SessionBundleTest, TruncatedJpegIsReportedAsCorrupt) {
  std::vector<unsigned char> jpeg;
  cv::Mat image(48, 64, CV_8UC3);
  cv::randu(image, 0, 255);
  cv::imencode(".jpg", image, jpeg);
  testing::write_text_file(bundle() / "camera/000000.jpg",
                           std::string(reinterpret_cast<const char*>(jpeg.data()), jpeg.size() * 2 / 3));
  edit_json([](nlohmann::json& j) { j["frames"][0]["camera"] = "camera/000000.jpg"; });
  EXPECT_EQ(problem_at(check(), "camera/000000.jpg"), "the JPEG is truncated (no end-of-image marker)");
}

TEST_F(SessionBundleTest, NonImageFileIsNamed) {
  testing::write_text_file(bundle() / "camera/000000.png", "hello, I am text");
  EXPECT_EQ(problem_at(check(), "camera/000000.png"),
            "not a readable image: the file is neither a PNG nor a JPEG image");
}

TEST_F(SessionBundleTest, ForgedHugeImageHeaderIsRefusedBeforeDecoding) {
  std::string bytes = testing::read_text_file(bundle() / "camera/000000.png");
  // IHDR width and height at bytes 16..23: claim 100000 x 100000.
  const unsigned char huge[8] = {0x00, 0x01, 0x86, 0xA0, 0x00, 0x01, 0x86, 0xA0};
  bytes.replace(16, 8, reinterpret_cast<const char*>(huge), 8);
  testing::write_text_file(bundle() / "camera/000000.png", bytes);
  const std::string message = problem_at(check(), "camera/000000.png");
  EXPECT_EQ(message.rfind("refused: its header declares 100000x100000 pixels", 0), 0u) << message;
}

TEST_F(SessionBundleTest, AllProblemsAreListedNotJustTheFirst) {
  edit_json([](nlohmann::json& j) {
    j["frames"][0]["t"] = "zero";
    j["frames"][2].erase("ultrasound");
  });
  fs::remove(bundle() / "camera/000001.png");
  const BundleCheck result = check();
  EXPECT_FALSE(result.ok());
  EXPECT_GE(result.problems.size(), 2u) << result.problems.to_text();
  EXPECT_TRUE(result.problems.has_problem_at("session.json:/frames/0/t"));
  EXPECT_TRUE(result.problems.has_problem_at("session.json:/frames/2/ultrasound"));
}

TEST_F(SessionBundleTest, GroundTruthMustHaveOneRigidPosePerFrame) {
  auto truth = nlohmann::json::parse(testing::read_text_file(bundle() / "ground_truth.json"));
  truth["T_world_camera"].erase(2);
  testing::write_text_file(bundle() / "ground_truth.json", truth.dump());
  EXPECT_EQ(problem_at(check(), "ground_truth.json:/T_world_camera"),
            "expected one transform per frame (3), found 2");
  truth["T_world_camera"].push_back({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1});
  testing::write_text_file(bundle() / "ground_truth.json", truth.dump());
  EXPECT_TRUE(check().problems.has_problem_at("ground_truth.json:/T_world_camera/2"));
}

TEST_F(SessionBundleTest, NeitherFolderNorArchive) {
  testing::write_text_file(dir_ / "notes.txt", "just some text");
  EXPECT_EQ(problem_at(check(dir_ / "notes.txt"), "notes.txt"),
            "not a session folder nor a .tar, .tar.gz or .zip archive");
  EXPECT_EQ(problem_at(check(dir_ / "nothing-here"), (dir_ / "nothing-here").string()), "no such file or folder");
}

TEST_F(SessionBundleTest, TruncatedArchiveIsReportedAsCorrupt) {
  testing::write_archive(dir_ / "s.tar.gz", ArchiveFormat::kTarGz, testing::entries_from_directory(bundle()));
  const std::string bytes = testing::read_text_file(dir_ / "s.tar.gz");
  testing::write_text_file(dir_ / "cut.tar.gz", bytes.substr(0, bytes.size() / 2));
  const BundleCheck result = check(dir_ / "cut.tar.gz");
  EXPECT_FALSE(result.ok());
  EXPECT_TRUE(result.problems.has_problem_at("cut.tar.gz") || result.problems.has_problem_at("archive:"))
      << result.problems.to_text();
}

TEST_F(SessionBundleTest, CalibrationRecordingIsChecked) {
  fs::create_directories(bundle() / "calibration/checkerboard");
  testing::write_text_file(bundle() / "calibration/checkerboard.json", R"({"inner_corners": [9, 1.5]})");
  cv::imwrite((bundle() / "calibration/checkerboard/000000.png").string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(9)));
  const BundleCheck result = check();
  EXPECT_NE(problem_at(result, "calibration/checkerboard.json:/inner_corners/1").find("integer"), std::string::npos);
  EXPECT_EQ(problem_at(result, "calibration/checkerboard.json:/square_mm"), "required field is missing");
}

}  // namespace
}  // namespace skinmap
