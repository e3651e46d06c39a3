// Skin SLAM on simulated sessions (issue 5, thesis 6.3.2): ultrasound image pose errors
// relative to the first image against ground truth, drift per 10 mm of travel (slope of
// error over distance), tracked frames, scale error against the marker, and stage
// times; error against travel distance for the plot (thesis figure 6-11).
// Baseline in the same run: the same sessions with loop closure and the final global
// bundle adjustment off (the thesis' incremental scheme).
//
// Beside it, the same full runs with the other frame stream (SIFT on every frame against
// Lucas-Kanade between SIFT keyframes, SlamOptions::stream), for speed against accuracy.
//
// Usage: bench_slam [--quick] [--only NAME] [--length-mm L] [--seed N] [--seeds COUNT] [--results DIR]
// --seeds COUNT > 1 runs the sweeps for COUNT patients from --seed instead (skin_slam_seeds.json).
//                   [--marker-gamma G] [--flat-skin]
// `--only lower-leg` runs the speed case alone.
// Development aids (environment): SKINMAP_BENCH_SESSION=DIR evaluates one recorded
// session with ground truth; SKINMAP_BENCH_NO_BASELINE skips the baseline runs;
// SKINMAP_BENCH_DEBUG prints per-window scale and per-frame errors;
// SKINMAP_BENCH_NO_RELOCALIZATION skips the relocalization figures;
// SKINMAP_BENCH_NO_STREAM_COMPARISON skips the other frame stream's runs;
// SKINMAP_BENCH_NO_PROBE_CONTACT skips the runs with the probe-contact adjustment;
// SKINMAP_BENCH_NO_FEATURES_ALONE skips the lower-leg scan's SIFT-alone baseline and
// SKINMAP_BENCH_SPEED_STREAM=sift|klt runs it with one stream only;
// SKINMAP_BENCH_MARKER_CHECK only compares the detected marker with its true projection. --marker-gamma G
// and --flat-skin override the marker's edge gamma and skin model (bisecting the scale).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <cstring>
#include <fstream>
#include <map>
#include <thread>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "bench/harness/bench_report.h"
#include "engine/core/log.h"
#include "engine/geometry/trajectory_error.h"
#include "engine/features/scale_marker_detector.h"
#include "engine/simulation/scene_camera_frames.h"
#include "engine/simulation/simulator.h"
#include "engine/io/session_bundle.h"
#include "engine/pipelines/relocalization.h"
#include "engine/slam/frame_tracker.h"
#include "engine/slam/map_descriptor_index.h"
#include "engine/slam/skin_slam.h"

namespace {

using namespace skinmap;
using namespace skinmap::sim;

// The sweep played forwards then backwards: the probe returns over skin it mapped,
// which is what loop closure is for.
class ThereAndBack : public CameraFrameSource {
 public:
  explicit ThereAndBack(const SimulatedScene& scene) : scene_(scene) {}
  std::size_t size() const override { return 2 * scene_.frame_count() - 1; }
  std::size_t scene_index(std::size_t i) const { return i < scene_.frame_count() ? i : size() - 1 - i; }
  cv::Mat camera_frame(std::size_t index) override { return scene_.render_camera(scene_index(index)); }

 private:
  const SimulatedScene& scene_;
};

void there_and_back_case(bench::BenchReport& report, std::uint32_t seed, double length_mm) {
  SimulationOptions simulation;
  simulation.seed = seed;
  simulation.path.type = PathType::kFreehand;
  simulation.path.length_mm = length_mm;
  const SimulatedScene scene(simulation);
  for (const bool loops : {false, true}) {
    ThereAndBack frames(scene);
    SlamOptions options;
    options.stream = FrameStreamKind::kSiftEveryFrame;  // as the unlabelled rows elsewhere
    options.marker_size_mm = simulation.marker_size_mm;
    options.loop_closure.enabled = loops;
    const SlamResult slam = run_skin_slam(frames, scene.camera(), options, Progress::none());
    std::vector<std::optional<Rigid3>> estimated;
    std::vector<Rigid3> truth;
    int tracked = 0;
    for (std::size_t i = 0; i < slam.frames.size(); ++i) {
      const SlamFrame& f = slam.frames[i];
      tracked += f.tracked ? 1 : 0;
      estimated.push_back(f.tracked ? std::optional<Rigid3>(f.camera_from_world.inverse() * scene.camera_from_image())
                                    : std::nullopt);
      truth.push_back(scene.world_from_image(frames.scene_index(i)));
    }
    const auto e = trajectory_error(estimated, truth, !slam.metric);
    if (!e) continue;
    const PoseError& last = e->frames.back();
    const std::string label = std::string("freehand there and back 2 x ") + std::to_string(static_cast<int>(length_mm)) +
                              " mm" + (loops ? "" : " (no loop closure, baseline)");
    std::printf("%-48s tracked %d/%zu loops %zu | max %.3f mm %.3f deg | back at the start: %.3f mm %.3f deg\n", label.c_str(),
                tracked, slam.frames.size(), slam.loops.size(), e->max_translation_mm, e->max_rotation_deg,
                last.translation_mm, last.rotation_deg);
    report.add({label + ": max translation error", e->max_translation_mm, "mm", "", "target <= 1 mm with loop closure"});
    report.add({label + ": max rotation error", e->max_rotation_deg, "deg", "", "target <= 1 deg"});
    report.add({label + ": error back at the start", last.translation_mm, "mm", "", ""});
    report.add({label + ": loops closed", static_cast<double>(slam.loops.size()), "", "", ""});
  }
}

// Frames rendered once and held decoded, so that timing measures SLAM alone.
class MemoryFrames : public CameraFrameSource {
 public:
  explicit MemoryFrames(const SimulatedScene& scene) {
    for (std::size_t i = 0; i < scene.frame_count(); ++i) frames_.push_back(scene.render_camera(i));
  }
  std::size_t size() const override { return frames_.size(); }
  cv::Mat camera_frame(std::size_t index) override { return frames_.at(index); }

