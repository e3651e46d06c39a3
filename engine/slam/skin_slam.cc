#include "engine/slam/skin_slam.h"

#include <chrono>
#include <cmath>
#include <memory>

#include "engine/core/error.h"
#include "engine/core/log.h"
#include "engine/features/thread_cpu_clock.h"

#include <nlohmann/json.hpp>
#include "engine/estimators/triangulation.h"
#include "engine/slam/frame_feature_stream.h"
#include "engine/slam/frame_tracker.h"
#include "engine/slam/tracked_frame_stream.h"
#include "engine/slam/map_descriptor_index.h"
#include "engine/slam/map_extension.h"
#include "engine/slam/marker_skin_surface.h"
#include "engine/slam/pose_refinement.h"

namespace skinmap {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// What the session-wide passes need to remember of each tracked frame.
struct FrameRecord {
  int reference_keyframe = -1;  // the newest keyframe when the frame was tracked
  Rigid3 reference_pose;        // that keyframe's pose then
  std::vector<int> points;      // inlier correspondences: map point ...
  std::vector<Eigen::Vector2d> pixels;  // ... and its ideal pixel in this frame
};

class SessionSlam {
 public:
  SessionSlam(CameraFrameSource& source, const CameraModel& camera, const SlamOptions& options, Progress& progress)
      : camera_(camera),
        options_(options),
        progress_(progress),
        extractor_(options.features, camera),
        stream_(make_stream(source)),
        view_{camera.K(), camera.width(), camera.height()} {
    result_.frames.resize(source.size());
    records_.resize(source.size());
    marker_sightings_.resize(source.size());
  }

  SlamResult run() {
    const auto cpu_start = ThreadCpuClock::now();
    SlamResult result = run_stages();
    result.times.tracker_cpu = std::chrono::duration<double>(ThreadCpuClock::now() - cpu_start).count();
    return result;
  }

 private:
  SlamResult run_stages() {
    const std::size_t n = result_.frames.size();
    progress_.begin("skin slam", static_cast<std::int64_t>(n));
    auto start = Clock::now();
    BundleAdjustmentOptions bundle = options_.bundle;
    bundle.threads = 1;  // multi-threaded Ceres sums in varying order: results would differ run to run
    result_.initialization = initialize_map(map(), *stream_, 0, view_, options_.initialization, bundle);
    result_.times.initialization = seconds_since(start);
    if (!result_.initialization) {
      log(LogLevel::kWarning, "slam.no_initial_pair", {{"frames", n}});
      return finish();
    }
    const std::size_t a = result_.initialization->first, b = result_.initialization->second;
    adopt_keyframe(a, 0);
    adopt_keyframe(b, 1);
    for (std::size_t i = a + 1; i < b; ++i) {
      const double s = static_cast<double>(i - a) / static_cast<double>(b - a);
      track(i, interpolate(map().keyframe(0).camera_from_world, map().keyframe(1).camera_from_world, s), false);
    }
    for (std::size_t i = b + 1; i < n; ++i) {
      track(i, predict(i, +1), true);
      // Frames before the initial pair are tracked backwards at the end: kept, since a
      // Lucas-Kanade stream cannot recompute them (a SIFT stream is spared the work).
      if (i > a + 8) stream_->release(a, i - 8);
    }
    for (std::size_t i = a; i-- > 0;) track(i, predict(i, -1), false);
    progress_.end();

    if (options_.final_bundle_adjustment && !result_.loops.empty()) {
      start = Clock::now();
      result_.final_bundle = adjust_whole_map(map(), view_.K, bundle);
      result_.times.global_adjustment = seconds_since(start);
    }
    start = Clock::now();
    refine_all_frames();
    result_.times.final_refinement = seconds_since(start);
    start = Clock::now();
    apply_marker_scale();
    result_.times.scale = seconds_since(start);
    start = Clock::now();
    adjust_to_probe_contact(bundle);
    result_.times.contact_adjustment = seconds_since(start);
    return finish();
  }

  SkinMap& map() { return result_.map; }
  const SkinMap& map() const { return result_.map; }

  std::unique_ptr<FrameStream> make_stream(CameraFrameSource& source) const {
    const ScaleMarkerOptions* marker = options_.marker_size_mm > 0.0 ? &options_.marker : nullptr;
    if (options_.stream == FrameStreamKind::kTrackedKeyframes) {
      return std::make_unique<TrackedFrameStream>(source, options_.features, options_.tracks, camera_, marker);
    }
    return std::make_unique<FrameFeatureStream>(source, extractor_, marker, options_.threads);
  }

