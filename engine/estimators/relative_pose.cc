#include "engine/estimators/relative_pose.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "engine/core/error.h"
#include "engine/estimators/usac_params.h"

namespace skinmap {

std::optional<RelativePoseEstimate> estimate_relative_pose(const std::vector<Eigen::Vector2d>& first,
                                                           const std::vector<Eigen::Vector2d>& second,
                                                           const Eigen::Matrix3d& K, const RansacOptions& options) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "estimate relative pose", "RansacOptions", bad);
  }
  if (first.size() != second.size()) {
    throw Error(ErrorKind::kInvalidArgument, "estimate relative pose", "correspondences",
                "the two point lists differ in count");
  }
  if (first.size() < 5) return std::nullopt;
  std::vector<cv::Point2d> a, b;
  for (std::size_t i = 0; i < first.size(); ++i) {
    a.emplace_back(first[i].x(), first[i].y());
    b.emplace_back(second[i].x(), second[i].y());
  }
  cv::Mat camera;
  cv::eigen2cv(K, camera);
  // Classic inlier counting, so inlier ratios compare with the thesis.
  const cv::UsacParams usac = usac_params(options, cv::SCORE_METHOD_RANSAC, cv::LOCAL_OPTIM_NULL);
  cv::Mat mask;
  const cv::Mat no_distortion;
  const cv::Mat E = cv::findEssentialMat(a, b, camera, camera, no_distortion, no_distortion, mask, usac);
  if (E.rows != 3 || E.cols != 3) return std::nullopt;  // several solutions stacked means a degenerate fit
  cv::Mat R, t, pose_mask = mask.clone();
  const int in_front = cv::recoverPose(E, a, b, camera, R, t, pose_mask);
  RelativePoseEstimate estimate;
  estimate.inliers.resize(first.size());
  for (std::size_t i = 0; i < first.size(); ++i) {
    estimate.inliers[i] = mask.at<unsigned char>(static_cast<int>(i)) != 0;
    estimate.inlier_count += estimate.inliers[i] ? 1 : 0;
  }
  estimate.points_in_front = in_front;
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  cv::cv2eigen(R, rotation);
  cv::cv2eigen(t, translation);
  estimate.second_from_first = Rigid3::from_rotation_matrix(rotation, translation);
  return estimate;
}

}  // namespace skinmap
