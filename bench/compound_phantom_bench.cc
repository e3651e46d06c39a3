// Volume error of the simulated phantom's 1.62 ml inclusion after compounding at the
// true poses, on plane and curved skin (issue 7; the thesis measured +2.65% and +6.30%
// at its own poses). Two figures per surface: from the renderer's inclusion mask (the
// geometry of compounding and surface extraction alone) and from the B-mode frames
// (hypoechoic inclusion in speckle: inverted, smoothed by sigma 0.3 mm, thresholded
// half-way between the mean grey inside the inclusion's core and in a shell around it,
// grown from its centre). The baseline is the same pipeline at 0.5 mm voxels.
//
// The sigma was chosen on patient seed 1 (with frames 0.5 mm apart and a 24 mm sweep)
// after trying 1.0 mm (-6.1% plane, -7.0% curved: smoothing shrinks the body), 0.5 mm
// (-1.4%, -2.1%) and 0.3 mm (-0.4%, -0.9%); seed 2 is a patient it was not chosen on.
//
// At SLAM poses: the same scene with the scale marker printed on the skin, its camera
// frames run through skin SLAM (metric from the marker), the ultrasound frames compounded
// at the poses SLAM gave (untracked frames left out) and measured the same way, with the
// inclusion's truth carried into the SLAM frame by the rigid fit of the frames' corners.
//
// Usage: bench_compound_phantom [--results DIR] [--no-slam] [--only NAME] [--dump-poses DIR]
// --only runs the cases whose name contains NAME (e.g. "curved, seed 2"); --dump-poses
// writes each SLAM case's true and estimated image poses (CSV, in the SLAM frame after
// the rigid fit) for looking at where along the sweep the estimate strays.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "bench/harness/bench_report.h"
#include "bench/harness/timing.h"
#include "engine/surface/segmentation.h"
#include "engine/surface/surface.h"
#include "engine/simulation/scene_camera_frames.h"
#include "engine/slam/skin_slam.h"
#include "engine/volume/scene_frame_source.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;

struct Measured {
  double mask_error = 0.0, bmode_error = 0.0, threshold = 0.0;
  int frames = 0;
};

// A scene's ultrasound frames placed at other poses (SLAM's): frame i's pixels go where
// `world_from_image[i]` puts them; frames without a pose are left out.
class PosedSceneFrames : public FrameSource {
 public:
  PosedSceneFrames(const sim::SimulatedScene& scene, bool mask, std::vector<std::optional<Rigid3>> world_from_image)
      : scene_(scene), inner_(scene, mask), poses_(std::move(world_from_image)) {}
  int frame_count() const override { return inner_.frame_count(); }
  int width() const override { return inner_.width(); }
  int height() const override { return inner_.height(); }
  std::optional<Eigen::Matrix4d> reference_from_pixel(int frame) const override {
    const auto truth = inner_.reference_from_pixel(frame);
    if (!truth || !poses_[static_cast<std::size_t>(frame)]) return std::nullopt;
    return poses_[static_cast<std::size_t>(frame)]->to_matrix4() *
           scene_.world_from_image(static_cast<std::size_t>(frame)).inverse().to_matrix4() * *truth;
  }
  bool read_next(std::vector<std::uint8_t>& pixels) override { return inner_.read_next(pixels); }

 private:
  const sim::SimulatedScene& scene_;
  SceneFrameSource inner_;
  std::vector<std::optional<Rigid3>> poses_;
};

ReconstructionResult compound(FrameSource& source, double spacing) {
  ReconstructionOptions r;
  r.spacing_mm = spacing;
  r.interpolation = Interpolation::kLinear;
  r.fill.method = HoleFillMethod::kStick;
  r.threads = 2;
  return reconstruct(source, r, std::nullopt, Progress::none());
}

