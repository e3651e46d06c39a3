// Automatic detection of the scale marker (thesis 2.2.5, marked by hand there): a black
// square of known side with four smaller squares around it, stuck on the skin.
//
// Candidates are dark convex quadrilaterals; each is verified by small dark squares
// around it, found in the candidate's own frame (through its homography) in a
// symmetric layout: on its axes or on its diagonals, so sticker prints of either kind
// work. Plain skin, hairs and moles are not taken for it.
// Corners are refined to sub-pixel accuracy by fitting a line to each side's edge at
// the half-way grey level between ink and skin, and intersecting neighbouring sides.
#pragma once

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace skinmap {

struct ScaleMarkerOptions {
  // Satellite area and centre distance from the square's centre, in units of the main
  // square's area and side.
  double min_satellite_area = 0.03;
  double max_satellite_area = 0.35;
  double min_satellite_distance = 0.9;
  double max_satellite_distance = 2.5;
  // Main square side in pixels accepted: from too small to locate to filling the view.
  double min_side_px = 12.0;
  double max_side_px = 400.0;
  // Satellites that must be found (of 4): allows one hidden by a hair or a glint.
  int min_satellites = 3;
  // Reported confidence below this is no detection.
  double min_confidence = 0.5;

  std::string check() const;
};

struct ScaleMarkerDetection {
  // Corners of the main square in distorted image pixels, clockwise in the image,
  // starting from the one nearest the image's top-left corner. The marker is symmetric
  // under 90 degree turns, so this order is a convention, not an identity.
  std::array<Eigen::Vector2d, 4> corners;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  int satellites_found = 0;
  double side_px = 0.0;
  // 0..1: satellites found, ink/skin contrast and how square the outline is.
  double confidence = 0.0;
};

// The best marker in an 8-bit grey image, or nothing. Requires the whole marker,
// satellites included, inside the image.
std::optional<ScaleMarkerDetection> detect_scale_marker(const cv::Mat& grey, const ScaleMarkerOptions& options);

}  // namespace skinmap
