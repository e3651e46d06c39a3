#include "engine/fusion/pose_fusion.h"

#include <random>

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/fusion/probe_motion.h"
#include "engine/fusion/regularity_image.h"
#include "engine/simulation/simulator.h"
#include "engine/slam/pose_refinement.h"
#include "engine/slam/reprojection_cost.h"

namespace skinmap {
namespace {

// A short lower-leg-like sweep (about 25 frames): the ultrasound frames and poses are
// the simulator's; the "camera-only" SLAM result is built from skin points seen at
// chosen poses, so each test controls what the camera says.
sim::SimulationOptions short_sweep() {
  sim::SimulationOptions o;
  o.seed = 3;
  o.surface = sim::SurfaceType::kCylinder;
  o.path.length_mm = 10.0;  // 4 mm to the second frame, then 0.26 mm per frame
  o.path.speed_mm_s = 2.6;
  return o;
}

// Rendered once: fusion reads each frame up to three times.
class SceneUltrasound : public UltrasoundFrameSource {
 public:
  explicit SceneUltrasound(const sim::SimulatedScene& scene) {
    for (std::size_t i = 0; i < scene.frame_count(); ++i) frames_.push_back(scene.render_ultrasound(i));
  }
  std::size_t size() const override { return frames_.size(); }
  cv::Mat ultrasound_frame(std::size_t index) override { return frames_.at(index); }