 private:
  std::vector<cv::Mat> frames_;
};

// Process CPU time (all threads), seconds: on the shared machine a fairer figure than
// wall time for comparing two runs.
double process_cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

std::string stream_name(FrameStreamKind kind) {
  return kind == FrameStreamKind::kTrackedKeyframes ? "Lucas-Kanade stream" : "SIFT on every frame";
}

// Rows without a stream in their name are SIFT on every frame, whatever SlamOptions'
// default, so that they stay comparable with earlier runs; the Lucas-Kanade stream's
// rows are labelled.
constexpr FrameStreamKind kMainStream = FrameStreamKind::kSiftEveryFrame;
constexpr FrameStreamKind kComparisonStream = FrameStreamKind::kTrackedKeyframes;

struct Outcome {
  SlamResult slam;
  std::optional<TrajectoryError> error;       // ultrasound image poses, metric as estimated
  std::optional<TrajectoryError> aligned;     // with the scale fitted, for the scale error
  double seconds = 0.0;
  int tracked = 0;
};

// Skin SLAM over `frames` (the scene's, rendered or held), scored against the scene's truth.
Outcome run_on(CameraFrameSource& frames, const SimulatedScene& scene, const SlamOptions& options) {
  Outcome out;
  const auto start = std::chrono::steady_clock::now();
  out.slam = run_skin_slam(frames, scene.camera(), options, Progress::none());
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::vector<std::optional<Rigid3>> estimated;
  std::vector<Rigid3> truth;
  for (std::size_t i = 0; i < out.slam.frames.size(); ++i) {
    const SlamFrame& f = out.slam.frames[i];
    out.tracked += f.tracked ? 1 : 0;
    estimated.push_back(f.tracked ? std::optional<Rigid3>(f.camera_from_world.inverse() * scene.camera_from_image())
                                  : std::nullopt);
    truth.push_back(scene.world_from_image(i));
  }
  out.error = trajectory_error(estimated, truth, !out.slam.metric);
  out.aligned = trajectory_error(estimated, truth, true);
  return out;
}

// SLAM's defaults with what `skinmap reconstruct` takes from a session: the marker's size
// and the transducer face from the probe calibration.
SlamOptions scene_slam_options(const SimulatedScene& scene, const SimulationOptions& simulation) {
  SlamOptions options;
  options.marker_size_mm = simulation.marker ? simulation.marker_size_mm : 0.0;
  options.contact_in_camera_mm =
      transducer_face_centre(scene.camera_from_image(), simulation.ultrasound.width, simulation.ultrasound.spacing_mm);
  return options;
}

// |estimated / true scale - 1| in percent, or -1 without an aligned error.
double scale_error_percent(const std::optional<TrajectoryError>& aligned) {
  return aligned ? 100.0 * std::abs(1.0 / aligned->scale - 1.0) : -1.0;
}

Outcome run_case(const SimulatedScene& scene, const SlamOptions& options) {
  SceneCameraFrames frames(scene);
  return run_on(frames, scene, options);
}

// The thesis' lower-leg scan (table 6.1): 430 frames over ~111 mm. Reports the whole
// reconstruction's wall time against feature extraction alone on the same frames and
// threads (the floor any SIFT-on-every-frame SLAM pays), with either frame stream, the
// stage times, the trajectory error against ground truth, and the map's memory.
void speed_case(bench::BenchReport& report, std::uint32_t seed) {
  SimulationOptions simulation;
  simulation.seed = seed;
  simulation.surface = SurfaceType::kCylinder;
  simulation.path.length_mm = 111.0;
  simulation.path.speed_mm_s = 2.6;
  const SimulatedScene scene(simulation);
  MemoryFrames frames(scene);
  const std::string label = "lower-leg-like scan (" + std::to_string(frames.size()) + " frames, 111 mm)";
  const SlamOptions defaults;
  if (std::getenv("SKINMAP_BENCH_NO_FEATURES_ALONE") == nullptr) {
    const auto start = std::chrono::steady_clock::now();
    const FeatureExtractor extractor(defaults.features, scene.camera());
    std::vector<std::thread> pool;
    for (int t = 0; t < defaults.threads; ++t) {
      pool.emplace_back([&, t] {
        for (std::size_t i = static_cast<std::size_t>(t); i < frames.size(); i += static_cast<std::size_t>(defaults.threads)) {
          extractor.extract(frames.camera_frame(i));
        }
      });
    }
    for (std::thread& t : pool) t.join();
    const double features_only = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%s: SIFT features alone %.1f s\n", label.c_str(), features_only);
    report.add({label + ": SIFT features alone, 2 threads", features_only, "s", "", "baseline, same frames"});
  }
  std::string full_sift_label;
  if (std::getenv("SKINMAP_BENCH_NO_PROBE_CONTACT") == nullptr) {
    SlamOptions options = scene_slam_options(scene, simulation);
    options.contact.enabled = true;
    const Outcome outcome = run_on(frames, scene, options);
    const std::string name = label + " (probe contact)";
    if (outcome.error) {
      const ContactAdjustment& contact = outcome.slam.contact;
      std::printf("%s: %.1f s wall, %d sites, mean %.3f mm, max %.3f mm %.3f deg, drift %.3f mm %.3f deg /10mm, scale err %.2f%%\n",
                  name.c_str(), outcome.seconds, contact.sites, outcome.error->mean_translation_mm,
                  outcome.error->max_translation_mm, outcome.error->max_rotation_deg, outcome.error->drift_mm_per_10mm,
                  outcome.error->drift_deg_per_10mm,
                  scale_error_percent(outcome.aligned));
      report.add({name + ": mean translation error", outcome.error->mean_translation_mm, "mm", "", "against ground truth"});
      report.add({name + ": max translation error", outcome.error->max_translation_mm, "mm", "", ""});
      report.add({name + ": drift per 10 mm", outcome.error->drift_mm_per_10mm, "mm", "", ""});
      report.add({name + ": rotation drift per 10 mm", outcome.error->drift_deg_per_10mm, "deg", "", ""});
      report.add({name + ": keyframes with the face over mapped skin", static_cast<double>(contact.sites), "", "",
                  contact.applied ? "adjusted" : contact.skipped});
    }
  }
  for (const FrameStreamKind kind : {FrameStreamKind::kSiftEveryFrame, FrameStreamKind::kTrackedKeyframes}) {
    if (const char* only = std::getenv("SKINMAP_BENCH_SPEED_STREAM"); only != nullptr && std::string(only) != to_string(kind)) {
      continue;  // development aid: one stream alone (sift or klt)
    }
    SlamOptions options = scene_slam_options(scene, simulation);
    options.stream = kind;
    const double cpu_start = process_cpu_seconds();
    const Outcome outcome = run_on(frames, scene, options);
    const double cpu = process_cpu_seconds() - cpu_start;
    const SlamResult& slam = outcome.slam;
    const double seconds = outcome.seconds;
    const int tracked = outcome.tracked;
    const std::optional<TrajectoryError>& error = outcome.error;
    const std::optional<TrajectoryError>& aligned = outcome.aligned;
    const double per_1000 = 1000.0 * static_cast<double>(slam.map_bytes) / std::max<std::size_t>(1, slam.map.valid_point_count());
    // The SIFT stream's rows keep their earlier names; the other stream's are labelled.
    const bool sift = kind == FrameStreamKind::kSiftEveryFrame;
    const std::string name = sift ? label : label + ", " + stream_name(kind);
    std::printf("%s: %.1f s wall, %.1f s CPU, tracked %d, keyframes %d, points %zu, map %.1f MB (%.2f MB per 1000 points), "
                "SIFT on %d frames\n",
                name.c_str(), seconds, cpu, tracked, slam.map.keyframe_count(), slam.map.valid_point_count(),
                slam.map_bytes / 1e6, per_1000 / 1e6, slam.times.sift_frames);
    const SlamStageTimes& t = slam.times;
    std::printf("    CPU: SLAM thread %.1f s, Lucas-Kanade stream thread %.1f s\n", t.tracker_cpu, sift ? 0.0 : t.features);
    std::printf("    stages: features %.1f (tracker waited %.1f) init %.1f tracking %.1f mapping %.1f loops %.1f global BA %.1f "
                "refine %.1f scale %.1f s\n",
                t.features, t.waiting_for_frames, t.initialization, t.tracking, t.mapping, t.loop_closure,
                t.global_adjustment, t.final_refinement, t.scale);
    if (error) {
      std::printf("    error: mean %.3f mm, max %.3f mm %.3f deg, drift %.3f mm %.3f deg /10mm, scale err %.2f%%\n",
                  error->mean_translation_mm, error->max_translation_mm, error->max_rotation_deg, error->drift_mm_per_10mm,
                  error->drift_deg_per_10mm, scale_error_percent(aligned));
    }
    std::fflush(stdout);
    const std::string wall = name + ": whole reconstruction, 2 threads";
    if (sift) {
      full_sift_label = wall;
      if (std::getenv("SKINMAP_BENCH_NO_FEATURES_ALONE") == nullptr) {
        report.add_with_ratio({wall, seconds, "s", label + ": SIFT features alone, 2 threads", "target <= 15 s"});
      } else {
        report.add({wall, seconds, "s", "", "target <= 15 s"});
      }
    } else if (!full_sift_label.empty()) {
      report.add_with_ratio({wall, seconds, "s", full_sift_label, "target <= 15 s; baseline: SIFT on every frame, same run"});
    } else {
      report.add({wall, seconds, "s", "", "target <= 15 s"});
    }
    report.add({name + ": CPU time, all threads", cpu, "s", "", "process CPU time"});
    report.add({name + ": features (stream)", t.features, "s", "",
                sift ? "wall time of the SIFT batches" : "the stream thread's CPU time, beside the tracker"});
    report.add({name + ": tracker waiting for frames", t.waiting_for_frames, "s", "", ""});
    report.add({name + ": SLAM thread CPU time", t.tracker_cpu, "s", "", "without its waits for frames"});
    report.add({name + ": frames given a SIFT", static_cast<double>(t.sift_frames), "", "", "of " + std::to_string(frames.size())});
    report.add({name + ": initialization", t.initialization, "s", "", ""});
    report.add({name + ": tracking", t.tracking, "s", "", ""});
    report.add({name + ": mapping (keyframes, local bundle adjustment)", t.mapping, "s", "", ""});
    report.add({name + ": loop closure", t.loop_closure, "s", "", ""});
    report.add({name + ": global bundle adjustment", t.global_adjustment, "s", "", ""});
    report.add({name + ": final refinement", t.final_refinement, "s", "", ""});
    report.add({name + ": map memory per 1000 points", per_1000 / 1e6, "MB", "",
                "keyframe features (SIFT descriptors as floats) dominate"});
    report.add({name + ": tracked frames", 100.0 * tracked / static_cast<double>(frames.size()), "%", "", ""});
    if (error) {
      const std::string base = sift || full_sift_label.empty() ? "" : label + ": mean translation error";
      report.add({name + ": mean translation error", error->mean_translation_mm, "mm", base, "against ground truth"});
      report.add({name + ": max translation error", error->max_translation_mm, "mm", "", ""});
      report.add({name + ": max rotation error", error->max_rotation_deg, "deg", "", ""});
      report.add({name + ": drift per 10 mm", error->drift_mm_per_10mm, "mm", "", ""});
      report.add({name + ": rotation drift per 10 mm", error->drift_deg_per_10mm, "deg", "", ""});
    }
  }
}

struct Case {
  std::string name;
  SimulationOptions simulation;
};

std::vector<Case> cases(double length_mm, std::uint32_t seed, bool quick) {
  std::vector<Case> all;
  auto add = [&](const std::string& name, SurfaceType surface, PathType path, TextureKind texture, int tone) {
    Case c;
    c.name = name;
    c.simulation.seed = seed;
    c.simulation.surface = surface;
    c.simulation.path.type = path;
    c.simulation.path.length_mm = length_mm;
    c.simulation.texture.kind = texture;
    c.simulation.texture.tone = tone;
    all.push_back(c);
  };
  add("plane linear natural tone 2", SurfaceType::kPlane, PathType::kLinear, TextureKind::kNatural, 2);
  if (quick) return all;
  add("cylinder linear natural tone 2", SurfaceType::kCylinder, PathType::kLinear, TextureKind::kNatural, 2);
  add("curved freehand natural tone 2", SurfaceType::kCurved, PathType::kFreehand, TextureKind::kNatural, 2);
  add("plane tilt natural tone 1", SurfaceType::kPlane, PathType::kTilt, TextureKind::kNatural, 1);
  add("plane rotation natural tone 3", SurfaceType::kPlane, PathType::kRotation, TextureKind::kNatural, 3);
  add("cylinder freehand natural tone 4", SurfaceType::kCylinder, PathType::kFreehand, TextureKind::kNatural, 4);
  add("curved linear artificial", SurfaceType::kCurved, PathType::kLinear, TextureKind::kArtificial, 2);
  // Once round a circle without turning, back over the start by another way: 100 mm at
  // least, so that half-way the view no longer overlaps the start (loop closure's case).
  add("plane loop natural tone 2", SurfaceType::kPlane, PathType::kLoop, TextureKind::kNatural, 2);
  all.back().simulation.path.length_mm = std::max(length_mm, 100.0);
  if (std::getenv("SKINMAP_BENCH_TEST_CASE") != nullptr) {  // the unit test's tattoo scene
    Case c;
    c.name = "test tattoo";
    c.simulation.seed = 12;
    c.simulation.surface = SurfaceType::kCurved;
    c.simulation.texture.kind = TextureKind::kArtificial;
    c.simulation.marker = false;
    c.simulation.path.length_mm = 25.0;
    all.push_back(c);
    for (const char* effect : {"no gel drift", "no skin motion", "no focus breathing", "none of the three"}) {
      Case d = c;
      d.name = std::string("test tattoo, ") + effect;
      const std::string e = effect;
      if (e == "no gel drift" || e == "none of the three") d.simulation.camera.gel_drift = 0.0;
      if (e == "no skin motion" || e == "none of the three") d.simulation.camera.skin_motion_mm = 0.0;
      if (e == "no focus breathing" || e == "none of the three") d.simulation.camera.focus_breathing_mm = 0.0;
      all.push_back(d);
    }
  }
  return all;
}

// The map's own scale where the marker is (development aid, SKINMAP_BENCH_DEBUG): the
// map points seen within three marker sides of it against their true places (each
// pixel's ray from the true camera met with the true skin, gel refraction ignored),
// fitted by a similarity. 1 when the marker gave the map its true scale there, whatever
// the scale drift elsewhere along the sweep does to the trajectory's overall scale.
std::optional<double> map_scale_at_marker(const SlamResult& slam, const SimulatedScene& scene) {
  const ScaleMarker* marker = scene.marker();
  if (marker == nullptr) return std::nullopt;
  const Surface& surface = scene.surface();
  const Eigen::Vector3d centre = surface.point(marker->center_uv.x(), marker->center_uv.y());
  const Eigen::Matrix3d K = scene.camera().K();
  const Eigen::Matrix3d K_inv = K.inverse();
  std::vector<char> taken(static_cast<std::size_t>(slam.map.point_count()), 0);
  std::vector<Eigen::Vector3d> estimated, truth;
  for (std::size_t i = 0; i < slam.frames.size(); ++i) {
    const SlamFrame& f = slam.frames[i];
    if (!f.tracked) continue;
    const Rigid3 world_from_camera = scene.world_from_camera(i);
    const Eigen::Vector3d in_camera = world_from_camera.inverse() * centre;
    if (in_camera.z() <= 0.0) continue;
    const Eigen::Vector2d px = (K * in_camera).hnormalized();
    const double radius = 3.0 * marker->size_mm * K(0, 0) / in_camera.z();
    if (px.x() < radius || px.y() < radius || px.x() > scene.camera().width() - radius ||
        px.y() > scene.camera().height() - radius) {
      continue;
    }
    for (std::size_t j = 0; j < f.map_points.size(); ++j) {
      if ((f.pixels[j] - px).norm() > radius) continue;
      const int p = slam.map.resolve(f.map_points[j]);
      if (p < 0 || taken[static_cast<std::size_t>(p)]) continue;
      const Eigen::Vector3d ray = world_from_camera.rotate(K_inv * f.pixels[j].homogeneous());
      const auto t = surface.intersect(world_from_camera.translation, ray);
      if (!t) continue;
      taken[static_cast<std::size_t>(p)] = 1;
      estimated.push_back(slam.map.point(p).position);
      truth.push_back(world_from_camera.translation + *t * ray);
    }
  }
  if (estimated.size() < 20) return std::nullopt;
  Eigen::Matrix3Xd a(3, static_cast<Eigen::Index>(estimated.size())), b(3, static_cast<Eigen::Index>(truth.size()));
  for (std::size_t k = 0; k < estimated.size(); ++k) {
    a.col(static_cast<Eigen::Index>(k)) = estimated[k];
    b.col(static_cast<Eigen::Index>(k)) = truth[k];
  }
  return std::cbrt(Eigen::umeyama(a, b, true).topLeftCorner<3, 3>().determinant());
}

// The detector's side against the true corners' projection, per frame that sees the
// whole marker (development aid): the median of detected / true - 1 over the frames
// and its spread. Gel over the sticker magnifies its image by ~1% (apparent depth).
void print_marker_side_check(const SimulatedScene& scene, const ScaleMarkerOptions& options) {
  const ScaleMarker* marker = scene.marker();
  if (marker == nullptr) return;
  std::vector<double> ratios;
  for (std::size_t i = 0; i < scene.frame_count(); ++i) {
    const Rigid3 camera_from_world = scene.world_from_camera(i).inverse();
    std::array<Eigen::Vector2d, 4> truth;
    bool visible = true;
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector2d uv = marker->corners_uv()[static_cast<std::size_t>(c)];
      const auto px = scene.camera().project(camera_from_world * scene.surface().point(uv.x(), uv.y()));
      visible = visible && px && scene.camera().in_image(*px, 40.0);
      if (px) truth[static_cast<std::size_t>(c)] = *px;
    }
    if (!visible) continue;
    const auto d = detect_scale_marker(marker_grey(scene.render_camera(i)), options);
    if (!d) {
      std::printf("    frame %zu: marker in view, not detected\n", i);
      continue;
    }
    double detected = 0.0, expected = 0.0;
    for (int c = 0; c < 4; ++c) {
      detected += (d->corners[static_cast<std::size_t>((c + 1) % 4)] - d->corners[static_cast<std::size_t>(c)]).norm();
      expected += (truth[static_cast<std::size_t>((c + 1) % 4)] - truth[static_cast<std::size_t>(c)]).norm();
    }
    ratios.push_back(detected / expected - 1.0);
    std::printf("    frame %zu: detected side %.2f px, true %.2f px (%+.2f%%), corners %.2f px off\n", i, detected / 4,
                expected / 4, 100.0 * ratios.back(), marker_corner_distance(d->corners, truth));
  }
  if (ratios.empty()) return;
  std::sort(ratios.begin(), ratios.end());
  std::printf("    detected side against the true projection: median %+.2f%% (%zu frames, %+.2f..%+.2f%%)\n",
              100.0 * ratios[ratios.size() / 2], ratios.size(), 100.0 * ratios.front(), 100.0 * ratios.back());
}

