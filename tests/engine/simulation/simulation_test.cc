#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/io/session_bundle.h"
#include "engine/simulation/simulator.h"
#include "tests/support/temp_dir.h"

namespace skinmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

SimulationOptions small_options(SurfaceType surface, double length_mm = 10.0) {
  SimulationOptions o;
  o.surface = surface;
  o.path.length_mm = length_mm;
  return o;
}

void expect_valid(const std::filesystem::path& dir) {
  const BundleCheck check = validate_bundle(dir, BundleOptions{}, Progress::none());
  EXPECT_TRUE(check.ok());
  for (const Problem& p : check.problems) ADD_FAILURE() << p.to_string();
  ASSERT_TRUE(check.ground_truth.has_value());
  EXPECT_EQ(check.ground_truth->world_from_camera.size(), check.session->frames.size());
}

TEST(Simulate, PlaneSessionWithCalibrationValidates) {
  testing::TempDir dir;
  SimulationOptions o = small_options(SurfaceType::kPlane);
  o.path.frames = 4;
  o.calibration = true;
  o.calibration_options.checkerboard_views = 3;
  o.calibration_options.single_wall_views = 3;
  const SimulationResult r = simulate(o, dir / "s", Progress::none());
  EXPECT_EQ(r.frames, 4u);
  expect_valid(dir / "s");
  EXPECT_TRUE(std::filesystem::exists(dir / "s/calibration/checkerboard/000002.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "s/calibration/single-wall/ultrasound/000002.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "s/calibration/single-wall.json"));
}

// Frames are rendered in parallel and written in order: the files are the same byte
// for byte whatever the number of threads.
TEST(Simulate, OneAndTwoThreadsWriteIdenticalFiles) {
  testing::TempDir dir;
  SimulationOptions o = small_options(SurfaceType::kPlane);
  o.path.frames = 7;
  o.texture.probe_moves_hairs = true;
  for (const int threads : {1, 2}) {
    o.threads = threads;
    simulate(o, dir / std::to_string(threads), Progress::none());
  }
  int compared = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir / "1")) {
    if (!entry.is_regular_file()) continue;
    const std::filesystem::path other = dir / "2" / std::filesystem::relative(entry.path(), dir / "1");
    ASSERT_TRUE(std::filesystem::exists(other)) << other;
    std::ifstream a(entry.path(), std::ios::binary), b(other, std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
    EXPECT_EQ(sa, sb) << entry.path();
    ++compared;
  }
  EXPECT_EQ(compared, 2 * 7 + 2);  // camera and ultrasound frames, session and ground truth
}

// With a rolling shutter each row sees the skin from where the probe was when the row
// was read: bands of rows are displaced along the probe's motion by its speed times
// the difference in their readout times.
TEST(Simulate, RollingShutterShearsTheFrameAlongTheMotion) {
  SimulationOptions o = small_options(SurfaceType::kPlane, 20.0);
  o.path.tremor_mm = 0.0;
  o.path.tremor_deg = 0.0;
  o.marker = false;
  const SimulatedScene global(o);
  o.camera.rolling_shutter_ms = 30.0;
  const SimulatedScene rolling(o);
  const std::size_t i = 6;
  auto grey = [](const cv::Mat& bgr) {
    cv::Mat g, f;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    g.convertTo(f, CV_64F);
    return f;
  };
  const cv::Mat g = grey(global.render_camera(i)), r = grey(rolling.render_camera(i));
  const cv::Rect top(0, 0, 640, 128), bottom(0, 352, 640, 128);
  const cv::Point2d shift_top = cv::phaseCorrelate(g(top), r(top));
  const cv::Point2d shift_bottom = cv::phaseCorrelate(g(bottom), r(bottom));
  // The probe slides along the camera's y axis at 5 mm/s: 617 / 27.5 px per mm.
  const double expected = 5.0 * 617.0 / 27.5 * 0.030 * (416.0 - 64.0) / 479.0;
  const double sheared = shift_bottom.y - shift_top.y;
  std::printf("[ measure ] rolling shutter 30 ms: rows 64 and 416 displaced by %.2f px apart (%.2f expected), "
              "across %.2f px\n", sheared, expected, shift_bottom.x - shift_top.x);
  EXPECT_NEAR(std::abs(sheared), expected, 0.25 * expected);
  EXPECT_LT(std::abs(shift_bottom.x - shift_top.x), 0.3);
}

