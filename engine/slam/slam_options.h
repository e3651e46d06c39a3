// Every setting of skin SLAM in one place, grouped by stage; check() names the first
// bad field ("tracking.window_px: must be positive").
#pragma once

#include <optional>
#include <string>

#include "engine/estimators/ransac_options.h"
#include "engine/features/descriptor_matching.h"
#include "engine/features/feature_extractor.h"
#include "engine/features/feature_track_front_end.h"
#include "engine/features/scale_marker_detector.h"
#include "engine/slam/bundle_adjustment.h"
#include "engine/slam/epipolar_matching.h"
#include "engine/slam/guided_matching.h"
#include "engine/slam/map_descriptor_index.h"
#include "engine/slam/marker_scale.h"
#include "engine/slam/probe_contact.h"
#include "engine/slam/surface_consistency.h"

namespace skinmap {

struct InitializationOptions {
  MatchOptions matching;        // the five-point pose from ratio-test matches ...
  RansacOptions relative_pose;  // ... in RANSAC, 2 px as in the thesis; then the initial
  EpipolarMatchOptions search;  // points from a search along the epipolar segments
  double depth_margin = 0.3;    // widening of the inliers' depth range for that search
  SurfaceConsistencyOptions surface;  // initial points off the skin's local surface dropped
  // Second frames whose initial points reach this median parallax (a baseline of ~2 mm
  // at the rig's 27.5 mm working distance) qualify; of the first to qualify and the
  // `quality_window` frames after it, the pair whose points condition the map best
  // (each point counting in proportion to its parallax, up to this median) is taken.
  double min_median_parallax_deg = 4.0;
  int quality_window = 4;
  double min_point_parallax_deg = 1.0;  // per initial point
  // A pose hypothesis moving the camera another way than the best one and triangulating
  // more than this fraction of its points is a rival: rivals are told apart by the skin
  // facing the camera (map_initializer.cc), or the pair is not used.
  double max_ambiguity = 0.75;
  // Pairs with fewer five-point inliers are not used (the thesis: "tens of inliers").
  int min_inliers = 30;
  int max_frame_span = 40;  // frames searched for the partner of a first frame
  // First frames tried together, the best pair of all taken. 2 on the bench's rotation
  // sweep gave the pair (1, 4) with 240 points for (0, 1) with 82, yet drift 0.72 mm
  // against 0.54 mm per 10 mm: one, as before.
  int first_frames = 1;
  // While the best pair so far has fewer points than this, later first frames are tried
  // too, up to `max_first_frames` in all: the rotation sweep's first move (7-9 mm and
  // 7-11 deg between frames 0 and 1) left 42-47 points on two of five simulated
  // patients, and the tracker lost that map at frame 2. Twice what retrieval needs.
  int min_good_points = 60;
  int max_first_frames = 4;

  std::string check() const;
};

struct TrackingOptions {
  GuidedMatchOptions search;          // first search around the constant-velocity prediction
  double wide_window_px = 60.0;       // second try when the prediction was off
  double refine_window_px = 5.0;      // re-search around the refined pose
  RansacOptions absolute_pose;        // P3P RANSAC
  double inlier_px = 2.5;             // final inlier threshold after refinement
  // Fewer inliers: the frame is not localised. Around a prediction (checked against
  // max_prediction_error_mm) 20 suffice: on dark skin (tone 4) the map offers ~250
  // points in view and 35-45 inliers, and at 30 one poorer frame lost the sweep for
  // good (53 of 114 tracked; all 114 at 20). Retrieval with no prediction needs more.
  int min_inliers = 20;
  int min_relocalization_inliers = 30;
  double min_inlier_ratio = 0.25;     // of the final correspondences
  // A pose that jumps further than this from the prediction is not trusted (mm-scale
  // units of the map; checked only when the previous frame was tracked).
  double max_prediction_error_mm = 6.0;

  std::string check() const;
};

struct MappingOptions {
  // A new keyframe when tracked inliers occupy fewer than this fraction of an 8 x 6
  // grid over the image (the thesis: a third of the image area), or when fewer than
  // `min_tracked` inliers remain.
  double min_coverage = 0.5;
  int min_tracked = 80;
  // New correspondences with the partner keyframe, searched along epipolar segments
  // over the depths of the keyframe's tracked points widened by `depth_margin`.
  EpipolarMatchOptions search;
  double depth_margin = 0.3;
  SurfaceConsistencyOptions surface;  // new points off the skin's local surface dropped
  double triangulation_px = 2.0;   // reprojection limit in both views
  double min_parallax_deg = 1.5;   // per new point
  // Partners: of the most recent `partner_candidates` keyframes, up to `max_partners`
  // whose median parallax over shared points reaches min_parallax_deg, widest first.
  // Three partners tripled the points but raised the drift of realistic linear sweeps
  // by a third (0.50 against 0.37 mm per 10 mm): the extra points are short-lived.
  int partner_candidates = 6;
  int max_partners = 1;
  // A keyframe left with fewer map points than this after its partners is triangulated
  // against the other candidates too, nearest first, until it has them (0: never). Under
  // fast motion the widest partner shares little of the view: on the rotation sweep
  // (1.2 deg and 1.1 mm per frame) it gave 4-30 points per keyframe and the map starved
  // (9 of 114 frames tracked, patient 10). Twice what retrieval needs, as at the start:
  // over five patients 60 kept every sweep tracked and lowered the rotation's median
  // drift (0.93 -> 0.52 mm per 10 mm) and dark-skin freehand's (0.57 -> 0.43), others
  // equal; 80 and 120 drifted more (bench_slam --seeds 5, session 13).
  int min_keyframe_points = 60;
  int local_neighbours = 3;        // keyframes adjusted with the new one (thesis: three)
  int local_iterations = 10;       // solver iterations of the local adjustment