  // Frame i from the stream; the time spent waiting for it is the tracker's idle time.
  const StreamedFrame& frame_at(std::size_t i) {
    const auto start = Clock::now();
    const StreamedFrame& frame = stream_->at(i);
    result_.times.waiting_for_frames += seconds_since(start);
    return frame;
  }

  SlamResult finish() {
    result_.times.decode = stream_->decode_seconds();
    result_.times.features = stream_->feature_seconds();
    result_.times.sift_frames = static_cast<int>(stream_->sift_frames());
    result_.map_bytes = result_.map.bytes();
    return std::move(result_);
  }

  // The pose of frame i from its neighbours in the direction of travel (`step` = +1
  // forwards): constant velocity when the two previous frames are tracked.
  Rigid3 predict(std::size_t i, int step) const {
    const auto at = [&](long j) -> const SlamFrame* {
      if (j < 0 || j >= static_cast<long>(result_.frames.size())) return nullptr;
      const SlamFrame& f = result_.frames[static_cast<std::size_t>(j)];
      return f.tracked ? &f : nullptr;
    };
    const long i_long = static_cast<long>(i);
    const SlamFrame* previous = at(i_long - step);
    const SlamFrame* before = at(i_long - 2 * step);
    if (previous != nullptr && before != nullptr && !reset_velocity_) {
      const Rigid3 velocity = previous->camera_from_world * before->camera_from_world.inverse();
      return velocity * previous->camera_from_world;
    }
    if (previous != nullptr) return previous->camera_from_world;
    return last_tracked_pose_;
  }

  void adopt_keyframe(std::size_t frame, int k) {
    const Keyframe& key = map().keyframe(k);
    SlamFrame& f = result_.frames[frame];
    f.tracked = true;
    f.keyframe = true;
    f.camera_from_world = key.camera_from_world;
    f.matches = f.inliers = key.mapped_keypoints();
    last_tracked_pose_ = key.camera_from_world;
    remember_marker(frame, frame_at(frame));
    progress_.advance();
  }

  void remember_marker(std::size_t frame, const StreamedFrame& streamed) {
    if (streamed.marker) marker_sightings_[frame] = streamed.marker;
  }

  const MapDescriptorIndex& whole_map_index() {
    if (!index_ || index_keyframes_ != map().keyframe_count()) {
      index_ = std::make_unique<MapDescriptorIndex>(map(), options_.retrieval);
      index_keyframes_ = map().keyframe_count();
    }
    return *index_;
  }

