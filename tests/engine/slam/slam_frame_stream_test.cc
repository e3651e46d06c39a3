// Skin SLAM fed by the Lucas-Kanade frame stream against SIFT on every frame, on the
// same simulated sweep.
#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/geometry/trajectory_error.h"
#include "engine/simulation/scene_camera_frames.h"
#include "engine/simulation/simulator.h"
#include "engine/slam/skin_slam.h"
#include "tests/engine/slam/simulated_slam_run.h"

namespace skinmap {
namespace {

using StreamRun = SimulatedSlamRun;

StreamRun run(const sim::SimulatedScene& scene, FrameStreamKind stream) {
  SlamOptions options;
  options.stream = stream;
  options.marker_size_mm = scene.marker() != nullptr ? scene.marker()->size_mm : 0.0;
  return run_slam_on(scene, options);
}

TEST(SlamFrameStream, LucasKanadeStreamTracksEveryFrameWithSiftOnAFifthOfThemAndFullSiftsMeanError) {
  const sim::SimulatedScene scene(limb_sweep(30.0));
  const StreamRun sift = run(scene, FrameStreamKind::kSiftEveryFrame);
  const StreamRun klt = run(scene, FrameStreamKind::kTrackedKeyframes);
  EXPECT_EQ(sift.tracked, scene.frame_count());
  EXPECT_EQ(klt.tracked, scene.frame_count());
  EXPECT_EQ(sift.slam.times.sift_frames, static_cast<int>(scene.frame_count()));
  EXPECT_LE(klt.slam.times.sift_frames, static_cast<int>(scene.frame_count()) / 5);  // 7 of 54 when written
  ASSERT_TRUE(sift.slam.metric);
  ASSERT_TRUE(klt.slam.metric);
  // When written: mean 0.51 against 0.48 mm, drift 0.19 against 0.26 mm per 10 mm, but
  // the worst frame 2.9 against 1.1 mm.
  EXPECT_LT(klt.error.mean_translation_mm, sift.error.mean_translation_mm + 0.1);
  EXPECT_LT(klt.error.drift_mm_per_10mm, sift.error.drift_mm_per_10mm + 0.1);
  EXPECT_LT(klt.error.max_translation_mm, 3.5);
}

TEST(SlamFrameStream, LucasKanadeStreamGivesIdenticalPosesOnEveryRun) {
  sim::SimulationOptions simulation = limb_sweep(30.0);
  simulation.path.length_mm = 15.0;
  const sim::SimulatedScene scene(simulation);
  const StreamRun a = run(scene, FrameStreamKind::kTrackedKeyframes);
  const StreamRun b = run(scene, FrameStreamKind::kTrackedKeyframes);
  ASSERT_EQ(a.slam.frames.size(), b.slam.frames.size());
  for (std::size_t i = 0; i < a.slam.frames.size(); ++i) {
    ASSERT_EQ(a.slam.frames[i].tracked, b.slam.frames[i].tracked) << "frame " << i;
    EXPECT_EQ(a.slam.frames[i].camera_from_world.translation, b.slam.frames[i].camera_from_world.translation) << "frame " << i;
  }
  EXPECT_EQ(a.slam.map.valid_point_count(), b.slam.map.valid_point_count());
}

TEST(SlamFrameStream, RefusesBadTrackOptionsNamingTheField) {
  const sim::SimulatedScene scene(limb_sweep(30.0));
  sim::SceneCameraFrames frames(scene);
  SlamOptions options;
  options.stream = FrameStreamKind::kTrackedKeyframes;
  options.tracks.window_px = 4;
  EXPECT_NE(options.check().find("tracks.window_px"), std::string::npos) << options.check();
  EXPECT_THROW(run_skin_slam(frames, scene.camera(), options, Progress::none()), Error);
}

}  // namespace
}  // namespace skinmap
