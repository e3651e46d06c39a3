// A camera-rate feature front end: SIFT on keyframes only, pyramidal Lucas-Kanade
// between them (issue 4, "Speed").
//
// Full SIFT on a 640x480 frame costs several times the 33 ms a frame has at 30 fps;
// tracking the keyframe's points with optical flow on the CLAHE image costs a few ms
// and localises them at least as well between consecutive frames. Each track keeps the
// SIFT descriptor and keypoint of the keyframe where it was born and a track id, so a
// consumer gets correspondences to the previous frame (or any earlier frame) by id and
// can still match descriptors when tracks were lost. A forward-backward check drops
// points that flow does not follow both ways (occlusion, glare, leaving the view).
// A new keyframe is taken every `keyframe_interval` frames, or sooner when the tracks
// thin out or stop covering the image; its SIFT searches only where tracks no longer
// cover the image (a few percent of a full-image SIFT's time on a steady sweep) and
// its points start new tracks where none survive; only the points it keeps are
// described. When tracking is lost (a jump), the keyframe's descriptors are matched to
// the previous frame's tracks so the ids carry on.
//
// Not thread-safe: one front end follows one frame sequence.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "engine/camera/camera_model.h"
#include "engine/features/descriptor_matching.h"
#include "engine/features/feature_extractor.h"
#include "engine/features/frame_features.h"
#include "engine/features/uncovered_regions.h"

namespace skinmap {

struct FeatureTrackOptions {
  // Lucas-Kanade window (odd, pixels) and pyramid levels above full resolution.
  int window_px = 21;
  int pyramid_levels = 3;
  int max_iterations = 30;
  double epsilon_px = 0.01;
  // Flow on the CLAHE image (what SIFT sees) or on the grey image before CLAHE, whose
  // tile-wise contrast mapping changes as the skin moves under the camera.
  bool flow_on_clahe = true;
  // Flow on the image minus its mean over this box (odd, pixels; 0: off), which
  // removes the camera-fixed illumination falloff. On the planar sample and simulated
  // skin, no high-pass cost several times the full-SIFT front end's accuracy.
  int flow_highpass_px = 25;
  // When fewer than min_tracks points survive the flow (the view jumped beyond the
  // pyramid's reach), the flow is tried again from the whole view's shift that phase
  // correlation of the two frames finds, if its normalised peak reaches
  // min_recentre_response; only if that also fails are the tracks re-linked by
  // descriptors.
  bool recentre_on_loss = true;
  double min_recentre_response = 0.02;
  // A point tracked forwards then backwards must land this close to where it started.
  double max_forward_backward_px = 0.5;
  // SIFT at least every N frames (1: every frame, the SIFT front end with ids).
  int keyframe_interval = 10;
  // A keyframe as soon as fewer tracks survive than this fraction of the last
  // keyframe's, or than min_tracks, or they cover less than min_coverage of the cells
  // the last keyframe covered in a coverage_grid_x x coverage_grid_y grid (the view
  // has moved on to skin without tracks).
  double min_track_fraction = 0.6;
  int min_tracks = 80;
  int coverage_grid_x = 8;
  int coverage_grid_y = 6;
  double min_coverage = 0.8;
  // A keyframe's SIFT point starts a new track only this far from every other track
  // (SIFT gives several orientations at one place; one track is enough).
  double min_track_distance_px = 4.0;
  // Most tracks kept (0: no limit); bounds the flow's cost on very textured skin.
  int max_tracks = 800;
  // Most new points a keyframe with live tracks adds (0: as many as max_tracks leaves
  // room for; the first keyframe and one after a loss always fill up to max_tracks).
  // Either way a keyframe chooses its points from SIFT's detections first and
  // describes only those: on CLAHE skin SIFT finds thousands, and describing them all
  // cost three times detecting them.
  int keyframe_max_new_points = 0;
  // Describing only the kept points costs a second Gaussian pyramid (about as much as
  // 300 descriptors per 100,000 pixels searched); a keyframe describes in its
  // detection's pass instead when the last keyframe's density of points predicts no
  // more than this many points per 100,000 pixels left undescribed. The first
  // keyframe describes separately (nothing to predict from).
  double describe_separately_above = 300.0;
  // A keyframe with tracks still alive runs SIFT only on the rectangles they no
  // longer cover (with uncovered_margin_px of context), not on the whole image: the
  // view moved little since the last keyframe, so most of its skin is tracked
  // already (see uncovered_regions.h: new skin, and skin that lost its tracks since
  // the last keyframe). The first frame and a keyframe after a loss search the whole
  // image.
  bool keyframe_uncovered_only = true;
  UncoveredRegionOptions uncovered;
  int uncovered_margin_px = 16;
  // Descriptor matching that re-links a keyframe to the previous frame's tracks when
  // fewer than min_tracks survived the flow: the strongest relink_max_candidates
  // points found (0: all) are described and matched. Simulated light skin has 8000
  // points a frame under CLAHE, and all cost ~0.5 s; but 2500 raised the planar error
  // of a simulated 20 mm sweep from 0.33 to 0.45 mm (1500: 10 mm tone 1 from 0.28 to
  // 0.77 mm), so all is the default.
  MatchOptions relink;
  int relink_max_candidates = 0;