  void track(std::size_t i, const Rigid3& predicted, bool may_add_keyframe) {
    progress_.check_cancelled();
    const StreamedFrame& streamed = frame_at(i);
    auto start = Clock::now();
    FrameLocalization loc = track_frame(map(), streamed.features, predicted, view_, options_.tracking, false);
    const bool had_previous = lost_ == 0;
    const double jump = loc.tracked ? (camera_centre(loc.camera_from_world) - camera_centre(predicted)).norm() : 0.0;
    if (loc.tracked && had_previous && jump > options_.tracking.max_prediction_error_mm) {
      loc = FrameLocalization{};  // a jump the probe cannot make between frames
    }
    bool relocalized = false;
    if (!loc.tracked) {
      loc = relocalize_frame(map(), whole_map_index(), streamed.features, view_, options_.tracking, false);
      relocalized = loc.tracked;
    }
    result_.times.tracking += seconds_since(start);
    SlamFrame& frame = result_.frames[i];
    frame.matches = loc.matches;
    reset_velocity_ = false;
    log(LogLevel::kDebug, "slam.frame",
        {{"frame", i}, {"tracked", loc.tracked}, {"prediction_error", jump}, {"relocalized", relocalized},
         {"matches", loc.matches},
         {"inliers", loc.inliers}, {"keypoints", streamed.features.keypoints.size()}, {"map_points", map().valid_point_count()}});
    if (!loc.tracked) {
      ++lost_;
      progress_.advance();
      return;
    }
    lost_ = 0;
    frame.tracked = true;
    frame.relocalized = relocalized;
    frame.camera_from_world = loc.camera_from_world;
    frame.inliers = loc.inliers;
    frame.rms_px = loc.rms_px;
    last_tracked_pose_ = loc.camera_from_world;
    remember_marker(i, streamed);
    FrameRecord& record = records_[i];
    record.reference_keyframe = map().keyframe_count() - 1;
    record.reference_pose = map().keyframe(record.reference_keyframe).camera_from_world;
    for (const PointMatch& m : loc.inlier_matches) {
      record.points.push_back(m.point);
      record.pixels.push_back(streamed.features.undistorted[static_cast<std::size_t>(m.keypoint)]);
    }

    if (may_add_keyframe &&
        needs_keyframe(inlier_coverage(loc, streamed.features, view_), loc.inliers, options_.mapping)) {
      start = Clock::now();
      BundleAdjustmentOptions bundle = options_.bundle;
      bundle.threads = 1;  // multi-threaded Ceres sums in varying order: results would differ run to run
      bundle.max_iterations = options_.mapping.local_iterations;
      const MapExtension extension =
          extend_map(map(), i, streamed.features, loc, view_, options_.mapping, bundle);
      result_.times.mapping += seconds_since(start);
      log(LogLevel::kDebug, "slam.keyframe",
          {{"frame", i}, {"keyframe", extension.keyframe}, {"partner", extension.partner},
           {"partner_parallax_deg", extension.partner_parallax_deg}, {"new_points", extension.new_points},
           {"starving_partners", extension.starving_partners}});
      frame.keyframe = true;
      if (options_.loop_closure.enabled && extension.keyframe % options_.loop_closure.check_every == 0) {
        start = Clock::now();
        if (!old_skin_index_) old_skin_index_ = std::make_unique<MapDescriptorIndex>(options_.retrieval);
        if (auto loop = close_loop(map(), extension.keyframe, view_, options_, *old_skin_index_)) {
          result_.loops.push_back(*loop);
          reset_velocity_ = true;
          log(LogLevel::kInfo, "slam.loop_closed",
              {{"frame", i}, {"old_keyframe", loop->old_keyframe}, {"correction_mm", loop->correction_mm}});
        }
        result_.times.loop_closure += seconds_since(start);
      }
      frame.camera_from_world = map().keyframe(extension.keyframe).camera_from_world;
      last_tracked_pose_ = frame.camera_from_world;
      record.reference_keyframe = extension.keyframe;
      record.reference_pose = frame.camera_from_world;
    }
    progress_.advance();
  }

  // After the global adjustment: keyframes take their adjusted poses; every other
  // frame is moved with its reference keyframe and re-refined on its own
  // correspondences against the final map, with its covariance.
  void refine_all_frames() {
    std::vector<int> keyframe_of_frame(result_.frames.size(), -1);
    for (int k = 0; k < map().keyframe_count(); ++k) keyframe_of_frame[map().keyframe(k).frame_index] = k;
    PoseRefinementOptions refine;
    refine.inlier_px = options_.tracking.inlier_px;
    refine.covariance = true;
    for (std::size_t i = 0; i < result_.frames.size(); ++i) {
      SlamFrame& frame = result_.frames[i];
      if (!frame.tracked) continue;
      const FrameRecord& record = records_[i];
      std::vector<Eigen::Vector3d> points;
      std::vector<Eigen::Vector2d> pixels;
      std::vector<int> point_ids;
      Rigid3 initial = frame.camera_from_world;
      if (keyframe_of_frame[i] >= 0) {
        const Keyframe& key = map().keyframe(keyframe_of_frame[i]);
        initial = key.camera_from_world;
        for (std::size_t kp = 0; kp < key.point_of_keypoint.size(); ++kp) {
          const int p = key.point_of_keypoint[kp];
          if (p < 0) continue;
          point_ids.push_back(p);
          points.push_back(map().point(p).position);
          pixels.push_back(key.features.undistorted[kp]);
        }
        refine.max_iterations = 0;  // the adjusted pose stands; only its covariance is wanted
      } else {
        if (record.reference_keyframe >= 0) {
          initial = frame.camera_from_world * record.reference_pose.inverse() *
                    map().keyframe(record.reference_keyframe).camera_from_world;
        }
        for (std::size_t j = 0; j < record.points.size(); ++j) {
          const int p = map().resolve(record.points[j]);
          if (p < 0) continue;
          point_ids.push_back(p);
          points.push_back(map().point(p).position);
          pixels.push_back(record.pixels[j]);
        }
        refine.max_iterations = 20;
      }
      if (static_cast<int>(points.size()) < options_.tracking.min_inliers) {
        frame = SlamFrame{};  // its evidence did not survive the global adjustment
        continue;
      }
      const PoseRefinement refined = refine_pose(initial, points, pixels, view_.K, refine);
      if (refined.inliers < options_.tracking.min_inliers ||
          refined.inliers < options_.tracking.min_inlier_ratio * static_cast<double>(points.size())) {
        frame = SlamFrame{};
        continue;
      }
      frame.camera_from_world = keyframe_of_frame[i] >= 0 ? initial : refined.camera_from_world;
      frame.inliers = refined.inliers;
      frame.rms_px = refined.rms_px;
      if (refined.covariance) frame.covariance = *refined.covariance * std::max(refined.rms_px * refined.rms_px, 0.01);
      frame.map_points.clear();
      frame.pixels.clear();
      for (std::size_t j = 0; j < points.size(); ++j) {
        if (!refined.inlier[j]) continue;
        frame.map_points.push_back(point_ids[j]);
        frame.pixels.push_back(pixels[j]);
      }
    }
  }

