#include "engine/camera/camera_model.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "engine/core/error.h"
#include "engine/core/problems.h"

namespace skinmap {
namespace {

struct CameraCase {
  const char* name;
  std::vector<double> k;
  std::vector<double> distortion;
};

// A mild lens, and OpenCV's own calibration of its left*.jpg chessboard views
// (samples/data/left_intrinsics.yml, also in ../shared/data/chessboard/): strong barrel
// distortion, the hardest case for undistortion at the image corners.
const std::vector<CameraCase>& camera_cases() {
  static const std::vector<CameraCase> cases = {
      {"mild", {617, 0, 320, 0, 617, 240, 0, 0, 1}, {-0.05, 0, 0, 0, 0}},
      {"opencv_left",
       {5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0., 5.3591573396163199e+02,
        2.3557082909788173e+02, 0., 0., 1.},
       {-2.6637260909660682e-01, -3.8588898922304653e-02, 1.7831947042852964e-03,
        -2.8122100441115472e-04, 2.3839153080878486e-01}},
  };
  return cases;
}

// Every 8 px over the whole 640x480 image, including the last row and column.
std::vector<Eigen::Vector2d> image_grid() {
  std::vector<Eigen::Vector2d> pixels;
  for (double v = 0.0;; v = std::min(v + 8.0, 479.0)) {
    for (double u = 0.0;; u = std::min(u + 8.0, 639.0)) {
      pixels.emplace_back(u, v);
      if (u == 639.0) break;
    }
    if (v == 479.0) break;
  }
  return pixels;
}

cv::Mat cv_k(const CameraCase& c) { return cv::Mat(3, 3, CV_64F, const_cast<double*>(c.k.data())).clone(); }
cv::Mat cv_distortion(const CameraCase& c) {
  return cv::Mat(c.distortion, true).reshape(1, 1);
}

CameraModel make_camera(const CameraCase& c) { return CameraModel::from_k(c.k, c.distortion, 640, 480); }

// Location of the Error that `f` throws, or "" when it does not throw.
template <typename F>
std::string thrown_location(F f) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidArgument);
    return e.location();
  }
  return "";
}

TEST(CameraModel, FromKStoresTheIntrinsics) {
  const CameraModel camera =
      CameraModel::from_k({600, 0.5, 330, 0, 610, 250, 0, 0, 1}, {0.1, -0.2, 0.01, 0.02}, 640, 480);
  EXPECT_EQ(camera.width(), 640);
  EXPECT_EQ(camera.height(), 480);
  EXPECT_EQ(camera.fx(), 600.0);
  EXPECT_EQ(camera.fy(), 610.0);
  EXPECT_EQ(camera.cx(), 330.0);
  EXPECT_EQ(camera.cy(), 250.0);
  EXPECT_EQ(camera.skew(), 0.5);
  const std::array<double, 5> expected_distortion = {0.1, -0.2, 0.01, 0.02, 0.0};
  EXPECT_EQ(camera.distortion(), expected_distortion);  // 4 coefficients: k3 = 0
  const std::array<double, 9> expected_k = {600, 0.5, 330, 0, 610, 250, 0, 0, 1};
  EXPECT_EQ(camera.k_row_major9(), expected_k);
  Eigen::Matrix3d k;
  k << 600, 0.5, 330, 0, 610, 250, 0, 0, 1;
  EXPECT_EQ(camera.K(), k);
}

TEST(CameraModel, EmptyDistortionMeansNone) {
  const CameraModel camera = CameraModel::from_k({500, 0, 320, 0, 500, 240, 0, 0, 1}, {}, 640, 480);
  EXPECT_FALSE(camera.has_distortion());
  const Eigen::Vector2d p(0.3, -0.2);
  EXPECT_EQ(camera.distort_normalized(p), p);
  EXPECT_EQ(camera.undistort_normalized(p), p);
}

TEST(CameraModel, FromKNamesTheOffendingField) {
  const std::vector<double> good = {617, 0, 320, 0, 617, 240, 0, 0, 1};
  auto with = [&](std::size_t index, double value) {
    std::vector<double> k = good;
    k[index] = value;
    return k;
  };
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(with(0, -617), {}, 640, 480); }),
            "/camera/K/0");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(with(4, 0), {}, 640, 480); }), "/camera/K/4");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(with(8, 2), {}, 640, 480); }), "/camera/K/8");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(with(3, 1), {}, 640, 480); }), "/camera/K/3");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(with(2, std::nan("")), {}, 640, 480); }),
            "/camera/K/2");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k({1, 2, 3}, {}, 640, 480); }), "/camera/K");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(good, {0.1, 0.2, 0.3}, 640, 480); }),
            "/camera/distortion");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(good, {0, 0, 0, HUGE_VAL}, 640, 480); }),
            "/camera/distortion/3");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(good, {}, 0, 480); }), "/camera/width");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(good, {}, 640, -1); }), "/camera/height");
  EXPECT_EQ(thrown_location([&] { CameraModel::from_k(with(0, -1), {}, 640, 480, "/cams/1"); }),
            "/cams/1/K/0");
}

