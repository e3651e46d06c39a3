// Automatic detection of the scale marker (thesis 2.2.5, marked by hand there): a black
// square of known side with four smaller squares around it, stuck on the skin.
//
// Candidates are dark convex quadrilaterals in two ink masks - adaptive (ink darker than
// the local mean) and against the local skin level (on a tattoo the dots pull the local
// mean down to the ink's grey) - and in their erosions at several depths (from the
// distance transform): erosion cuts the ink off dots, skin lines and hairs that touch the
// square, which a contour alone would merge with it, and the eroded square, grown back
// by the depth, is the candidate.
// Each candidate is then verified on the grey image itself, not on any mask: every side
// is fitted as a line to sub-pixel gradient edge points found across it, with RANSAC
// along the side and the ink and skin levels of that side (a gel reflection lights one
// side of the marker far more than the others), so glints, gel lumps and touching blobs
// that bend part of an edge are outliers rather than a bent corner; the corners are the
// intersections of the lines. A marker this small is seen affinely, so opposite sides
// that are not parallel mean touching ink took one side over most of its length: the
// pair is refitted as parallel lines on the points both agree on. A side supported on less than half its length needs the
// square solidly inked, and the corners must be those of a square seen at most ~45
// degrees obliquely: the sides of a cluster of dots are tangents across skin.
// Satellites are dark quadrilateral blobs (at any erosion depth; dots are not) in the
// refined square's own (affine) frame in a symmetric layout on its axes or diagonals,
// so sticker prints of either kind work; where the mask loses them (dark skin, glints,
// tattoo ink) all four must be dark, and darker than around them, at one layout's
// places. A square with a much larger dark quadrilateral, or a larger accepted square,
// next to it is a satellite, not the marker. Amid dense ink (a tattoo) squares under three times `min_side_px` are not
// taken: their satellites would be the size of the tattoo's dots.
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
  // Fraction of points along each side that must lie on its fitted edge line: a side
  // three quarters covered by touching ink or a glint still locates the corner.
  double min_side_support = 0.25;
  // Largest angle between opposite sides' fitted lines (deg) before the one bent by
  // touching ink is refitted along the other.
  double max_opposite_side_angle_deg = 3.0;
  // Reported confidence below this is no detection.
  double min_confidence = 0.5;
  // The camera's output encoding, so that edges are located in linear light, where a
  // blurred edge is symmetric (video cameras: about 2.2); 0: per candidate, from its edges' skew
  // (weak: on simulated frames it hardly moves with gamma). 1 (grey as it is) by default:
  // with a sharp marker, or blur applied to encoded grey, that is exact; SLAM's metric
  // scale asks for 2.2 (see SlamOptions::marker).
  double camera_gamma = 1.0;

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
  // Mean fraction of each side's edge points on its fitted line, and their RMS
  // distance from it (px).
  double edge_support = 0.0;
  double edge_rms_px = 0.0;
  // 0..1: satellites found, edge support, ink/skin contrast and how square it is.
  double confidence = 0.0;
};

// The grey image the detector is given for a camera frame: the red channel of a BGR
// frame (a grey one as it is). Skin reflects red most (melanin and blood absorb it
// least) and the ink is black in every channel, so red gives the ink the most contrast:
// on simulated dark skin 25 grey levels against the grey conversion's 16, which on the
// bench took the tone-4 hits from 13 to 15 of 15 and all hits within 6 px from 141 to
// 152 of 179 (bench_marker, no false detections either way). A
// tattoo is neutral, so any channel serves it. Red light spreads further under the
// skin, blurring the ink's edge a little (median corner error 0.63 -> 0.75 px with the
// optics' effects off).
cv::Mat marker_grey(const cv::Mat& frame);

// The best marker in an 8-bit grey image, or nothing. Requires the whole marker,
// satellites included, inside the image.
std::optional<ScaleMarkerDetection> detect_scale_marker(const cv::Mat& grey, const ScaleMarkerOptions& options);

// Largest corner distance (px) between two corner sets under the best matching of their
// orders (cyclic shifts, either direction): the marker is symmetric, so a detector's
// order is a convention.
double marker_corner_distance(const std::array<Eigen::Vector2d, 4>& a, const std::array<Eigen::Vector2d, 4>& b);

}  // namespace skinmap