  // The map points tracked next to the marker (within a few of its sides) in the frames
  // of `sightings` (ideal corners; frame index of each in `frames`).
  std::optional<MarkerSkinPlane> skin_plane_around_marker(const std::vector<MarkerSighting>& sightings,
                                                          const std::vector<std::size_t>& frames) const {
    if (options_.marker_fit.skin_radius_sides <= 0.0) return std::nullopt;
    std::vector<char> taken(static_cast<std::size_t>(map().point_count()), 0);
    std::vector<Eigen::Vector3d> near;
    for (std::size_t k = 0; k < sightings.size(); ++k) {
      const SlamFrame& frame = result_.frames[frames[k]];
      Eigen::Vector2d centre = Eigen::Vector2d::Zero();
      for (const Eigen::Vector2d& c : sightings[k].corners) centre += c / 4.0;
      double half_diagonal = 0.0;
      for (const Eigen::Vector2d& c : sightings[k].corners) half_diagonal = std::max(half_diagonal, (c - centre).norm());
      const double radius = options_.marker_fit.skin_radius_sides * half_diagonal * std::sqrt(2.0);
      for (std::size_t j = 0; j < frame.map_points.size(); ++j) {
        if ((frame.pixels[j] - centre).norm() > radius) continue;
        const int p = map().resolve(frame.map_points[j]);
        if (p < 0 || taken[static_cast<std::size_t>(p)]) continue;
        taken[static_cast<std::size_t>(p)] = 1;
        near.push_back(map().point(p).position);
      }
    }
    if (!options_.marker_fit.skin_height_field) return fit_marker_skin_plane(near);
    return fit_skin_at_marker(near, sightings, view_.K);
  }

  // A global adjustment with the transducer face held on the mapped skin, then every
  // frame re-refined and the marker's scale refitted (the adjustment holds one keyframe
  // distance, not the marker's side, and moves the skin the marker lies on).
  void adjust_to_probe_contact(const BundleAdjustmentOptions& bundle) {
    ContactAdjustment& out = result_.contact;
    if (!options_.contact.enabled) {
      out.skipped = "disabled";
      return;
    }
    if (!options_.contact_in_camera_mm) {
      out.skipped = "the session has no probe calibration";
      return;
    }
    if (!result_.metric) {
      out.skipped = "the map has no metric scale";
      return;
    }
    const Eigen::Vector3d& contact = *options_.contact_in_camera_mm;
    const std::vector<ContactSite> sites = find_contact_sites(map(), contact, options_.contact);
    out.sites = static_cast<int>(sites.size());
    if (out.sites < options_.contact.min_sites) {
      out.skipped = "the face came over mapped skin at " + std::to_string(out.sites) + " keyframes, fewer than " +
                    std::to_string(options_.contact.min_sites);
      return;
    }
    const auto spread = [](const std::vector<double>& depths, double& mean) {
      mean = 0.0;
      for (double d : depths) mean += d / static_cast<double>(depths.size());
      double sq = 0.0;
      for (double d : depths) sq += (d - mean) * (d - mean);
      return std::sqrt(sq / static_cast<double>(depths.size()));
    };
    double mean = 0.0;
    out.spread_before_mm = spread(contact_depths(map(), contact, sites), mean);
    // Non-keyframes follow their reference keyframe's move in refine_all_frames().
    for (std::size_t i = 0; i < records_.size(); ++i) {
      FrameRecord& record = records_[i];
      if (record.reference_keyframe >= 0) record.reference_pose = map().keyframe(record.reference_keyframe).camera_from_world;
    }
    ProbeContactTerms terms(sites, contact, options_.contact, mean);
    out.bundle = adjust_whole_map(map(), view_.K, bundle, &terms);
    out.depth_mm = terms.depth_mm();
    out.spread_after_mm = spread(contact_depths(map(), contact, sites), mean);
    out.applied = true;
    refine_all_frames();
    const double before = result_.scale_applied;
    apply_marker_scale();
    out.rescale = result_.scale_applied / before;
    log(LogLevel::kInfo, "slam.probe_contact",
        {{"sites", out.sites}, {"depth_mm", out.depth_mm}, {"spread_before_mm", out.spread_before_mm},
         {"spread_after_mm", out.spread_after_mm}, {"rescale", out.rescale}});
  }

