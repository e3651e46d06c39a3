#include "engine/calibration/single_wall_measurement.h"

#include "engine/calibration/board_pose.h"

namespace skinmap {

SingleWallMeasurement measure_single_wall_view(const std::string& name, const cv::Mat& camera_image,
                                               const cv::Mat& ultrasound_image, const CameraModel& camera,
                                               const CheckerboardSpec& board, const WallLineOptions& line_options) {
  SingleWallMeasurement m;
  m.view.name = name;
  std::string why;
  const auto pose = find_board_pose(camera_image, camera, board, &why);
  if (!pose) {
    m.reason = "camera view: " + why;
    return m;
  }
  m.board_rms_px = pose->rms_px;
  m.view.pattern_from_camera = pose->camera_from_board.inverse();
  m.view.corners_px = pose->corners;
  m.line = extract_wall_line(ultrasound_image, line_options);
  if (!m.line.found) {
    m.reason = "ultrasound image: " + m.line.reason;
    return m;
  }
  m.view.line_px = m.line.points;
  m.usable = true;
  return m;
}

}  // namespace skinmap
