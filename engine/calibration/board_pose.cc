#include "engine/calibration/board_pose.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/geometry/rotation.h"

namespace skinmap {

std::optional<BoardPose> find_board_pose(const cv::Mat& image, const CameraModel& camera, const CheckerboardSpec& board,
                                         std::string* why) {
  if (const std::string bad = board.check(); !bad.empty()) throw Error(ErrorKind::kInvalidArgument, "find board pose", "board", bad);
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  if (grey.empty() || grey.depth() != CV_8U || grey.cols != camera.width() || grey.rows != camera.height()) {
    throw Error(ErrorKind::kInvalidArgument, "find board pose", "image",
                "need an 8-bit image of the camera's size " + std::to_string(camera.width()) + "x" +
                    std::to_string(camera.height()));
  }
  const cv::Size pattern(board.inner_cols, board.inner_rows);
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCorners(grey, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    if (why) *why = "the whole checkerboard was not found";
    return std::nullopt;
  }
  // Refinement window: most of a square, never reaching the next corner.
  double spacing = 1e9;
  for (std::size_t k = 0; k + 1 < corners.size(); ++k) {
    if ((k + 1) % static_cast<std::size_t>(board.inner_cols) == 0) continue;
    spacing = std::min(spacing, static_cast<double>(cv::norm(corners[k + 1] - corners[k])));
  }
  const int half = std::clamp(static_cast<int>(0.4 * spacing), 2, 11);
  cv::cornerSubPix(grey, corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-3));
  std::vector<Eigen::Vector2d> found;
  for (const cv::Point2f& c : corners) found.emplace_back(c.x, c.y);
  std::optional<BoardPose> pose = board_pose_from_corners(found, camera, board);
  if (!pose && why) *why = "no board pose fits the corners";
  return pose;
}

std::optional<BoardPose> board_pose_from_corners(const std::vector<Eigen::Vector2d>& found, const CameraModel& camera,
                                                 const CheckerboardSpec& board) {
  if (found.size() != static_cast<std::size_t>(board.inner_cols * board.inner_rows)) {
    throw Error(ErrorKind::kInvalidArgument, "board pose from corners", "corners",
                "need " + std::to_string(board.inner_cols * board.inner_rows) + " corners, got " + std::to_string(found.size()));
  }
  std::vector<cv::Point2f> corners;
  for (const Eigen::Vector2d& c : found) corners.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  std::vector<cv::Point3f> object;
  for (int j = 0; j < board.inner_rows; ++j)
    for (int i = 0; i < board.inner_cols; ++i)
      object.emplace_back(static_cast<float>(i * board.square_mm), static_cast<float>(j * board.square_mm), 0.0f);
  cv::Mat K, distortion(5, 1, CV_64F);
  cv::eigen2cv(camera.K(), K);
  for (int i = 0; i < 5; ++i) distortion.at<double>(i) = camera.distortion()[static_cast<std::size_t>(i)];
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(object, corners, K, distortion, rvec, tvec, false, cv::SOLVEPNP_IPPE)) return std::nullopt;
  cv::solvePnPRefineLM(object, corners, K, distortion, rvec, tvec,
                       cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-10));
  std::vector<cv::Point2f> projected;
  cv::projectPoints(object, rvec, tvec, K, distortion, projected);
  BoardPose pose;
  double sum2 = 0.0;
  for (std::size_t k = 0; k < corners.size(); ++k) {
    const cv::Point2f d = projected[k] - corners[k];
    sum2 += d.dot(d);
    pose.corners.emplace_back(corners[k].x, corners[k].y);
  }
  pose.rms_px = std::sqrt(sum2 / static_cast<double>(corners.size()));
  Eigen::Vector3d r, t;
  cv::cv2eigen(rvec, r);
  cv::cv2eigen(tvec, t);
  pose.camera_from_board = Rigid3::from_rotation_matrix(rotation_from_angle_axis(r), t);
  return pose;
}

}  // namespace skinmap
