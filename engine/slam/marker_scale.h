// Metric scale from the scale marker (thesis 2.2.5, automatic here): the marker's four
// corners, detected in every tracked frame that sees it, are triangulated from all
// those views, a 3D square of free pose and size is fitted to them (closed form), then
// refined against the corner observations themselves; its side against the printed
// side is the scale.
#pragma once

#include <array>
#include <optional>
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
};

struct MarkerFitOptions {
  double min_parallax_deg = 1.0;  // between the two most distant views
  // Views whose corners reproject worse than this are dropped one at a time (a false
  // detection, a corner hidden by a glint); the fit is refused when the remaining
  // views still disagree by more than `max_rms_px`. Gel lumps over the sticker refract
  // its edges by 1-3 px, so the limits leave room for that; false detections on a
  // tattoo disagree by tens of pixels.
  double max_view_rms_px = 6.0;
  double max_rms_px = 4.0;
};

// Nothing when fewer than two consistent views remain, no view pair has enough
// parallax, or the views disagree. Corner order may rotate between views (the
// detector's order is tied to the image); each sighting is aligned to the one before
// by the cyclic shift that best agrees.
std::optional<MarkerSquareFit> fit_marker_square(const std::vector<MarkerSighting>& sightings,
                                                 const Eigen::Matrix3d& K, const MarkerFitOptions& options = {});

}  // namespace skinmap
