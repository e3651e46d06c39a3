// The bright line a flat tank floor draws in an ultrasound image (single-wall
// calibration, thesis 4.2.2). Per sampled column, sub-pixel peaks of a speckle-smoothed
// profile are candidates; a RANSAC line through them, scored by summed peak strength,
// is the wall. The floor's reverberation (an echo at about twice the range) lies deeper
// and weaker, so it loses the score; a second line nearly as strong and as complete
// makes the image ambiguous and it is rejected rather than guessed. A missing segment
// (a shadow, a bubble) only lowers the coverage.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace skinmap {

struct WallLineOptions {
  int column_step = 3;                 // px between sampled columns
  double lateral_smoothing_px = 2.0;   // Gaussian sigma across columns (speckle)
  double axial_smoothing_px = 1.0;     // Gaussian sigma along the beam
  int top_margin_px = 10;              // near field (transducer ring-down) ignored
  int candidates_per_column = 3;       // strongest local maxima kept per column
  // A peak must stand this many robust noise sigmas above the image's median.
  double min_peak_sigmas = 3.0;
  double inlier_band_px = 2.0;         // candidates this close to the line support it
  double min_coverage = 0.4;           // fraction of sampled columns supporting the line
  double max_rms_px = 1.0;             // RMS of supporting peaks about the fitted line
  // Ambiguous: another line with this fraction of the wall's support and of its mean
  // peak strength. A reverberation is typically at half the strength or less.
  double ambiguous_support_ratio = 0.6;
  double ambiguous_strength_ratio = 0.75;
  int ransac_iterations = 300;
  unsigned seed = 1;

  std::string check() const;
};

struct WallLine {
  bool found = false;
  std::string reason;                   // why not found, one sentence
  // row = intercept_px + slope * column (pixel centres, as stored).
  double intercept_px = 0.0, slope = 0.0;
  double rms_px = 0.0;
  double coverage = 0.0;                // fraction of sampled columns supporting it
  double mean_strength = 0.0;           // mean smoothed peak value of its support
  double first_column = 0.0, last_column = 0.0;  // lateral extent of its support
  std::vector<Eigen::Vector2d> points;  // supporting peaks (column, row), sub-pixel
};

// `image` is an 8-bit grey ultrasound frame.
WallLine extract_wall_line(const cv::Mat& image, const WallLineOptions& options);

}  // namespace skinmap