struct RelocalizationFigures {
  int frames = 0, found = 0;
  double precision = 0.0, recall = 0.0, mean_mm = 0.0, mean_deg = 0.0, max_mm = 0.0;
};

// Each frame of `scene` matched against the whole map with no pose prior (thesis 2.4).
// Errors against `reference` (camera_from_world in the map's frame for each frame), or
// nothing where the reference is unknown; keyframes of the map's own session skipped
// as in the thesis (their descriptors are in the map). `relocalization`: `skinmap
// relocalize`'s features, retrieval and tracking by default.
RelocalizationFigures relocalize_all(const SlamResult& map, const SimulatedScene& scene,
                                     const std::vector<std::optional<Rigid3>>& reference, bool skip_keyframes,
                                     const RelocalizationOptions& relocalization = RelocalizationOptions{}) {
  const FeatureExtractor extractor(relocalization.features, scene.camera());
  const MapDescriptorIndex index(map.map, relocalization.retrieval);
  const ViewGeometry view{scene.camera().K(), scene.camera().width(), scene.camera().height()};
  std::vector<bool> keyframe(scene.frame_count(), false);
  if (skip_keyframes) {
    for (const Keyframe& k : map.map.keyframes()) keyframe[k.frame_index] = true;
  }
  RelocalizationFigures f;
  for (std::size_t i = 0; i < scene.frame_count(); ++i) {
    if (keyframe[i] || !reference[i]) continue;
    ++f.frames;
    const FrameFeatures features = extractor.extract(scene.render_camera(i));
    const FrameLocalization loc = relocalize_frame(map.map, index, features, view, relocalization.tracking, false);
    if (!loc.tracked) continue;
    ++f.found;
    const std::size_t visible = points_in_view(map.map, loc.camera_from_world, view.K, view.width, view.height, 0.0).size();
    f.precision += loc.retrieved > 0 ? static_cast<double>(loc.retrieved_inliers) / loc.retrieved : 0.0;
    f.recall += visible > 0 ? static_cast<double>(loc.retrieved_inliers) / static_cast<double>(visible) : 0.0;
    const Rigid3 est = loc.camera_from_world.inverse() * scene.camera_from_image();
    const Rigid3 ref = reference[i]->inverse() * scene.camera_from_image();
    const double mm = translation_distance(est, ref);
    f.mean_mm += mm;
    f.max_mm = std::max(f.max_mm, mm);
    f.mean_deg += rotation_distance_deg(est, ref);
  }
  if (f.found > 0) {
    f.precision /= f.found;
    f.recall /= f.found;
    f.mean_mm /= f.found;
    f.mean_deg /= f.found;
  }
  return f;
}

