#include "engine/slam/marker_scale.h"
#include "engine/slam/marker_skin_surface.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "engine/features/scale_marker_detector.h"
#include "engine/simulation/simulator.h"
#include "engine/slam/slam_options.h"
#include "tests/engine/slam/synthetic_scene.h"

namespace skinmap {
namespace {

// A 3 mm square on the skin seen by the sweep cameras, in map units of `unit` mm.
std::vector<MarkerSighting> sightings(double unit, double noise_px, int views, unsigned seed) {
  const Eigen::Matrix3d K = testing::rig_K();
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  const Eigen::Vector3d centre(2.0, 1.0, 27.5);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<MarkerSighting> out;
  for (int v = 0; v < views; ++v) {
    MarkerSighting s;
    Rigid3 pose = testing::sweep_camera(v);
    s.camera_from_world = pose;
    s.camera_from_world.translation /= unit;
    const double xy[4][2] = {{-1.5, -1.5}, {1.5, -1.5}, {1.5, 1.5}, {-1.5, 1.5}};
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector3d corner = centre + R * Eigen::Vector3d(xy[c][0], xy[c][1], 0.0);
      s.corners[static_cast<std::size_t>((c + v) % 4)] =
          (K * (pose * corner)).hnormalized() + Eigen::Vector2d(noise(rng), noise(rng));
    }
    out.push_back(s);
  }
  return out;
}

TEST(MarkerScale, RecoversTheSideInMapUnitsDespiteRotatedCornerOrder) {
  const double unit = 1.7;  // one map unit is 1.7 mm
  const auto fit = fit_marker_square(sightings(unit, 0.2, 8, 1), testing::rig_K());
  ASSERT_TRUE(fit);
  EXPECT_NEAR(fit->side * unit, 3.0, 3.0 * 0.003);  // scale within 0.3% at 0.2 px noise
  EXPECT_EQ(fit->views, 8);
  EXPECT_LT(fit->triangulation_residual * unit, 0.02);
  EXPECT_LT(fit->reprojection_rms_px, 0.4);
  EXPECT_GT(std::abs(fit->normal.z()), 0.99);
}

TEST(MarkerScale, DropsAFalseDetectionAndRefusesDisagreeingViews) {
  auto views = sightings(1.0, 0.2, 6, 2);
  views[3].corners[0] += Eigen::Vector2d(25, 10);  // a glint took one corner away
  views[3].corners[2] += Eigen::Vector2d(-15, 20);
  const auto fit = fit_marker_square(views, testing::rig_K());
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->views, 5);
  EXPECT_NEAR(fit->side, 3.0, 0.015);

  // Two views of different squares (false detections) cannot give a scale.
  auto two = sightings(1.0, 0.2, 2, 3);
  for (auto& c : two[1].corners) c = (c - Eigen::Vector2d(320, 240)) * 0.5 + Eigen::Vector2d(100, 80);
  EXPECT_FALSE(fit_marker_square(two, testing::rig_K()));
}

TEST(MarkerScale, NeedsParallax) {
  auto views = sightings(1.0, 0.2, 3, 4);
  for (auto& v : views) v = views[0];
  EXPECT_FALSE(fit_marker_square(views, testing::rig_K()));
}

TEST(MarkerScale, HeldOnTheMappedSkinTheSideIgnoresRefractionThatBiasesTheCornersParallax) {
  // Gel over the sticker dragged along with the probe: the corners' apparent motion is
  // 8% short of the skin's, so triangulated alone the square sits deeper and grows.
  auto views = sightings(1.0, 0.2, 8, 5);
  for (std::size_t v = 0; v < views.size(); ++v) {
    for (auto& c : views[v].corners) c.x() += 0.08 * (617.0 / 27.5) * 1.5 * static_cast<double>(v);
  }
  const auto free = fit_marker_square(views, testing::rig_K());
  MarkerSkinPlane skin;
  skin.point = Eigen::Vector3d(0.0, 0.0, 27.5);
  skin.normal = Eigen::Vector3d(0.0, 0.0, -1.0);
  skin.offset_sigma = 0.01;
  skin.points = 80;
  const auto held = fit_marker_square(views, testing::rig_K(), {}, nullptr, &skin);
  ASSERT_TRUE(free);
  ASSERT_TRUE(held);
  EXPECT_GT(std::abs(free->side - 3.0), 0.15);  // over 5% off
  EXPECT_NEAR(held->side, 3.0, 0.03);           // within 1%
  EXPECT_TRUE(held->on_skin_plane);
  EXPECT_NEAR(held->mean_depth, 27.5, 0.3);
  EXPECT_LT(held->side_relative_error, MarkerFitOptions{}.max_side_relative_error);
}

