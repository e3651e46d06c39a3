// Settings of the Bayesian pose fusion (thesis 2.3): the three energies' spreads, the
// ultrasound region and its smoothing, the solver, and the guard that keeps the
// camera-only pose where fusion would move it beyond what the camera allows.
// A spread of 0 means "measure it on the session" (see fusion_noise.h).
#pragma once

#include <string>

namespace skinmap {

struct FusionOptions {
  // E_prior: 1-sigma of the change of the probe's frame-to-frame motion (ultrasound
  // image frame), the same on the three axes as in the thesis.
  double prior_translation_mm = 0.0;
  double prior_rotation_deg = 0.0;
  // E_reproj: 1-sigma of a tracked point's pixel; 0 takes the frame's own camera-only
  // reprojection RMS (floored at `min_reprojection_px`). Huber beyond `huber_px`.
  double reprojection_px = 0.0;
  double min_reprojection_px = 0.2;
  double huber_px = 1.5;
  // E_us: scale of the absolute intensity difference (Laplace, grey levels).
  double ultrasound_grey = 0.0;
  // How many samples of the image term make one independent one (sample_correlation.h);
  // the term's information is divided by it. 0: measured on the session; 1: every
  // sample independent, as the thesis treats them (3-4x optimistic covariances).
  double ultrasound_samples_per_independent = 0.0;
  // The absolute value is smoothed below this many grey levels so Levenberg-Marquardt
  // sees a differentiable cost.
  double ultrasound_smooth_grey = 2.0;
  // The central region (thesis figure 2-9): fractions of the height cut at the top
  // (compression) and bottom (weak signal), of the width at each side.
  double roi_top = 0.2;
  double roi_bottom = 0.2;
  double roi_sides = 0.2;
  // Gaussian low-pass before interpolation, in pixels: speckle decorrelates between
  // frames and is not smooth enough for bicubic interpolation to give useful slopes.
  double blur_sigma_px = 2.0;
  int stride_px = 4;              // ROI sampled every `stride_px` pixels in both directions
  double outside_grey = 255.0;    // difference of a pixel projected outside the previous image
  int max_iterations = 15;
  // Guard: the camera-only pose is kept when the fused one raises the frame's
  // reprojection RMS by more than this fraction, or moves further than this many
  // sigma (Mahalanobis, 6 DoF) of the camera-only covariance.
  double max_rms_increase = 0.25;
  double max_sigma = 3.0;
  // The fused pose's covariance: the solver's information, the previous pose's
  // uncertainty carried over by the prior and the image term (pose_fusion.h).
  bool covariance = true;

  // The first bad field and why ("blur_sigma_px must be positive"), or "".
  std::string check() const;
};

}  // namespace skinmap
