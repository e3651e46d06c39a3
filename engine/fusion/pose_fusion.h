// Bayesian pose fusion (thesis 2.3): each tracked frame's camera pose re-solved, in
// time order, as the minimiser of E_prior + E_reproj + E_us with Levenberg-Marquardt:
//   E_prior  constant velocity of the probe's step (from the two previous fused poses);
//   E_reproj the frame's final SLAM correspondences against the fixed skin map;
//   E_us     the regularity of the current ultrasound image with the previous one.
// Spreads left at 0 are measured on the session's camera-only result. A guard keeps the
// camera-only pose wherever the fused one disagrees with the camera beyond its
// covariance, so fusion can only move a pose within what the camera allows.
// Needs metric poses (T_camera_image is in mm): with arbitrary scale nothing is fused.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/core/progress.h"
#include "engine/fusion/fusion_options.h"
#include "engine/fusion/ultrasound_frames.h"
#include "engine/geometry/rigid3.h"
#include "engine/slam/skin_slam.h"

namespace skinmap {

enum class FusionOutcome {
  kUntracked,          // no camera pose: nothing to fuse
  kFused,              // the fused pose replaced the camera-only one
  kNoPrevious,         // the previous frame is untracked: no ultrasound pair
  kGuardReprojection,  // kept camera-only: fused pose raised the reprojection RMS too much
  kGuardCovariance,    // kept camera-only: fused pose beyond max_sigma of the camera covariance
  kSolverFailed,       // kept camera-only: no usable solution
};

const char* to_string(FusionOutcome outcome);

struct FusedFrame {
  FusionOutcome outcome = FusionOutcome::kUntracked;
  Rigid3 camera_from_world;  // the pose used (fused, or camera-only where kept)
  // Covariance of the pose used ([rotation (rad), translation], as SlamFrame's). A fused
  // one counts the previous pose's uncertainty, which the prior and the image term
  // carry over, and the image term's samples as only partly independent.
  std::optional<Eigen::Matrix<double, 6, 6>> covariance;
  double camera_rms_px = 0.0, fused_rms_px = 0.0;  // over the frame's correspondences
  double camera_us_grey = 0.0, fused_us_grey = 0.0;  // mean |difference| with the previous image
  double sigma_moved = 0.0;  // Mahalanobis distance of the fused pose from the camera-only one
  double seconds = 0.0;      // solve and covariance
};

struct FusionResult {
  std::vector<FusedFrame> frames;
  std::string skipped;  // why nothing was fused ("arbitrary scale"), or ""
  // The spreads used, and whether each was measured on the session.
  double prior_translation_mm = 0.0, prior_rotation_deg = 0.0, ultrasound_grey = 0.0;
  double ultrasound_samples_per_independent = 1.0;
  bool measured_prior = false, measured_ultrasound = false, measured_correlation = false;
  int fused = 0, kept = 0;
  double seconds = 0.0;  // whole fusion, including reading and smoothing ultrasound frames
};

// `times[i]` is frame i's time (s); `ultrasound` has one frame per SLAM frame.
// Throws Error(kInvalidArgument) for bad options or mismatched sizes.
FusionResult fuse_poses(const SlamResult& slam, const std::vector<double>& times, UltrasoundFrameSource& ultrasound,
                        const UltrasoundGeometry& geometry, const Eigen::Matrix3d& K, const FusionOptions& options,
                        Progress& progress);

// Puts the fused poses and covariances in place of the camera-only ones.
void apply_fused_poses(SlamResult& slam, const FusionResult& fusion);

}  // namespace skinmap