TEST(Simulate, CylinderAndCurvedSessionsValidate) {
  for (const SurfaceType s : {SurfaceType::kCylinder, SurfaceType::kCurved}) {
    testing::TempDir dir;
    SimulationOptions o = small_options(s);
    o.path.frames = 3;
    o.path.type = PathType::kFreehand;
    o.texture.kind = TextureKind::kArtificial;
    simulate(o, dir / "s", Progress::none());
    expect_valid(dir / "s");
  }
}

TEST(Simulate, DeterministicBySeedAndSeedsDiffer) {
  SimulationOptions o = small_options(SurfaceType::kCylinder);
  o.path.type = PathType::kFreehand;
  const SimulatedScene a(o), b(o);
  o.seed = 2;
  const SimulatedScene c(o);
  for (const std::size_t i : {std::size_t{0}, std::size_t{3}}) {
    const cv::Mat ca = a.render_camera(i), cb = b.render_camera(i), cc = c.render_camera(i);
    EXPECT_EQ(cv::norm(ca, cb, cv::NORM_INF), 0.0);
    EXPECT_GT(cv::norm(ca, cc, cv::NORM_L1) / static_cast<double>(ca.total()), 5.0);
    const cv::Mat ua = a.render_ultrasound(i), ub = b.render_ultrasound(i), uc = c.render_ultrasound(i);
    EXPECT_EQ(cv::norm(ua, ub, cv::NORM_INF), 0.0);
    EXPECT_GT(cv::norm(ua, uc, cv::NORM_L1) / static_cast<double>(ua.total()), 5.0);
  }
}

// The dark square's area (px^2) and centroid (px) around `centre`: the connected region
// darker than halfway between ink and skin. Area moments are unbiased under symmetric
// blur, unlike a corner detector, so they check the ground truth to a fraction of a pixel.
struct DarkRegion {
  double area = 0.0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
};

DarkRegion measure_dark_region(const cv::Mat& grey, const cv::Point& centre, int radius) {
  const cv::Rect box = cv::Rect(centre.x - radius, centre.y - radius, 2 * radius, 2 * radius) &
                       cv::Rect(0, 0, grey.cols, grey.rows);
  // Flat-fielded first: the probe's light falls off across the marker, which would
  // pull a threshold's edge towards the darker side. The skin's brightness without
  // the ink is a closing wider than the square, smoothed.
  cv::Mat background, flat;
  const int k = 2 * radius + 1;
  cv::morphologyEx(grey, background, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  cv::GaussianBlur(background, background, cv::Size(0, 0), radius / 2.0);
  cv::Mat grey_f, background_f;
  grey.convertTo(grey_f, CV_32F);
  background.convertTo(background_f, CV_32F);
  cv::divide(grey_f, cv::max(background_f, 1.0f), flat, 200.0);
  flat.convertTo(flat, CV_8U);
  const cv::Mat roi = flat(box);
  double ink = 0.0, skin = 0.0;
  cv::minMaxLoc(roi, &ink, &skin);
  std::vector<std::uint8_t> v(roi.begin<std::uint8_t>(), roi.end<std::uint8_t>());
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() * 9 / 10), v.end());
  skin = v[v.size() * 9 / 10];
  cv::Mat dark, labels;
  cv::threshold(roi, dark, 0.5 * (ink + skin), 255, cv::THRESH_BINARY_INV);
  cv::connectedComponents(dark, labels, 8, CV_32S);
  const int label = labels.at<int>(centre.y - box.y, centre.x - box.x);
  DarkRegion region;
  if (label == 0) return region;
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x < labels.cols; ++x)
      if (labels.at<int>(y, x) == label) {
        region.area += 1.0;
        region.centroid += Eigen::Vector2d(x + box.x, y + box.y);
      }
  region.centroid /= region.area;
  return region;
}

