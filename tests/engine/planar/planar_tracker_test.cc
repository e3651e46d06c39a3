#include "engine/planar/planar_tracker.h"

#include <gtest/gtest.h>

#include "engine/io/session_bundle.h"
#include "engine/simulation/scene_camera_frames.h"
#include "engine/simulation/simulator.h"
#include "tests/support/shared_data.h"

namespace skinmap {
namespace {

// The first `count` frames of a source: the secondary checks need no full sweep.
class FirstFrames : public CameraFrameSource {
 public:
  FirstFrames(CameraFrameSource& source, std::size_t count) : source_(source), count_(std::min(count, source.size())) {}
  std::size_t size() const override { return count_; }
  cv::Mat camera_frame(std::size_t index) override { return source_.camera_frame(index); }

 private:
  CameraFrameSource& source_;
  std::size_t count_;
};

struct PoseErrors {
  double mean_mm = 0.0, max_mm = 0.0, mean_deg = 0.0, max_deg = 0.0;
  int tracked = 0;
};

// Errors of every ultrasound image pose relative to the first one (thesis 6.3.2): the
// world frames of truth and estimate differ, relative poses do not.
PoseErrors relative_image_pose_errors(const PlanarTrackingResult& result, const GroundTruth& truth,
                                      const Rigid3& camera_from_image) {
  PoseErrors e;
  std::size_t first = 0;
  while (first < result.frames.size() && !result.frames[first].tracked) ++first;
  const Rigid3 est_first = result.frames[first].world_from_camera * camera_from_image;
  const Rigid3 true_first = truth.world_from_camera[first] * camera_from_image;
  for (std::size_t i = 0; i < result.frames.size(); ++i) {
    if (!result.frames[i].tracked) continue;
    const Rigid3 est = est_first.inverse() * (result.frames[i].world_from_camera * camera_from_image);
    const Rigid3 real = true_first.inverse() * (truth.world_from_camera[i] * camera_from_image);
    const double mm = translation_distance(est, real), deg = rotation_distance_deg(est, real);
    e.mean_mm += mm;
    e.mean_deg += deg;
    e.max_mm = std::max(e.max_mm, mm);
    e.max_deg = std::max(e.max_deg, deg);
    ++e.tracked;
  }
  e.mean_mm /= e.tracked;
  e.mean_deg /= e.tracked;
  return e;
}

TEST(PlanarTracker, TracksTheIndependentPlanarSampleWithMetricScale) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "sessions/plane-natural-linear");
  SessionBundle bundle = SessionBundle::open(dir, {}, Progress::none());
  BundleCameraFrames frames(bundle);
  PlanarTrackerOptions options;
  options.marker_size_mm = bundle.session().marker->size_mm;
  const PlanarTrackingResult result = track_planar(frames, camera_model(bundle.session()), options, Progress::none());
  ASSERT_TRUE(result.metric);
  const PoseErrors e = relative_image_pose_errors(result, *bundle.ground_truth(), camera_from_image(bundle.session()));
  int anchored = 0;
  for (const auto& f : result.frames) anchored += f.marker_anchored ? 1 : 0;
  std::printf("[ measure ] planar sample: %d/%zu tracked, %d marker-anchored; image pose error vs first image: "
              "mean %.3f mm max %.3f mm, mean %.3f deg max %.3f deg\n",
              e.tracked, result.frames.size(), anchored, e.mean_mm, e.max_mm, e.mean_deg, e.max_deg);
  EXPECT_EQ(e.tracked, static_cast<int>(result.frames.size()));
  // Thesis 6.3.2 (in vivo, planar): 0.91 mm and 0.55 deg on average.
  EXPECT_LT(e.mean_mm, 0.5);
  EXPECT_LT(e.max_mm, 1.0);
  EXPECT_LT(e.mean_deg, 0.5);
  EXPECT_LT(e.max_deg, 1.0);
}

}  // namespace
}  // namespace skinmap

namespace skinmap {
namespace {

// The camera-rate front end (SIFT keyframes, Lucas-Kanade between) against SIFT on
// every frame, on the same independent sample.
TEST(PlanarTracker, KltFrontEndTracksTheSampleAboutAsWellAsSiftOnEveryFrame) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "sessions/plane-natural-linear");
  SessionBundle bundle = SessionBundle::open(dir, {}, Progress::none());
  PlanarTrackerOptions options;
  options.marker_size_mm = bundle.session().marker->size_mm;
  PoseErrors errors[2];
  int keyframes[2] = {0, 0};
  for (const PlanarFrontEnd front_end : {PlanarFrontEnd::kSift, PlanarFrontEnd::kKlt}) {
    BundleCameraFrames frames(bundle);
    options.front_end = front_end;
    const PlanarTrackingResult result = track_planar(frames, camera_model(bundle.session()), options, Progress::none());
    const int k = front_end == PlanarFrontEnd::kKlt ? 1 : 0;
    errors[k] = relative_image_pose_errors(result, *bundle.ground_truth(), camera_from_image(bundle.session()));
    keyframes[k] = result.keyframes;
    EXPECT_EQ(errors[k].tracked, static_cast<int>(result.frames.size())) << to_string(front_end);
  }
  std::printf("[ measure ] planar sample: sift mean %.3f max %.3f mm (%d SIFT frames); klt mean %.3f max %.3f mm "
              "(%d SIFT frames)\n",
              errors[0].mean_mm, errors[0].max_mm, keyframes[0], errors[1].mean_mm, errors[1].max_mm, keyframes[1]);
  EXPECT_LT(keyframes[1] * 3, keyframes[0]);
  EXPECT_LT(errors[1].mean_mm, errors[0].mean_mm + 0.1);
  EXPECT_LT(errors[1].max_mm, 0.5);
  EXPECT_LT(errors[1].max_deg, 1.0);
}

