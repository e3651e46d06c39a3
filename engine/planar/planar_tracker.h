// Planar skin tracking (thesis 2.1): the skin under the sweep is taken as a plane.
//
// The world frame is the scale marker's: origin at its centre, X and Y along its sides
// in millimetres on the skin, Z into the body. Frame-to-frame homographies (SIFT
// matches, RANSAC, Levenberg-Marquardt) chain the world-to-image homography from the
// frames where the marker is seen; each time the marker is visible again the chain is
// re-anchored to it, which bounds the drift. Camera poses follow from each
// homography with the nearest proper rotation. Frames are processed outwards from the
// first marker frame, so frames recorded before the marker came into view get poses
// too. A frame whose homography has too little support is reported untracked, never
// given a guessed pose; tracking resumes from the last tracked frame.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "engine/core/progress.h"
#include "engine/estimators/ransac_options.h"
#include "engine/features/descriptor_matching.h"
#include "engine/features/feature_extractor.h"
#include "engine/features/feature_track_front_end.h"
#include "engine/features/scale_marker_detector.h"
#include "engine/geometry/rigid3.h"
#include "engine/io/camera_frame_source.h"

namespace skinmap {

// kSift: SIFT on every frame, matched by descriptor (the thesis). kKlt: SIFT on
// keyframes and Lucas-Kanade tracks between them, matched by track id (camera rate);
// descriptors still link frames the tracks do not join.
enum class PlanarFrontEnd { kSift, kKlt };

const char* to_string(PlanarFrontEnd front_end);
// "sift" or "klt"; nothing for another name.
std::optional<PlanarFrontEnd> planar_front_end_from_string(const std::string& name);

struct PlanarTrackerOptions {
  FeatureOptions features;  // grey, CLAHE, SIFT (on keyframes only with kKlt)
  PlanarFrontEnd front_end = PlanarFrontEnd::kSift;
  FeatureTrackOptions tracking;  // kKlt only
  MatchOptions matching;
  RansacOptions homography;  // threshold in ideal (undistorted) pixels
  ScaleMarkerOptions marker;
  double marker_size_mm = 3.0;  // 0: no marker; poses then have arbitrary scale
  // Re-anchor to the marker whenever it is seen (thesis: only the first frame).
  bool reanchor = true;
  // Fewer homography inliers than this leaves a frame untracked.
  int min_inliers = 25;

  std::string check() const;
};

struct PlanarFrameResult {
  bool tracked = false;
  Rigid3 world_from_camera;
  bool marker_anchored = false;  // pose from the marker itself in this frame
  int matches = 0;
  int inliers = 0;
  double rms_transfer_px = 0.0;
};

struct PlanarTrackingResult {
  std::vector<PlanarFrameResult> frames;
  bool metric = false;  // the marker fixed the world frame and its scale
  // The anchor's plane tilt came from feature motion (else from the marker alone).
  bool plane_from_features = false;
  int keyframes = 0;  // frames where SIFT ran (all of them with kSift)
  double feature_seconds = 0.0;
  double matching_seconds = 0.0;
  double marker_seconds = 0.0;
};

PlanarTrackingResult track_planar(CameraFrameSource& frames, const CameraModel& camera, const PlanarTrackerOptions& options,
                                  Progress& progress);

}  // namespace skinmap
