// One view of a single-wall recording measured: the camera's pose over the pattern
// (from the checkerboard) and the floor line in the paired ultrasound image. A view
// that fails either is kept with the reason, so the caller can report it.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

#include "engine/calibration/camera_calibration.h"
#include "engine/calibration/ultrasound_calibration.h"
#include "engine/calibration/wall_line_extraction.h"
#include "engine/camera/camera_model.h"

namespace skinmap {

struct SingleWallMeasurement {
  SingleWallView view;       // line_px empty when not usable
  bool usable = false;
  std::string reason;        // why not usable
  double board_rms_px = 0.0;
  WallLine line;
};

SingleWallMeasurement measure_single_wall_view(const std::string& name, const cv::Mat& camera_image,
                                               const cv::Mat& ultrasound_image, const CameraModel& camera,
                                               const CheckerboardSpec& board, const WallLineOptions& line_options);

}  // namespace skinmap