TEST(PlanarTracker, FrontEndNamesRoundTrip) {
  for (const PlanarFrontEnd f : {PlanarFrontEnd::kSift, PlanarFrontEnd::kKlt}) {
    EXPECT_EQ(planar_front_end_from_string(to_string(f)), f);
  }
  EXPECT_FALSE(planar_front_end_from_string("orb"));
  PlanarTrackerOptions options;
  options.tracking.keyframe_interval = 0;
  EXPECT_NE(options.check().find("tracking.keyframe_interval"), std::string::npos);
}

TEST(PlanarTracker, ThesisSchemeWithoutReanchoringAlsoTracks) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "sessions/plane-natural-linear");
  SessionBundle bundle = SessionBundle::open(dir, {}, Progress::none());
  BundleCameraFrames frames(bundle);
  PlanarTrackerOptions options;
  options.marker_size_mm = bundle.session().marker->size_mm;
  options.reanchor = false;  // the thesis' scheme: the marker only at the start
  FirstFrames first(frames, 20);
  const PlanarTrackingResult result = track_planar(first, camera_model(bundle.session()), options, Progress::none());
  const PoseErrors e = relative_image_pose_errors(result, *bundle.ground_truth(), camera_from_image(bundle.session()));
  std::printf("[ measure ] planar sample without re-anchoring: mean %.3f mm max %.3f mm, mean %.3f deg max %.3f deg\n",
              e.mean_mm, e.max_mm, e.mean_deg, e.max_deg);
  EXPECT_EQ(e.tracked, static_cast<int>(result.frames.size()));
  EXPECT_LT(e.max_mm, 3.0);
}

// A 10 mm sweep over simulated dark skin (patient `seed`), planar tracking with
// `options`, with or without the marker; errors against the truth.
struct DarkSkinRun {
  PlanarTrackerOptions options;
  PlanarTrackingResult result;
  PoseErrors errors;
};

DarkSkinRun track_dark_skin(std::uint32_t seed, PlanarTrackerOptions options, bool with_marker) {
  sim::SimulationOptions simulation;
  simulation.seed = seed;
  simulation.texture.tone = 4;
  simulation.path.length_mm = 10.0;
  const sim::SimulatedScene scene(simulation);
  sim::SceneCameraFrames frames(scene);
  DarkSkinRun run;
  run.options = std::move(options);
  run.options.marker_size_mm = with_marker ? simulation.marker_size_mm : 0.0;
  run.result = track_planar(frames, scene.camera(), run.options, Progress::none());
  GroundTruth truth;
  for (std::size_t i = 0; i < scene.frame_count(); ++i)
    truth.world_from_camera.push_back(scene.world_from_image(i) * scene.camera_from_image().inverse());
  run.errors = relative_image_pose_errors(run.result, truth, scene.camera_from_image());
  return run;
}

// Patient 1 with the Lucas-Kanade front end (`recentre`: whether the flow is retried
// from the view's shift after a jump).
DarkSkinRun track_dark_skin_with_klt(bool recentre) {
  PlanarTrackerOptions options;
  options.front_end = PlanarFrontEnd::kKlt;
  options.tracking.recentre_on_loss = recentre;
  return track_dark_skin(1, options, true);
}

// Dark skin, the flow not re-centred after a jump: the sweep's first step (4 mm, ~90 px)
// is too far for the flow and too few descriptor matches pass, so the second frame is
// placed by the marker alone. The marker looks the same after a quarter turn; taken in
// the detector's own corner order that frame's world axes had turned, and every later
// frame chained from it lay ~26 mm off. Four corners of a 3 mm square fix that frame's
// tilt only to a few degrees, which the chain then carries: 1.9 mm / 1.1 deg at most
// with the marker found in the grey image, 6.9 mm / 7.9 deg since it is found in the red
// channel (which finds it in more frames elsewhere, issue 4's marker bench).
TEST(PlanarTracker, AFrameOnlyTheMarkerPlacesKeepsTheWorldsAxes) {
  const DarkSkinRun run = track_dark_skin_with_klt(false);
  const PoseErrors& e = run.errors;
  int marker_only = 0;
  for (std::size_t i = 1; i < run.result.frames.size(); ++i)
    marker_only += run.result.frames[i].marker_anchored && run.result.frames[i].inliers < run.options.min_inliers ? 1 : 0;
  std::printf("[ measure ] tone 4 klt: %d frames placed by the marker alone; mean %.3f max %.3f mm, max %.3f deg\n",
              marker_only, e.mean_mm, e.max_mm, e.max_deg);
  EXPECT_EQ(e.tracked, static_cast<int>(run.result.frames.size()));
  EXPECT_GE(marker_only, 1);  // what this test is about: otherwise it proves nothing
  EXPECT_LT(e.max_mm, 10.0);
  EXPECT_LT(e.max_deg, 10.0);
}

