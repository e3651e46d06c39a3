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
  int single_wall_views = 30;
  int inner_corners_x = 9, inner_corners_y = 6;
  double square_mm = 0.5;
  double wall_depth_mm = 15.0;
  int ultrasound_width = 300, ultrasound_height = 400;
  double ultrasound_spacing_mm = 0.1;
  std::string check() const;
};

// Writes calibration/ under `session_dir` and returns the ground truth block
// (poses of the board / pattern per view, the wall depth, T_camera_image).
nlohmann::json write_calibration_recordings(const std::filesystem::path& session_dir, const CameraModel& camera,
                                            const Rigid3& camera_from_image, const CalibrationOptions& options,
                                            unsigned seed);

}  // namespace skinmap::sim
