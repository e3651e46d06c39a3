// Bayesian pose fusion (issue 6, thesis 2.3 and 6.3.2) on simulated sessions of the
// thesis' kind (lower-leg-like linear freehand sweeps of ~110 mm): fused versus
// camera-only poses of the same SLAM run, errors per axis in the first ultrasound
// image's frame (X lateral, Y axial, Z elevational; rotations as the components of the
// error rotation about those axes), the fusion's cost per frame, and how often the
// guard kept the camera-only pose. The same fusion without the guard shows what the
// thesis' energy alone does to the camera's poses, and with the camera down-weighted
// (5 px) where the ultrasound alone would lead.
//
// Usage: bench_fusion [--quick] [--only NAME] [--results DIR]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "bench/harness/bench_report.h"
#include "engine/fusion/pose_fusion.h"
#include "engine/simulation/scene_camera_frames.h"
#include "engine/simulation/simulator.h"
#include "engine/slam/skin_slam.h"

namespace {

using namespace skinmap;
using namespace skinmap::sim;

class MemoryUltrasound : public UltrasoundFrameSource {
 public:
  explicit MemoryUltrasound(const SimulatedScene& scene) {
    for (std::size_t i = 0; i < scene.frame_count(); ++i) frames_.push_back(scene.render_ultrasound(i));
  }
  std::size_t size() const override { return frames_.size(); }
  cv::Mat ultrasound_frame(std::size_t index) override { return frames_.at(index); }

 private:
  std::vector<cv::Mat> frames_;
};

// Per axis of the first image's frame U1: |error| maximum and mean over tracked frames.
struct AxisErrors {
  Eigen::Vector3d max_mm = Eigen::Vector3d::Zero(), mean_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_deg = Eigen::Vector3d::Zero(), mean_deg = Eigen::Vector3d::Zero();
  double max_translation_mm = 0.0, max_rotation_deg = 0.0;
  int frames = 0;
};

AxisErrors axis_errors(const std::vector<SlamFrame>& frames, const SimulatedScene& scene) {
  AxisErrors e;
  std::size_t reference = frames.size();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].tracked) {
      reference = i;
      break;
    }
  }
  if (reference == frames.size()) return e;
  auto estimate = [&](std::size_t i) { return frames[i].camera_from_world.inverse() * scene.camera_from_image(); };
  const Rigid3 est_ref_inv = estimate(reference).inverse();
  const Rigid3 true_ref_inv = scene.world_from_image(reference).inverse();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].tracked) continue;
    const Rigid3 est = est_ref_inv * estimate(i);
    const Rigid3 truth = true_ref_inv * scene.world_from_image(i);
    const Eigen::Vector3d dt = (est.translation - truth.translation).cwiseAbs();
    const Eigen::AngleAxisd aa(est.rotation * truth.rotation.inverse());
    const Eigen::Vector3d dr = (aa.angle() * aa.axis() * 180.0 / M_PI).cwiseAbs();
    e.max_mm = e.max_mm.cwiseMax(dt);
    e.max_deg = e.max_deg.cwiseMax(dr);
    e.mean_mm += dt;
    e.mean_deg += dr;
    e.max_translation_mm = std::max(e.max_translation_mm, (est.translation - truth.translation).norm());
    e.max_rotation_deg = std::max(e.max_rotation_deg, std::abs(aa.angle()) * 180.0 / M_PI);
    ++e.frames;
  }
  e.mean_mm /= e.frames;
  e.mean_deg /= e.frames;
  return e;
}

struct Case {
  std::string name;
  SimulationOptions simulation;
};

std::vector<Case> cases(bool quick) {
  std::vector<Case> all;
  auto add = [&](const std::string& name, SurfaceType surface, std::uint32_t seed, TextureKind texture) {
    Case c;
    c.name = name;
    c.simulation.seed = seed;
    c.simulation.surface = surface;
    c.simulation.path.type = PathType::kLinear;
    c.simulation.path.length_mm = 111.0;
    c.simulation.path.speed_mm_s = 2.6;  // 413 frames at 10 fps, as bench_slam's lower-leg scan
    c.simulation.texture.kind = texture;
    all.push_back(c);
  };
  add("lower leg seed 1", SurfaceType::kCylinder, 1, TextureKind::kNatural);
  if (quick) return all;
  add("lower leg seed 2", SurfaceType::kCylinder, 2, TextureKind::kNatural);
  add("lower leg seed 3", SurfaceType::kCylinder, 3, TextureKind::kNatural);
  add("plane seed 4", SurfaceType::kPlane, 4, TextureKind::kNatural);
  add("curved seed 5", SurfaceType::kCurved, 5, TextureKind::kNatural);
  return all;
}

const char* kAxis[3] = {"X lateral", "Y axial", "Z elevational"};

