#include "engine/features/scale_marker_detector.h"

#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/io/session_bundle.h"
#include "tests/support/shared_data.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;

// The sample session was written by an independent tool: its ground truth gives the
// marker's centre, rotation and side on the plane z = 0.
std::vector<Eigen::Vector3d> marker_points_world(const nlohmann::json& marker, double half_u, double half_v,
                                                 double offset_u, double offset_v) {
  const double angle = marker["rotation_deg"].get<double>() * M_PI / 180.0;
  const Eigen::Vector3d centre(marker["center_mm"][0].get<double>(), marker["center_mm"][1].get<double>(), 0.0);
  const Eigen::Vector3d u(std::cos(angle), std::sin(angle), 0.0), v(-std::sin(angle), std::cos(angle), 0.0);
  std::vector<Eigen::Vector3d> points;
  for (const auto& [a, b] : {std::pair{-1, -1}, std::pair{1, -1}, std::pair{1, 1}, std::pair{-1, 1}}) {
    points.push_back(centre + (offset_u * a + half_u * a) * u + (offset_v * b + half_v * b) * v);
  }
  return points;
}

TEST(ScaleMarkerDetector, FindsTheMarkerWhereverItIsFullyVisibleAndNowhereElse) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "sessions/plane-natural-linear");
  SessionBundle bundle = SessionBundle::open(dir, {}, Progress::none());
  const CameraModel camera = camera_model(bundle.session());
  const nlohmann::json& marker = bundle.ground_truth()->extra["marker"];
  const double half = marker["size_mm"].get<double>() / 2.0;
  // Satellite layouts differ between sticker prints; whatever the layout, a disc of
  // 1.9 sides around the centre holds the whole marker, and the main square alone is
  // the least that can be detected. Frames in between are not counted either way.
  const double whole_marker_radius = 1.9 * 2.0 * half;
  int visible = 0, detected = 0, false_detections = 0;
  double worst = 0.0;
  std::vector<double> errors;
  for (std::size_t i = 0; i < bundle.frame_count(); ++i) {
    const Rigid3 camera_from_world = bundle.ground_truth()->world_from_camera[i].inverse();
    std::vector<Eigen::Vector2d> corners;
    bool square_visible = true;
    for (const auto& p : marker_points_world(marker, half, half, 0, 0)) {
      const auto px = camera.project(camera_from_world * p);
      square_visible = square_visible && px && camera.in_image(*px, 0.0);
      if (px) corners.push_back(*px);
    }
    bool marker_visible = square_visible;
    for (const auto& p : marker_points_world(marker, whole_marker_radius, whole_marker_radius, 0, 0)) {
      const auto px = camera.project(camera_from_world * p);
      marker_visible = marker_visible && px && camera.in_image(*px, 2.0);
    }
    cv::Mat grey;
    cv::cvtColor(bundle.camera_frame(i), grey, cv::COLOR_BGR2GRAY);
    const auto found = detect_scale_marker(grey, ScaleMarkerOptions{});
    if (!square_visible) {
      if (found) ++false_detections;
      continue;
    }
    if (!marker_visible) continue;
    ++visible;
    if (!found) continue;
    ++detected;
    double frame_worst = 0.0;
    for (const Eigen::Vector2d& c : corners) {
      double best = 1e9;
      for (const Eigen::Vector2d& d : found->corners) best = std::min(best, (c - d).norm());
      frame_worst = std::max(frame_worst, best);
    }
    errors.push_back(frame_worst);
    worst = std::max(worst, frame_worst);
  }
  std::sort(errors.begin(), errors.end());
  const double median = errors.empty() ? 0.0 : errors[errors.size() / 2];
  std::printf("[ measure ] marker fully visible in %d frames, detected in %d, false detections %d, corner error "
              "median %.3f max %.3f px\n", visible, detected, false_detections, median, worst);
  ASSERT_GE(visible, 2);
  EXPECT_EQ(detected, visible);
  EXPECT_EQ(false_detections, 0);
  // Sub-pixel on most frames; a hair or glint across an edge costs up to ~2 px.
  EXPECT_LT(median, 0.5);
  EXPECT_LT(worst, 2.5);
}

TEST(ScaleMarkerDetector, NoFalseDetectionsOnRealSkin) {
  SKINMAP_REQUIRE_SHARED_DATA(dir, "skin");
  int images = 0, detections = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".jpg") continue;
    cv::Mat grey = cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE);
    // Bring each photo to the probe camera's 640-pixel width.
    cv::resize(grey, grey, cv::Size(640, grey.rows * 640 / grey.cols), 0, 0, cv::INTER_AREA);
    ++images;
    if (detect_scale_marker(grey, ScaleMarkerOptions{})) ++detections;
  }
  EXPECT_GE(images, 10);
  EXPECT_EQ(detections, 0);
}

TEST(ScaleMarkerDetector, DrawnMarkerIsFoundWithSubPixelCorners) {
  // A marker drawn at 8x resolution and averaged down: exact corners known to 1/8 px.
  const int scale = 8;
  cv::Mat big(480 * scale, 640 * scale, CV_8U, cv::Scalar(170));
  const double side = 60.0, cx = 300.3, cy = 200.7, angle = 0.3;
  auto corner = [&](double u, double v) {
    return cv::Point(cvRound((cx + std::cos(angle) * u - std::sin(angle) * v) * scale + (scale - 1) / 2.0),
                     cvRound((cy + std::sin(angle) * u + std::cos(angle) * v) * scale + (scale - 1) / 2.0));
  };
  auto square = [&](double u0, double v0, double half) {
    std::vector<cv::Point> p = {corner(u0 - half, v0 - half), corner(u0 + half, v0 - half), corner(u0 + half, v0 + half),
                                corner(u0 - half, v0 + half)};
    cv::fillConvexPoly(big, p, cv::Scalar(30));
  };
  square(0, 0, side / 2);
  for (const auto& [a, b] : {std::pair{-1, -1}, std::pair{1, -1}, std::pair{1, 1}, std::pair{-1, 1}}) {
    square(a * side, b * side, side / 6);
  }
  cv::Mat grey;
  cv::resize(big, grey, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(grey, grey, cv::Size(0, 0), 1.2);
  const auto found = detect_scale_marker(grey, ScaleMarkerOptions{});
  ASSERT_TRUE(found);
  EXPECT_EQ(found->satellites_found, 4);
  EXPECT_NEAR(found->side_px, side, 0.3);
  EXPECT_NEAR(found->centre.x(), cx, 0.15);
  EXPECT_NEAR(found->centre.y(), cy, 0.15);
  EXPECT_GT(found->confidence, 0.8);
}

}  // namespace
}  // namespace skinmap
