#include "engine/estimators/homography.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engine/core/error.h"
#include "engine/geometry/rotation.h"
#include "tests/support/shared_data.h"

namespace skinmap {
namespace {

const Eigen::Matrix3d kK = (Eigen::Matrix3d() << 617, 0, 320, 0, 617, 240, 0, 0, 1).finished();

Eigen::Matrix3d homography_of(const Rigid3& camera_from_plane) {
  Eigen::Matrix3d H;
  const Eigen::Matrix3d R = camera_from_plane.rotation_matrix();
  H.col(0) = R.col(0);
  H.col(1) = R.col(1);
  H.col(2) = camera_from_plane.translation;
  return kK * H;
}

TEST(PoseFromHomography, RecoversTheCameraAboveAPlane) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-0.4, 0.4), offset(-10.0, 10.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Rigid3 truth = Rigid3::from_rotation_matrix(
        rotation_from_angle_axis(Eigen::Vector3d(angle(rng), angle(rng), angle(rng))),
        Eigen::Vector3d(offset(rng), offset(rng), 27.5 + offset(rng)));
    const Eigen::Matrix3d H = homography_of(truth) * (trial % 2 == 0 ? 3.7 : -0.02);  // any scale, any sign
    const Rigid3 recovered = camera_from_plane_homography(H, kK);
    EXPECT_LT(translation_distance(recovered, truth), 1e-9) << trial;
    EXPECT_LT(rotation_distance_deg(recovered, truth), 1e-7) << trial;
  }
}

TEST(EstimateHomography, FindsTheModelAmongOutliersDeterministically) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> coord(0, 600), noise(-0.3, 0.3);
  const Eigen::Matrix3d truth = (Eigen::Matrix3d() << 0.9, 0.1, 12, -0.05, 1.1, -7, 1e-4, -2e-4, 1).finished();
  std::vector<Eigen::Vector2d> src, dst;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d p(coord(rng), coord(rng));
    src.push_back(p);
    dst.push_back(i % 3 == 0 ? Eigen::Vector2d(coord(rng), coord(rng))
                             : apply_homography(truth, p) + Eigen::Vector2d(noise(rng), noise(rng)));
  }
  RansacOptions options;
  const auto a = estimate_homography(src, dst, options);
  const auto b = estimate_homography(src, dst, options);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->inliers, b->inliers);
  EXPECT_NEAR(a->inlier_count, 200, 3);
  EXPECT_LT(a->rms_transfer_px, 0.3);
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(0, 0), Eigen::Vector2d(600, 600)}) {
    EXPECT_LT((apply_homography(a->H, corner) - apply_homography(truth, corner)).norm(), 0.3);
  }
  EXPECT_FALSE(estimate_homography({src.begin(), src.begin() + 3}, {dst.begin(), dst.begin() + 3}, options));
  options.threshold_px = -1.0;
  EXPECT_THROW(estimate_homography(src, dst, options), Error);
}

// Oxford VGG scenes: SIFT + ratio test + our estimator, against the published homographies.
Eigen::Matrix3d read_oxford_homography(const std::filesystem::path& path) {
  std::ifstream in(path);
  Eigen::Matrix3d H;
  for (int i = 0; i < 9; ++i) in >> H(i / 3, i % 3);
  return H;
}

// Colour scenes are .ppm, grey ones (boat) .pgm.
cv::Mat read_oxford_image(const std::filesystem::path& dir, int index) {
  const std::string stem = "img" + std::to_string(index);
  cv::Mat image = cv::imread((dir / (stem + ".ppm")).string(), cv::IMREAD_GRAYSCALE);
  return image.empty() ? cv::imread((dir / (stem + ".pgm")).string(), cv::IMREAD_GRAYSCALE) : image;
}

double max_corner_error(const std::filesystem::path& dir, int pair) {
  const cv::Mat a = read_oxford_image(dir, 1);
  const cv::Mat b = read_oxford_image(dir, pair);
  const auto sift = cv::SIFT::create();
  std::vector<cv::KeyPoint> ka, kb;
  cv::Mat da, db;
  sift->detectAndCompute(a, cv::noArray(), ka, da);
  sift->detectAndCompute(b, cv::noArray(), kb, db);
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_L2).knnMatch(da, db, knn, 2);
  std::vector<Eigen::Vector2d> src, dst;
  for (const auto& m : knn) {
    if (m.size() == 2 && m[0].distance < 0.8f * m[1].distance) {
      src.emplace_back(ka[m[0].queryIdx].pt.x, ka[m[0].queryIdx].pt.y);
      dst.emplace_back(kb[m[0].trainIdx].pt.x, kb[m[0].trainIdx].pt.y);
    }
  }
  const auto estimate = estimate_homography(src, dst, RansacOptions{});
  if (!estimate) return 1e9;
  const Eigen::Matrix3d truth = read_oxford_homography(dir / ("H1to" + std::to_string(pair) + "p"));
  double worst = 0.0;
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(0, 0), Eigen::Vector2d(a.cols - 1, 0),
                                        Eigen::Vector2d(0, a.rows - 1), Eigen::Vector2d(a.cols - 1, a.rows - 1)}) {
    worst = std::max(worst, (apply_homography(estimate->H, corner) - apply_homography(truth, corner)).norm());
  }
  return worst;
}

TEST(EstimateHomography, MatchesOxfordGroundTruthOnEasyPairs) {
  SKINMAP_REQUIRE_SHARED_DATA(oxford, "oxford");
  // Pairs 1-2 of each scene: small changes, where VGG's ~1 px ground truth is the limit.
  for (const char* scene : {"graf", "boat", "bikes", "wall"}) {
    const double error = max_corner_error(oxford / scene, 2);
    std::printf("[ measure ] %s 1-2: max corner transfer error %.2f px\n", scene, error);
    EXPECT_LT(error, 5.0) << scene;  // VGG quotes ~1 px ground truth; corners extrapolate it
  }
}

}  // namespace
}  // namespace skinmap
