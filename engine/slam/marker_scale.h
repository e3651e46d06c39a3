// Metric scale from the scale marker (thesis 2.2.5, automatic here): the marker's four
// corners, detected in every tracked frame that sees it, are triangulated from all
// those views, a 3D square of free pose and size is fitted to them (closed form), then
// refined against the corner observations themselves; its side against the printed
// side is the scale.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/geometry/rigid3.h"

namespace skinmap {

struct MarkerSighting {
  Rigid3 camera_from_world;                   // the frame's pose in the map
  std::array<Eigen::Vector2d, 4> corners;     // ideal pixels, clockwise in the image
};

struct MarkerSquareFit {
  double side = 0.0;              // in map units
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  // RMS distance of the triangulated corners from the fitted square (map units; the
  // thesis' figure, < 0.01 mm there) and the corners' RMS reprojection error.
  double triangulation_residual = 0.0;
  double reprojection_rms_px = 0.0;
  int views = 0;
  double max_parallax_deg = 0.0;  // between the most distant views, at the centre
  // Standard error of the side relative to the side (0.01 = 1%), from the fit's
  // covariance with the residual variance estimated from the fit itself.
  double side_relative_error = 0.0;
  bool on_skin_plane = false;  // held on the mapped skin (MarkerSkinPlane)
  double mean_depth = 0.0;     // of the square's centre in the views' cameras (map units)
};

// The skin around the marker as the map has it: a plane fitted to the map points seen
// next to the marker. With it the square is held on the mapped skin and only its
// in-plane pose and side are fitted, so its side comes from its image size at the
// map's depth rather than from the corners' own parallax, which refraction in the gel
// over the sticker biases (tens of percent on short sweeps).
struct MarkerSkinPlane {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset_sigma = 0.0;  // standard error of the plane's offset (map units)
  int points = 0;
};

// Least squares with outliers (beyond 3 robust sigma) trimmed; nothing from fewer than
// `min_points` points or points that do not span a plane.
std::optional<MarkerSkinPlane> fit_marker_skin_plane(const std::vector<Eigen::Vector3d>& points, int min_points = 12);

struct MarkerFitOptions {
  double min_parallax_deg = 1.0;  // between the two most distant views
  // Views whose corners reproject worse than this are dropped one at a time (a false
  // detection, a corner hidden by a glint); the fit is refused when the remaining
  // views still disagree by more than `max_rms_px`. Gel lumps over the sticker refract
  // its edges by 1-3 px, so the limits leave room for that; false detections on a
  // tattoo disagree by tens of pixels.
  double max_view_rms_px = 6.0;
  double max_rms_px = 5.0;
  // The scale is only as good as the side is determined: a few noisy views of a small
  // square may agree within the pixel limits and still leave the side loose.
  double max_side_relative_error = 0.015;
  // The skin plane is fitted to map points seen within this many marker sides of its
  // centre (0: fit the square free, from the corners alone).
  double skin_radius_sides = 3.0;
  // The skin at the marker from a quadratic height field (fit_skin_at_marker) rather
  // than the plane through the points.
  bool skin_height_field = true;

  std::string check() const;  // empty when valid, else what is wrong
};

// Nothing when fewer than two consistent views remain, no view pair has enough
// parallax, or the views disagree. Corner order may rotate between views (the
// detector's order is tied to the image); each sighting is aligned to the one before
// by the cyclic shift that best agrees.
// When refused and `why_refused` is given, it receives the reason in words. With
// `skin_plane` the square is held on that plane.
std::optional<MarkerSquareFit> fit_marker_square(const std::vector<MarkerSighting>& sightings,
                                                 const Eigen::Matrix3d& K, const MarkerFitOptions& options = {},
                                                 std::string* why_refused = nullptr,
                                                 const MarkerSkinPlane* skin_plane = nullptr);

}  // namespace skinmap
