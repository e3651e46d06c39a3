#include "engine/features/scale_marker_detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/io/session_bundle.h"
#include "engine/simulation/simulator.h"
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
    const cv::Mat grey = marker_grey(bundle.camera_frame(i));  // what the trackers give the detector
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
    cv::Mat grey = marker_grey(cv::imread(entry.path().string(), cv::IMREAD_COLOR));
    // Bring each photo to the probe camera's 640-pixel width.
    cv::resize(grey, grey, cv::Size(640, grey.rows * 640 / grey.cols), 0, 0, cv::INTER_AREA);
    ++images;
    if (detect_scale_marker(grey, ScaleMarkerOptions{})) ++detections;
  }
  EXPECT_GE(images, 10);
  EXPECT_EQ(detections, 0);
}

// Where the marker's main square is seen, and whether the whole marker (every corner
// of every square, with a margin) is in view; `on_skin` maps texture (u, v) to 3D.
struct MarkerInView {
  std::array<Eigen::Vector2d, 4> corners;
  bool whole = true, any = false;
};

MarkerInView project_marker(const sim::ScaleMarker& marker,
                            const std::function<Eigen::Vector3d(const Eigen::Vector2d&)>& on_skin,
                            const CameraModel& camera, const Rigid3& camera_from_world) {
  MarkerInView view;
  const auto squares = marker.squares_uv();
  for (std::size_t s = 0; s < squares.size(); ++s) {
    for (std::size_t c = 0; c < 4; ++c) {
      const auto px = camera.project(camera_from_world * on_skin(squares[s][c]));
      view.whole = view.whole && px && camera.in_image(*px, 3.0);
      if (s == 0 && px) {
        view.corners[c] = *px;
        view.any = view.any || camera.in_image(*px, 0.0);
      }
    }
  }
  return view;
}

TEST(ScaleMarkerDetector, FindsTheMarkerOnTheRealTattooSample) {
  // The sample session's skin is a "temporary tattoo" of black dots as dark as the ink,
  // touching the square and its satellites, on a cylinder of radius R whose texture
  // coordinates are (x, R atan2(y, R - z)).
  SKINMAP_REQUIRE_SHARED_DATA(dir, "sessions/cylinder-artificial-freehand");
  SessionBundle bundle = SessionBundle::open(dir, {}, Progress::none());
  const CameraModel camera = camera_model(bundle.session());
  const nlohmann::json& truth = bundle.ground_truth()->extra;
  const nlohmann::json& marker = truth["marker"];
  const double radius = truth["surface"]["radius_mm"].get<double>();
  sim::ScaleMarker m;
  m.center_uv = Eigen::Vector2d(marker["skin_uv_mm"][0].get<double>(), marker["skin_uv_mm"][1].get<double>());
  m.rotation_deg = marker["rotation_deg"].get<double>();
  m.size_mm = marker["size_mm"].get<double>();
  m.satellite_mm = marker["satellites"]["size_mm"].get<double>();
  m.satellite_offset_mm = marker["satellites"]["centres_uv_offset_mm"].get<double>();
  int whole = 0, hits = 0, false_detections = 0;
  double worst = 0.0;
  for (std::size_t i = 0; i < bundle.frame_count(); ++i) {
    const Rigid3 camera_from_world = bundle.ground_truth()->world_from_camera[i].inverse();
    const auto on_cylinder = [radius](const Eigen::Vector2d& uv) {
      const double a = uv.y() / radius;
      return Eigen::Vector3d(uv.x(), radius * std::sin(a), radius - radius * std::cos(a));
    };
    const MarkerInView view = project_marker(m, on_cylinder, camera, camera_from_world);
    const bool all_in = view.whole, any_in = view.any;
    const std::array<Eigen::Vector2d, 4>& corners = view.corners;
    const cv::Mat grey = marker_grey(bundle.camera_frame(i));  // what the trackers give the detector
    const auto found = detect_scale_marker(grey, ScaleMarkerOptions{});
    if (all_in) ++whole;
    if (!found) continue;
    const double error = any_in ? marker_corner_distance(corners, found->corners) : 1e9;
    if (error > 0.2 * (corners[0] - corners[1]).norm()) {
      ++false_detections;
    } else if (all_in) {
      ++hits;
      worst = std::max(worst, error);
    }
  }
  std::printf("[ measure ] whole marker in %d frames, found in %d, false %d, worst corner error %.2f px\n", whole, hits,
              false_detections, worst);
  ASSERT_GE(whole, 3);
  EXPECT_EQ(hits, whole);
  EXPECT_EQ(false_detections, 0);
  EXPECT_LT(worst, 3.0);  // measured 2.63 px: dots touching a side
}

