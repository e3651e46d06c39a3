#include "engine/slam/map_initializer.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "engine/estimators/triangulation.h"
#include "engine/features/feature_extractor.h"
#include "engine/slam/frame_feature_stream.h"
#include "engine/simulation/simulator.h"

namespace skinmap {
namespace {

// The first `count` frames of a simulated sweep, frame `degraded` (if any) defocused as
// by a probe pressed off the focal plane for a moment.
class SweepStart : public CameraFrameSource {
 public:
  SweepStart(const sim::SimulatedScene& scene, std::size_t count, std::optional<std::size_t> degraded = {})
      : scene_(scene), count_(std::min(count, scene.frame_count())), degraded_(degraded) {}
  std::size_t size() const override { return count_; }
  cv::Mat camera_frame(std::size_t index) override {
    cv::Mat frame = scene_.render_camera(index);
    if (degraded_ && index == *degraded_) cv::GaussianBlur(frame, frame, cv::Size(0, 0), 1.5);
    return frame;
  }

 private:
  const sim::SimulatedScene& scene_;
  std::size_t count_;
  std::optional<std::size_t> degraded_;
};

struct Initialized {
  std::optional<MapInitialization> init;
  SkinMap map;
};

Initialized initialize(const sim::SimulatedScene& scene, CameraFrameSource& source, const InitializationOptions& options) {
  const SlamOptions defaults;
  const FeatureExtractor extractor(defaults.features, scene.camera());
  FrameFeatureStream stream(source, extractor, nullptr, 2);
  const ViewGeometry view{scene.camera().K(), scene.camera().width(), scene.camera().height()};
  Initialized r;
  BundleAdjustmentOptions bundle = defaults.bundle;
  bundle.threads = 1;
  r.init = initialize_map(r.map, stream, 0, view, options, bundle);
  return r;
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

// The bench's rotation sweep (seed 7): frames 0 and 1 are 4 mm apart and turned, and the
// five-point RANSAC alone returned the planar twin of their motion (the camera moving
// along the skin's normal), which triangulated no point: the pair was refused.
sim::SimulationOptions rotation_sweep() {
  sim::SimulationOptions simulation;
  simulation.seed = 7;
  simulation.path.type = sim::PathType::kRotation;
  simulation.path.length_mm = 60.0;
  simulation.texture.tone = 3;
  return simulation;
}

struct MotionError {
  double direction_deg = 0.0;
  double rotation_deg = 0.0;
};

// Initialization on the pair (0, 1) alone, its relative pose against the truth.
MotionError first_pair_error(const sim::SimulatedScene& scene, int min_points) {
  SweepStart source(scene, 4);
  InitializationOptions options;
  options.max_frame_span = 1;
  const Initialized r = initialize(scene, source, options);
  EXPECT_TRUE(r.init);
  if (!r.init) return {180.0, 180.0};
  EXPECT_EQ(r.init->first, 0u);
  EXPECT_EQ(r.init->second, 1u);
  EXPECT_GE(r.init->points, min_points);
  const Rigid3 truth = scene.world_from_camera(1).inverse() * scene.world_from_camera(0);  // second_from_first
  const Rigid3& estimated = r.map.keyframe(1).camera_from_world;
  const Eigen::AngleAxisd rotation_error(estimated.rotation * truth.rotation.inverse());
  return {angle_deg(camera_centre(estimated), camera_centre(truth)), rotation_error.angle() * 180.0 / M_PI};
}

TEST(SlamInitialization, TakesTheTrueMotionNotItsPlanarTwinOnFlatSkin) {
  const sim::SimulatedScene scene(rotation_sweep());
  const MotionError e = first_pair_error(scene, 60);
  EXPECT_LT(e.direction_deg, 3.0);
  EXPECT_LT(e.rotation_deg, 0.5);
}

// The bench's curved freehand sweep (seed 7): for frames 0 and 1 (4 mm apart, turned by
// ~8 deg) the true motion and its twin triangulate the same matches; the twin puts the
// skin at depths 2 : 1 apart across the view, the truth at one depth within 10%.
TEST(SlamInitialization, TellsTheTwinsApartByTheSkinFacingTheCamera) {
  sim::SimulationOptions simulation;
  simulation.seed = 7;
  simulation.surface = sim::SurfaceType::kCurved;
  simulation.path.type = sim::PathType::kFreehand;
  simulation.path.length_mm = 60.0;
  const sim::SimulatedScene scene(simulation);
  const MotionError e = first_pair_error(scene, 60);
  EXPECT_LT(e.direction_deg, 5.0);
  EXPECT_LT(e.rotation_deg, 1.0);
}

TEST(SlamInitialization, TakesTheBestConditionedPartnerNotTheFirstThatPasses) {
  sim::SimulationOptions simulation;
  simulation.seed = 5;
  simulation.path.length_mm = 12.0;
  const sim::SimulatedScene scene(simulation);
  InitializationOptions first_that_passes;
  first_that_passes.quality_window = 0;
  SweepStart sharp(scene, 12);
  const Initialized plain = initialize(scene, sharp, first_that_passes);
  ASSERT_TRUE(plain.init);
  // That partner defocused: it still passes, but with a poorer map.
  const std::size_t poor = plain.init->second;
  SweepStart blurred(scene, 12, poor);
  const Initialized taken = initialize(scene, blurred, first_that_passes);
  ASSERT_TRUE(taken.init);
  ASSERT_EQ(taken.init->second, poor);
  const Initialized chosen = initialize(scene, blurred, InitializationOptions{});
  ASSERT_TRUE(chosen.init);
  EXPECT_NE(chosen.init->second, poor);
  EXPECT_GT(chosen.init->points, taken.init->points * 3 / 2);
  EXPECT_GE(chosen.init->median_parallax_deg, InitializationOptions{}.min_median_parallax_deg);
}

// Patient 8's rotation sweep: frames 0 and 1 are 8.9 mm and 10.7 deg apart and share 42
// points, a map the tracker lost at frame 2 (2 of 114 frames tracked). A pair that weak
// sends the search on to later first frames, whose pairs share many more.
TEST(SlamInitialization, LooksFurtherWhenTheFirstFramesGiveOnlyAWeakMap) {
  sim::SimulationOptions simulation = rotation_sweep();
  simulation.seed = 8;
  const sim::SimulatedScene scene(simulation);
  SweepStart source(scene, 12);
  InitializationOptions first_frame_only;
  first_frame_only.min_good_points = 0;
  const Initialized weak = initialize(scene, source, first_frame_only);
  ASSERT_TRUE(weak.init);
  EXPECT_EQ(weak.init->first, 0u);
  EXPECT_LT(weak.init->points, InitializationOptions{}.min_good_points);
  const Initialized strong = initialize(scene, source, InitializationOptions{});
  ASSERT_TRUE(strong.init);
  EXPECT_GT(strong.init->first, 0u);
  EXPECT_LT(strong.init->first, static_cast<std::size_t>(InitializationOptions{}.max_first_frames));
  EXPECT_GE(strong.init->points, 2 * InitializationOptions{}.min_good_points);
}

TEST(SlamInitialization, RefusesBadOptionsNamingTheField) {
  InitializationOptions options;
  EXPECT_EQ(options.check(), "");
  options.quality_window = -1;
  EXPECT_EQ(options.check(), "quality_window must not be negative");
  options = InitializationOptions{};
  options.max_ambiguity = 1.5;
  EXPECT_EQ(options.check(), "max_ambiguity must be in (0, 1]");
  options = InitializationOptions{};
  options.first_frames = 0;
  EXPECT_EQ(options.check(), "first_frames must be at least 1");
  options = InitializationOptions{};
  options.max_first_frames = 0;
  EXPECT_EQ(options.check(), "max_first_frames must be at least first_frames");
  options = InitializationOptions{};
  options.min_good_points = -1;
  EXPECT_EQ(options.check(), "min_good_points must not be negative");
}

}  // namespace
}  // namespace skinmap
