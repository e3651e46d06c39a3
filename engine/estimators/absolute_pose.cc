#include "engine/estimators/absolute_pose.h"

#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "engine/core/error.h"
#include "engine/estimators/usac_params.h"

namespace skinmap {

double squared_reprojection_error(const Rigid3& camera_from_world, const Eigen::Matrix3d& K,
                                  const Eigen::Vector3d& point, const Eigen::Vector2d& pixel) {
  const Eigen::Vector3d p = camera_from_world * point;
  if (p.z() <= 1e-9) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d h = K * p;
  return (h.head<2>() / h.z() - pixel).squaredNorm();
}

std::optional<AbsolutePoseEstimate> estimate_absolute_pose(const std::vector<Eigen::Vector3d>& points,
                                                           const std::vector<Eigen::Vector2d>& pixels,
                                                           const Eigen::Matrix3d& K, const RansacOptions& options) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "estimate absolute pose", "RansacOptions", bad);
  }
  if (points.size() != pixels.size()) {
    throw Error(ErrorKind::kInvalidArgument, "estimate absolute pose", "correspondences",
                "the point and pixel lists differ in count");
  }
  if (points.size() < 6) return std::nullopt;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  object.reserve(points.size());
  image.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    object.emplace_back(points[i].x(), points[i].y(), points[i].z());
    image.emplace_back(pixels[i].x(), pixels[i].y());
  }
  cv::Mat camera;
  cv::eigen2cv(K, camera);
  // MSAC scoring with inner local optimisation: a better model than plain counting at
  // the same sample budget; the adaptive stopping rule sets the sample count.
  const cv::UsacParams usac = usac_params(options, cv::SCORE_METHOD_MSAC, cv::LOCAL_OPTIM_INNER_LO);
  cv::Mat rvec, tvec, inlier_index;
  bool found = false;
  try {
    found = cv::solvePnPRansac(object, image, camera, cv::noArray(), rvec, tvec, inlier_index, usac);
  } catch (const cv::Exception&) {
    found = false;  // degenerate configurations make OpenCV's minimal solvers throw
  }
  if (!found || rvec.empty() || tvec.empty()) return std::nullopt;
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  cv::cv2eigen(R, rotation);
  cv::cv2eigen(tvec, translation);
  if (!rotation.allFinite() || !translation.allFinite()) return std::nullopt;
  AbsolutePoseEstimate estimate;
  estimate.camera_from_world = Rigid3::from_rotation_matrix(rotation, translation);
  estimate.inliers.resize(points.size());
  const double threshold2 = options.threshold_px * options.threshold_px;
  for (std::size_t i = 0; i < points.size(); ++i) {
    estimate.inliers[i] =
        squared_reprojection_error(estimate.camera_from_world, K, points[i], pixels[i]) < threshold2;
    estimate.inlier_count += estimate.inliers[i] ? 1 : 0;
  }
  return estimate;
}

}  // namespace skinmap