TEST(MarkerScale, SkinPlaneTrimsAGhostLayerAndRefusesPointsOnALine) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> x(-3.0, 7.0), y(-4.0, 6.0);
  std::normal_distribution<double> depth_noise(0.0, 0.02);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 200; ++i) points.emplace_back(x(rng), y(rng), 27.5 + depth_noise(rng));
  for (int i = 0; i < 40; ++i) points.emplace_back(x(rng), y(rng), 1.18 * 27.5 + depth_noise(rng));  // gel ghosts
  const auto plane = fit_marker_skin_plane(points);
  ASSERT_TRUE(plane);
  EXPECT_NEAR(plane->point.z(), 27.5, 0.01);
  EXPECT_GT(std::abs(plane->normal.z()), 0.999);
  EXPECT_GE(plane->points, 190);
  EXPECT_LE(plane->points, 200);
  EXPECT_LT(plane->offset_sigma, 0.005);

  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 30; ++i) line.emplace_back(0.1 * i, 0.0, 27.5);
  EXPECT_FALSE(fit_marker_skin_plane(line));
  EXPECT_FALSE(fit_marker_skin_plane(std::vector<Eigen::Vector3d>(points.begin(), points.begin() + 8)));
}

TEST(MarkerScale, OnALimbTheSkinIsTakenWhereTheMarkerLiesNotAsThePlaneAroundIt) {
  // A 40 mm limb bulging towards the camera, its crest under the marker, with the map's
  // points within 9 mm of the marker (three sides) and a 15% ghost layer of gel.
  const double radius = 40.0;
  const Eigen::Vector3d centre(2.0, 1.0, 27.5);  // where sightings() puts the marker
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(-9.0, 9.0);
  std::normal_distribution<double> depth_noise(0.0, 0.02);
  std::vector<Eigen::Vector3d> points;
  while (points.size() < 300) {
    const double dx = x(rng), dy = x(rng);
    if (std::hypot(dx, dy) > 9.0) continue;
    const double sag = radius - std::sqrt(radius * radius - dx * dx);  // the limb's axis along y
    const bool ghost = points.size() % 7 == 0;
    points.emplace_back(centre.x() + dx, centre.y() + dy, centre.z() + sag + (ghost ? 4.5 : depth_noise(rng)));
  }
  const auto plane = fit_marker_skin_plane(points);
  const auto skin = fit_skin_at_marker(points, sightings(1.0, 0.2, 8, 12), testing::rig_K());
  ASSERT_TRUE(plane);
  ASSERT_TRUE(skin);
  const auto depth_at_marker = [&](const MarkerSkinPlane& p) {
    return p.point.z() - (p.normal.x() * (centre.x() - p.point.x()) + p.normal.y() * (centre.y() - p.point.y())) / p.normal.z();
  };
  EXPECT_GT(depth_at_marker(*plane) - 27.5, 0.2);         // the plane passes ~0.3 mm behind the crest
  EXPECT_NEAR(depth_at_marker(*skin), 27.5, 0.03);        // the tangent touches it
  EXPECT_GT(std::abs(skin->normal.z()), std::cos(0.01));  // and is level there
  EXPECT_LT(skin->offset_sigma, 0.01);

  // Points that leave the curvature free (one thin band) fall back to the plane.
  std::vector<Eigen::Vector3d> band;
  for (int i = 0; i < 60; ++i) band.emplace_back(centre.x() + 0.2 * (i % 30) - 3.0, centre.y() + 0.05 * (i / 30), 27.5);
  const auto flat = fit_skin_at_marker(band, sightings(1.0, 0.2, 8, 12), testing::rig_K());
  if (flat) {
    EXPECT_NEAR(depth_at_marker(*flat), 27.5, 0.01);
  }
}