// Same-run baseline for retrieval: skin SLAM's features, plain SIFT distances and loop
// detection's leaf count, no covisibility vote, as `skinmap relocalize` searched until
// session 10.
RelocalizationOptions session_10_relocalization() {
  RelocalizationOptions r;
  r.features = slam_feature_defaults();
  r.retrieval = RetrievalOptions{};
  r.retrieval.root_sift = false;
  r.retrieval.checks = 128;
  r.retrieval.vote.enabled = false;
  return r;
}

// Today's relocalization with every correspondence the descriptors accept.
RelocalizationOptions relocalization_without_vote() {
  RelocalizationOptions r;
  r.retrieval.vote.enabled = false;
  return r;
}

void add_relocalization(bench::BenchReport& report, const std::string& label, const RelocalizationFigures& f) {
  std::printf("%-48s found %d/%d precision %.3f recall %.3f error mean %.3f mm (max %.3f) %.3f deg\n", label.c_str(), f.found,
              f.frames, f.precision, f.recall, f.mean_mm, f.max_mm, f.mean_deg);
  report.add({label + ": frames relocalized", f.frames > 0 ? 100.0 * f.found / f.frames : 0.0, "%", "",
              "of " + std::to_string(f.frames)});
  report.add({label + ": precision", f.precision, "", "", "target >= 0.9 (thesis 0.86-0.91)"});
  report.add({label + ": recall", f.recall, "", "", "target >= 0.3 (thesis 0.05-0.11)"});
  report.add({label + ": mean translation error", f.mean_mm, "mm", "", "target <= 0.2 (thesis 0.32-0.39)"});
  report.add({label + ": mean rotation error", f.mean_deg, "deg", "", "target <= 0.3 (thesis 0.42-0.60)"});
}