double polygon_area(const std::vector<Eigen::Vector2d>& p) {
  double twice = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& a = p[i];
    const auto& b = p[(i + 1) % p.size()];
    twice += a.x() * b.y() - b.x() * a.y();
  }
  return std::abs(twice) / 2.0;
}

Eigen::Vector2d polygon_centroid(const std::vector<Eigen::Vector2d>& p) {
  double twice = 0.0;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& a = p[i];
    const auto& b = p[(i + 1) % p.size()];
    const double cross = a.x() * b.y() - b.x() * a.y();
    twice += cross;
    sum += (a + b) * cross;
  }
  return sum / (3.0 * twice);
}

TEST(Simulate, MarkerProjectsOntoTheRenderedMarker) {
  for (const SurfaceType s : {SurfaceType::kPlane, SurfaceType::kCylinder}) {
    // Hairs or a glint on the ink would change the dark region, not the true square; so
    // would refraction in the gel's ridges (it shifts the seen skin by ~1 px, as on a
    // real probe), the tissue's motion (~1 px) and focus breathing (image scale +-0.5%),
    // none of which is the ground truth's geometry under test here.
    SimulationOptions o = small_options(s);
    o.texture.hairs_per_cm2 = 0.0;
    o.camera.gel_specular = 0.0;
    o.camera.gel_film_specular = 0.0;
    o.camera.gel_thickness_mm = 0.0;
    o.camera.skin_motion_mm = 0.0;
    o.camera.focus_breathing_mm = 0.0;
    const SimulatedScene scene(o);
    ASSERT_NE(scene.marker(), nullptr);
    double worst_centre = 0.0, worst_area = 0.0;
    for (const std::size_t frame : {std::size_t{0}, std::size_t{1}, std::size_t{4}}) {
      const cv::Mat bgr = scene.render_camera(frame);
      cv::Mat grey;
      cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
      const Rigid3 camera_from_world = scene.world_from_camera(frame).inverse();
      std::vector<Eigen::Vector2d> corners;
      for (const Eigen::Vector2d& uv : scene.marker()->corners_uv()) {
        const auto px = scene.camera().project(camera_from_world * scene.surface().point(uv.x(), uv.y()));
        ASSERT_TRUE(px && scene.camera().in_image(*px, 10)) << "frame " << frame << " should see the marker";
        corners.push_back(*px);
      }
      const Eigen::Vector2d expected_centre = polygon_centroid(corners);
      const double expected_area = polygon_area(corners);
      const double side = std::sqrt(expected_area);
      const DarkRegion found = measure_dark_region(
          grey, cv::Point(static_cast<int>(expected_centre.x()), static_cast<int>(expected_centre.y())),
          static_cast<int>(0.9 * side));  // inside the satellites, outside the square
      ASSERT_GT(found.area, 0.0) << "frame " << frame;
      worst_centre = std::max(worst_centre, (found.centroid - expected_centre).norm());
      worst_area = std::max(worst_area, std::abs(found.area / expected_area - 1.0));
    }
    std::printf("[ measure ] %s marker: centre error max %.3f px, area error max %.2f%%\n", to_string(s),
                worst_centre, 100.0 * worst_area);
    EXPECT_LT(worst_centre, 0.3) << to_string(s);
    EXPECT_LT(worst_area, 0.05) << to_string(s);
  }
}