// The same sweep with the flow re-centred on the view's shift after the jump (the
// default): the first step is linked by hundreds of tracks instead of the marker alone.
// Measured: 0.307 / 0.576 mm (0.290 / 0.555 with the marker found in grey), against
// 4.512 / 6.928 mm without (1.038 / 1.914 in grey).
TEST(PlanarTracker, ARecentredFlowLinksTheFirstStepOnDarkSkin) {
  const DarkSkinRun run = track_dark_skin_with_klt(true);
  const PoseErrors& e = run.errors;
  std::printf("[ measure ] tone 4 klt, re-centred: first step %d inliers of %d; mean %.3f max %.3f mm, max %.3f deg\n",
              run.result.frames[1].inliers, run.result.frames[1].matches, e.mean_mm, e.max_mm, e.max_deg);
  EXPECT_EQ(e.tracked, static_cast<int>(run.result.frames.size()));
  EXPECT_GE(run.result.frames[1].inliers, 100);
  EXPECT_LT(e.max_mm, 1.0);
  EXPECT_LT(e.max_deg, 1.0);
}

// No marker, dark skin, SIFT on every frame: the sweep's 4 mm first step is not matched
// (15 inliers of the 25 needed on this patient), so a chain anchored at the first frame
// tracked that frame alone; anchored at the first frame that links to the next, all
// the others are tracked. Rotations do not depend on the arbitrary scale, so they are
// checked against the truth.
TEST(PlanarTracker, WithoutAMarkerAnUnmatchedFirstStepMovesTheAnchorInsteadOfLosingTheSweep) {
  const DarkSkinRun run = track_dark_skin(4, PlanarTrackerOptions{}, false);
  const PlanarTrackingResult& result = run.result;
  const PoseErrors& e = run.errors;
  std::printf("[ measure ] no marker, tone 4 seed 4: %d of %zu frames tracked, first frame %s (%d inliers); max %.3f deg\n",
              e.tracked, result.frames.size(), result.frames[0].tracked ? "tracked" : "untracked",
              result.frames[0].inliers, e.max_deg);
  EXPECT_FALSE(result.metric);
  EXPECT_FALSE(result.frames[0].tracked);  // what this test is about: otherwise it proves nothing
  EXPECT_EQ(e.tracked, static_cast<int>(result.frames.size()) - 1);
  EXPECT_LT(e.max_deg, 2.0);
}

// The same sweep with its marker: found (on the red channel) in the first frames, so
// the chain started at frame 0, which links to nothing, and held that frame alone. The
// anchor moves to the next frame that sees the marker and links to its neighbour, and
// the scale stays metric.
TEST(PlanarTracker, AMarkerFrameThatLinksToNoOtherHandsTheAnchorToTheNextMarkerFrame) {
  const DarkSkinRun run = track_dark_skin(4, PlanarTrackerOptions{}, true);
  const PoseErrors& e = run.errors;
  std::printf("[ measure ] marker, tone 4 seed 4: %d of %zu frames tracked, metric %d; mean %.3f max %.3f mm, max %.3f deg\n",
              e.tracked, run.result.frames.size(), run.result.metric, e.mean_mm, e.max_mm, e.max_deg);
  ASSERT_TRUE(run.result.metric);
  EXPECT_GE(e.tracked, static_cast<int>(run.result.frames.size()) - 1);
  EXPECT_LT(e.max_mm, 3.0);
  EXPECT_LT(e.max_deg, 3.0);
}

TEST(PlanarTracker, WithoutAMarkerScaleIsArbitraryButEveryFrameIsTracked) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "sessions/plane-natural-linear");
  SessionBundle bundle = SessionBundle::open(dir, {}, Progress::none());
  BundleCameraFrames frames(bundle);
  PlanarTrackerOptions options;
  options.marker_size_mm = 0.0;
  FirstFrames first(frames, 12);
  const PlanarTrackingResult result = track_planar(first, camera_model(bundle.session()), options, Progress::none());
  EXPECT_FALSE(result.metric);
  for (const auto& f : result.frames) EXPECT_TRUE(f.tracked);
}

}  // namespace
}  // namespace skinmap