  void apply_marker_scale() {
    if (options_.marker_size_mm <= 0.0) return;
    std::vector<MarkerSighting> sightings;
    std::vector<std::size_t> frames;
    for (std::size_t i = 0; i < result_.frames.size(); ++i) {
      if (!result_.frames[i].tracked || !marker_sightings_[i]) continue;
      frames.push_back(i);
      MarkerSighting s;
      s.camera_from_world = result_.frames[i].camera_from_world;
      std::vector<Eigen::Vector2d> distorted(marker_sightings_[i]->corners.begin(), marker_sightings_[i]->corners.end());
      const std::vector<Eigen::Vector2d> ideal = camera_.undistort_pixels(distorted);
      for (int c = 0; c < 4; ++c) s.corners[static_cast<std::size_t>(c)] = ideal[static_cast<std::size_t>(c)];
      sightings.push_back(s);
    }
    result_.marker_sightings = static_cast<int>(sightings.size());
    const std::optional<MarkerSkinPlane> skin = skin_plane_around_marker(sightings, frames);
    auto fit = fit_marker_square(sightings, view_.K, options_.marker_fit, &result_.marker_refusal, skin ? &*skin : nullptr);
    if (!fit) {
      if (sightings.empty()) result_.marker_refusal = "no tracked frame saw the whole marker";
      log(LogLevel::kWarning, "slam.marker_unusable", {{"sightings", sightings.size()}, {"why", result_.marker_refusal}});
      return;
    }
    const double scale = options_.marker_size_mm / fit->side;
    map().apply_scale(scale);
    for (SlamFrame& frame : result_.frames) {
      frame.camera_from_world.translation *= scale;
      if (frame.covariance) {
        frame.covariance->block<3, 3>(3, 3) *= scale * scale;
        frame.covariance->block<3, 3>(0, 3) *= scale;
        frame.covariance->block<3, 3>(3, 0) *= scale;
      }
    }
    const auto to_mm = [scale](MarkerSquareFit& f) {
      f.side *= scale;
      f.centre *= scale;
      f.triangulation_residual *= scale;
      f.mean_depth *= scale;
    };
    to_mm(*fit);
    if (skin) {
      result_.marker_free = fit_marker_square(sightings, view_.K, options_.marker_fit);
      if (result_.marker_free) to_mm(*result_.marker_free);
    }
    result_.marker = fit;
    result_.metric = true;
    result_.scale_applied *= scale;
  }

  const CameraModel& camera_;
  const SlamOptions& options_;
  Progress& progress_;
  FeatureExtractor extractor_;
  std::unique_ptr<FrameStream> stream_;
  ViewGeometry view_;
  SlamResult result_;
  std::vector<FrameRecord> records_;
  std::vector<std::optional<ScaleMarkerDetection>> marker_sightings_;
  std::unique_ptr<MapDescriptorIndex> index_;
  std::unique_ptr<MapDescriptorIndex> old_skin_index_;  // loop detection's, grown as skin gets old
  int index_keyframes_ = -1;
  Rigid3 last_tracked_pose_;
  int lost_ = 0;
  bool reset_velocity_ = false;
};

}  // namespace

SlamResult run_skin_slam(CameraFrameSource& frames, const CameraModel& camera, const SlamOptions& options,
                         Progress& progress) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "skin slam", "SlamOptions", bad);
  }
  SessionSlam slam(frames, camera, options, progress);
  return slam.run();
}

}  // namespace skinmap