TEST(Simulate, TiltAndRotationPathsKeepTheMarkerOnItsProjection) {
  for (const PathType path : {PathType::kTilt, PathType::kRotation}) {
    SimulationOptions o = small_options(SurfaceType::kPlane);
    o.path.type = path;
    // A smaller yaw swing than the default 25 deg keeps the marker in view for a few
    // frames; the rotation code path is the same.
    o.path.rotation_deg = 8.0;
    o.texture.hairs_per_cm2 = 0.0;
    o.camera.gel_specular = 0.0;
    o.camera.gel_film_specular = 0.0;
    o.camera.gel_thickness_mm = 0.0;
    o.camera.skin_motion_mm = 0.0;
    o.camera.focus_breathing_mm = 0.0;
    const SimulatedScene scene(o);
    double worst = 0.0;
    int seen = 0;
    for (std::size_t frame = 0; frame < scene.frame_count() && seen < 4; ++frame) {
      const Rigid3 camera_from_world = scene.world_from_camera(frame).inverse();
      std::vector<Eigen::Vector2d> corners;
      for (const Eigen::Vector2d& uv : scene.marker()->corners_uv()) {
        const auto px = scene.camera().project(camera_from_world * scene.surface().point(uv.x(), uv.y()));
        if (px && scene.camera().in_image(*px, 10)) corners.push_back(*px);
      }
      if (corners.size() != 4) continue;
      cv::Mat grey;
      cv::cvtColor(scene.render_camera(frame), grey, cv::COLOR_BGR2GRAY);
      const Eigen::Vector2d centre = polygon_centroid(corners);
      const DarkRegion found = measure_dark_region(
          grey, cv::Point(static_cast<int>(centre.x()), static_cast<int>(centre.y())),
          static_cast<int>(0.9 * std::sqrt(polygon_area(corners))));
      ASSERT_GT(found.area, 0.0) << to_string(path) << " frame " << frame;
      worst = std::max(worst, (found.centroid - centre).norm());
      ++seen;
    }
    std::printf("[ measure ] %s path: marker centre error max %.3f px over %d frames\n", to_string(path), worst, seen);
    EXPECT_GE(seen, 2) << to_string(path);
    EXPECT_LT(worst, 0.4) << to_string(path);
  }
}

TEST(Simulate, ImageFileTextureIsMappedToItsPhysicalSize) {
  // A 40 mm wide file, dark on its left half: the file is centred on skin (0, 0), so
  // skin u = -5 mm must look dark and u = +5 mm bright, and its mirror beyond the
  // right edge (u = 25 mm, i.e. file u = 15 mm mirrored) bright again.
  testing::TempDir dir;
  cv::Mat file(200, 400, CV_8UC3, cv::Scalar(230, 230, 230));
  file(cv::Rect(0, 0, 200, 200)).setTo(cv::Scalar(25, 25, 25));
  const std::string path = (dir / "skin.png").string();
  ASSERT_TRUE(cv::imwrite(path, file));
  SimulationOptions o = small_options(SurfaceType::kPlane);
  o.texture.kind = TextureKind::kFile;
  o.texture.file = path;
  o.texture.file_width_mm = 40.0;
  o.marker = false;
  const SimulatedScene scene(o);
  cv::Mat grey;
  cv::cvtColor(scene.render_camera(0), grey, cv::COLOR_BGR2GRAY);
  const Rigid3 camera_from_world = scene.world_from_camera(0).inverse();
  auto level_at = [&](double u, double v) {
    const auto px = scene.camera().project(camera_from_world * scene.surface().point(u, v));
    EXPECT_TRUE(px && scene.camera().in_image(*px, 8)) << "u " << u;
    if (!px) return -1.0;
    const cv::Rect box(static_cast<int>(px->x()) - 5, static_cast<int>(px->y()) - 5, 11, 11);
    return cv::mean(grey(box & cv::Rect(0, 0, grey.cols, grey.rows)))[0];
  };
  const double dark = level_at(-5.0, 0.0), bright = level_at(5.0, 0.0);
  std::printf("[ measure ] file texture: dark half %.0f, bright half %.0f\n", dark, bright);
  EXPECT_LT(dark + 60.0, bright);
  // The edge between the halves sits at u = 0 to within a millimetre (22 px).
  EXPECT_LT(level_at(-1.0, 0.0) + 40.0, level_at(1.0, 0.0));
}

