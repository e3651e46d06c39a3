// The sample sessions in shared/data/sessions were written by an independent tool, so
// reading them checks our reading of the spec rather than our writer.
#include <gtest/gtest.h>

#include "engine/io/session_bundle.h"
#include "tests/support/shared_data.h"

namespace skinmap {
namespace {

void expect_sample_session(const std::filesystem::path& dir) {
  BundleCheck check = validate_bundle(dir, {}, Progress::none());
  ASSERT_TRUE(check.ok()) << check.problems.to_text();
  const Session& s = *check.session;
  EXPECT_EQ(s.frames.size(), 40u);
  EXPECT_EQ(s.camera.width, 640);
  EXPECT_EQ(s.camera.height, 480);
  EXPECT_DOUBLE_EQ(s.camera.K[0], 617.0);
  EXPECT_EQ(s.ultrasound.width, 300);
  EXPECT_EQ(s.ultrasound.height, 400);
  ASSERT_TRUE(s.marker);
  EXPECT_DOUBLE_EQ(s.marker->size_mm, 3.0);
  ASSERT_TRUE(check.ground_truth);
  EXPECT_EQ(check.ground_truth->world_from_camera.size(), 40u);
  EXPECT_EQ(check.ground_truth->world_from_image.size(), 40u);
  // T_world_image = T_world_camera * T_camera_image must hold in the independent data.
  const Rigid3 camera_from_image_pose = camera_from_image(s);
  for (std::size_t i = 0; i < 40; ++i) {
    const Rigid3 composed = check.ground_truth->world_from_camera[i] * camera_from_image_pose;
    EXPECT_LT(translation_distance(composed, check.ground_truth->world_from_image[i]), 1e-6) << i;
    EXPECT_LT(rotation_distance_deg(composed, check.ground_truth->world_from_image[i]), 1e-6) << i;
  }
  EXPECT_EQ(check.ground_truth->inclusions.size(), 1u);
  EXPECT_TRUE(check.ground_truth->extra.contains("surface"));
  SessionBundle opened = SessionBundle::open(dir, {}, Progress::none());
  EXPECT_EQ(opened.camera_frame(39).cols, 640);
  EXPECT_EQ(opened.ultrasound_frame(39).rows, 400);
}

TEST(SampleSessions, PlaneNaturalLinearLoadsWithCalibration) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "sessions/plane-natural-linear");
  expect_sample_session(dir);
}

TEST(SampleSessions, CylinderArtificialFreehandLoads) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "sessions/cylinder-artificial-freehand");
  expect_sample_session(dir);
}

}  // namespace
}  // namespace skinmap
