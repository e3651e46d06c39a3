#include "engine/slam/slam_options.h"

namespace skinmap {

namespace {
std::string prefixed(const std::string& prefix, const std::string& bad) {
  return bad.empty() ? std::string() : prefix + "." + bad;
}
}  // namespace

std::string InitializationOptions::check() const {
  if (auto bad = prefixed("matching", matching.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("relative_pose", relative_pose.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("search", search.check()); !bad.empty()) return bad;
  if (!(depth_margin >= 0.0)) return "depth_margin must not be negative";
  if (auto bad = prefixed("surface", surface.check()); !bad.empty()) return bad;
  if (!(min_median_parallax_deg > 0.0 && min_median_parallax_deg < 60.0)) {
    return "min_median_parallax_deg must be in (0, 60)";
  }
  if (quality_window < 0) return "quality_window must not be negative";
  if (!(min_point_parallax_deg >= 0.0)) return "min_point_parallax_deg must not be negative";
  if (!(max_ambiguity > 0.0 && max_ambiguity <= 1.0)) return "max_ambiguity must be in (0, 1]";
  if (min_inliers < 8) return "min_inliers must be at least 8";
  if (max_frame_span < 1) return "max_frame_span must be at least 1";
  if (first_frames < 1) return "first_frames must be at least 1";
  if (min_good_points < 0) return "min_good_points must not be negative";
  if (max_first_frames < first_frames) return "max_first_frames must be at least first_frames";
  return {};
}

std::string TrackingOptions::check() const {
  if (auto bad = prefixed("search", search.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("absolute_pose", absolute_pose.check()); !bad.empty()) return bad;
  if (!(wide_window_px >= search.window_px)) return "wide_window_px must be at least search.window_px";
  if (!(refine_window_px > 0.0)) return "refine_window_px must be positive";
  if (!(inlier_px > 0.0)) return "inlier_px must be positive";
  if (min_inliers < 6) return "min_inliers must be at least 6";
  if (min_relocalization_inliers < min_inliers) return "min_relocalization_inliers must be at least min_inliers";
  if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0)) return "min_inlier_ratio must be in [0, 1]";
  if (!(max_prediction_error_mm > 0.0)) return "max_prediction_error_mm must be positive";
  return {};
}

std::string MappingOptions::check() const {
  if (!(min_coverage > 0.0 && min_coverage <= 1.0)) return "min_coverage must be in (0, 1]";
  if (min_tracked < 0) return "min_tracked must not be negative";
  if (auto bad = prefixed("search", search.check()); !bad.empty()) return bad;
  if (!(depth_margin >= 0.0)) return "depth_margin must not be negative";
  if (auto bad = prefixed("surface", surface.check()); !bad.empty()) return bad;
  if (!(triangulation_px > 0.0)) return "triangulation_px must be positive";
  if (!(min_parallax_deg > 0.0)) return "min_parallax_deg must be positive";
  if (partner_candidates < 1) return "partner_candidates must be at least 1";
  if (max_partners < 1) return "max_partners must be at least 1";
  if (min_keyframe_points < 0) return "min_keyframe_points must not be negative";
  if (local_neighbours < 0) return "local_neighbours must not be negative";
  if (local_iterations < 1) return "local_iterations must be at least 1";
  return {};
}

std::string LoopClosureOptions::check() const {
  if (min_keyframe_gap < 2) return "min_keyframe_gap must be at least 2";
  if (check_every < 1) return "check_every must be at least 1";
  if (min_inliers < 6) return "min_inliers must be at least 6";
  if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0)) return "min_inlier_ratio must be in [0, 1]";
  if (!(min_correction_mm >= 0.0)) return "min_correction_mm must not be negative";
  return {};
}

const char* to_string(FrameStreamKind kind) {
  switch (kind) {
    case FrameStreamKind::kSiftEveryFrame: return "sift";
    case FrameStreamKind::kTrackedKeyframes: return "klt";
  }
  return "unknown";
}

std::string SlamOptions::check() const {
  if (auto bad = prefixed("features", features.check()); !bad.empty()) return bad;
  if (stream != FrameStreamKind::kSiftEveryFrame && stream != FrameStreamKind::kTrackedKeyframes) {
    return "stream must be kSiftEveryFrame or kTrackedKeyframes";
  }
  if (stream == FrameStreamKind::kTrackedKeyframes) {
    if (auto bad = prefixed("tracks", tracks.check()); !bad.empty()) return bad;
  }
  if (auto bad = prefixed("initialization", initialization.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("tracking", tracking.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("mapping", mapping.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("retrieval", retrieval.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("loop_closure", loop_closure.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("bundle", bundle.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("marker", marker.check()); !bad.empty()) return bad;
  if (auto bad = prefixed("marker_fit", marker_fit.check()); !bad.empty()) return bad;
  if (!(marker_size_mm >= 0.0)) return "marker_size_mm must not be negative";
  if (auto bad = prefixed("contact", contact.check()); !bad.empty()) return bad;
  if (contact_in_camera_mm && !contact_in_camera_mm->allFinite()) return "contact_in_camera_mm must be finite";
  if (threads < 1) return "threads must be at least 1";
  return {};
}

}  // namespace skinmap
