#include "tests/support/sample_session.h"

#include <opencv2/core.hpp>

#include "engine/io/session_write.h"

namespace skinmap::testing {

Session small_session_header() {
  Session s;
  s.session_id = "test-small";
  s.patient_id = "p-1";
  s.body_site = "forearm";
  s.acquired_at = "2026-12-13T10:00:00Z";
  s.camera.width = 64;
  s.camera.height = 48;
  s.camera.K = {60.0, 0.0, 32.0, 0.0, 60.0, 24.0, 0.0, 0.0, 1.0};
  s.camera.distortion = {-0.05, 0.0, 0.0, 0.0, 0.0};
  s.ultrasound.width = 40;
  s.ultrasound.height = 50;
  s.ultrasound.spacing_mm = {0.1, 0.1};
  s.ultrasound.T_camera_image = {1, 0, 0, -2, 0, 0, -1, 40, 0, 1, 0, 27.5, 0, 0, 0, 1};
  s.marker = MarkerBlock{"square", 3.0};
  return s;
}

Session write_small_session(const std::filesystem::path& dir, int frames) {
  SessionWriter writer(dir, small_session_header());
  cv::RNG rng(7);
  GroundTruth truth;
  for (int i = 0; i < frames; ++i) {
    cv::Mat camera(48, 64, CV_8UC3), ultrasound(50, 40, CV_8UC1);
    rng.fill(camera, cv::RNG::UNIFORM, 0, 255);
    rng.fill(ultrasound, cv::RNG::UNIFORM, 0, 255);
    writer.add_frame(0.1 * i, camera, ultrasound);
    Rigid3 pose;
    pose.translation = Eigen::Vector3d(0.5 * i, 0.0, -27.5);
    truth.world_from_camera.push_back(pose);
  }
  writer.set_ground_truth(truth);
  return writer.finish();
}

}  // namespace skinmap::testing
