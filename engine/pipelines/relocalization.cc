#include "engine/pipelines/relocalization.h"

#include <chrono>

#include "engine/core/error.h"
#include "engine/slam/frame_feature_stream.h"
#include "engine/slam/frame_tracker.h"
#include "engine/slam/map_descriptor_index.h"
#include "engine/slam/skin_map_file.h"

namespace skinmap {

std::string RelocalizationOptions::check() const {
  if (auto bad = features.check(); !bad.empty()) return "features." + bad;
  if (auto bad = retrieval.check(); !bad.empty()) return "retrieval." + bad;
  if (auto bad = tracking.check(); !bad.empty()) return "tracking." + bad;
  if (threads < 1) return "threads must be at least 1";
  return {};
}

namespace {
double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

RelocalizationSummary relocalize_session(SessionBundle& bundle, const std::filesystem::path& map_dir,
                                         const RelocalizationOptions& options, const std::filesystem::path& out_dir,
                                         Progress& progress) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "relocalize", "RelocalizationOptions", bad);
  }
  const std::filesystem::path map_file = map_dir / "skin_map.bin";
  if (!std::filesystem::exists(map_file)) {
    throw Error(ErrorKind::kInvalidArgument, "relocalize", map_file.string(),
                "no skin map there; run `skinmap reconstruct` (skin SLAM) on the earlier session first");
  }
  auto start = std::chrono::steady_clock::now();
  const SavedSkinMap saved = read_skin_map(map_file);
  const double load_seconds = seconds_since(start);
  const Session& session = bundle.session();
  const CameraModel camera = camera_model(session);
  const ViewGeometry view{camera.K(), camera.width(), camera.height()};
  start = std::chrono::steady_clock::now();
  const MapDescriptorIndex index(saved.map, options.retrieval);
  const double index_seconds = seconds_since(start);

  const FeatureExtractor extractor(options.features, camera);
  BundleCameraFrames frames(bundle);
  FrameFeatureStream stream(frames, extractor, nullptr, options.threads);
  RelocalizationSummary summary;
  summary.frames = stream.size();
  summary.metric = saved.metric;
  summary.poses.scale = saved.metric ? PoseScale::kMetric : PoseScale::kArbitrary;
  Report& report = summary.report;
  report.method = "relocalize";
  report.scale = saved.metric ? "metric" : "arbitrary";
  const Rigid3 image_to_camera = camera_from_image(session);
  nlohmann::json retrieval = nlohmann::json::array();
  std::optional<Rigid3> previous;
  double match_seconds = 0.0;
  int precision_frames = 0;
  progress.begin("relocalize", static_cast<std::int64_t>(summary.frames));
  for (std::size_t i = 0; i < summary.frames; ++i) {
    progress.check_cancelled();
    const FrameFeatures& features = stream.at(i).features;
    start = std::chrono::steady_clock::now();
    FrameLocalization loc = relocalize_frame(saved.map, index, features, view, options.tracking, false);
    const bool by_retrieval = loc.tracked;
    double precision = 0.0, recall = 0.0;
    if (by_retrieval) {
      const std::size_t visible =
          points_in_view(saved.map, loc.camera_from_world, view.K, view.width, view.height, 0.0).size();
      precision = loc.retrieved > 0 ? static_cast<double>(loc.retrieved_inliers) / loc.retrieved : 0.0;
      recall = visible > 0 ? static_cast<double>(loc.retrieved_inliers) / static_cast<double>(visible) : 0.0;
      summary.mean_precision += precision;
      summary.mean_recall += recall;
      ++precision_frames;
      ++summary.retrieved;
    } else if (options.track_between_frames && previous) {
      loc = track_frame(saved.map, features, *previous, view, options.tracking, false);
    }
    match_seconds += seconds_since(start);
    FramePose pose;
    pose.index = i;
    pose.t = session.frames[i].t;
    pose.tracked = loc.tracked;
    if (loc.tracked) {
      pose.world_from_camera = loc.camera_from_world.inverse();
      pose.world_from_image = *pose.world_from_camera * image_to_camera;
      previous = loc.camera_from_world;
      ++summary.tracked;
    } else {
      previous.reset();
    }
    summary.poses.frames.push_back(pose);
    report.frames.push_back({i, loc.tracked, loc.matches, loc.inliers,
                             loc.matches > 0 ? static_cast<double>(loc.inliers) / loc.matches : 0.0, loc.rms_px, false});
    retrieval.push_back({{"index", i},
                         {"by_retrieval", by_retrieval},
                         {"descriptor_matches", loc.descriptor_matches},
                         {"retrieved", loc.retrieved},
                         {"retrieved_inliers", loc.retrieved_inliers},
                         {"precision", precision},
                         {"recall", recall}});
    stream.release_before(i);
    progress.advance();
  }
  progress.end();
  if (precision_frames > 0) {
    summary.mean_precision /= precision_frames;
    summary.mean_recall /= precision_frames;
  }
  report.stages = {{"reading the skin map", load_seconds},
                   {"descriptor index", index_seconds},
                   {"decoding", stream.decode_seconds()},
                   {"features", stream.feature_seconds()},
                   {"matching and pose", match_seconds}};
  report.extra["retrieval"] = retrieval;
  report.extra["retrieval_meaning"] =
      "precision = retrieved correspondences consistent with the pose / all retrieved; recall = consistent / map points "
      "visible in the frame (thesis 6.3.3); descriptor_matches = correspondences the descriptor criterion accepted, of "
      "which `retrieved` survived the covisibility vote (all when it is off); frames placed by tracking from the "
      "previous frame have by_retrieval false";
  report.extra["mean_precision"] = summary.mean_precision;
  report.extra["mean_recall"] = summary.mean_recall;
  report.extra["map"] = {{"keyframes", saved.map.keyframe_count()},
                         {"points", saved.map.valid_point_count()},
                         {"descriptors", index.descriptor_count()}};
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw Error(ErrorKind::kIo, "create output folder", out_dir.string(), ec.message());
  write_poses_file(out_dir / "poses.json", summary.poses);
  write_report_file(out_dir / "report.json", report);
  return summary;
}

}  // namespace skinmap