// `make_source(mask)` gives the frames to compound; `truth` is the inclusion in the
// frame they are placed in.
template <typename MakeSource>
Measured measure(const MakeSource& make_source, const sim::CylinderInclusion& truth, double spacing) {
  Measured out;
  {
    auto source = make_source(true);
    const ReconstructionResult r = compound(source, spacing);
    out.frames = r.frames_used;
    SegmentationOptions so;
    so.threshold = 127.5;
    so.seed_mm = truth.center;
    const SurfaceMeasures m =
        extract_surface(segment(make_volume8(r.compounded.grid, r.compounded.voxels), so)).measure();
    out.mask_error = m.volume_ml / truth.volume_ml() - 1.0;
  }
  auto source = make_source(false);
  const ReconstructionResult r = compound(source, spacing);
  const CompoundedVolume& c = r.compounded;
  // Inverted so the inclusion is bright; voxels without data count as tissue.
  std::vector<std::uint8_t> inverted(c.voxels.size());
  double core = 0, shell = 0;
  std::int64_t n_core = 0, n_shell = 0;
  const Eigen::Matrix4d world = c.grid.world_from_voxel();
  for (int k = 0; k < c.grid.dims[2]; ++k)
    for (int j = 0; j < c.grid.dims[1]; ++j)
      for (int i = 0; i < c.grid.dims[0]; ++i) {
        const auto v = static_cast<std::size_t>(c.grid.index(i, j, k));
        const bool data = c.weight[v] > 0 || c.voxels[v] != 0;
        inverted[v] = data ? static_cast<std::uint8_t>(255 - c.voxels[v]) : 0;
        const Eigen::Vector3d p = (world * Eigen::Vector4d(i, j, k, 1)).head<3>() - truth.center;
        const double along = p.dot(truth.axis), across = (p - along * truth.axis).norm();
        if (!data || std::fabs(along) > 0.4 * truth.length_mm) continue;
        if (across < 0.6 * truth.radius_mm) {
          core += inverted[v];
          ++n_core;
        } else if (across > 1.3 * truth.radius_mm && across < 1.8 * truth.radius_mm) {
          shell += inverted[v];
          ++n_shell;
        }
      }
  out.threshold = 0.5 * (core / std::max<std::int64_t>(1, n_core) + shell / std::max<std::int64_t>(1, n_shell));
  SegmentationOptions so;
  so.threshold = out.threshold;
  so.seed_mm = truth.center;
  so.smoothing_sigma_mm = 0.3;
  const SurfaceMeasures m = extract_surface(segment(make_volume8(c.grid, std::move(inverted)), so)).measure();
  out.bmode_error = m.volume_ml / truth.volume_ml() - 1.0;
  return out;
}


struct SlamPoses {
  std::vector<std::optional<Rigid3>> world_from_image;
  sim::CylinderInclusion truth;  // in the SLAM frame
  int tracked = 0;
  bool metric = false;
  double scale_error = 0.0;  // of the SLAM trajectory against the truth (fitted scale - 1)
  double corner_rms_mm = 0.0;  // the image corners' RMS distance from the truth after the rigid fit
  Eigen::Matrix4d slam_from_truth = Eigen::Matrix4d::Identity();  // the rigid fit
};

// frame, tracked, true image origin (x y z) and estimated origin in the SLAM frame, then
// the rotation between the true and estimated image orientations (angle-axis, degrees).
void dump_poses(const fs::path& file, const sim::SimulatedScene& scene, const SlamPoses& slam) {
  std::FILE* f = std::fopen(file.string().c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + file.string());
  std::fprintf(f, "frame,tracked,tx,ty,tz,ex,ey,ez,rx_deg,ry_deg,rz_deg\n");
  const Eigen::Matrix3d r_fit = slam.slam_from_truth.topLeftCorner<3, 3>();
  for (std::size_t i = 0; i < slam.world_from_image.size(); ++i) {
    const Rigid3 truth = scene.world_from_image(i);
    const Eigen::Vector3d t = (slam.slam_from_truth * truth.translation.homogeneous()).head<3>();
    if (!slam.world_from_image[i]) {
      std::fprintf(f, "%zu,0,%.5f,%.5f,%.5f,,,,,,\n", i, t.x(), t.y(), t.z());
      continue;
    }
    const Rigid3& e = *slam.world_from_image[i];
    const Eigen::AngleAxisd d(e.rotation.toRotationMatrix() * (r_fit * truth.rotation.toRotationMatrix()).transpose());
    const Eigen::Vector3d rv = d.axis() * d.angle() * 180.0 / M_PI;
    std::fprintf(f, "%zu,1,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f\n", i, t.x(), t.y(), t.z(), e.translation.x(),
                 e.translation.y(), e.translation.z(), rv.x(), rv.y(), rv.z());
  }
  std::fclose(f);
}