 private:
  std::vector<cv::Mat> frames_;
};

struct Fixture {
  sim::SimulatedScene scene;
  SceneUltrasound ultrasound{scene};
  UltrasoundGeometry geometry{0.1, 0.1, scene.camera_from_image()};
  std::vector<double> times;
  explicit Fixture(const sim::SimulationOptions& options = short_sweep()) : scene(options) {
    for (std::size_t i = 0; i < scene.frame_count(); ++i) times.push_back(scene.time(i));
  }
  Rigid3 true_camera_from_world(std::size_t i) const { return scene.world_from_camera(i).inverse(); }
  Rigid3 true_previous_from_current(std::size_t i) const {
    return scene.world_from_image(i - 1).inverse() * scene.world_from_image(i);
  }
};

// Skin points 20-35 mm in front of each camera at `seen_from[i]`, observed with
// `pixel_noise` px; each frame's pose is refined against them, as SLAM's final pass.
SlamResult camera_only(const Fixture& f, const std::vector<Rigid3>& seen_from, double pixel_noise, unsigned seed = 7) {
  const Eigen::Matrix3d K = f.scene.camera().K();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(40.0, 600.0), v(40.0, 440.0), depth(20.0, 35.0);
  std::normal_distribution<double> noise(0.0, pixel_noise);
  SlamResult slam;
  slam.metric = true;
  for (std::size_t i = 0; i < seen_from.size(); ++i) {
    SlamFrame frame;
    std::vector<Eigen::Vector3d> points;
    for (int k = 0; k < 80; ++k) {
      const Eigen::Vector2d px(u(rng), v(rng));
      const double z = depth(rng);
      const Eigen::Vector3d in_camera(z * (px.x() - K(0, 2)) / K(0, 0), z * (px.y() - K(1, 2)) / K(1, 1), z);
      const Eigen::Vector3d world = seen_from[i].inverse() * in_camera;
      frame.map_points.push_back(slam.map.add_point(world));
      frame.pixels.push_back(px + Eigen::Vector2d(noise(rng), noise(rng)));
      points.push_back(world);
    }
    PoseRefinementOptions refine;
    refine.covariance = true;
    const PoseRefinement r = refine_pose(seen_from[i], points, frame.pixels, K, refine);
    frame.tracked = true;
    frame.camera_from_world = r.camera_from_world;
    frame.rms_px = r.rms_px;
    frame.inliers = r.inliers;
    frame.covariance = *r.covariance * std::max(r.rms_px * r.rms_px, 0.01);
    slam.frames.push_back(std::move(frame));
  }
  return slam;
}

std::vector<Rigid3> true_poses(const Fixture& f) {
  std::vector<Rigid3> poses;
  for (std::size_t i = 0; i < f.scene.frame_count(); ++i) poses.push_back(f.true_camera_from_world(i));
  return poses;
}

// The image pose error of a camera pose, in the (true) image frame's axes.
Eigen::Vector3d image_translation_error(const Fixture& f, std::size_t i, const Rigid3& camera_from_world) {
  const Rigid3 estimated = camera_from_world.inverse() * f.scene.camera_from_image();
  return f.scene.world_from_image(i).inverse() * estimated.translation;
}

TEST(UltrasoundRegularity, IsLowestAtTheTruePoseInPlaneAndBlindToElevation) {
  Fixture f;
  const FusionOptions options;
  const std::size_t i = 8;
  const RegularityImage previous = smooth_ultrasound(f.scene.render_ultrasound(i - 1), options.blur_sigma_px);
  const RegularityImage current = smooth_ultrasound(f.scene.render_ultrasound(i), options.blur_sigma_px);
  const std::vector<RegularitySample> samples = central_samples(current, f.geometry, options);
  ASSERT_GT(samples.size(), 1000u);
  const Rigid3 truth = f.true_previous_from_current(i);
  const double at_truth = regularity(previous, samples, truth, f.geometry, 255.0).mean_abs_grey;
  auto shifted = [&](int axis, double mm) {
    Rigid3 shift;
    shift.translation[axis] = mm;
    return regularity(previous, samples, shift * truth, f.geometry, 255.0).mean_abs_grey;
  };
  // Lateral and axial shifts of 0.1 mm (one pixel) are seen; an elevational one is
  // projected away, as the thesis notes for its Z axis.
  EXPECT_GT(shifted(0, 0.1), at_truth + 0.3);
  EXPECT_GT(shifted(0, -0.1), at_truth + 0.3);
  EXPECT_GT(shifted(1, 0.1), at_truth + 0.3);
  EXPECT_GT(shifted(1, -0.1), at_truth + 0.3);
  EXPECT_NEAR(shifted(2, 0.5), at_truth, 1e-9);
  Rigid3 far_away;
  far_away.translation = Eigen::Vector3d(100.0, 0.0, 0.0);
  const RegularityScore far = regularity(previous, samples, far_away * truth, f.geometry, 255.0);
  EXPECT_EQ(far.outside, far.samples);
  EXPECT_DOUBLE_EQ(far.mean_abs_grey, 255.0);
}

TEST(ProbeMotion, MeasuresNoVelocityChangeOnAConstantVelocityPath) {
  const Rigid3 camera_from_image = Rigid3::from_rotation_matrix(
      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix(), Eigen::Vector3d(1.0, 27.5, 42.0));
  const Rigid3 step = Rigid3::from_rotation_matrix(
      Eigen::AngleAxisd(0.002, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix(), Eigen::Vector3d(0.1, 0.02, 0.26));
  std::vector<std::optional<Rigid3>> camera_from_world;
  std::vector<double> times;
  Rigid3 world_from_image;
  for (int i = 0; i < 20; ++i) {
    camera_from_world.push_back((world_from_image * camera_from_image.inverse()).inverse());
    times.push_back(0.1 * i);
    world_from_image = world_from_image * step;
  }
  const ProbeStep measured = probe_step(*camera_from_world[3], *camera_from_world[4], camera_from_image);
  EXPECT_NEAR((measured.translation - step.translation).norm(), 0.0, 1e-9);
  const PriorSpread still = measure_prior_spread(camera_from_world, times, camera_from_image);
  EXPECT_EQ(still.samples, 18);
  EXPECT_LT(still.translation_mm, 1e-9);
  EXPECT_LT(still.rotation_deg, 1e-7);
  // Jitter of known size on every frame shows up as a spread of that order.
  std::mt19937 rng(3);
  std::normal_distribution<double> jitter(0.0, 0.02);
  for (auto& pose : camera_from_world) pose->translation += Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
  const PriorSpread noisy = measure_prior_spread(camera_from_world, times, camera_from_image);
  EXPECT_GT(noisy.translation_mm, 0.02);
  EXPECT_LT(noisy.translation_mm, 0.2);
}

TEST(PoseFusion, KeepsAccurateCameraPosesWhereTheyAre) {
  Fixture f;
  const SlamResult slam = camera_only(f, true_poses(f), 0.3);
  const FusionResult fused =
      fuse_poses(slam, f.times, f.ultrasound, f.geometry, f.scene.camera().K(), FusionOptions{}, Progress::none());
  EXPECT_TRUE(fused.skipped.empty());
  EXPECT_TRUE(fused.measured_prior && fused.measured_ultrasound);
  EXPECT_GT(fused.ultrasound_grey, 1.0);
  EXPECT_LT(fused.ultrasound_grey, 30.0);
  EXPECT_EQ(fused.frames[0].outcome, FusionOutcome::kNoPrevious);
  EXPECT_GT(fused.fused, static_cast<int>(slam.frames.size()) / 2);
  for (std::size_t i = 0; i < slam.frames.size(); ++i) {
    const FusedFrame& frame = fused.frames[i];
    // The guard: a fused pose is within max_sigma of the camera's covariance, and
    // every frame has a covariance.
    if (frame.outcome == FusionOutcome::kFused) EXPECT_LE(frame.sigma_moved, FusionOptions{}.max_sigma) << i;
    else EXPECT_EQ(translation_distance(frame.camera_from_world, slam.frames[i].camera_from_world), 0.0) << i;
    ASSERT_TRUE(frame.covariance) << i;
    EXPECT_GT((frame.covariance->bottomRightCorner<3, 3>().trace()), 0.0);
    EXPECT_LT(translation_distance(frame.camera_from_world, f.true_camera_from_world(i)), 0.05) << i;
  }
}

TEST(PoseFusion, UltrasoundPullsAnAxiallyWrongCameraTowardsTheTruthWhenTheCameraIsWeak) {
  Fixture f;
  ASSERT_GT(f.scene.frame_count(), 20u);
  // Frames 10 on seen by a camera that believes the image 0.15 mm deeper than it is.
  std::vector<Rigid3> seen = true_poses(f);
  Rigid3 deeper;
  deeper.translation = Eigen::Vector3d(0.0, 0.15, 0.0);
  for (std::size_t i = 10; i < seen.size(); ++i) {
    const Rigid3 image = f.scene.world_from_image(i) * deeper;
    seen[i] = (image * f.scene.camera_from_image().inverse()).inverse();
  }
  const SlamResult slam = camera_only(f, seen, 0.3);
  FusionOptions weak_camera;
  weak_camera.reprojection_px = 6.0;
  weak_camera.max_sigma = 1e9;
  weak_camera.max_rms_increase = 1e9;
  const FusionResult fused =
      fuse_poses(slam, f.times, f.ultrasound, f.geometry, f.scene.camera().K(), weak_camera, Progress::none());
  // At the jump the previous image pins the axial position: most of the 0.15 mm is removed.
  const double camera_error = image_translation_error(f, 10, slam.frames[10].camera_from_world).y();
  const double fused_error = image_translation_error(f, 10, fused.frames[10].camera_from_world).y();
  EXPECT_NEAR(camera_error, 0.15, 0.03);
  EXPECT_LT(std::abs(fused_error), 0.5 * std::abs(camera_error)) << fused_error;
  EXPECT_LT(fused.frames[10].fused_us_grey, fused.frames[10].camera_us_grey);

  // With the default guard the camera's covariance does not allow such a move.
  const FusionResult guarded =
      fuse_poses(slam, f.times, f.ultrasound, f.geometry, f.scene.camera().K(), FusionOptions{}, Progress::none());
  EXPECT_NE(guarded.frames[10].outcome, FusionOutcome::kFused);
  EXPECT_EQ(translation_distance(guarded.frames[10].camera_from_world, slam.frames[10].camera_from_world), 0.0);
}

// Predicted against actual: over the fused frames of sweeps seen by a noisy camera
// (1 px on 80 points, so that the ultrasound term carries weight), the RMS of each
// pose parameter's error over the RMS of its predicted sd, and the mean Mahalanobis
// distance squared (6 when the covariance is right).
struct CovarianceCheck {
  std::array<double, 6> ratio{};  // actual / predicted, [rotation x y z, translation x y z]
  double mean_chi2 = 0.0;
  double samples_per_independent = 0.0;  // as measured, mean over the sweeps
  int frames = 0;
};

CovarianceCheck check_fused_covariance(const FusionOptions& options) {
  CovarianceCheck out;
  std::array<double, 6> error2{}, predicted2{};
  for (const unsigned seed : {3u, 4u}) {
    sim::SimulationOptions o = short_sweep();
    o.seed = seed;
    o.path.length_mm = 14.0;
    Fixture f(o);
    const SlamResult slam = camera_only(f, true_poses(f), 1.0, seed);
    const FusionResult fused = fuse_poses(slam, f.times, f.ultrasound, f.geometry, f.scene.camera().K(), options, Progress::none());
    std::printf("[ measure ] seed %u: spreads %.4f mm %.4f deg %.2f grey, %.2f samples per independent one\n", seed,
                fused.prior_translation_mm, fused.prior_rotation_deg, fused.ultrasound_grey, fused.ultrasound_samples_per_independent);
    out.samples_per_independent += 0.5 * fused.ultrasound_samples_per_independent;
    for (std::size_t i = 0; i < fused.frames.size(); ++i) {
      const FusedFrame& frame = fused.frames[i];
      if (frame.outcome != FusionOutcome::kFused || !frame.covariance) continue;
      const std::array<double, 6> a = slam_detail::camera_parameters(frame.camera_from_world);
      const std::array<double, 6> b = slam_detail::camera_parameters(f.true_camera_from_world(i));
      Eigen::Matrix<double, 6, 1> e;
      for (int k = 0; k < 6; ++k) e[k] = a[static_cast<std::size_t>(k)] - b[static_cast<std::size_t>(k)];
      out.mean_chi2 += e.dot(frame.covariance->ldlt().solve(e));
      for (std::size_t k = 0; k < 6; ++k) {
        error2[k] += e[static_cast<Eigen::Index>(k)] * e[static_cast<Eigen::Index>(k)];
        predicted2[k] += (*frame.covariance)(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k));
      }
      ++out.frames;
    }
  }
  for (std::size_t k = 0; k < 6; ++k) out.ratio[k] = std::sqrt(error2[k] / predicted2[k]);
  out.mean_chi2 /= std::max(1, out.frames);
  std::printf("[ measure ] %d fused frames: actual / predicted sd rotation %.2f %.2f %.2f translation %.2f %.2f %.2f; "
              "mean chi2 %.2f (6 expected)\n",
              out.frames, out.ratio[0], out.ratio[1], out.ratio[2], out.ratio[3], out.ratio[4], out.ratio[5], out.mean_chi2);
  return out;
}

// Counting the previous pose's uncertainty and the image samples' correlation (the
// thesis' independent samples with the previous pose taken as exact were 18x optimistic
// about the in-plane rotation, mean chi2 ~13800). Still optimistic about the in-plane
// rotation (~3.8x) and the rotation about the axial axis (~2.1x): the differences
// between slices hold anatomy, not only speckle, which no noise level captures.
TEST(PoseFusion, FusedCovarianceCountsThePreviousPoseAndCorrelatedSamples) {
  FusionOptions options;
  options.max_sigma = 1e9;  // every frame fused, so that each one is checked
  options.max_rms_increase = 1e9;
  const CovarianceCheck c = check_fused_covariance(options);
  ASSERT_GT(c.frames, 40);
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_GT(c.ratio[k], 1.0 / 1.5) << k;
    EXPECT_LT(c.ratio[k], k < 3 ? 4.5 : 2.0) << k;
  }
  EXPECT_LT(c.mean_chi2, 30.0);
  EXPECT_GT(c.samples_per_independent, 2.0);
  EXPECT_LT(c.samples_per_independent, 8.0);
}

TEST(PoseFusion, LeavesArbitraryScalePosesAloneAndRefusesMismatchedInput) {
  Fixture f;
  SlamResult slam = camera_only(f, true_poses(f), 0.3);
  slam.metric = false;
  const FusionResult skipped =
      fuse_poses(slam, f.times, f.ultrasound, f.geometry, f.scene.camera().K(), FusionOptions{}, Progress::none());
  EXPECT_NE(skipped.skipped.find("arbitrary scale"), std::string::npos);
  EXPECT_EQ(skipped.fused, 0);
  for (std::size_t i = 0; i < slam.frames.size(); ++i) {
    EXPECT_EQ(translation_distance(skipped.frames[i].camera_from_world, slam.frames[i].camera_from_world), 0.0);
  }
  std::vector<double> short_times(f.times.begin(), f.times.end() - 1);
  EXPECT_THROW(fuse_poses(slam, short_times, f.ultrasound, f.geometry, f.scene.camera().K(), FusionOptions{}, Progress::none()),
               Error);
  FusionOptions bad;
  bad.blur_sigma_px = 0.0;
  EXPECT_EQ(bad.check(), "blur_sigma_px must be in (0, 20]");
  try {
    fuse_poses(slam, f.times, f.ultrasound, f.geometry, f.scene.camera().K(), bad, Progress::none());
    FAIL() << "bad options accepted";
  } catch (const Error& e) {
    EXPECT_NE(e.reason().find("blur_sigma_px"), std::string::npos);
  }
}

}  // namespace
}  // namespace skinmap