  std::string check() const;
};

struct LoopClosureOptions {
  bool enabled = true;
  // Keyframes this far back (or further) count as "old" skin for loop detection.
  int min_keyframe_gap = 6;
  // Look for a loop at every n-th keyframe: each look builds an index of the old points.
  int check_every = 2;
  int min_inliers = 40;
  double min_inlier_ratio = 0.3;
  // Corrections smaller than this (mm, rotation-equivalent 0.1 deg) are left to bundle
  // adjustment without redistributing the poses first.
  double min_correction_mm = 0.05;

  std::string check() const;
};

// The strongest 2500 SIFT keypoints: plenty for pose (the thesis tracked ~120 inliers
// per frame), and matching and bundle adjustment cost grow with the count.
inline FeatureOptions slam_feature_defaults() {
  FeatureOptions f;
  f.sift.max_features = 2500;
  return f;
}

// Where the tracker's per-frame features come from.
enum class FrameStreamKind {
  kSiftEveryFrame,    // SIFT on every frame, in parallel batches (frame_feature_stream.h)
  kTrackedKeyframes,  // SIFT on the front end's keyframes, Lucas-Kanade between (tracked_frame_stream.h)
};

const char* to_string(FrameStreamKind kind);

struct SlamOptions {
  FeatureOptions features = slam_feature_defaults();
  // SIFT on every frame by measurement (bench_slam, 60 mm sweeps, same run): the
  // Lucas-Kanade stream ran SIFT on 11-40% of the frames and took ~4x less CPU, matched
  // it on cylinder and tattoo sweeps (drift 0.41 / 0.12 against 0.43 / 0.13 mm per 10 mm)
  // but drifted 2.3x more on the plane (0.82 / 0.35), 3-7x on freehand skin, 15x under
  // tilt (2.70 / 0.18) and 6x under rotation (3.32 / 0.54, 110 of 114 frames tracked).
  // With it, `threads` does not apply to features: the flow runs on one thread (OpenCV
  // may share its work), the marker search on another.
  FrameStreamKind stream = FrameStreamKind::kSiftEveryFrame;
  FeatureTrackOptions tracks;  // the Lucas-Kanade front end's, for kTrackedKeyframes
  InitializationOptions initialization;
  TrackingOptions tracking;
  MappingOptions mapping;
  // Relocalization after loss and loop detection. Its covisibility vote stays off here:
  // loop acceptance reads the inlier ratio of the raw retrieval, which the vote would raise.
  RetrievalOptions retrieval;
  LoopClosureOptions loop_closure;
  BundleAdjustmentOptions bundle;  // the global adjustments (loop closure, final)
  // A global adjustment at the end of a session in which a loop closed (it spreads the
  // loop's correction over the later keyframes too). Without a loop it never helped on
  // the benches: the local adjustments leave a self-consistent map, and a global one
  // over non-rigid skin traded drift for residual (plane sweep 0.30 -> 0.37 mm/10 mm).
  bool final_bundle_adjustment = true;
  // The marker's edges in linear light at a video camera's encoding (2.2, as sRGB): read
  // in encoded grey a blurred marker measures small and the scale comes out large.
  // Against the true corners' projection, over the 8 bench_slam sweeps' marker frames,
  // the median side error went from -1.1..-6.6% (grey as is) to -0.6..-3.5% at 2.2.
  // Not the gamma guessed per candidate from its edges' skew (camera_gamma = 0): on
  // those frames the skew hardly moves with gamma, and the guess fell back to 1 or 2.2
  // at random, giving -1.1..-5.4%.
  ScaleMarkerOptions marker = [] {
    ScaleMarkerOptions o;
    o.camera_gamma = 2.2;
    return o;
  }();
  MarkerFitOptions marker_fit;
  double marker_size_mm = 0.0;  // 0: no marker, arbitrary scale
  // The transducer face's centre in the camera frame (mm; the ultrasound image's top
  // centre through T_camera_image), when the session has a probe calibration. With a
  // metric map, a last global adjustment holds the face on the mapped skin (probe_contact.h).
  std::optional<Eigen::Vector3d> contact_in_camera_mm;
  ProbeContactOptions contact;
  int threads = 2;              // SIFT stream's extraction (bundle adjustment runs on one, to repeat exactly)

  std::string check() const;
};

}  // namespace skinmap
