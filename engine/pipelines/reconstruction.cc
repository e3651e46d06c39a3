#include "engine/pipelines/reconstruction.h"

#include <chrono>

#include "engine/core/error.h"
#include "engine/fusion/pose_fusion.h"
#include "engine/io/poses_file.h"
#include "engine/pipelines/slam_report.h"
#include "engine/slam/skin_map_file.h"
#include "engine/slam/skin_slam.h"
#include "engine/volume/reconstruct.h"
#include "engine/volume/session_frame_source.h"
#include "engine/volume/volume_grid.h"
#include "engine/volume/volume_writers.h"

namespace skinmap {

namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

struct MethodOutput {
  PosesFile poses;
  Report report;
};

MethodOutput run_planar(SessionBundle& bundle, const SessionReconstructionOptions& options, Progress& progress) {
  const Session& session = bundle.session();
  const auto start = std::chrono::steady_clock::now();
  PlanarTrackerOptions planar = options.planar;
  planar.marker_size_mm = session.marker ? session.marker->size_mm : 0.0;
  BundleCameraFrames frames(bundle);
  const PlanarTrackingResult tracking = track_planar(frames, camera_model(session), planar, progress);
  const double tracking_seconds = seconds_since(start);

  MethodOutput out;
  out.poses.scale = tracking.metric ? PoseScale::kMetric : PoseScale::kArbitrary;
  const Rigid3 image_to_camera = camera_from_image(session);
  Report& report = out.report;
  report.method = "planar";
  report.scale = tracking.metric ? "metric" : "arbitrary";
  for (std::size_t i = 0; i < tracking.frames.size(); ++i) {
    const PlanarFrameResult& f = tracking.frames[i];
    FramePose pose;
    pose.index = i;
    pose.t = session.frames[i].t;
    pose.tracked = f.tracked;
    if (f.tracked) {
      pose.world_from_camera = f.world_from_camera;
      pose.world_from_image = f.world_from_camera * image_to_camera;
    }
    out.poses.frames.push_back(std::move(pose));
    report.frames.push_back({i, f.tracked, f.matches, f.inliers,
                             f.matches > 0 ? static_cast<double>(f.inliers) / f.matches : 0.0, f.rms_transfer_px,
                             f.marker_anchored});
  }
  report.stages = {{"features", tracking.feature_seconds},
                   {"marker detection", tracking.marker_seconds},
                   {"matching and homographies", tracking.matching_seconds},
                   {"other (decoding, pose recovery)",
                    std::max(0.0, tracking_seconds - tracking.feature_seconds - tracking.marker_seconds -
                                      tracking.matching_seconds)}};
  report.extra["reprojection_error_meaning"] = "planar: RMS homography transfer error of the inliers, ideal pixels";
  report.extra["keyframe_meaning"] = "planar: the frame was re-anchored to the scale marker";
  return out;
}

MethodOutput run_slam(SessionBundle& bundle, const SessionReconstructionOptions& options,
                      const std::filesystem::path& out_dir, Progress& progress) {
  const Session& session = bundle.session();
  SlamOptions slam_options = options.slam;
  slam_options.marker_size_mm = session.marker ? session.marker->size_mm : 0.0;
  slam_options.contact_in_camera_mm =
      transducer_face_centre(camera_from_image(session), session.ultrasound.width, session.ultrasound.spacing_mm[0]);
  BundleCameraFrames frames(bundle);
  const CameraModel camera = camera_model(session);
  SlamResult slam = run_skin_slam(frames, camera, slam_options, progress);
  std::optional<FusionResult> fusion;
  if (options.fusion) {
    BundleUltrasoundFrames ultrasound(bundle);
    std::vector<double> times;
    for (const FrameEntry& f : session.frames) times.push_back(f.t);
    fusion = fuse_poses(slam, times, ultrasound, ultrasound_geometry(bundle), camera.K(), options.fusion_options, progress);
    apply_fused_poses(slam, *fusion);
  }
  MethodOutput out{slam_poses(slam, session), slam_report(slam, fusion ? &*fusion : nullptr)};
  if (slam.map.keyframe_count() > 0) {
    const auto start = std::chrono::steady_clock::now();
    write_skin_map(out_dir / "skin_map.bin", slam.map, camera, slam.metric);
    out.report.stages.push_back({"writing the skin map", seconds_since(start)});
  }
  return out;
}

}  // namespace

std::string SessionReconstructionOptions::check() const {
  if (std::string bad = planar.check(); !bad.empty()) return "planar." + bad;
  if (std::string bad = slam.check(); !bad.empty()) return "slam." + bad;
  if (std::string bad = volume.check(); !bad.empty()) return "volume." + bad;
  if (std::string bad = fusion_options.check(); !bad.empty()) return "fusion_options." + bad;
  if (fusion && method == ReconstructionMethod::kPlanar) {
    return "fusion needs skin SLAM's map correspondences: use method auto or slam with fusion";
  }
  return {};
}

ReconstructionSummary reconstruct_session(SessionBundle& bundle, const SessionReconstructionOptions& options,
                                          const std::filesystem::path& out_dir, Progress& progress) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "reconstruct", "SessionReconstructionOptions", bad);
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw Error(ErrorKind::kIo, "create output folder", out_dir.string(), ec.message());
  const bool planar = options.method == ReconstructionMethod::kPlanar;
  MethodOutput out = planar ? run_planar(bundle, options, progress) : run_slam(bundle, options, out_dir, progress);

  ReconstructionSummary summary;
  summary.method = out.report.method;
  summary.frames = out.poses.frames.size();
  summary.metric = out.poses.scale == PoseScale::kMetric;
  for (const FramePose& f : out.poses.frames) summary.tracked += f.tracked ? 1 : 0;
  write_poses_file(out_dir / "poses.json", out.poses);
  Report& report = out.report;
  if (summary.tracked > 0) {
    const auto start = std::chrono::steady_clock::now();
    SessionFrameSource source(bundle, out.poses);
    const ReconstructionResult volume = reconstruct(source, options.volume, std::nullopt, progress);
    write_volume(out_dir / "volume.mha", make_volume8(volume.compounded.grid, volume.compounded.voxels));
    report.stages.push_back({"compounding", seconds_since(start)});
    report.extra["volume"] = {{"dims", volume.compounded.grid.dims},
                              {"spacing_mm", volume.compounded.grid.spacing.x()},
                              {"frames_used", volume.frames_used}};
  }
  write_report_file(out_dir / "report.json", report);
  summary.report = std::move(report);
  return summary;
}

}  // namespace skinmap
