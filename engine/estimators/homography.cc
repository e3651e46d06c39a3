#include "engine/estimators/homography.h"

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "engine/core/error.h"
#include "engine/estimators/usac_params.h"
#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

std::vector<cv::Point2d> to_cv(const std::vector<Eigen::Vector2d>& points) {
  std::vector<cv::Point2d> out;
  out.reserve(points.size());
  for (const auto& p : points) out.emplace_back(p.x(), p.y());
  return out;
}

Eigen::Matrix3d to_eigen(const cv::Mat& m) {
  Eigen::Matrix3d out;
  cv::cv2eigen(m, out);
  return out / out(2, 2);
}

}  // namespace

Eigen::Vector2d apply_homography(const Eigen::Matrix3d& H, const Eigen::Vector2d& point) {
  const Eigen::Vector3d q = H * point.homogeneous();
  return q.hnormalized();
}

Eigen::Matrix3d fit_homography(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst) {
  if (src.size() < 4 || src.size() != dst.size()) {
    throw Error(ErrorKind::kInvalidArgument, "fit homography", "correspondences",
                "need at least 4 pairs of equal count, got " + std::to_string(src.size()) + " and " +
                    std::to_string(dst.size()));
  }
  // Method 0: least squares over all points followed by LM refinement of the transfer error.
  const cv::Mat H = cv::findHomography(to_cv(src), to_cv(dst), 0);
  if (H.empty()) throw Error(ErrorKind::kInvalidData, "fit homography", "correspondences", "the points are degenerate");
  return to_eigen(H);
}

std::optional<HomographyEstimate> estimate_homography(const std::vector<Eigen::Vector2d>& src,
                                                      const std::vector<Eigen::Vector2d>& dst,
                                                      const RansacOptions& options) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "estimate homography", "RansacOptions", bad);
  }
  if (src.size() != dst.size()) {
    throw Error(ErrorKind::kInvalidArgument, "estimate homography", "correspondences", "src and dst differ in count");
  }
  if (src.size() < 4) return std::nullopt;
  const cv::UsacParams usac = usac_params(options, cv::SCORE_METHOD_MSAC, cv::LOCAL_OPTIM_INNER_LO);
  cv::Mat mask;
  const auto cv_src = to_cv(src), cv_dst = to_cv(dst);
  cv::Mat H = cv::findHomography(cv_src, cv_dst, mask, usac);
  if (H.empty()) return std::nullopt;
  HomographyEstimate estimate;
  std::vector<cv::Point2d> in_src, in_dst;
  for (std::size_t i = 0; i < src.size(); ++i) {
    const bool inlier = mask.at<unsigned char>(static_cast<int>(i)) != 0;
    if (inlier) {
      in_src.push_back(cv_src[i]);
      in_dst.push_back(cv_dst[i]);
    }
  }
  if (in_src.size() < 4) return std::nullopt;
  const cv::Mat refined = cv::findHomography(in_src, in_dst, 0);
  if (!refined.empty()) H = refined;
  estimate.H = to_eigen(H);
  // Re-derive the inlier set from the refined model, so mask and H agree.
  double sum_squared = 0.0;
  estimate.inliers.assign(src.size(), false);
  for (std::size_t i = 0; i < src.size(); ++i) {
    const double error = (apply_homography(estimate.H, src[i]) - dst[i]).norm();
    if (error <= options.threshold_px) {
      estimate.inliers[i] = true;
      ++estimate.inlier_count;
      sum_squared += error * error;
    }
  }
  if (estimate.inlier_count < 4) return std::nullopt;
  estimate.rms_transfer_px = std::sqrt(sum_squared / estimate.inlier_count);
  return estimate;
}

Rigid3 camera_from_plane_homography(const Eigen::Matrix3d& image_from_plane, const Eigen::Matrix3d& K) {
  Eigen::Matrix3d M = K.inverse() * image_from_plane;
  const double norm1 = M.col(0).norm(), norm2 = M.col(1).norm();
  if (!(norm1 > 0.0 && norm2 > 0.0)) {
    throw Error(ErrorKind::kInvalidData, "recover pose from homography", "H", "the homography is degenerate");
  }
  // The geometric mean of both column norms spreads the error between r1 and r2.
  M /= std::sqrt(norm1 * norm2);
  if (M(2, 2) < 0.0) M = -M;  // the plane's origin lies in front of the camera
  Eigen::Matrix3d R;
  R.col(0) = M.col(0);
  R.col(1) = M.col(1);
  R.col(2) = M.col(0).cross(M.col(1));
  return Rigid3::from_rotation_matrix(nearest_rotation(R), M.col(2));
}

std::optional<Eigen::Vector3d> plane_normal_from_homography(const Eigen::Matrix3d& second_from_first,
                                                           const Eigen::Matrix3d& K,
                                                           const std::vector<Eigen::Vector2d>& first_points,
                                                           const std::vector<Eigen::Vector2d>& second_points,
                                                           const Eigen::Vector3d& prior) {
  cv::Mat H, camera;
  cv::eigen2cv(second_from_first, H);
  cv::eigen2cv(K, camera);
  std::vector<cv::Mat> rotations, translations, normals;
  const int solutions = cv::decomposeHomographyMat(H, camera, rotations, translations, normals);
  if (solutions == 0) return std::nullopt;
  // Visibility filtering works on normalised image coordinates.
  const Eigen::Matrix3d K_inverse = K.inverse();
  std::vector<cv::Point2f> before, after;
  for (std::size_t i = 0; i < first_points.size() && i < second_points.size(); ++i) {
    const Eigen::Vector2d a = (K_inverse * first_points[i].homogeneous()).hnormalized();
    const Eigen::Vector2d b = (K_inverse * second_points[i].homogeneous()).hnormalized();
    before.emplace_back(static_cast<float>(a.x()), static_cast<float>(a.y()));
    after.emplace_back(static_cast<float>(b.x()), static_cast<float>(b.y()));
  }
  std::vector<int> possible;
  cv::filterHomographyDecompByVisibleRefpoints(rotations, normals, before, after, possible);
  std::optional<Eigen::Vector3d> best;
  const Eigen::Vector3d reference = prior.normalized();
  for (int index : possible) {
    Eigen::Vector3d n;
    cv::cv2eigen(normals[static_cast<std::size_t>(index)], n);
    if (n.z() < 0.0) n = -n;  // away from the camera, into the body
    const Eigen::Vector3d t = [&] {
      Eigen::Vector3d v;
      cv::cv2eigen(translations[static_cast<std::size_t>(index)], v);
      return v;
    }();
    if (t.norm() < 1e-3) return std::nullopt;  // no parallax: the normal is undetermined
    if (!best || n.normalized().dot(reference) > best->dot(reference)) best = n.normalized();
  }
  return best;
}

}  // namespace skinmap