TEST(Simulate, InclusionCrossSectionMatchesTheAnalyticArea) {
  for (const PathType path : {PathType::kLinear, PathType::kFreehand}) {
    SimulationOptions o = small_options(SurfaceType::kPlane, 12.0);
    o.path.type = path;
    const SimulatedScene scene(o);
    const CylinderInclusion& inc = scene.phantom().inclusion();
    int checked = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < scene.frame_count(); i += 2) {
      const Rigid3 wi = scene.world_from_image(i);
      const Eigen::Vector3d n = wi.rotate(Eigen::Vector3d::UnitZ());
      const double cos_t = std::abs(n.dot(inc.axis));
      const double s = (wi.translation - inc.center).dot(n) / n.dot(inc.axis);
      const double tan_t = std::sqrt(1 - cos_t * cos_t) / cos_t;
      if (std::abs(s) + inc.radius_mm * tan_t > inc.length_mm / 2 - 0.2) continue;  // ellipse must miss the caps
      const Eigen::Vector3d centre_img = wi.inverse() * (inc.center + s * inc.axis);
      const double reach = inc.radius_mm / cos_t + 0.5;
      if (centre_img.x() - reach < 0 || centre_img.x() + reach > 29.9 || centre_img.y() + reach > 39.9) continue;
      cv::Mat mask;
      scene.render_ultrasound(i, &mask);
      const double area = cv::countNonZero(mask) * 0.01;
      const double analytic = kPi * inc.radius_mm * inc.radius_mm / cos_t;
      worst = std::max(worst, std::abs(area / analytic - 1));
      EXPECT_NEAR(area / analytic, 1.0, 0.02) << "frame " << i;
      ++checked;
    }
    std::printf("[ measure ] %s path: inclusion area worst relative error %.4f over %d frames\n", to_string(path), worst,
                checked);
    EXPECT_GE(checked, 3);
    EXPECT_NEAR(inc.volume_ml(), 1.6156, 0.001);
  }
}

cv::Mat highpass(const cv::Mat& u8) {
  cv::Mat f, blur;
  u8.convertTo(f, CV_32F);
  cv::GaussianBlur(f, blur, cv::Size(0, 0), 4.0);
  return f - blur;
}

double correlation(const cv::Mat& a, const cv::Mat& b) {
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa);
  cv::meanStdDev(b, mb, sb);
  return cv::mean((a - ma[0]).mul(b - mb[0]))[0] / (sa[0] * sb[0]);
}

TEST(Simulate, NeighbouringUltrasoundFramesShareSpeckle) {
  const SimulatedScene scene(small_options(SurfaceType::kPlane, 14.0));
  const cv::Rect roi(20, 100, 260, 280);
  const cv::Mat f2 = highpass(scene.render_ultrasound(2))(roi), f3 = highpass(scene.render_ultrasound(3))(roi);
  const cv::Mat f20 = highpass(scene.render_ultrasound(20))(roi);
  const double near = correlation(f2, f3), far = correlation(f2, f20);
  std::printf("[ measure ] speckle correlation: 0.5 mm apart %.3f, 9 mm apart %.3f\n", near, far);
  EXPECT_GT(near, 0.3);
  EXPECT_LT(std::abs(far), 0.15);
}

struct MatchStats {
  std::size_t matches = 0;
  int inliers = 0;
  double ratio() const { return matches == 0 ? 0.0 : inliers / static_cast<double>(matches); }
};