// A marker drawn at 8x resolution and averaged down, so its corners are known to 1/8 px,
// with whatever else `extra` draws (in full-resolution pixel units) before the blur.
struct DrawnMarker {
  double side = 60.0, cx = 300.3, cy = 200.7, angle = 0.3;
  std::array<Eigen::Vector2d, 4> corners() const {
    std::array<Eigen::Vector2d, 4> c;
    const double h = side / 2;
    const std::array<std::pair<double, double>, 4> signs = {{{-h, -h}, {h, -h}, {h, h}, {-h, h}}};
    for (std::size_t i = 0; i < 4; ++i) c[i] = point(signs[i].first, signs[i].second);
    return c;
  }
  Eigen::Vector2d point(double u, double v) const {
    return {cx + std::cos(angle) * u - std::sin(angle) * v, cy + std::sin(angle) * u + std::cos(angle) * v};
  }
  cv::Mat render(const std::function<void(cv::Mat&, int)>& extra = {},
               const std::function<void(cv::Mat&, int)>& background = {}) const {
    const int scale = 8;
    cv::Mat big(480 * scale, 640 * scale, CV_8U, cv::Scalar(170));
    if (background) background(big, scale);
    auto at = [&](const Eigen::Vector2d& p) {
      return cv::Point(cvRound(p.x() * scale + (scale - 1) / 2.0), cvRound(p.y() * scale + (scale - 1) / 2.0));
    };
    auto square = [&](double u0, double v0, double half) {
      std::vector<cv::Point> p = {at(point(u0 - half, v0 - half)), at(point(u0 + half, v0 - half)),
                                  at(point(u0 + half, v0 + half)), at(point(u0 - half, v0 + half))};
      cv::fillConvexPoly(big, p, cv::Scalar(30));
    };
    square(0, 0, side / 2);
    for (const auto& [a, b] : {std::pair{-1, -1}, std::pair{1, -1}, std::pair{1, 1}, std::pair{-1, 1}}) {
      square(a * side, b * side, side / 6);
    }
    if (extra) extra(big, scale);
    cv::Mat grey;
    cv::resize(big, grey, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
    cv::GaussianBlur(grey, grey, cv::Size(0, 0), 1.2);
    return grey;
  }
};

TEST(ScaleMarkerDetector, DrawnMarkerIsFoundWithSubPixelCorners) {
  const DrawnMarker marker;
  const auto found = detect_scale_marker(marker.render(), ScaleMarkerOptions{});
  ASSERT_TRUE(found);
  EXPECT_EQ(found->satellites_found, 4);
  EXPECT_NEAR(found->side_px, marker.side, 0.3);
  EXPECT_NEAR(found->centre.x(), marker.cx, 0.15);
  EXPECT_NEAR(found->centre.y(), marker.cy, 0.15);
  EXPECT_LT(marker_corner_distance(marker.corners(), found->corners), 0.3);
  EXPECT_GT(found->edge_support, 0.9);
  EXPECT_GT(found->confidence, 0.8);
}

TEST(ScaleMarkerDetector, InkDotsTouchingTheSquareDoNotMoveItsCorners) {
  // A tattoo's dots overlapping every side and one satellite merge with them in any
  // ink mask; the sides between the dots still hold the square.
  const DrawnMarker marker;
  const cv::Mat grey = marker.render([&](cv::Mat& big, int scale) {
    const double h = marker.side / 2;
    for (const auto& [u, v] : {std::pair{-0.2 * h, -h - 3.0}, std::pair{h + 4.0, 0.4 * h}, std::pair{0.5 * h, h + 2.0},
                               std::pair{-h - 3.5, -0.5 * h}, std::pair{marker.side + 8.0, marker.side}}) {
      const Eigen::Vector2d p = marker.point(u, v);
      cv::circle(big, cv::Point(cvRound(p.x() * scale), cvRound(p.y() * scale)), 6 * scale, cv::Scalar(30), cv::FILLED);
    }
  });
  const auto found = detect_scale_marker(grey, ScaleMarkerOptions{});
  ASSERT_TRUE(found);
  const double error = marker_corner_distance(marker.corners(), found->corners);
  std::printf("[ measure ] worst corner error %.3f px, edge support %.2f, satellites %d\n", error, found->edge_support,
              found->satellites_found);
  EXPECT_LT(error, 0.35);
  EXPECT_GE(found->satellites_found, 3);
}

// A drawn marker with a tattoo blob as dark as the ink merged with one side: a wedge from
// near one end of the side out to `reach` px beyond the far corner, so that along most
// of the side the first step from ink to skin is the blob's outline.
cv::Mat marker_with_blob_on_one_side(const DrawnMarker& marker, double reach) {
  const double h = marker.side / 2;
  return marker.render([&](cv::Mat& big, int scale) {
    std::vector<cv::Point> blob;
    for (const auto& [u, v] : {std::pair{h - 2.0, -0.7 * h}, std::pair{h + 0.7 * reach, 0.45 * h},
                               std::pair{h + reach, h}, std::pair{h - 2.0, h}}) {
      const Eigen::Vector2d p = marker.point(u, v);
      blob.emplace_back(cvRound(p.x() * scale), cvRound(p.y() * scale));
    }
    cv::fillConvexPoly(big, blob, cv::Scalar(30));
  });
}

TEST(ScaleMarkerDetector, TattooBlobMergedWithOneSideIsNotTakenForThatSide) {
  // A line fitted to that side alone follows the blob's outline and puts a corner over
  // a fifth of the side off (measured 12.8 px of 60 before opposite sides were made
  // parallel); the straight opposite side gives the direction, and the bent side's
  // points on the true edge its place.
  const DrawnMarker marker;
  const auto found = detect_scale_marker(marker_with_blob_on_one_side(marker, 13.0), ScaleMarkerOptions{});
  ASSERT_TRUE(found);
  const double error = marker_corner_distance(marker.corners(), found->corners);
  std::printf("[ measure ] worst corner error %.3f px (side %.0f px), edge support %.2f\n", error, marker.side,
              found->edge_support);
  EXPECT_LT(error, 1.0);
}

TEST(ScaleMarkerDetector, SideHiddenByATattooBlobIsRefusedRatherThanMisplaced) {
  // A larger blob leaves the true edge only at the side's end (before: a corner 15.4 px
  // off, taken as the marker): no corner is better than a wrong one, whose side SLAM
  // would take as the metric scale.
  const DrawnMarker marker;
  const auto found = detect_scale_marker(marker_with_blob_on_one_side(marker, 15.0), ScaleMarkerOptions{});
  if (found) {
    const double error = marker_corner_distance(marker.corners(), found->corners);
    std::printf("[ measure ] worst corner error %.3f px (side %.0f px)\n", error, marker.side);
    EXPECT_LT(error, 1.0);
  } else {
    std::printf("[ measure ] refused\n");
  }
}

TEST(ScaleMarkerDetector, GlintsOnTheEdgesDoNotBendTheSides) {
  // Bright gel glints straddling two sides near their corners, and one inside.
  const DrawnMarker marker;
  const cv::Mat grey = marker.render([&](cv::Mat& big, int scale) {
    const double h = marker.side / 2;
    for (const auto& [u, v] : {std::pair{h - 4.0, -h}, std::pair{h, h - 5.0}, std::pair{-0.3 * h, 0.2 * h}}) {
      const Eigen::Vector2d p = marker.point(u, v);
      cv::circle(big, cv::Point(cvRound(p.x() * scale), cvRound(p.y() * scale)), 3 * scale, cv::Scalar(250), cv::FILLED);
    }
  });
  const auto found = detect_scale_marker(grey, ScaleMarkerOptions{});
  ASSERT_TRUE(found);
  const double error = marker_corner_distance(marker.corners(), found->corners);
  std::printf("[ measure ] worst corner error %.3f px, edge support %.2f\n", error, found->edge_support);
  EXPECT_LT(error, 0.35);
}

TEST(ScaleMarkerDetector, SkinLitUnevenlyAroundTheSquareStillLocatesEverySide) {
  // A gel reflection over one corner of the marker: the skin along two sides is far
  // brighter than along the other two (up to 240 against 100, ink 30), so one ink/skin
  // midpoint for the whole square lies above the skin on the dark sides.
  const DrawnMarker marker;
  const cv::Mat grey = marker.render({}, [&](cv::Mat& big, int scale) {
    const Eigen::Vector2d glow = marker.point(0.5 * marker.side + 10.0, 0.5 * marker.side + 10.0);
    for (int r = 0; r < big.rows; r += scale) {
      for (int c = 0; c < big.cols; c += scale) {
        const double d2 = (Eigen::Vector2d(c, r) / scale - glow).squaredNorm();
        big(cv::Rect(c, r, scale, scale)).setTo(cv::Scalar(100.0 + 140.0 * std::exp(-d2 / (2.0 * 35.0 * 35.0))));
      }
    }
  });
  const auto found = detect_scale_marker(grey, ScaleMarkerOptions{});
  ASSERT_TRUE(found);
  const double error = marker_corner_distance(marker.corners(), found->corners);
  std::printf("[ measure ] worst corner error %.3f px, edge support %.2f\n", error, found->edge_support);
  EXPECT_LT(error, 0.5);
  EXPECT_EQ(found->satellites_found, 4);
}

// Simulated frames against the marker's true corners projected through the true pose.
struct SimulatedTally {
  int whole = 0, hits = 0, false_detections = 0;
  std::vector<double> errors;
  double median() const {
    std::vector<double> e = errors;
    std::sort(e.begin(), e.end());
    return e.empty() ? 0.0 : e[e.size() / 2];
  }
  double worst() const { return errors.empty() ? 0.0 : *std::max_element(errors.begin(), errors.end()); }
};

SimulatedTally detect_in_simulation(const sim::SimulationOptions& options, std::size_t frames) {
  const sim::SimulatedScene scene(options);
  const CameraModel& camera = scene.camera();
  SimulatedTally tally;
  const std::size_t stride = scene.marker() != nullptr ? 1 : scene.frame_count() / frames;
  for (std::size_t k = 0; k < frames; ++k) {
    const std::size_t i = k * stride;
    const Rigid3 camera_from_world = scene.world_from_camera(i).inverse();
    // The main square's corners; the whole marker is in view when every corner of
    // every square is, with a margin.
    MarkerInView view;
    view.whole = false;
    if (scene.marker() != nullptr) {
      const auto on_surface = [&](const Eigen::Vector2d& uv) { return scene.surface().point(uv.x(), uv.y()); };
      view = project_marker(*scene.marker(), on_surface, camera, camera_from_world);
    }
    const bool whole = view.whole, any = view.any;
    const std::array<Eigen::Vector2d, 4>& corners = view.corners;
    const cv::Mat grey = marker_grey(scene.render_camera(i));  // what the trackers give the detector
    const auto found = detect_scale_marker(grey, ScaleMarkerOptions{});
    if (whole) ++tally.whole;
    if (!found) continue;
    const double error = any ? marker_corner_distance(corners, found->corners) : 1e9;
    // A fifth of the side off is another square, not an inaccurate corner.
    if (error > 0.2 * (corners[0] - corners[1]).norm()) {
      ++tally.false_detections;
    } else if (whole) {
      ++tally.hits;
      tally.errors.push_back(error);
    }
  }
  return tally;
}

TEST(ScaleMarkerDetector, FindsTheMarkerInRealisticSimulatedFramesWithoutFalseDetections) {
  // Realistic defaults: gel lumps refract the edges, glints cover parts of the ink, and
  // focus breathing changes the image scale against the fixed K, so the ink lies a few
  // pixels from the projected truth.
  sim::SimulationOptions options;
  options.seed = 12;
  options.path.length_mm = 30.0;  // the marker is out of view after ~20 mm
  const SimulatedTally tally = detect_in_simulation(options, 20);
  std::printf("[ measure ] whole marker in %d frames, found in %d, false %d, worst corner error median %.2f max %.2f px\n",
              tally.whole, tally.hits, tally.false_detections, tally.median(), tally.worst());
  ASSERT_GE(tally.whole, 10);
  EXPECT_GE(tally.hits, 0.8 * tally.whole);
  EXPECT_EQ(tally.false_detections, 0);
  EXPECT_LT(tally.worst(), 8.0);
}

TEST(ScaleMarkerDetector, CornersAreSubPixelWhereTheOpticsDoNotMoveTheInk) {
  // The same session without gel refraction, focus breathing or tissue motion: what is
  // left of the corner error is the detector's (and the lens blur's and noise's).
  sim::SimulationOptions options;
  options.seed = 12;
  options.path.length_mm = 30.0;  // the marker is out of view after ~20 mm
  options.camera.gel_thickness_mm = 0.0;
  options.camera.focus_breathing_mm = 0.0;
  options.camera.skin_motion_mm = 0.0;
  const SimulatedTally tally = detect_in_simulation(options, 20);
  std::printf("[ measure ] whole marker in %d frames, found in %d, false %d, worst corner error median %.2f max %.2f px\n",
              tally.whole, tally.hits, tally.false_detections, tally.median(), tally.worst());
  ASSERT_GE(tally.whole, 10);
  EXPECT_GE(tally.hits, 0.85 * tally.whole);
  EXPECT_EQ(tally.false_detections, 0);
  EXPECT_LT(tally.median(), 1.0);
  EXPECT_LT(tally.worst(), 1.5);
}

TEST(ScaleMarkerDetector, FindsTheMarkerPrintedOverASimulatedTattoo) {
  // The simulator's "temporary tattoo": a binary random pattern whose dark blobs touch
  // and merge with the square and the satellites in any ink mask.
  sim::SimulationOptions options;
  options.seed = 31;
  options.texture.kind = sim::TextureKind::kArtificial;
  options.path.length_mm = 30.0;
  const SimulatedTally tally = detect_in_simulation(options, 20);
  std::printf("[ measure ] whole marker in %d frames, found in %d, false %d, worst corner error median %.2f max %.2f px\n",
              tally.whole, tally.hits, tally.false_detections, tally.median(), tally.worst());
  ASSERT_GE(tally.whole, 10);
  EXPECT_GE(tally.hits, 0.75 * tally.whole);
  EXPECT_EQ(tally.false_detections, 0);
}

TEST(ScaleMarkerDetector, FindsTheMarkerOnDarkSkinUnderGelReflections) {
  // Tone 3 at realistic defaults: gel reflections light one side of the marker far more
  // than the others, and glints lie over the ink.
  sim::SimulationOptions options;
  options.seed = 33;
  options.texture.tone = 3;
  options.path.length_mm = 30.0;
  const SimulatedTally tally = detect_in_simulation(options, 20);
  std::printf("[ measure ] whole marker in %d frames, found in %d, false %d, worst corner error median %.2f max %.2f px\n",
              tally.whole, tally.hits, tally.false_detections, tally.median(), tally.worst());
  ASSERT_GE(tally.whole, 10);
  // Half the frames (measured 8 of 16): where a reflection covers a whole side, that
  // side's edge is gone.
  EXPECT_GE(tally.hits, 0.4 * tally.whole);
  EXPECT_EQ(tally.false_detections, 0);
}

// Simulated dark skin where the marker, fully in view in the first frame, has little
// contrast in grey (tone 4, patient 4).
sim::SimulationOptions low_contrast_dark_skin() {
  sim::SimulationOptions options;
  options.seed = 4;
  options.texture.tone = 4;
  options.path.length_mm = 30.0;
  return options;
}

// The marker's first frame in a simulated session: the worst corner distance of the
// detection from the projected truth, or nothing when it is not found.
std::optional<double> corner_error_in_first_frame(const sim::SimulationOptions& options) {
  const sim::SimulatedScene scene(options);
  if (scene.marker() == nullptr) return std::nullopt;
  const auto on_surface = [&](const Eigen::Vector2d& uv) { return scene.surface().point(uv.x(), uv.y()); };
  const MarkerInView view = project_marker(*scene.marker(), on_surface, scene.camera(), scene.world_from_camera(0).inverse());
  if (!view.whole) return std::nullopt;
  cv::Mat grey;
  cv::cvtColor(scene.render_camera(0), grey, cv::COLOR_BGR2GRAY);
  const auto found = detect_scale_marker(grey, ScaleMarkerOptions{});
  if (!found) return std::nullopt;
  std::printf("[ measure ] worst corner error %.2f px (side %.1f px), satellites %d, confidence %.2f\n",
              marker_corner_distance(view.corners, found->corners), found->side_px, found->satellites_found,
              found->confidence);
  return marker_corner_distance(view.corners, found->corners);
}

TEST(ScaleMarkerDetector, ALowContrastMarkerOnDarkSkinIsFound) {
  // Tone 4, the marker fully in view: grey ink ~56 against skin ~64 along the two
  // vignetted sides and ~85 along the others. Each side is located against its own ink
  // and skin levels; the square's (skin ~80) put the dim sides' ink/skin midpoint above
  // their skin, so no edge point was found there (before: missed in every frame).
  sim::SimulationOptions options = low_contrast_dark_skin();
  const auto error = corner_error_in_first_frame(options);
  ASSERT_TRUE(error);
  // At realistic defaults gel refraction and focus breathing move the ink a few px from
  // the projected truth (the bench's hits within 6 px are what SLAM's marker fit keeps).
  EXPECT_LT(*error, 6.0);
  // Without them, the detector's own error.
  options.camera.gel_thickness_mm = 0.0;
  options.camera.focus_breathing_mm = 0.0;
  options.camera.skin_motion_mm = 0.0;
  const auto clean = corner_error_in_first_frame(options);
  ASSERT_TRUE(clean);
  EXPECT_LT(*clean, 1.5);
}

// The ink's contrast against the skin just around it, in the detector's input and in
// the plain grey conversion, on the low-contrast dark-skin frame above.
TEST(ScaleMarkerDetector, TheRedChannelGivesTheInkMoreContrastThanGreyOnDarkSkin) {
  const sim::SimulatedScene scene(low_contrast_dark_skin());
  ASSERT_NE(scene.marker(), nullptr);
  const auto on_surface = [&](const Eigen::Vector2d& uv) { return scene.surface().point(uv.x(), uv.y()); };
  const MarkerInView view = project_marker(*scene.marker(), on_surface, scene.camera(), scene.world_from_camera(0).inverse());
  ASSERT_TRUE(view.whole);
  const cv::Mat frame = scene.render_camera(0);
  std::vector<cv::Point> square;
  for (const Eigen::Vector2d& c : view.corners) square.emplace_back(cvRound(c.x()), cvRound(c.y()));
  cv::Mat inside(frame.size(), CV_8U, cv::Scalar(0)), near(frame.size(), CV_8U, cv::Scalar(0));
  cv::fillConvexPoly(inside, square, cv::Scalar(255));
  cv::dilate(inside, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(25, 25)));
  cv::Mat ring = near.clone(), core;
  cv::dilate(inside, core, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(9, 9)));
  ring.setTo(0, core);
  cv::erode(inside, inside, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(9, 9)));
  const auto contrast = [&](const cv::Mat& grey) { return cv::mean(grey, ring)[0] - cv::mean(grey, inside)[0]; };
  cv::Mat grey;
  cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
  const double red_contrast = contrast(marker_grey(frame)), grey_contrast = contrast(grey);
  std::printf("[ measure ] ink against the skin around it: red %.1f, grey %.1f levels\n", red_contrast, grey_contrast);
  EXPECT_GT(red_contrast, 1.3 * grey_contrast);  // measured 25.1 against 16.1
  EXPECT_TRUE(detect_scale_marker(marker_grey(frame), ScaleMarkerOptions{}).has_value());
  // A grey frame is taken as it is.
  EXPECT_EQ(cv::norm(marker_grey(grey), grey, cv::NORM_INF), 0.0);
}

TEST(ScaleMarkerDetector, NoFalseDetectionsOnSimulatedPlainSkin) {
  // Fair natural skin (hairs, furrows, glints) and a tattoo's dense dots, no marker (the
  // bench covers every tone).
  int detections = 0;
  for (const auto& [kind, tone] : {std::pair{sim::TextureKind::kNatural, 1}, std::pair{sim::TextureKind::kArtificial, 2}}) {
    sim::SimulationOptions options;
    options.seed = 21;
    options.marker = false;
    options.texture.kind = kind;
    options.texture.tone = tone;
    options.path.type = sim::PathType::kFreehand;
    options.texture.hairs_per_cm2 = 1.0;
    options.path.length_mm = 30.0;
    detections += detect_in_simulation(options, 6).false_detections;
  }
  EXPECT_EQ(detections, 0);
}

}  // namespace
}  // namespace skinmap