// The same sweeps for `count` patients (seeds first..first+count-1): one seed is one sample
// of a wide spread (session 12: plane drift 0.15-0.71 mm per 10 mm over five seeds), so
// choices between methods are read from the medians. Full runs only, with and without
// the probe contact (SKINMAP_BENCH_NO_PROBE_CONTACT: without only).
void seeds_study(bench::BenchReport& report, double length_mm, std::uint32_t first, int count, const std::string& only) {
  struct Figures {
    std::vector<double> drift, max_mm, scale, tracked;
  };
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n == 0 ? -1.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  const bool contact_too = std::getenv("SKINMAP_BENCH_NO_PROBE_CONTACT") == nullptr;
  const std::vector<Case> names = cases(length_mm, first, false);
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (!only.empty() && names[c].name.find(only) == std::string::npos) continue;
    std::map<bool, Figures> by_variant;
    for (int k = 0; k < count; ++k) {
      const std::uint32_t seed = first + static_cast<std::uint32_t>(k);
      const Case one = cases(length_mm, seed, false)[c];
      const SimulatedScene scene(one.simulation);
      for (const bool contact : {false, true}) {
        if (contact && !contact_too) continue;
        SlamOptions options = scene_slam_options(scene, one.simulation);
        options.contact.enabled = contact;
        const Outcome out = run_case(scene, options);
        const std::string label = one.name + (contact ? " (probe contact)" : "") + ", seed " + std::to_string(seed);
        const double n = static_cast<double>(out.slam.frames.size());
        const double tracked = 100.0 * out.tracked / std::max(1.0, n);
        report.add({label + ": tracked frames", tracked, "%", "", ""});
        Figures& f = by_variant[contact];
        f.tracked.push_back(tracked);
        if (!out.error) {
          std::printf("%-56s tracked %.0f%%, no error against the truth (first frame untracked)\n", label.c_str(), tracked);
          continue;
        }
        const double scale = out.slam.metric ? scale_error_percent(out.aligned) : -1.0;
        std::printf("%-56s tracked %.0f%% drift %.3f mm /10mm max %.3f mm scale err %.2f%%\n", label.c_str(), tracked,
                    out.error->drift_mm_per_10mm, out.error->max_translation_mm, scale);
        std::fflush(stdout);
        report.add({label + ": drift per 10 mm", out.error->drift_mm_per_10mm, "mm", "", "target <= 0.3"});
        report.add({label + ": max translation error", out.error->max_translation_mm, "mm", "", ""});
        f.drift.push_back(out.error->drift_mm_per_10mm);
        f.max_mm.push_back(out.error->max_translation_mm);
        if (scale >= 0.0) {
          report.add({label + ": scale error", scale, "%", "", "target <= 0.5"});
          f.scale.push_back(scale);
        }
      }
    }
    const std::string over = " over " + std::to_string(count) + " seeds from " + std::to_string(first);
    for (const auto& [contact, f] : by_variant) {
      const std::string name = names[c].name + (contact ? " (probe contact)" : "");
      const std::string base = contact ? names[c].name + ": median drift per 10 mm" + over : "";
      report.add({name + ": median drift per 10 mm" + over, median(f.drift), "mm", base,
                  std::to_string(f.drift.size()) + " with an error; target <= 0.3"});
      report.add({name + ": median max translation error" + over, median(f.max_mm), "mm", "", ""});
      if (!f.scale.empty()) report.add({name + ": median scale error" + over, median(f.scale), "%", "", "target <= 0.5"});
      report.add({name + ": fewest tracked frames" + over, *std::min_element(f.tracked.begin(), f.tracked.end()), "%",
                  "", "target >= 99 natural skin, 100 artificial"});
      std::printf("%-56s median drift %.3f mm /10mm, median max %.3f mm\n", (name + over).c_str(), median(f.drift),
                  median(f.max_mm));
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  double length_mm = 60.0;
  std::uint32_t seed = 7;
  int seeds = 1;
  bool quick = false;
  std::string only;
  double marker_gamma = -1.0;  // development aid: <0 keeps SlamOptions' choice
  bool flat_skin = false;      // development aid: the plane through the skin points
  std::filesystem::path results = bench::default_results_dir();
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    else if (i + 1 < argc && std::strcmp(argv[i], "--only") == 0) only = argv[++i];
    else if (i + 1 < argc && std::strcmp(argv[i], "--length-mm") == 0) length_mm = std::atof(argv[++i]);
    else if (i + 1 < argc && std::strcmp(argv[i], "--seed") == 0) seed = static_cast<std::uint32_t>(std::atoi(argv[++i]));
    else if (i + 1 < argc && std::strcmp(argv[i], "--seeds") == 0) seeds = std::atoi(argv[++i]);
    else if (i + 1 < argc && std::strcmp(argv[i], "--results") == 0) results = argv[++i];
    else if (i + 1 < argc && std::strcmp(argv[i], "--marker-gamma") == 0) marker_gamma = std::atof(argv[++i]);
    else if (std::strcmp(argv[i], "--flat-skin") == 0) flat_skin = true;
  }
  if (std::getenv("SKINMAP_BENCH_DEBUG") != nullptr) set_log_level(LogLevel::kDebug);
  if (const char* dir = std::getenv("SKINMAP_BENCH_SESSION"); dir != nullptr) {
    // Development aid: one recorded session with ground_truth.json, no report written.
    SessionBundle bundle = SessionBundle::open(dir, {}, Progress::none());
    BundleCameraFrames frames(bundle);
    SlamOptions options;
    options.marker_size_mm = bundle.session().marker ? bundle.session().marker->size_mm : 0.0;
    const SlamResult slam = run_skin_slam(frames, camera_model(bundle.session()), options, Progress::none());
    std::vector<std::optional<Rigid3>> estimated;
    std::vector<Rigid3> truth;
    const Rigid3 image = camera_from_image(bundle.session());
    for (std::size_t i = 0; i < slam.frames.size(); ++i) {
      estimated.push_back(slam.frames[i].tracked ? std::optional<Rigid3>(slam.frames[i].camera_from_world.inverse() * image)
                                                 : std::nullopt);
      truth.push_back(bundle.ground_truth()->world_from_camera[i] * image);
    }
    const auto e = trajectory_error(estimated, truth, !slam.metric);
    const auto a = trajectory_error(estimated, truth, true);
    if (e && a) {
      std::printf("final BA: residuals %d cameras %d points %d rms %.3f -> %.3f px, dropped %d obs %d pts; times: features %.1f init %.1f track %.1f map %.1f loop %.1f\n",
                  slam.final_bundle.residuals, slam.final_bundle.cameras, slam.final_bundle.points,
                  slam.final_bundle.initial_rms_px, slam.final_bundle.final_rms_px, slam.final_bundle.observations_dropped,
                  slam.final_bundle.points_dropped, slam.times.features, slam.times.initialization, slam.times.tracking,
                  slam.times.mapping, slam.times.loop_closure);
      for (std::size_t w = 0; w + 10 <= estimated.size(); w += 10) {
        const std::vector<std::optional<Rigid3>> est(estimated.begin() + static_cast<long>(w), estimated.begin() + static_cast<long>(w + 10));
        const std::vector<Rigid3> tru(truth.begin() + static_cast<long>(w), truth.begin() + static_cast<long>(w + 10));
        if (const auto we = trajectory_error(est, tru, true)) std::printf("  frames %zu-%zu: scale %.4f\n", w, w + 9, we->scale);
      }
      std::printf("%s: kf %d pts %zu drift %.3f mm %.3f deg /10mm max %.3f mm %.3f deg scale err %.2f%% marker views %d\n", dir,
                  slam.map.keyframe_count(), slam.map.valid_point_count(), e->drift_mm_per_10mm, e->drift_deg_per_10mm,
                  e->max_translation_mm, e->max_rotation_deg, 100.0 * std::abs(1.0 / a->scale - 1.0),
                  slam.marker ? slam.marker->views : 0);
    }
    return 0;
  }
  if (seeds < 1) {
    std::fprintf(stderr, "bench_slam: --seeds must be at least 1\n");
    return 2;
  }
  if (seeds > 1) {
    bench::BenchReport study(
        "skin_slam_seeds",
        "Skin SLAM's sweeps (as skin_slam) for several simulated patients (seeds), full runs with and without the "
        "probe-contact adjustment: per seed the drift per 10 mm, max translation error, scale error and tracked frames, "
        "and their medians; the probe-contact medians are compared with the plain ones of the same run.");
    study.set_parameter("length_mm", length_mm);
    study.set_parameter("first_seed", seed);
    study.set_parameter("seeds", seeds);
    seeds_study(study, length_mm, seed, seeds, only);
    study.write(results);
    return 0;
  }
  bench::BenchReport report(
      "skin_slam",
      "Skin SLAM on simulated sessions: ultrasound image poses relative to the first image against ground truth "
      "(thesis 6.3.2), drift per 10 mm as the slope of error over travel, scale error of the marker-scaled result, "
      "tracked frames, wall time on 2 threads. Baseline: the same run without loop closure and final bundle "
      "adjustment (the thesis' incremental scheme); rows marked (Lucas-Kanade stream): the full run with SIFT on the "
      "front end's keyframes only and Lucas-Kanade tracks between, against SIFT on every frame in the same run.");
  report.set_parameter("length_mm", length_mm);
  report.set_parameter("seed", seed);
  nlohmann::json curves = nlohmann::json::object();
  for (const Case& c : cases(length_mm, seed, quick)) {
    if (!only.empty() && c.name.find(only) == std::string::npos) continue;
    const SimulatedScene scene(c.simulation);
    if (std::getenv("SKINMAP_BENCH_MARKER_CHECK") != nullptr) {
      std::printf("%s:\n", c.name.c_str());
      SlamOptions options;
      if (marker_gamma >= 0.0) options.marker.camera_gamma = marker_gamma;
      print_marker_side_check(scene, options.marker);
      continue;
    }
    struct Variant {
      bool full;              // loop closure and the final global adjustment on
      FrameStreamKind stream;
      std::string suffix;     // of the rows' names
      bool contact = false;   // the probe-contact adjustment too
    };
    const FrameStreamKind main_stream = kMainStream;
    std::vector<Variant> variants = {{false, main_stream, " (incremental baseline)"}, {true, main_stream, ""}};
    if (std::getenv("SKINMAP_BENCH_NO_PROBE_CONTACT") == nullptr) {
      variants.push_back({true, main_stream, " (probe contact)", true});
    }
    if (std::getenv("SKINMAP_BENCH_NO_STREAM_COMPARISON") == nullptr) {
      variants.push_back({true, kComparisonStream, " (" + stream_name(kComparisonStream) + ")"});
    }
    for (const Variant& variant : variants) {
      const bool full = variant.full;
      const bool comparison = variant.stream != main_stream;
      if (!full && std::getenv("SKINMAP_BENCH_NO_BASELINE") != nullptr) continue;
      SlamOptions options = scene_slam_options(scene, c.simulation);
      options.stream = variant.stream;
      options.loop_closure.enabled = full;
      options.final_bundle_adjustment = full;
      options.contact.enabled = variant.contact;
      if (marker_gamma >= 0.0) options.marker.camera_gamma = marker_gamma;
      if (flat_skin) options.marker_fit.skin_height_field = false;
      const Outcome out = run_case(scene, options);
      const std::string label = c.name + variant.suffix;
      int tracked = 0;
      for (const SlamFrame& f : out.slam.frames) tracked += f.tracked ? 1 : 0;
      const double n = static_cast<double>(out.slam.frames.size());
      const double scale_error = scale_error_percent(out.aligned);
      std::printf("%-48s tracked %3d/%3.0f kf %2d pts %5zu loops %zu | drift %.3f mm %.3f deg /10mm | max %.3f mm %.3f deg | "
                  "mean %.3f mm | scale err %.2f%% | %.1f s | SIFT on %d frames\n",
                  label.c_str(), tracked, n, out.slam.map.keyframe_count(), out.slam.map.valid_point_count(),
                  out.slam.loops.size(), out.error ? out.error->drift_mm_per_10mm : -1.0,
                  out.error ? out.error->drift_deg_per_10mm : -1.0, out.error ? out.error->max_translation_mm : -1.0,
                  out.error ? out.error->max_rotation_deg : -1.0, out.error ? out.error->mean_translation_mm : -1.0,
                  scale_error, out.seconds, out.slam.times.sift_frames);
      const SlamStageTimes& t = out.slam.times;
      std::printf("    stages: decode %.1f features %.1f (waited %.1f) init %.1f tracking %.1f mapping %.1f loops %.1f global BA %.1f refine %.1f scale %.2f s; marker views %d\n",
                  t.decode, t.features, t.waiting_for_frames, t.initialization, t.tracking, t.mapping, t.loop_closure, t.global_adjustment,
                  t.final_refinement, t.scale, out.slam.marker ? out.slam.marker->views : 0);
      const ContactAdjustment& contact = out.slam.contact;
      std::printf("    probe contact: %s, %d sites, depth %.3f mm, spread %.3f -> %.3f mm, rescale %.5f, %.1f s\n",
                  contact.applied ? "applied" : contact.skipped.c_str(), contact.sites, contact.depth_mm,
                  contact.spread_before_mm, contact.spread_after_mm, contact.rescale, t.contact_adjustment);
      if (std::getenv("SKINMAP_BENCH_DEBUG") != nullptr && out.aligned) {
        // Scale of the estimate against truth over successive windows of frames: a drifting
        // scale shows as a trend, a wrong marker scale as a constant offset.
        for (std::size_t w = 0; w + 10 <= out.slam.frames.size(); w += 10) {
          std::vector<std::optional<Rigid3>> est;
          std::vector<Rigid3> tru;
          for (std::size_t i = w; i < w + 10; ++i) {
            const SlamFrame& f = out.slam.frames[i];
            est.push_back(f.tracked ? std::optional<Rigid3>(f.camera_from_world.inverse()) : std::nullopt);
            tru.push_back(scene.world_from_camera(i));
          }
          const auto e = trajectory_error(est, tru, true);
          if (e) std::printf("    frames %zu-%zu: scale %.4f\n", w, w + 9, e->scale);
        }
        for (std::size_t j = 0; j < out.error->frames.size(); j += 5) {
          const PoseError& e = out.error->frames[j];
          std::printf("    frame %zu travel %.1f: %.3f mm (%.3f %.3f %.3f) %.3f deg%s\n", e.index, e.travel_mm, e.translation_mm,
                      e.translation_xyz_mm.x(), e.translation_xyz_mm.y(), e.translation_xyz_mm.z(), e.rotation_deg,
                      out.slam.frames[e.index].keyframe ? " kf" : "");
        }
        if (const auto local = map_scale_at_marker(out.slam, scene)) {
          std::printf("    signed scale error (estimate/truth - 1): overall %+.2f%%, of the map at the marker %+.2f%%",
                      100.0 * (1.0 / out.aligned->scale - 1.0), 100.0 * (1.0 / *local - 1.0));
          if (out.slam.marker && out.slam.marker_free) {
            std::printf(", the free corner fit's at the marker %+.2f%%",
                        100.0 * (out.slam.marker->side / (*local * out.slam.marker_free->side) - 1.0));
          }
          std::printf("\n");
        }
        if (out.slam.marker) {
          std::printf("    marker: views %d side %.4f mm residual %.5f mm reproj %.3f px parallax %.2f deg scale %.4f\n",
                      out.slam.marker->views, out.slam.marker->side, out.slam.marker->triangulation_residual,
                      out.slam.marker->reprojection_rms_px, out.slam.marker->max_parallax_deg, out.slam.scale_applied);
        }
      }
      std::fflush(stdout);
      report.add({label + ": tracked frames", 100.0 * tracked / n, "%", "", "of " + std::to_string(static_cast<int>(n))});
      if (!out.error) continue;
      const std::string base = comparison || variant.contact ? c.name + ": drift per 10 mm"
                               : full     ? c.name + " (incremental baseline): drift per 10 mm"
                                          : "";
      report.add({label + ": drift per 10 mm", out.error->drift_mm_per_10mm, "mm", base, "target <= 0.3"});
      report.add({label + ": rotation drift per 10 mm", out.error->drift_deg_per_10mm, "deg", "", "target <= 0.2"});
      report.add({label + ": max translation error", out.error->max_translation_mm, "mm", "", ""});
      if (c.simulation.path.type == PathType::kLoop && !out.error->frames.empty()) {
        const PoseError& end = out.error->frames.back();
        report.add({label + ": error back at the start", end.translation_mm, "mm", "",
                    std::to_string(out.slam.loops.size()) + " loop(s) closed; " + std::to_string(end.rotation_deg) + " deg"});
      }
      report.add({label + ": max rotation error", out.error->max_rotation_deg, "deg", "", ""});
      if (out.slam.metric) report.add({label + ": scale error", scale_error, "%", "", "target <= 0.5"});
      if (variant.contact) {
        report.add({label + ": keyframes with the face over mapped skin", static_cast<double>(contact.sites), "",
                    "", contact.applied ? "adjusted" : contact.skipped});
        if (contact.applied) {
          report.add({label + ": face depth spread after", contact.spread_after_mm, "mm", "",
                      "before " + std::to_string(contact.spread_before_mm) + " mm"});
        }
      }
      // Same run, same map: the scale the square fitted from its corners alone would have
      // given (the marker is held on the mapped skin otherwise).
      if (out.slam.metric && out.aligned && out.slam.marker && out.slam.marker_free) {
        const double free_error =
            100.0 * std::abs(out.slam.marker->side / (out.aligned->scale * out.slam.marker_free->side) - 1.0);
        report.add({label + ": scale error with the free corner fit", free_error, "%", "", "same-run baseline"});
        std::printf("    scale err %.2f%% held on the mapped skin, %.2f%% from the corners alone\n", scale_error, free_error);
      }
      report.add({label + ": wall time", out.seconds, "s", "", std::to_string(static_cast<int>(n)) + " frames"});
      report.add({label + ": frames given a SIFT", static_cast<double>(out.slam.times.sift_frames), "", "",
                  stream_name(variant.stream)});
      const bool relocalization = std::getenv("SKINMAP_BENCH_NO_RELOCALIZATION") == nullptr && !variant.contact;
      if (full && relocalization && c.name.find("plane linear natural") != std::string::npos) {
        // Relocalization, thesis protocol: the session's own non-keyframes against its map,
        // compared with their SLAM poses (map units: mm when metric, else the nominal
        // working distance's unit, within a few percent of mm).
        std::vector<std::optional<Rigid3>> own;
        for (const SlamFrame& f : out.slam.frames) own.push_back(f.tracked ? std::optional<Rigid3>(f.camera_from_world) : std::nullopt);
        add_relocalization(report, label + ", relocalized in its own map", relocalize_all(out.slam, scene, own, true));
        add_relocalization(report, label + ", relocalized in its own map, baseline",
                           relocalize_all(out.slam, scene, own, true, session_10_relocalization()));
        add_relocalization(report, label + ", relocalized in its own map, without the covisibility vote",
                           relocalize_all(out.slam, scene, own, true, relocalization_without_vote()));
      }
      if (full && relocalization && c.name.find("plane linear natural") != std::string::npos && out.slam.metric) {
        // A second visit under other lighting and exposure, against ground truth brought into
        // the map's frame through the map's first keyframe.
        SimulationOptions second = c.simulation;
        second.visit = 2;
        const SimulatedScene revisit(second);
        const Keyframe& first = out.slam.map.keyframe(0);
        const Rigid3 truth_from_map = scene.world_from_camera(first.frame_index) * first.camera_from_world;
        std::vector<std::optional<Rigid3>> truth_in_map;
        for (std::size_t i = 0; i < revisit.frame_count(); ++i) {
          truth_in_map.emplace_back((truth_from_map.inverse() * revisit.world_from_camera(i)).inverse());
        }
        add_relocalization(report, label + ", second visit relocalized", relocalize_all(out.slam, revisit, truth_in_map, false));
        add_relocalization(report, label + ", second visit relocalized, baseline",
                           relocalize_all(out.slam, revisit, truth_in_map, false, session_10_relocalization()));
        add_relocalization(report, label + ", second visit relocalized, without the covisibility vote",
                           relocalize_all(out.slam, revisit, truth_in_map, false, relocalization_without_vote()));
      }
      if (full && !comparison) {
        nlohmann::json curve = nlohmann::json::array();
        for (const PoseError& e : out.error->frames) {
          curve.push_back({e.travel_mm, e.translation_mm, e.rotation_deg});
        }
        curves[c.name] = curve;
      }
    }
  }
  if (!quick && (only.empty() || only == "there and back")) there_and_back_case(report, seed, length_mm / 2);
  if (!quick && (only.empty() || only == "lower-leg")) speed_case(report, seed);
  report.set_parameter("error_against_travel (travel_mm, translation_mm, rotation_deg)", curves);
  report.write(results);
  return 0;
}