TEST(CameraModel, FromKExplainsWhyInTheMessage) {
  try {
    CameraModel::from_k({-617, 0, 320, 0, 617, 240, 0, 0, 1}, {}, 640, 480);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fx (K[0][0]) must be positive, got -617"),
              std::string::npos)
        << e.what();
  }
}

TEST(CameraModel, ProjectReturnsNothingBehindTheCamera) {
  const CameraModel camera = make_camera(camera_cases()[0]);
  EXPECT_FALSE(camera.project({0.0, 0.0, 0.0}).has_value());
  EXPECT_FALSE(camera.project({1.0, 2.0, -5.0}).has_value());
  EXPECT_FALSE(camera.project({std::nan(""), 2.0, 5.0}).has_value());
  const auto centre = camera.project({0.0, 0.0, 100.0});
  ASSERT_TRUE(centre.has_value());
  EXPECT_EQ(*centre, Eigen::Vector2d(320.0, 240.0));
}

TEST(CameraModel, ProjectMatchesOpenCvProjectPoints) {
  std::mt19937 rng(61);
  std::uniform_real_distribution<double> depth(20.0, 500.0);
  for (const CameraCase& c : camera_cases()) {
    const CameraModel camera = make_camera(c);
    std::vector<cv::Point3d> points;
    for (const Eigen::Vector2d& pixel : image_grid()) {
      const Eigen::Vector3d p = camera.unproject(pixel) * depth(rng);
      points.emplace_back(p.x(), p.y(), p.z());
    }
    std::vector<cv::Point2d> expected;
    cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv_k(c), cv_distortion(c),
                      expected);
    double worst = 0.0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const auto pixel = camera.project({points[i].x, points[i].y, points[i].z});
      ASSERT_TRUE(pixel.has_value());
      worst = std::max(worst, (*pixel - Eigen::Vector2d(expected[i].x, expected[i].y)).norm());
    }
    std::cout << "[ measure  ] " << c.name << ": project vs cv::projectPoints, max error "
              << worst << " px over " << points.size() << " points\n";
    EXPECT_LT(worst, 1e-6) << c.name;
  }
}

TEST(CameraModel, UndistortMatchesConvergedOpenCvUndistortPoints) {
  for (const CameraCase& c : camera_cases()) {
    const CameraModel camera = make_camera(c);
    const std::vector<Eigen::Vector2d> grid = image_grid();
    std::vector<cv::Point2d> distorted;
    for (const auto& p : grid) distorted.emplace_back(p.x(), p.y());
    // OpenCV's default is 5 fixed-point iterations, short of convergence at the corners
    // of the strong lens; let it run to convergence for a fair reference.
    std::vector<cv::Point2d> expected;
    cv::undistortPoints(distorted, expected, cv_k(c), cv_distortion(c), cv::noArray(), cv_k(c),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 1000,
                                         1e-14));
    const std::vector<Eigen::Vector2d> ideal = camera.undistort_pixels(grid);
    ASSERT_EQ(ideal.size(), expected.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < ideal.size(); ++i) {
      worst = std::max(worst, (ideal[i] - Eigen::Vector2d(expected[i].x, expected[i].y)).norm());
    }
    std::cout << "[ measure  ] " << c.name << ": undistort vs cv::undistortPoints, max error "
              << worst << " px over " << ideal.size() << " pixels\n";
    EXPECT_LT(worst, 1e-6) << c.name;
  }
}

TEST(CameraModel, ProjectInvertsUnprojectOverTheWholeImage) {
  for (const CameraCase& c : camera_cases()) {
    const CameraModel camera = make_camera(c);
    double worst = 0.0;
    for (const Eigen::Vector2d& pixel : image_grid()) {
      bool converged = false;
      const Eigen::Vector3d ray = camera.unproject(pixel, &converged);
      EXPECT_TRUE(converged) << c.name << " at " << pixel.transpose();
      EXPECT_NEAR(ray.norm(), 1.0, 1e-15);
      EXPECT_GT(ray.z(), 0.0);
      const auto back = camera.project(37.0 * ray);
      ASSERT_TRUE(back.has_value());
      worst = std::max(worst, (*back - pixel).norm());
    }
    std::cout << "[ measure  ] " << c.name << ": project(unproject(p)) - p, max " << worst
              << " px\n";
    EXPECT_LT(worst, 1e-9) << c.name;
  }
}