SlamPoses slam_poses(const sim::SimulatedScene& scene) {
  sim::SceneCameraFrames frames(scene);
  SlamOptions options;
  options.marker_size_mm = scene.options().marker_size_mm;
  const SlamResult slam = run_skin_slam(frames, scene.camera(), options, Progress::none());
  SlamPoses out;
  out.metric = slam.metric;
  // The rigid motion taking the truth's frame to SLAM's, from the image corners of every
  // tracked frame (corners, not centres: a straight sweep leaves a roll about its line).
  std::vector<Eigen::Vector3d> from, to;
  const double w = scene.options().ultrasound.width * scene.options().ultrasound.spacing_mm;
  const double h = scene.options().ultrasound.height * scene.options().ultrasound.spacing_mm;
  for (std::size_t i = 0; i < slam.frames.size(); ++i) {
    if (!slam.frames[i].tracked) {
      out.world_from_image.emplace_back();
      continue;
    }
    ++out.tracked;
    const Rigid3 estimated = slam.frames[i].camera_from_world.inverse() * scene.camera_from_image();
    out.world_from_image.push_back(estimated);
    for (const Eigen::Vector3d& corner : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(w, 0, 0), Eigen::Vector3d(0, h, 0),
                                         Eigen::Vector3d(w, h, 0)}) {
      from.push_back(scene.world_from_image(i) * corner);
      to.push_back(estimated * corner);
    }
  }
  out.truth = scene.phantom().inclusion();
  if (from.size() < 8) return out;
  Eigen::Matrix3Xd a(3, static_cast<Eigen::Index>(from.size())), b(3, static_cast<Eigen::Index>(to.size()));
  for (std::size_t k = 0; k < from.size(); ++k) {
    a.col(static_cast<Eigen::Index>(k)) = from[k];
    b.col(static_cast<Eigen::Index>(k)) = to[k];
  }
  const Eigen::Matrix4d rigid = Eigen::umeyama(a, b, false);
  out.scale_error = std::cbrt(Eigen::umeyama(a, b, true).topLeftCorner<3, 3>().determinant()) - 1.0;
  double sum_sq = 0.0;
  for (std::size_t k = 0; k < from.size(); ++k) sum_sq += ((rigid * from[k].homogeneous()).head<3>() - to[k]).squaredNorm();
  out.corner_rms_mm = std::sqrt(sum_sq / static_cast<double>(from.size()));
  out.slam_from_truth = rigid;
  out.truth.center = (rigid * out.truth.center.homogeneous()).head<3>();
  out.truth.axis = rigid.topLeftCorner<3, 3>() * out.truth.axis;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path results = bench::default_results_dir();
  bool with_slam = true;
  std::string only;
  fs::path dump_dir;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--results") == 0 && i + 1 < argc) results = argv[++i];
    if (std::strcmp(argv[i], "--no-slam") == 0) with_slam = false;
    if (std::strcmp(argv[i], "--only") == 0 && i + 1 < argc) only = argv[++i];
    if (std::strcmp(argv[i], "--dump-poses") == 0 && i + 1 < argc) dump_dir = argv[++i];
  }
  bench::BenchReport report(
      "compound_phantom",
      "Volume error of the simulated 1.62 ml inclusion compounded at true poses (linear "
      "splatting, STICK filling), from the inclusion mask and from B-mode; plane and curved skin; "
      "then at the poses skin SLAM gives on the same scan with the scale marker.");
  report.set_parameter("frame_spacing_mm", 0.25);
  report.set_parameter("image", "160x260 at 0.1 mm");
  report.set_parameter("sweep_mm", 32.0);
  for (const std::uint32_t seed : {1u, 2u}) {
    for (sim::SurfaceType surface : {sim::SurfaceType::kPlane, sim::SurfaceType::kCurved}) {
      sim::SimulationOptions o;
      o.seed = seed;
      o.surface = surface;
      o.marker = false;
      o.path.length_mm = 32.0;
      o.path.fps = 20.0;  // frames 0.25 mm apart: the caps lie across the frames
      o.path.first_baseline_mm = 0.25;
      o.ultrasound.width = 160;  // 16 x 26 mm around the inclusion
      o.ultrasound.height = 260;
      const sim::SimulatedScene scene(o);
      const std::string name = std::string(to_string(surface)) + ", seed " + std::to_string(seed);
      if (name.find(only) == std::string::npos) continue;
      const auto at_truth = [&](bool mask) { return SceneFrameSource(scene, mask); };
      const sim::CylinderInclusion& truth = scene.phantom().inclusion();
      const Measured coarse = measure(at_truth, truth, 0.5);
      Measured fine;
      const auto t = bench::time_runs(1, [&] { fine = measure(at_truth, truth, 0.25); });
      char note[256];
      std::snprintf(note, sizeof note, "%d frames; target <= 1%% at true poses; thesis %s at its poses", fine.frames,
                    surface == sim::SurfaceType::kPlane ? "+2.65%" : "+6.30%");
      report.add({name + ": mask, 0.5 mm voxels (baseline)", 100 * coarse.mask_error, "%", "", "volume error"});
      report.add({name + ": mask, 0.25 mm voxels", 100 * fine.mask_error, "%", "", note});
      std::snprintf(note, sizeof note, "threshold %.1f (inverted grey), sigma 0.3 mm", coarse.threshold);
      report.add({name + ": B-mode, 0.5 mm voxels (baseline)", 100 * coarse.bmode_error, "%", "", note});
      std::snprintf(note, sizeof note, "threshold %.1f (inverted grey), sigma 0.3 mm; %.1f s for both 0.25 mm runs",
                    fine.threshold, t.median_s);
      report.add({name + ": B-mode, 0.25 mm voxels", 100 * fine.bmode_error, "%", "", note});
      if (!with_slam) continue;
      sim::SimulationOptions with_marker = o;
      with_marker.marker = true;
      const sim::SimulatedScene marked(with_marker);
      const SlamPoses slam = slam_poses(marked);
      if (!dump_dir.empty())
        dump_poses(dump_dir / (std::string(to_string(surface)) + "_seed" + std::to_string(seed) + "_poses.csv"), marked,
                   slam);
      const auto at_slam = [&](bool mask) { return PosedSceneFrames(marked, mask, slam.world_from_image); };
      const Measured at_true_poses = measure([&](bool mask) { return SceneFrameSource(marked, mask); },
                                             marked.phantom().inclusion(), 0.25);
      const Measured at_slam_poses = measure(at_slam, slam.truth, 0.25);
      std::snprintf(note, sizeof note,
                    "%d of %zu frames tracked, %s scale, trajectory scale error %+.2f%%, image corners %.2f mm RMS off; "
                    "target <= 2%%",
                    slam.tracked, slam.world_from_image.size(), slam.metric ? "metric" : "arbitrary",
                    100 * slam.scale_error, slam.corner_rms_mm);
      report.add({name + " with marker: mask at true poses (baseline)", 100 * at_true_poses.mask_error, "%", "", ""});
      report.add({name + " with marker: mask at SLAM poses", 100 * at_slam_poses.mask_error, "%", "", note});
      report.add({name + " with marker: B-mode at true poses (baseline)", 100 * at_true_poses.bmode_error, "%", "", ""});
      report.add({name + " with marker: B-mode at SLAM poses", 100 * at_slam_poses.bmode_error, "%", "", note});
      std::printf("%s: SLAM %s; volume error mask %+.2f%% (true poses %+.2f%%), B-mode %+.2f%% (%+.2f%%)\n", name.c_str(),
                  note, 100 * at_slam_poses.mask_error, 100 * at_true_poses.mask_error, 100 * at_slam_poses.bmode_error,
                  100 * at_true_poses.bmode_error);
      std::fflush(stdout);
    }
  }
  report.write(results);
  std::printf("%s\n", report.to_json()["figures"].dump(1).c_str());
  return 0;
}
