// Skin SLAM over a whole session (thesis 2.2, with relocalization after loss, loop
// closure and a final global bundle adjustment): camera frames in, one pose per frame
// (or none), the skin map, per-frame quality and stage times out.
//
// Order of work: two-frame initialization at the first frames with enough parallax;
// tracking forwards with a constant-velocity prediction, extending the map with
// keyframes as needed and checking each new keyframe for a loop; frames before the
// initial pair are tracked backwards; a global bundle adjustment; every frame's pose
// re-refined against the final map; metric scale from the scale marker.
// A frame that cannot be localised is left untracked, never given a guessed pose.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/camera/camera_model.h"
#include "engine/core/progress.h"
#include "engine/io/camera_frame_source.h"
#include "engine/slam/loop_closure.h"
#include "engine/slam/map_initializer.h"
#include "engine/slam/marker_scale.h"
#include "engine/slam/skin_map.h"
#include "engine/slam/slam_options.h"

namespace skinmap {

struct SlamFrame {
  bool tracked = false;
  Rigid3 camera_from_world;
  bool keyframe = false;
  bool relocalized = false;   // found again by retrieval after tracking was lost
  int matches = 0;
  int inliers = 0;
  double rms_px = 0.0;
  // Pose covariance from the final refinement (rotation in rad, translation in map
  // units; scaled by the measured reprojection variance).
  std::optional<Eigen::Matrix<double, 6, 6>> covariance;
  // The final refinement's inlier correspondences: map point index (into the result's
  // map) and the ideal (undistorted) pixel it was seen at, so later stages such as pose
  // fusion can re-solve the pose against the fixed map.
  std::vector<int> map_points;
  std::vector<Eigen::Vector2d> pixels;
};

struct SlamStageTimes {
  double decode = 0.0;
  // Feature extraction and marker detection: wall time of the SIFT stream's batches, or
  // the Lucas-Kanade stream thread's CPU time (it runs beside the tracker).
  double features = 0.0;
  double waiting_for_frames = 0.0;  // the tracker waiting for the stream (SIFT stream: its batches)
  int sift_frames = 0;              // frames given a SIFT (the Lucas-Kanade stream's keyframes)
  // CPU time of the thread running SLAM (without its waits); beside the Lucas-Kanade
  // stream's `features`, the two threads' work, whatever the machine's load.
  double tracker_cpu = 0.0;
  double initialization = 0.0;
  double tracking = 0.0;
  double mapping = 0.0;       // keyframes, triangulation, local bundle adjustment
  double loop_closure = 0.0;
  double global_adjustment = 0.0;
  double final_refinement = 0.0;
  double scale = 0.0;
  double contact_adjustment = 0.0;  // the probe-contact adjustment, its re-refinement and re-scaling
};

// The last global adjustment, holding the transducer face on the mapped skin.
struct ContactAdjustment {
  bool applied = false;
  std::string skipped;           // why not, when it was not
  int sites = 0;                 // keyframes whose face lay over mapped skin
  double depth_mm = 0.0;         // the face's estimated mean depth in the skin
  double spread_before_mm = 0.0; // RMS of the sites' depths about their mean, before and after
  double spread_after_mm = 0.0;
  BundleAdjustmentSummary bundle;
  double rescale = 1.0;          // the marker's scale refitted afterwards (x)
};

struct SlamResult {
  std::vector<SlamFrame> frames;
  SkinMap map;
  bool metric = false;
  double scale_applied = 1.0;             // map units -> mm (1 without a marker)
  std::optional<MarkerSquareFit> marker;  // in mm after scaling
  // The square fitted from its corners alone (free of the mapped skin), in the same
  // units, when `marker` was held on the skin: their disagreement is a quality flag.
  std::optional<MarkerSquareFit> marker_free;
  int marker_sightings = 0;
  std::string marker_refusal;             // why the marker gave no scale, when it did not
  std::optional<MapInitialization> initialization;
  std::vector<LoopClosureEvent> loops;
  BundleAdjustmentSummary final_bundle;
  ContactAdjustment contact;
  SlamStageTimes times;
  std::size_t map_bytes = 0;
};

SlamResult run_skin_slam(CameraFrameSource& frames, const CameraModel& camera, const SlamOptions& options,
                         Progress& progress);

}  // namespace skinmap