TEST(CameraModel, UndistortInvertsDistortAtNormalizedLevel) {
  const CameraModel camera = make_camera(camera_cases()[1]);
  std::mt19937 rng(67);
  std::uniform_real_distribution<double> coordinate(-0.8, 0.8);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector2d x(coordinate(rng), coordinate(rng) * 0.75);
    bool converged = false;
    const Eigen::Vector2d back = camera.undistort_normalized(camera.distort_normalized(x), &converged);
    EXPECT_TRUE(converged);
    EXPECT_LT((back - x).norm(), 1e-12) << x.transpose();
  }
}

TEST(CameraModel, UndistortReportsFailureWhereTheLensModelFolds) {
  // With k1 < 0 and no higher terms, r (1 + k1 r^2) peaks at r = 1/sqrt(-3 k1): distorted
  // radii beyond its maximum have no preimage.
  const CameraModel camera =
      CameraModel::from_k({500, 0, 320, 0, 500, 240, 0, 0, 1}, {-0.3, 0, 0, 0, 0}, 640, 480);
  const double r_peak = 1.0 / std::sqrt(0.9);
  const double distorted_max = r_peak * (1.0 - 0.3 * r_peak * r_peak);
  bool converged = true;
  camera.undistort_normalized({distorted_max * 1.2, 0.0}, &converged);
  EXPECT_FALSE(converged);
  camera.undistort_normalized({distorted_max * 0.5, 0.0}, &converged);
  EXPECT_TRUE(converged);
}

TEST(CameraModel, SkewIsAppliedAndInverted) {
  const CameraModel camera =
      CameraModel::from_k({600, 4, 320, 0, 600, 240, 0, 0, 1}, {-0.1, 0.01, 0, 0, 0}, 640, 480);
  const auto pixel = camera.project({0.0, 10.0, 100.0});
  ASSERT_TRUE(pixel.has_value());
  EXPECT_GT(pixel->x(), 320.0);  // y > 0 shifts u by skew * yd
  const Eigen::Vector2d p(101.5, 377.25);
  EXPECT_LT((*camera.project(camera.unproject(p)) - p).norm(), 1e-9);
}

TEST(CameraModel, UndistortPixelsIsIdentityWithoutDistortion) {
  const CameraModel camera = CameraModel::from_k({617, 0, 320, 0, 617, 240, 0, 0, 1}, {}, 640, 480);
  const std::vector<Eigen::Vector2d> pixels = {{0, 0}, {639, 479}, {100.25, 33.5}};
  const std::vector<Eigen::Vector2d> ideal = camera.undistort_pixels(pixels);
  for (std::size_t i = 0; i < pixels.size(); ++i) EXPECT_LT((ideal[i] - pixels[i]).norm(), 1e-12);
}

TEST(CameraModel, InImageCountsPixelCentresAndHonoursTheMargin) {
  const CameraModel camera = make_camera(camera_cases()[0]);
  EXPECT_TRUE(camera.in_image({0.0, 0.0}));
  EXPECT_TRUE(camera.in_image({639.0, 479.0}));
  EXPECT_FALSE(camera.in_image({639.5, 100.0}));
  EXPECT_FALSE(camera.in_image({-0.1, 100.0}));
  EXPECT_FALSE(camera.in_image({5.0, 100.0}, 8.0));
  EXPECT_TRUE(camera.in_image({8.0, 471.0}, 8.0));
  EXPECT_FALSE(camera.in_image({8.0, 471.5}, 8.0));
}

TEST(CheckPlausibleIntrinsics, AcceptsRealCameras) {
  for (const CameraCase& c : camera_cases()) {
    ProblemList problems;
    check_plausible_intrinsics(c.k, 640, 480, "/camera/K", problems);
    EXPECT_TRUE(problems.empty()) << c.name << ":\n" << problems.to_text();
    check_distortion(c.distortion, "/camera/distortion", problems);
    EXPECT_TRUE(problems.empty()) << c.name << ":\n" << problems.to_text();
  }
}

