// The pose of a checkerboard in one camera view with known intrinsics (the extrinsic
// calibration of the single-wall recording, thesis 4.2.2): sub-pixel inner corners,
// then an iterative PnP and a Levenberg-Marquardt refinement of the reprojection error.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "engine/calibration/camera_calibration.h"
#include "engine/camera/camera_model.h"
#include "engine/geometry/rigid3.h"

namespace skinmap {

struct BoardPose {
  Rigid3 camera_from_board;             // board frame: corner (i, j) at (i * square, j * square, 0)
  double rms_px = 0.0;                  // reprojection RMS of the corners
  std::vector<Eigen::Vector2d> corners;  // detected corners, row by row
};

// nullopt with `why` set when the whole board is not found. `image` is 8-bit grey or
// BGR of the camera's size.
std::optional<BoardPose> find_board_pose(const cv::Mat& image, const CameraModel& camera, const CheckerboardSpec& board,
                                         std::string* why);

// The pose from corners already found (row by row, board.inner_cols * inner_rows of
// them): the detection does not depend on the intrinsics, so a view can be re-posed
// under other intrinsics without its image. nullopt when no pose fits.
std::optional<BoardPose> board_pose_from_corners(const std::vector<Eigen::Vector2d>& corners, const CameraModel& camera,
                                                 const CheckerboardSpec& board);

}  // namespace skinmap
