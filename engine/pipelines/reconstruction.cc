#include "engine/pipelines/reconstruction.h"

#include <chrono>

#include "engine/core/error.h"
#include "engine/io/poses_file.h"
#include "engine/volume/reconstruct.h"
#include "engine/volume/session_frame_source.h"
#include "engine/volume/volume_grid.h"
#include "engine/volume/volume_writers.h"

namespace skinmap {

std::string SessionReconstructionOptions::check() const {
  if (std::string bad = planar.check(); !bad.empty()) return "planar." + bad;
  if (std::string bad = volume.check(); !bad.empty()) return "volume." + bad;
  return {};
}

ReconstructionSummary reconstruct_session(SessionBundle& bundle, const SessionReconstructionOptions& options,
                                  const std::filesystem::path& out_dir, Progress& progress) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "reconstruct", "SessionReconstructionOptions", bad);
  }
  if (options.method == ReconstructionMethod::kSlam) {
    throw Error(ErrorKind::kInvalidArgument, "reconstruct", "--method slam",
                "skin SLAM for curved skin is not in this build yet; use --method planar (near-planar skin)");
  }
  const Session& session = bundle.session();
  const auto start = std::chrono::steady_clock::now();
  PlanarTrackerOptions planar = options.planar;
  planar.marker_size_mm = session.marker ? session.marker->size_mm : 0.0;
  BundleCameraFrames frames(bundle);
  const CameraModel camera = camera_model(session);
  const PlanarTrackingResult tracking = track_planar(frames, camera, planar, progress);
  const double tracking_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  ReconstructionSummary summary;
  summary.method = "planar";
  summary.frames = session.frames.size();
  summary.metric = tracking.metric;
  PosesFile poses;
  poses.scale = tracking.metric ? PoseScale::kMetric : PoseScale::kArbitrary;
  const Rigid3 image_to_camera = camera_from_image(session);
  Report& report = summary.report;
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
      ++summary.tracked;
    }
    poses.frames.push_back(std::move(pose));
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
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw Error(ErrorKind::kIo, "create output folder", out_dir.string(), ec.message());
  write_poses_file(out_dir / "poses.json", poses);

  if (summary.tracked > 0) {
    const auto compound_start = std::chrono::steady_clock::now();
    SessionFrameSource source(bundle, poses);
    const ReconstructionResult volume = reconstruct(source, options.volume, std::nullopt, progress);
    write_volume(out_dir / "volume.mha", make_volume8(volume.compounded.grid, volume.compounded.voxels));
    report.stages.push_back(
        {"compounding", std::chrono::duration<double>(std::chrono::steady_clock::now() - compound_start).count()});
    report.extra["volume"] = {{"dims", volume.compounded.grid.dims},
                              {"spacing_mm", volume.compounded.grid.spacing.x()},
                              {"frames_used", volume.frames_used}};
  }
  write_report_file(out_dir / "report.json", report);
  return summary;
}

}  // namespace skinmap