TEST(CheckPlausibleIntrinsics, RecordsEachProblemAtItsEntry) {
  ProblemList problems;
  // fx < 0, K[2][0] != 0, cx outside the image.
  check_plausible_intrinsics({-617, 0, 900, 0, 617, 240, 0.5, 0, 1}, 640, 480, "/camera/K",
                             problems);
  EXPECT_TRUE(problems.has_problem_at("/camera/K/0")) << problems.to_text();
  EXPECT_TRUE(problems.has_problem_at("/camera/K/6")) << problems.to_text();
  EXPECT_TRUE(problems.has_problem_at("/camera/K/2")) << problems.to_text();
  EXPECT_FALSE(problems.has_problem_at("/camera/K/4")) << problems.to_text();
  EXPECT_FALSE(problems.has_problem_at("/camera/K/5")) << problems.to_text();
  EXPECT_EQ(problems.size(), 3u) << problems.to_text();
}

TEST(CheckPlausibleIntrinsics, RecordsAWrongLastRowEntryByEntry) {
  ProblemList problems;
  check_plausible_intrinsics({617, 0, 320, 0, 617, 240, 0, 1, 2}, 640, 480, "/camera/K", problems);
  EXPECT_TRUE(problems.has_problem_at("/camera/K/7"));
  EXPECT_TRUE(problems.has_problem_at("/camera/K/8"));
  EXPECT_EQ(problems.size(), 2u) << problems.to_text();
}

TEST(CheckPlausibleIntrinsics, RecordsPrincipalPointOutsideTheImage) {
  ProblemList problems;
  check_plausible_intrinsics({617, 0, -3, 0, 617, 481, 0, 0, 1}, 640, 480, "/camera/K", problems);
  EXPECT_TRUE(problems.has_problem_at("/camera/K/2"));
  EXPECT_TRUE(problems.has_problem_at("/camera/K/5"));
  EXPECT_EQ(problems.size(), 2u) << problems.to_text();
}

TEST(CheckPlausibleIntrinsics, RecordsAspectSkewAndFieldOfView) {
  ProblemList aspect;
  check_plausible_intrinsics({617, 0, 320, 0, 200, 240, 0, 0, 1}, 640, 480, "/K", aspect);
  EXPECT_TRUE(aspect.has_problem_at("/K/4")) << aspect.to_text();
  EXPECT_EQ(aspect.size(), 1u) << aspect.to_text();

  ProblemList skew;
  check_plausible_intrinsics({617, 80, 320, 0, 617, 240, 0, 0, 1}, 640, 480, "/K", skew);
  EXPECT_TRUE(skew.has_problem_at("/K/1")) << skew.to_text();
  EXPECT_EQ(skew.size(), 1u) << skew.to_text();

  // fx = 20 px on a 640 px wide image: 172.8 degrees; fx = 40000: 0.92 degrees.
  for (double fx : {20.0, 40000.0}) {
    ProblemList fov;
    check_plausible_intrinsics({fx, 0, 320, 0, fx, 240, 0, 0, 1}, 640, 480, "/K", fov);
    EXPECT_TRUE(fov.has_problem_at("/K/0")) << fov.to_text();
    EXPECT_EQ(fov.size(), 1u) << fov.to_text();
    EXPECT_NE(fov.to_text().find("field of view"), std::string::npos) << fov.to_text();
  }
}

TEST(CheckPlausibleIntrinsics, RecordsAWrongCountAtThePointerItself) {
  ProblemList problems;
  check_plausible_intrinsics({617, 0, 320, 0, 617, 240}, 640, 480, "/camera/K", problems);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems.items()[0].location, "/camera/K");
}

TEST(CheckDistortion, AcceptsZeroFourOrFiveFiniteCoefficients) {
  ProblemList problems;
  check_distortion({}, "/d", problems);
  check_distortion({0.1, -0.2, 0.001, 0.002}, "/d", problems);
  check_distortion({0.1, -0.2, 0.001, 0.002, 0.5}, "/d", problems);
  EXPECT_TRUE(problems.empty()) << problems.to_text();
}

TEST(CheckDistortion, RecordsWrongCountNonFiniteAndAbsurdCoefficients) {
  ProblemList count;
  check_distortion({0.1, 0.2, 0.3}, "/camera/distortion", count);
  ASSERT_EQ(count.size(), 1u);
  EXPECT_EQ(count.items()[0].location, "/camera/distortion");

  ProblemList values;
  check_distortion({0.1, std::nan(""), 0.0, 12.0, -0.2}, "/camera/distortion", values);
  EXPECT_TRUE(values.has_problem_at("/camera/distortion/1"));
  EXPECT_TRUE(values.has_problem_at("/camera/distortion/3"));
  EXPECT_EQ(values.size(), 2u) << values.to_text();
}

}  // namespace
}  // namespace skinmap