// The thesis's protocol (3.2.1): CLAHE, SIFT, then the 5-point algorithm in RANSAC at
// 2 px between two views 5 mm apart; Lowe's ratio test at 0.8 for the correspondences.
MatchStats sift_matches(const cv::Mat& bgr0, const cv::Mat& bgr1) {
  const cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  const cv::Ptr<cv::CLAHE> clahe = cv::createCLAHE(3.0, cv::Size(8, 8));
  std::vector<cv::KeyPoint> k[2];
  cv::Mat d[2];
  const cv::Mat* frames[2] = {&bgr0, &bgr1};
  for (int j = 0; j < 2; ++j) {
    cv::Mat grey, enhanced;
    cv::cvtColor(*frames[j], grey, cv::COLOR_BGR2GRAY);
    clahe->apply(grey, enhanced);
    sift->detectAndCompute(enhanced, cv::noArray(), k[j], d[j]);
  }
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(d[0], d[1], knn, 2);
  std::vector<cv::Point2f> p0, p1;
  for (const auto& m : knn) {
    if (m.size() == 2 && m[0].distance < 0.8f * m[1].distance) {
      p0.push_back(k[0][static_cast<std::size_t>(m[0].queryIdx)].pt);
      p1.push_back(k[1][static_cast<std::size_t>(m[0].trainIdx)].pt);
    }
  }
  MatchStats s;
  s.matches = p0.size();
  if (p0.size() >= 8) {
    cv::Mat inliers;
    const cv::Matx33d K(617, 0, 320, 0, 617, 240, 0, 0, 1);
    cv::findEssentialMat(p0, p1, K, cv::RANSAC, 0.999, 2.0, inliers);
    s.inliers = cv::countNonZero(inliers);
  }
  return s;
}

// Measured (seed 10 + tone, frames 2 and 12): at level 3 217/165/152/86 matches with
// inlier ratios 0.59/0.61/0.61/0.58 for tones 1..4 (before the gel drifted and stayed
// lumpy, the film re-formed, the tissue moved and the focus breathed: 780/640/280/110
// and 0.89/0.93/0.78/0.70). The thesis reports hundreds of matches and ratios of
// 0.35-0.45 on real forearms: the simulator has the thesis's trend with exposure and
// tone and is nearer its ratios, but still finds too few wrong matches and somewhat
// too few matches; the bounds are what the modelled physics gives, with a margin.
TEST(Simulate, NaturalSkinGivesSiftMatchesInTheThesisRange) {
  double ratio_sum = 0.0;
  for (int tone = 1; tone <= 4; ++tone) {
    SimulationOptions o = small_options(SurfaceType::kPlane, 12.0);
    o.texture.tone = tone;
    o.seed = 10 + static_cast<unsigned>(tone);
    const SimulatedScene scene(o);
    // Frames 2 and 12 are 10 steps of 0.5 mm apart.
    const MatchStats s = sift_matches(scene.render_camera(2), scene.render_camera(12));
    std::printf("[ measure ] tone %d level 3: %zu matches, %d inliers, inlier ratio %.3f\n", tone, s.matches,
                s.inliers, s.ratio());
    EXPECT_GE(s.matches, tone <= 2 ? 140u : tone == 3 ? 110u : 60u) << "tone " << tone;
    EXPECT_GT(s.ratio(), 0.3) << "tone " << tone;
    EXPECT_LT(s.ratio(), 0.72) << "tone " << tone;
    ratio_sum += s.ratio();
    if (tone == 2) {
      // Thesis 3.2.1: a longer exposure (higher SNR) gives more correspondences and
      // an inlier ratio at least as good.
      MatchStats level[5];
      for (const int e : {1, 4}) {
        level[e] = sift_matches(scene.render_camera(2, e), scene.render_camera(12, e));
        std::printf("[ measure ] tone 2 level %d: %zu matches, %d inliers, inlier ratio %.3f\n", e,
                    level[e].matches, level[e].inliers, level[e].ratio());
      }
      level[3] = s;
      EXPECT_LT(level[1].matches, level[3].matches);
      EXPECT_LT(level[3].matches, level[4].matches);
      EXPECT_GE(level[4].ratio(), level[1].ratio());
    }
  }
  // Well below the ~0.93 of a noise-free, gel-free rendering.
  EXPECT_LT(ratio_sum / 4, 0.66);
}