void add_errors(bench::BenchReport& report, const std::string& label, const AxisErrors& e, const std::string& baseline) {
  for (int k = 0; k < 3; ++k) {
    const std::string t = std::string(" translation ") + kAxis[k];
    const std::string r = std::string(" rotation about ") + kAxis[k];
    report.add({label + ": max" + t, e.max_mm[k], "mm", baseline.empty() ? "" : baseline + ": max" + t, ""});
    report.add({label + ": mean" + t, e.mean_mm[k], "mm", baseline.empty() ? "" : baseline + ": mean" + t, ""});
    report.add({label + ": max" + r, e.max_deg[k], "deg", baseline.empty() ? "" : baseline + ": max" + r, ""});
    report.add({label + ": mean" + r, e.mean_deg[k], "deg", baseline.empty() ? "" : baseline + ": mean" + r, ""});
  }
  report.add({label + ": max translation error", e.max_translation_mm, "mm",
              baseline.empty() ? "" : baseline + ": max translation error", ""});
  report.add({label + ": max rotation error", e.max_rotation_deg, "deg",
              baseline.empty() ? "" : baseline + ": max rotation error", ""});
}

void print_errors(const char* what, const AxisErrors& e) {
  std::printf("  %-22s max t %.3f %.3f %.3f mm (|t| %.3f) mean t %.3f %.3f %.3f | max r %.3f %.3f %.3f deg (|r| %.3f) mean r %.3f %.3f %.3f\n",
              what, e.max_mm[0], e.max_mm[1], e.max_mm[2], e.max_translation_mm, e.mean_mm[0], e.mean_mm[1], e.mean_mm[2],
              e.max_deg[0], e.max_deg[1], e.max_deg[2], e.max_rotation_deg, e.mean_deg[0], e.mean_deg[1], e.mean_deg[2]);
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::string only;
  std::filesystem::path results = bench::default_results_dir();
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    else if (i + 1 < argc && std::strcmp(argv[i], "--only") == 0) only = argv[++i];
    else if (i + 1 < argc && std::strcmp(argv[i], "--results") == 0) results = argv[++i];
  }
  bench::BenchReport report("fusion",
                            "Bayesian pose fusion (thesis 2.3): fused vs camera-only poses of the same skin SLAM run on "
                            "simulated 111 mm lower-leg-like sweeps, per axis of the first ultrasound image (issue 6)");
  const FusionOptions defaults;
  report.set_parameter("blur_sigma_px", defaults.blur_sigma_px);
  report.set_parameter("stride_px", defaults.stride_px);
  report.set_parameter("max_sigma", defaults.max_sigma);
  report.set_parameter("machine_note", "2 cores shared with other builds: times are indicative");
  nlohmann::json spreads = nlohmann::json::array();
  for (const Case& c : cases(quick)) {
    if (!only.empty() && c.name != only) continue;
    const SimulatedScene scene(c.simulation);
    SceneCameraFrames camera_frames(scene);
    SlamOptions slam_options;
    slam_options.marker_size_mm = c.simulation.marker_size_mm;
    auto start = std::chrono::steady_clock::now();
    const SlamResult slam = run_skin_slam(camera_frames, scene.camera(), slam_options, Progress::none());
    const double slam_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    MemoryUltrasound ultrasound(scene);
    std::vector<double> times;
    for (std::size_t i = 0; i < scene.frame_count(); ++i) times.push_back(scene.time(i));
    const UltrasoundGeometry geometry{c.simulation.ultrasound.spacing_mm, c.simulation.ultrasound.spacing_mm,
                                      scene.camera_from_image()};
    const FusionResult fused = fuse_poses(slam, times, ultrasound, geometry, scene.camera().K(), defaults, Progress::none());
    FusionOptions unguarded = defaults;
    unguarded.max_sigma = std::numeric_limits<double>::max();
    unguarded.max_rms_increase = 1e9;
    const FusionResult raw = fuse_poses(slam, times, ultrasound, geometry, scene.camera().K(), unguarded, Progress::none());
    // Where the ultrasound would lead if trusted over the camera: the camera's pixels
    // given a 5 px spread (about 10x its measured RMS), no guard.
    FusionOptions ultrasound_led = unguarded;
    ultrasound_led.reprojection_px = 5.0;
    const FusionResult led = fuse_poses(slam, times, ultrasound, geometry, scene.camera().K(), ultrasound_led, Progress::none());

    SlamResult with_fusion = slam, without_guard = slam, led_by_ultrasound = slam;
    apply_fused_poses(with_fusion, fused);
    apply_fused_poses(without_guard, raw);
    apply_fused_poses(led_by_ultrasound, led);
    const AxisErrors camera_only = axis_errors(slam.frames, scene);
    const AxisErrors fusion = axis_errors(with_fusion.frames, scene);
    const AxisErrors no_guard = axis_errors(without_guard.frames, scene);
    const AxisErrors us_led = axis_errors(led_by_ultrasound.frames, scene);
    int tracked = 0, attempted = 0, guard_cov = 0, guard_rms = 0;
    double solve_seconds = 0.0, moved = 0.0;
    for (std::size_t i = 0; i < fused.frames.size(); ++i) {
      const FusedFrame& f = fused.frames[i];
      tracked += slam.frames[i].tracked ? 1 : 0;
      if (f.outcome == FusionOutcome::kUntracked || f.outcome == FusionOutcome::kNoPrevious) continue;
      ++attempted;
      solve_seconds += f.seconds;
      guard_cov += f.outcome == FusionOutcome::kGuardCovariance ? 1 : 0;
      guard_rms += f.outcome == FusionOutcome::kGuardReprojection ? 1 : 0;
      moved += raw.frames[i].sigma_moved;
    }
    const std::string label = c.name + " (" + std::to_string(scene.frame_count()) + " frames)";
    std::printf("%s: SLAM %.1f s, tracked %d, metric %d; fusion %.2f s (%.1f ms per frame solving), fused %d kept %d "
                "(covariance guard %d, reprojection guard %d); spreads %.4f mm %.4f deg %.2f grey; unguarded moved %.2f sigma on average\n",
                label.c_str(), slam_seconds, tracked, slam.metric ? 1 : 0, fused.seconds,
                attempted > 0 ? 1000.0 * solve_seconds / attempted : 0.0, fused.fused, fused.kept, guard_cov, guard_rms,
                fused.prior_translation_mm, fused.prior_rotation_deg, fused.ultrasound_grey,
                attempted > 0 ? moved / attempted : 0.0);
    print_errors("camera only", camera_only);
    print_errors("fused (guarded)", fusion);
    print_errors("fused without guard", no_guard);
    print_errors("ultrasound-led", us_led);
    std::fflush(stdout);
    const std::string cam = label + " camera only", fus = label + " fused", raw_label = label + " fused without guard";
    add_errors(report, cam, camera_only, "");
    add_errors(report, fus, fusion, cam);
    add_errors(report, raw_label, no_guard, cam);
    add_errors(report, label + " ultrasound-led (camera at 5 px, no guard)", us_led, cam);
    double worse_mm = -1e9, worse_deg = -1e9;
    for (int k = 0; k < 3; ++k) {
      worse_mm = std::max({worse_mm, fusion.max_mm[k] - camera_only.max_mm[k], fusion.mean_mm[k] - camera_only.mean_mm[k]});
      worse_deg = std::max({worse_deg, fusion.max_deg[k] - camera_only.max_deg[k], fusion.mean_deg[k] - camera_only.mean_deg[k]});
    }
    // The camera's own per-frame 1-sigma (median over frames): the noise level against
    // which a change in error is judged.
    std::vector<double> sigma_mm, sigma_deg;
    for (const SlamFrame& f : slam.frames) {
      if (!f.tracked || !f.covariance) continue;
      const Eigen::Matrix3d R = f.camera_from_world.rotation_matrix();
      sigma_mm.push_back(std::sqrt((R.transpose() * f.covariance->block<3, 3>(3, 3) * R).trace()));
      sigma_deg.push_back(std::sqrt(f.covariance->block<3, 3>(0, 0).trace()) * 180.0 / M_PI);
    }
    auto median = [](std::vector<double> v) {
      if (v.empty()) return 0.0;
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      return v[v.size() / 2];
    };
    std::printf("  guarded fusion's largest increase of a per-axis max or mean error: %+.4f mm %+.4f deg "
                "(camera-only 1-sigma, median: %.4f mm %.4f deg)\n",
                worse_mm, worse_deg, median(sigma_mm), median(sigma_deg));
    report.add({label + ": camera-only pose 1-sigma (median), translation", median(sigma_mm), "mm", "",
                "from the SLAM covariance: the noise level"});
    report.add({label + ": camera-only pose 1-sigma (median), rotation", median(sigma_deg), "deg", "", ""});
    report.add({label + ": guarded fusion, largest per-axis error increase", worse_mm, "mm", "",
                "max over axes of (fused - camera-only) max and mean errors; <= 0 means never worse"});
    report.add({label + ": guarded fusion, largest per-axis rotation error increase", worse_deg, "deg", "", ""});
    report.add({label + ": skin SLAM wall time", slam_seconds, "s", "", "baseline for the fusion's cost"});
    report.add_with_ratio({label + ": fusion wall time", fused.seconds, "s", label + ": skin SLAM wall time",
                           "includes measuring the spreads; ultrasound frames pre-rendered in memory"});
    report.add({label + ": fusion solve per frame", attempted > 0 ? 1000.0 * solve_seconds / attempted : 0.0, "ms", "",
                "LM solve and covariance per frame"});
    report.add({label + ": frames fused", static_cast<double>(fused.fused), "", "", ""});
    report.add({label + ": frames kept camera-only by the guard", static_cast<double>(guard_cov + guard_rms), "", "", ""});
    report.add({label + ": unguarded fused pose from camera-only, mean", attempted > 0 ? moved / attempted : 0.0, "sigma", "",
                "Mahalanobis, camera-only covariance"});
    spreads.push_back({{"case", c.name},
                       {"prior_translation_mm", fused.prior_translation_mm},
                       {"prior_rotation_deg", fused.prior_rotation_deg},
                       {"ultrasound_grey", fused.ultrasound_grey}});
  }
  report.set_parameter("measured spreads", spreads);
  report.write(results);
  return 0;
}