  std::string check() const;
};

struct TrackedFeatures {
  // Points at their tracked positions; each keypoint's size, angle and response and
  // each descriptor row are those SIFT gave where the track was born.
  FrameFeatures features;
  std::vector<std::int64_t> track_ids;  // one per keypoint, unique within a sequence
  bool keyframe = false;
  int carried = 0;   // tracks the flow followed from the previous frame
  int relinked = 0;  // tracks the flow lost that descriptor matching recovered
  int born = 0;      // new tracks from this keyframe's SIFT
  double recentred_px = 0.0;  // the shift the flow was retried from after losing the view (0: not retried or no better)
  double sift_area = 0.0;  // fraction of the image the keyframe's SIFT searched
  int detected = 0;        // SIFT points the keyframe's search found
  int described = 0;       // of those, the ones described (the kept ones, or all in one pass)
  // Stage times of this frame: milliseconds of the calling thread's CPU time (with
  // OpenCV on one thread, one core's work; waiting for a core is not counted).
  // sift_ms is the keyframe's detection (and description when done in one pass),
  // describe_ms its separate description, association_ms
  // choosing points, re-linking, id bookkeeping and undistortion.
  double grey_ms = 0.0, clahe_ms = 0.0, flow_ms = 0.0, sift_ms = 0.0, describe_ms = 0.0, association_ms = 0.0;
  double total_ms() const { return grey_ms + clahe_ms + flow_ms + sift_ms + describe_ms + association_ms; }
};

class FeatureTrackFrontEnd {
 public:
  // `features` sets grey conversion, CLAHE, and the keyframes' SIFT (its image_scale
  // too: flow refines the positions at full resolution). Throws Error(kInvalidArgument)
  // naming the bad option.
  FeatureTrackFrontEnd(FeatureOptions features, FeatureTrackOptions tracking, CameraModel camera);

  const FeatureTrackOptions& options() const { return tracking_; }

  // The next frame of the sequence (colour or grey, the camera's size).
  TrackedFeatures next(const cv::Mat& frame);
  // Forget the sequence: the next frame is a keyframe with new ids.
  void reset();

 private:
  // Adds the keyframe's SIFT points to the tracks the flow carried.
  void add_keyframe_points(const cv::Mat& prepared, bool relink, TrackedFeatures& out);
  // Where a keyframe with live tracks (positions and ids) searches.
  std::vector<cv::Rect> search_regions(const std::vector<cv::Point2f>& tracks, const std::vector<std::int64_t>& ids,
                                       cv::Size image) const;

  FeatureExtractor extractor_;
  FeatureTrackOptions tracking_;
  std::vector<cv::Mat> previous_pyramid_;
  cv::Mat previous_flow_input_;  // the last frame's flow image, for phase correlation after a loss
  TrackedFeatures previous_;
  bool has_previous_ = false;
  int frames_since_keyframe_ = 0;
  int keyframe_tracks_ = 0;
  double keyframe_coverage_ = 0.0;
  // The last keyframe's tracks per cell and positions by id: what the next keyframe's
  // search is planned against.
  std::vector<int> keyframe_cells_;
  std::unordered_map<std::int64_t, cv::Point2f> keyframe_positions_;
  double keyframe_density_ = -1.0;  // SIFT points per pixel the last keyframe searched (-1: none yet)
  std::int64_t next_id_ = 0;
};

// Correspondences between two frames of one sequence: pairs of indices (queryIdx in
// `from`, trainIdx in `to`) of the same track, sorted by queryIdx.
std::vector<cv::DMatch> match_track_ids(const std::vector<std::int64_t>& from, const std::vector<std::int64_t>& to);

}  // namespace skinmap