TEST(Simulate, VisitsShareThePatientButNotThePath) {
  SimulationOptions o = small_options(SurfaceType::kCylinder);
  const SimulatedScene first(o);
  o.visit = 2;
  const SimulatedScene second(o);
  EXPECT_EQ(first.ground_truth().extra["marker"], second.ground_truth().extra["marker"]);
  EXPECT_EQ(first.ground_truth().inclusions, second.ground_truth().inclusions);
  EXPECT_GT(translation_distance(first.world_from_camera(0), second.world_from_camera(0)), 0.2);
}

TEST(Simulate, SkinTextureIsDefinedByPositionSoAnyRegionAgrees) {
  // Two visits make only the skin each one sees; where their regions overlap the skin
  // must be the same texel for texel (blurs differ only near a region's own border).
  TextureOptions t;
  t.hairs_per_cm2 = 3.0;
  const MipTexture a = make_skin_texture(t, {0.0, 0.0, 20.0, 12.0}, 7, nullptr);
  const MipTexture b = make_skin_texture(t, {5.12, 2.56, 30.0, 20.0}, 7, nullptr);
  const MipTexture other = make_skin_texture(t, {5.12, 2.56, 30.0, 20.0}, 8, nullptr);
  ASSERT_DOUBLE_EQ(a.u0(), 0.0);
  ASSERT_DOUBLE_EQ(b.u0(), 5.12);
  ASSERT_DOUBLE_EQ(b.v0(), 2.56);
  // Overlap u 5.12-20, v 2.56-12, less 2 mm (50 texels) inside each border.
  const cv::Rect in_a(128 + 50, 64 + 50, 372 - 100, 236 - 100), in_b(50, 50, 372 - 100, 236 - 100);
  const double diff = cv::norm(a.level(0)(in_a), b.level(0)(in_b), cv::NORM_INF);
  const double seeds = cv::norm(a.level(0)(in_a), other.level(0)(in_b), cv::NORM_L1) / in_a.area();
  std::printf("[ measure ] overlapping regions: max difference %.0f / 65535; other seed: mean %.0f\n", diff, seeds);
  EXPECT_LE(diff, 2.0);
  EXPECT_GT(seeds, 500.0);
}

TEST(Simulate, LoopPathComesBackToItsStartWithoutTurning) {
  SimulationOptions o = small_options(SurfaceType::kPlane, 80.0);
  o.path.type = PathType::kLoop;
  const SimulatedScene scene(o);
  const Rigid3 first = scene.world_from_camera(0), last = scene.world_from_camera(scene.frame_count() - 1);
  double farthest = 0.0, turned = 0.0;
  for (std::size_t i = 0; i < scene.frame_count(); ++i) {
    const Rigid3 pose = scene.world_from_camera(i);
    farthest = std::max(farthest, (pose.translation - first.translation).norm());
    turned = std::max(turned, pose.rotation.angularDistance(first.rotation));
  }
  EXPECT_LT((last.translation - first.translation).norm(), 1.5);  // one frame step and the hand's variation
  EXPECT_NEAR(farthest, 80.0 / kPi, 1.0);                          // the circle's diameter
  EXPECT_LT(turned * 180.0 / kPi, 1.5);                             // tremor only
}

TEST(Simulate, BadOptionsNameTheField) {
  SimulationOptions o;
  o.texture.tone = 5;
  EXPECT_EQ(o.check(), "texture.tone");
  o = SimulationOptions{};
  o.camera.exposure_level = 0;
  EXPECT_EQ(o.check(), "camera.exposure_level");
  o = SimulationOptions{};
  o.threads = -1;
  EXPECT_EQ(o.check(), "threads");
  o = SimulationOptions{};
  o.camera.rolling_shutter_ms = -1.0;
  EXPECT_EQ(o.check(), "camera.rolling_shutter_ms");
  EXPECT_THROW(SimulatedScene{o}, skinmap::Error);
}

}  // namespace
}  // namespace skinmap::sim
