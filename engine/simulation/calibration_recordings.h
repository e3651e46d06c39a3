// Raw calibration recordings consistent with a session's rig (session-format.md,
// "Calibration recordings"): checkerboard views for the camera intrinsics and
// single-wall tank recordings for T_camera_image. The true poses are returned for
// ground_truth.json so calibration code can be checked against them.
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>

#include "engine/camera/camera_model.h"
#include "engine/geometry/rigid3.h"

namespace skinmap::sim {

struct CalibrationOptions {
  int checkerboard_views = 20;
  // The checkerboard session a clinic is told to record: the board moved across the
  // whole field of view and tilted 20-45 deg in every direction (fronto-parallel views
  // say nothing about the focal length, and central ones nothing about the distortion
  // at the edges). false: held near the image centre, tilted 0-30 deg, as a hurried user
  // would (about 35% coverage; fx then wanders by ~1%).
  bool checkerboard_cover_field = true;
  int single_wall_views = 40;  // the thesis used about 40
  // The boards SkinMap's calibration kit prints: 9 x 6 inner corners of 1 mm squares
  // (10 x 7 mm, a third of the field of view, so that a board stays whole in view as
  // the probe tilts), one for the intrinsics (`square_mm`) and one on the tank's stand
  // (`wall_square_mm`). With 0.5 mm squares (the spec's example) each view's board pose
  // was uncertain to ~0.1 deg about the axes in the board's plane, and those errors, not
  // the floor lines, made 40-view calibrations miss 0.3 deg (bench_us_calibration's
  // error budget); the intrinsics' fx error was 1.0 px against 0.2 px.
  int inner_corners_x = 9, inner_corners_y = 6;
  double square_mm = 1.0;
  double wall_square_mm = 1.0;
  double wall_depth_mm = 15.0;
  int ultrasound_width = 300, ultrasound_height = 400;
  double ultrasound_spacing_mm = 0.1;
  // Single-wall realism: multiplicative speckle (Rayleigh, correlated over a resolution
  // cell), the floor's reverberation at twice its range (relative amplitude, 0 = none),
  // the fraction of views where a bubble shadows a quarter of the floor, views with a
  // second line as bright as the floor (a calibration must reject them), and the
  // largest tilt of the probe over the floor: small values leave the problem degenerate,
  // and at 20 degrees the rotation about the lateral axis stays uncertain to ~0.5 deg
  // with 40 views (bench_us_calibration), hence 30.
  bool wall_speckle = true;
  double wall_reverberation = 0.35;
  double wall_dropout_fraction = 0.25;
  int wall_ambiguous_views = 0;
  double wall_max_tilt_deg = 30.0;
  // Camera-to-pattern distance range over the tank (the probe's height): the spread of
  // floor depths in the image is what separates elevational tilt from offset.
  double wall_min_distance_mm = 22.0, wall_max_distance_mm = 29.0;
  std::string check() const;
};

// Writes calibration/ under `session_dir` and returns the ground truth block
// (poses of the board / pattern per view, the wall depth, T_camera_image).
nlohmann::json write_calibration_recordings(const std::filesystem::path& session_dir, const CameraModel& camera,
                                            const Rigid3& camera_from_image, const CalibrationOptions& options,
                                            unsigned seed);

}  // namespace skinmap::sim