// Median over the frames that see the whole marker of detected side / true side - 1,
// the true side being the projection of the marker's true corners.
double median_side_error(const sim::SimulatedScene& scene, const ScaleMarkerOptions& options, int* frames) {
  const sim::ScaleMarker& marker = *scene.marker();
  std::vector<double> errors;
  for (std::size_t i = 0; i < scene.frame_count(); ++i) {
    const Rigid3 camera_from_world = scene.world_from_camera(i).inverse();
    std::array<Eigen::Vector2d, 4> truth;
    bool visible = true;
    for (std::size_t c = 0; c < 4; ++c) {
      const Eigen::Vector2d uv = marker.corners_uv()[c];
      const auto px = scene.camera().project(camera_from_world * scene.surface().point(uv.x(), uv.y()));
      visible = visible && px && scene.camera().in_image(*px, 40.0);
      if (px) truth[c] = *px;
    }
    if (!visible) continue;
    cv::Mat grey;
    cv::cvtColor(scene.render_camera(i), grey, cv::COLOR_BGR2GRAY);
    const auto detection = detect_scale_marker(grey, options);
    if (!detection) continue;
    double detected = 0.0, expected = 0.0;
    for (std::size_t c = 0; c < 4; ++c) {
      detected += (detection->corners[(c + 1) % 4] - detection->corners[c]).norm();
      expected += (truth[(c + 1) % 4] - truth[c]).norm();
    }
    errors.push_back(detected / expected - 1.0);
  }
  *frames = static_cast<int>(errors.size());
  if (errors.empty()) return 1.0;
  std::nth_element(errors.begin(), errors.begin() + static_cast<long>(errors.size() / 2), errors.end());
  return errors[errors.size() / 2];
}

TEST(MarkerScale, SlamReadsTheMarkersEdgesInLinearLightSoItsSideIsNotShrunkByTheBlur) {
  // The simulator's camera blurs in radiance and encodes at gamma 2.2; a tilted probe
  // sees the marker obliquely and partly out of focus.
  sim::SimulationOptions options;
  options.seed = 7;
  options.path.type = sim::PathType::kTilt;
  options.path.length_mm = 12.0;
  const sim::SimulatedScene scene(options);
  ScaleMarkerOptions grey_as_is;
  grey_as_is.camera_gamma = 1.0;
  int grey_frames = 0, slam_frames = 0;
  const double grey = median_side_error(scene, grey_as_is, &grey_frames);
  const double slam = median_side_error(scene, SlamOptions{}.marker, &slam_frames);
  ASSERT_GE(grey_frames, 5);
  ASSERT_GE(slam_frames, 5);
  // Measured: -1.6% grey as is, -0.3% in linear light (-1.9 / -0.4% with the 1 mm
  // aperture the simulator had before).
  EXPECT_LT(grey, -0.012) << "grey as is: the side shrinks by a fraction of the blur";
  EXPECT_GT(slam, grey + 0.01) << "grey " << grey << ", SLAM's " << slam;
  EXPECT_LT(std::abs(slam), 0.01);
}

TEST(MarkerScale, SaysWhyItRefuses) {
  auto views = sightings(1.0, 0.2, 3, 4);
  for (auto& v : views) v = views[0];
  std::string why;
  EXPECT_FALSE(fit_marker_square(views, testing::rig_K(), {}, &why));
  EXPECT_NE(why.find("parallax"), std::string::npos) << why;
  MarkerFitOptions bad;
  bad.max_side_relative_error = 0.0;
  EXPECT_NE(bad.check().find("max_side_relative_error"), std::string::npos);
}

}  // namespace
}  // namespace skinmap
