#include "engine/slam/skin_slam.h"

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/geometry/trajectory_error.h"
#include "engine/simulation/scene_camera_frames.h"
#include "engine/simulation/simulator.h"
#include "tests/engine/slam/simulated_slam_run.h"

namespace skinmap {
namespace {

using SlamRun = SimulatedSlamRun;

// The tissue held still (no pulse or breathing motion, gel not drifting, focus fixed):
// with rigid skin the map must be accurate; what non-rigid skin costs is the bench's.
sim::SimulationOptions rigid_skin() {
  sim::SimulationOptions simulation;
  simulation.camera.skin_motion_mm = 0.0;
  simulation.camera.gel_drift = 0.0;
  simulation.camera.focus_breathing_mm = 0.0;
  return simulation;
}

SlamRun run_slam(const sim::SimulationOptions& simulation) {
  SlamOptions options;
  options.marker_size_mm = simulation.marker ? simulation.marker_size_mm : 0.0;
  return run_slam_on(sim::SimulatedScene(simulation), options);
}

TEST(SkinSlam, TracksNaturalSkinOnALimbWithMetricScaleFromTheMarker) {
  sim::SimulationOptions simulation = rigid_skin();
  simulation.seed = 11;
  simulation.surface = sim::SurfaceType::kCylinder;
  simulation.path.length_mm = 25.0;
  const SlamRun r = run_slam(simulation);
  EXPECT_EQ(r.tracked, r.slam.frames.size());
  ASSERT_TRUE(r.slam.metric);
  ASSERT_TRUE(r.slam.marker);
  EXPECT_GE(r.slam.marker->views, 3);
  EXPECT_GE(r.slam.map.keyframe_count(), 4);
  // Ultrasound image poses relative to the first image, metric, against ground truth.
  EXPECT_LT(r.error.max_translation_mm, 2.0);
  EXPECT_LT(r.error.max_rotation_deg, 2.0);
  EXPECT_LT(r.error.drift_mm_per_10mm, 0.8);
  // Every tracked frame has a pose covariance, and it is small but not zero.
  for (const SlamFrame& f : r.slam.frames) {
    ASSERT_TRUE(f.covariance);
    const double translation_variance = f.covariance->bottomRightCorner<3, 3>().trace();
    EXPECT_GT(translation_variance, 0.0);
    EXPECT_LT(translation_variance, 1.0);
  }
}

TEST(SkinSlam, TracksEveryFrameOfATattooWithoutMarkerInArbitraryScale) {
  sim::SimulationOptions simulation = rigid_skin();
  simulation.seed = 12;
  simulation.surface = sim::SurfaceType::kCurved;
  simulation.texture.kind = sim::TextureKind::kArtificial;
  simulation.marker = false;
  simulation.path.length_mm = 25.0;
  const SlamRun r = run_slam(simulation);
  EXPECT_EQ(r.tracked, r.slam.frames.size());
  EXPECT_FALSE(r.slam.metric);
  EXPECT_FALSE(r.slam.marker);
  // After fitting the free scale, the trajectory's shape is right.
  EXPECT_LT(r.error.max_translation_mm, 1.5);
  EXPECT_LT(r.error.max_rotation_deg, 1.5);
}

// Patient 10's rotation sweep turns the probe 1.2 deg and moves the camera 1.1 mm per
// frame: the widest partner of each new keyframe (the oldest) shares too little of its
// view to triangulate more than a few points, and the map starved (3 of 44 frames
// tracked). Starving keyframes take their nearer partners too.
TEST(SkinSlam, KeepsTrackingARotationWhoseWidestPartnersShareLittleOfTheView) {
  sim::SimulationOptions simulation;  // realistic defaults
  simulation.seed = 10;
  simulation.path.type = sim::PathType::kRotation;
  simulation.path.length_mm = 25.0;
  simulation.texture.tone = 3;
  const sim::SimulatedScene scene(simulation);
  SlamOptions options;
  options.marker_size_mm = simulation.marker_size_mm;
  ASSERT_GT(options.mapping.min_keyframe_points, 0);
  const SlamRun fed = run_slam_on(scene, options);
  EXPECT_GE(fed.tracked, fed.slam.frames.size() - 1);  // all but frame 0, before the initial pair
  // The poses hold together (2.43 mm when written) but are not yet good: from frame 33
  // the image turns 5-7 deg off, after keyframes that took many points from nearer
  // partners (a tighter jump limit did not help; open, issue 5's notes).
  EXPECT_LT(fed.error.max_translation_mm, 3.0);
}

// A clinic re-running a session (and the server re-running an interrupted job) gets the
// same poses to the last bit, whatever the threads' timing.
TEST(SkinSlam, SameSessionGivesIdenticalPosesOnEveryRun) {
  sim::SimulationOptions simulation;  // realistic defaults
  simulation.seed = 13;
  simulation.path.length_mm = 12.0;
  const SlamRun first = run_slam(simulation);
  const SlamRun second = run_slam(simulation);
  ASSERT_GT(first.tracked, first.slam.frames.size() / 2);
  ASSERT_EQ(first.slam.frames.size(), second.slam.frames.size());
  for (std::size_t i = 0; i < first.slam.frames.size(); ++i) {
    const SlamFrame& a = first.slam.frames[i];
    const SlamFrame& b = second.slam.frames[i];
    ASSERT_EQ(a.tracked, b.tracked) << "frame " << i;
    if (!a.tracked) continue;
    EXPECT_EQ(a.camera_from_world.translation, b.camera_from_world.translation) << "frame " << i;
    EXPECT_EQ(a.camera_from_world.rotation.coeffs(), b.camera_from_world.rotation.coeffs()) << "frame " << i;
  }
  EXPECT_EQ(first.slam.map.valid_point_count(), second.slam.map.valid_point_count());
}

TEST(SkinSlam, ClosesTheLoopWhenTheProbeComesBackOverTheStartByAnotherWay) {
  // Realistic skin (drifting gel, tissue motion, focus breathing): by the time the probe
  // is back over the start, tracking no longer finds the first keyframes' points, so
  // only loop detection can tie the end of the circle to its beginning.
  sim::SimulationOptions simulation;
  simulation.seed = 7;
  simulation.path.type = sim::PathType::kLoop;
  simulation.path.length_mm = 100.0;
  const SlamRun r = run_slam(simulation);
  EXPECT_EQ(r.tracked, r.slam.frames.size());
  ASSERT_GE(r.slam.loops.size(), 1u);
  EXPECT_LT(r.slam.loops.front().old_keyframe, 5);       // tied to the start of the circle
  EXPECT_GT(r.slam.loops.front().correction_mm, 0.3);    // and it moved something
  EXPECT_LT(r.error.frames.back().translation_mm, 1.0);  // back at the start (bench: 1.4 mm max en route)
  EXPECT_LT(r.error.max_translation_mm, 2.0);
}

TEST(SkinSlam, RefusesBadOptionsNamingTheField) {
  SlamOptions options;
  options.tracking.min_inliers = 2;
  EXPECT_EQ(options.check(), "tracking.min_inliers must be at least 6");
  options = SlamOptions{};
  options.mapping.min_keyframe_points = -1;
  EXPECT_EQ(options.check(), "mapping.min_keyframe_points must not be negative");
  options.tracking.min_inliers = 2;
  const sim::SimulatedScene scene(sim::SimulationOptions{});
  sim::SceneCameraFrames frames(scene);
  EXPECT_THROW(run_skin_slam(frames, scene.camera(), options, Progress::none()), Error);
}

}  // namespace
}  // namespace skinmap
