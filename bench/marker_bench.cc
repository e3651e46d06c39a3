// Scale marker detection (issue 4): per frame, against the marker's ground-truth corners
// projected through the true camera pose. Simulated sessions of every texture and tone
// at the simulator's realistic defaults (gel lumps, glints, focus breathing), one with
// the gel's refraction and focus breathing off (the detector's own error, without the
// optics moving the ink), plain skin without a marker, the real sample sessions and the
// dermoscopy photographs. Baseline in the same run: the contour detector this one
// replaced (kept below, unchanged, as `contour_baseline`).
//
// A detection counts as a hit when every corner is within a fifth of the side of the
// truth (it is the marker), as a false detection otherwise; hits within 6 px are also
// counted (the SLAM marker fit drops views disagreeing by more). At realistic defaults
// the simulator's optics move the ink against the projected truth by several pixels
// (gel refraction, focus breathing that a fixed K cannot model, tissue motion): the
// case without them gives the detector's own error. Hit rate is over frames where the whole marker,
// satellites included, is in view; frames where only part of it is in view count
// neither way unless the detection is wrong.
//
// Usage: bench_marker [--quick] [--data DIR] [--results DIR] [--dump DIR] [--cache DIR]
//                     [--only SUBSTRING] [--no-baseline] [--verbose]
//   --dump writes every miss and false detection (whole frame and a magnified crop);
//   --cache keeps rendered frames between runs; --only and --no-baseline narrow the run
//   (no results are written then); --frame N evaluates only frame N of each group;
//   --verbose prints every detection and miss.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/harness/bench_report.h"
#include "engine/features/scale_marker_detector.h"
#include "engine/io/session_bundle.h"
#include "engine/simulation/simulator.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;
using Clock = std::chrono::steady_clock;

constexpr double kFoundFraction = 0.2;
constexpr double kAccuratePx = 6.0;

// ---------------------------------------------------------------------------------------
// The previous detector (contour of the adaptive-threshold blob, approxPolyDP quad,
// satellites by blob centroids, sides fitted to the upsampled threshold contour), kept
// verbatim as the same-run baseline.
namespace contour_baseline {

struct DarkBlob {
  double area = 0.0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
};

int count_satellites(const cv::Matx33d& H, double square_area, const std::vector<DarkBlob>& blobs,
                     const ScaleMarkerOptions& options) {
  const cv::Matx33d inverse = H.inv();
  std::vector<Eigen::Vector2d> offsets;
  for (const DarkBlob& blob : blobs) {
    const double relative_area = blob.area / square_area;
    if (relative_area < options.min_satellite_area || relative_area > options.max_satellite_area) continue;
    const cv::Vec3d q = inverse * cv::Vec3d(blob.centroid.x(), blob.centroid.y(), 1.0);
    const Eigen::Vector2d offset(q[0] / q[2] - 0.5, q[1] / q[2] - 0.5);
    const double distance = offset.norm();
    if (distance < options.min_satellite_distance || distance > options.max_satellite_distance) continue;
    offsets.push_back(offset);
  }
  int symmetric = 0;
  for (const Eigen::Vector2d& a : offsets) {
    for (const Eigen::Vector2d& b : offsets) {
      if ((a + b).norm() < 0.15 * a.norm()) {
        ++symmetric;
        break;
      }
    }
  }
  return symmetric;
}

cv::Matx33d unit_square_homography(const std::array<Eigen::Vector2d, 4>& corners) {
  const std::vector<cv::Point2f> unit = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  std::vector<cv::Point2f> image;
  for (const auto& c : corners) image.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  return cv::Matx33d(cv::getPerspectiveTransform(unit, image));
}

cv::Point2d map(const cv::Matx33d& H, double u, double v) {
  const cv::Vec3d q = H * cv::Vec3d(u, v, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

double mean_in_polygon(const cv::Mat& grey, const std::vector<cv::Point>& polygon) {
  const cv::Rect box = cv::boundingRect(polygon) & cv::Rect(0, 0, grey.cols, grey.rows);
  if (box.area() == 0) return 255.0;
  cv::Mat mask(box.size(), CV_8U, cv::Scalar(0));
  std::vector<cv::Point> shifted;
  for (const auto& p : polygon) shifted.emplace_back(p.x - box.x, p.y - box.y);
  cv::fillConvexPoly(mask, shifted, cv::Scalar(255));
  return cv::mean(grey(box), mask)[0];
}

std::vector<cv::Point> mapped_square(const cv::Matx33d& H, double cu, double cv_, double half) {
  std::vector<cv::Point> polygon;
  for (const auto& [du, dv] : {std::pair{-half, -half}, std::pair{half, -half}, std::pair{half, half}, std::pair{-half, half}}) {
    const cv::Point2d p = map(H, cu + du, cv_ + dv);
    polygon.emplace_back(cvRound(p.x), cvRound(p.y));
  }
  return polygon;
}

std::array<Eigen::Vector2d, 4> order_corners(std::array<Eigen::Vector2d, 4> c) {
  const Eigen::Vector2d centre = (c[0] + c[1] + c[2] + c[3]) / 4.0;
  std::sort(c.begin(), c.end(), [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return std::atan2(a.y() - centre.y(), a.x() - centre.x()) < std::atan2(b.y() - centre.y(), b.x() - centre.x());
  });
  const auto first = std::min_element(c.begin(), c.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() + a.y() < b.x() + b.y();
  });
  std::rotate(c.begin(), first, c.end());
  return c;
}

std::optional<std::array<Eigen::Vector2d, 4>> refine_corners(const cv::Mat& grey,
                                                            const std::array<Eigen::Vector2d, 4>& rough,
                                                            double threshold) {
  double side = 0.0;
  for (int i = 0; i < 4; ++i) side = std::max(side, (rough[i] - rough[(i + 1) % 4]).norm());
  const int margin = static_cast<int>(side * 0.5) + 4;
  cv::Rect box(cvFloor(std::min({rough[0].x(), rough[1].x(), rough[2].x(), rough[3].x()})) - margin,
               cvFloor(std::min({rough[0].y(), rough[1].y(), rough[2].y(), rough[3].y()})) - margin, 0, 0);
  box.width = static_cast<int>(side * 1.5) + 2 * margin;
  box.height = box.width;
  box &= cv::Rect(0, 0, grey.cols, grey.rows);
  constexpr double kScale = 4.0;
  cv::Mat roi, dark;
  cv::resize(grey(box), roi, cv::Size(), kScale, kScale, cv::INTER_LINEAR);
  cv::threshold(roi, dark, threshold, 255, cv::THRESH_BINARY_INV);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(dark, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  const Eigen::Vector2d centre = (rough[0] + rough[1] + rough[2] + rough[3]) / 4.0;
  const cv::Point2f centre_roi(static_cast<float>((centre.x() - box.x + 0.5) * kScale - 0.5),
                               static_cast<float>((centre.y() - box.y + 0.5) * kScale - 0.5));
  const std::vector<cv::Point>* outline = nullptr;
  for (const auto& c : contours) {
    if (cv::pointPolygonTest(c, centre_roi, false) > 0) outline = &c;
  }
  if (outline == nullptr) return std::nullopt;
  std::array<std::vector<cv::Point2f>, 4> side_points;
  for (const cv::Point& p : *outline) {
    const Eigen::Vector2d q((p.x + 0.5) / kScale - 0.5 + box.x, (p.y + 0.5) / kScale - 0.5 + box.y);
    int best = -1;
    double best_distance = 1e9;
    for (int s = 0; s < 4; ++s) {
      const Eigen::Vector2d a = rough[s], b = rough[(s + 1) % 4];
      const double t = (q - a).dot(b - a) / (b - a).squaredNorm();
      if (t < 0.15 || t > 0.85) continue;
      const double distance = std::abs((b - a).x() * (q - a).y() - (b - a).y() * (q - a).x()) / (b - a).norm();
      if (distance < best_distance) {
        best_distance = distance;
        best = s;
      }
    }
    if (best >= 0 && best_distance < 0.15 * side) side_points[static_cast<std::size_t>(best)].emplace_back(
        static_cast<float>(q.x()), static_cast<float>(q.y()));
  }
  std::array<Eigen::Vector3d, 4> lines;
  for (int s = 0; s < 4; ++s) {
    if (side_points[static_cast<std::size_t>(s)].size() < 5) return std::nullopt;
    cv::Vec4f line;
    cv::fitLine(side_points[static_cast<std::size_t>(s)], line, cv::DIST_HUBER, 0, 0.01, 0.01);
    const Eigen::Vector3d p(line[2], line[3], 1.0), d(line[0], line[1], 0.0);
    lines[static_cast<std::size_t>(s)] = p.cross(p + d);
  }
  std::array<Eigen::Vector2d, 4> refined;
  for (int s = 0; s < 4; ++s) {
    const Eigen::Vector3d x = lines[static_cast<std::size_t>((s + 3) % 4)].cross(lines[static_cast<std::size_t>(s)]);
    if (std::abs(x.z()) < 1e-12) return std::nullopt;
    refined[static_cast<std::size_t>(s)] = x.hnormalized();
    if ((refined[static_cast<std::size_t>(s)] - rough[static_cast<std::size_t>(s)]).norm() > 0.2 * side) return std::nullopt;
  }
  return refined;
}

std::optional<ScaleMarkerDetection> detect(const cv::Mat& grey) {
  const ScaleMarkerOptions options;
  cv::Mat dark;
  cv::adaptiveThreshold(grey, dark, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV, 401, 25);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(dark, contours, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
  std::vector<DarkBlob> blobs;
  for (const auto& contour : contours) {
    const cv::Moments m = cv::moments(contour);
    if (m.m00 > 4.0) blobs.push_back({m.m00, Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00)});
  }
  std::optional<ScaleMarkerDetection> best;
  for (const auto& contour : contours) {
    const double area = cv::contourArea(contour);
    if (area < 12.0 * 12.0 * 0.5 || area > 400.0 * 400.0) continue;
    std::vector<cv::Point> hull, quad;
    cv::convexHull(contour, hull);
    cv::approxPolyDP(hull, quad, 0.06 * cv::arcLength(hull, true), true);
    if (quad.size() != 4 || !cv::isContourConvex(quad)) continue;
    std::array<Eigen::Vector2d, 4> rough;
    for (int i = 0; i < 4; ++i) rough[static_cast<std::size_t>(i)] = Eigen::Vector2d(quad[static_cast<std::size_t>(i)].x, quad[static_cast<std::size_t>(i)].y);
    double shortest = 1e9, longest = 0.0;
    for (int i = 0; i < 4; ++i) {
      const double side = (rough[static_cast<std::size_t>(i)] - rough[static_cast<std::size_t>((i + 1) % 4)]).norm();
      shortest = std::min(shortest, side);
      longest = std::max(longest, side);
    }
    if (shortest < 12.0 || longest > 400.0 || longest > 1.6 * shortest) continue;
    const double fill = area / cv::contourArea(quad);
    if (fill < 0.85) continue;
    const cv::Matx33d H = unit_square_homography(rough);
    const double ink = mean_in_polygon(grey, mapped_square(H, 0.5, 0.5, 0.35));
    const double ring = mean_in_polygon(grey, mapped_square(H, 0.5, 0.5, 0.75));
    const double skin = (ring * 1.5 * 1.5 - ink * 1.0 * 1.0) / (1.5 * 1.5 - 1.0);
    if (!(skin - ink > 20.0)) continue;
    const int satellites = count_satellites(H, cv::contourArea(quad), blobs, options);
    if (satellites < options.min_satellites) continue;
    const double contrast = std::clamp((skin - ink) / 80.0, 0.0, 1.0);
    const double squareness = shortest / longest;
    const double confidence = (satellites / 4.0) * (0.5 + 0.5 * contrast) * (0.5 + 0.5 * squareness);
    if (confidence < options.min_confidence || (best && best->confidence >= confidence)) continue;
    const auto refined = refine_corners(grey, order_corners(rough), 0.5 * (ink + skin));
    if (!refined) continue;
    ScaleMarkerDetection detection;
    detection.corners = order_corners(*refined);
    detection.centre = (detection.corners[0] + detection.corners[1] + detection.corners[2] + detection.corners[3]) / 4.0;
    detection.satellites_found = satellites;
    detection.confidence = confidence;
    best = detection;
  }
  return best;
}

}  // namespace contour_baseline
// ---------------------------------------------------------------------------------------

// What the truth says about one frame.
struct Frame {
  std::string label;
  cv::Mat grey;
  enum class View { kNone, kPartial, kWhole } view = View::kNone;
  std::array<Eigen::Vector2d, 4> corners{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
                                         Eigen::Vector2d::Zero()};  // main square, when any of it is in view
};

struct Group {
  std::string name;
  std::vector<Frame> frames;
  bool has_truth = true;  // false: the dermoscopy photos (no marker, no poses)
};

using Detector = std::function<std::optional<ScaleMarkerDetection>(const cv::Mat&)>;

struct Tally {
  int frames = 0, whole = 0, hits = 0, accurate = 0, partial_hits = 0, false_detections = 0;
  std::vector<double> errors;  // per hit, worst corner (px)
  std::vector<double> false_confidence, hit_confidence;
  double seconds = 0.0;
  void merge(const Tally& o) {
    frames += o.frames;
    whole += o.whole;
    hits += o.hits;
    accurate += o.accurate;
    partial_hits += o.partial_hits;
    false_detections += o.false_detections;
    errors.insert(errors.end(), o.errors.begin(), o.errors.end());
    false_confidence.insert(false_confidence.end(), o.false_confidence.begin(), o.false_confidence.end());
    hit_confidence.insert(hit_confidence.end(), o.hit_confidence.begin(), o.hit_confidence.end());
    seconds += o.seconds;
  }
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

void dump(const fs::path& dir, const std::string& tag, const Frame& f, const std::optional<ScaleMarkerDetection>& d) {
  cv::Mat colour;
  cv::cvtColor(f.grey, colour, cv::COLOR_GRAY2BGR);
  auto poly = [&](const std::array<Eigen::Vector2d, 4>& c, const cv::Scalar& col) {
    for (int k = 0; k < 4; ++k) {
      const auto& a = c[static_cast<std::size_t>(k)];
      const auto& b = c[static_cast<std::size_t>((k + 1) % 4)];
      cv::line(colour, cv::Point2d(a.x(), a.y()), cv::Point2d(b.x(), b.y()), col, 1, cv::LINE_AA);
    }
  };
  if (f.view != Frame::View::kNone) poly(f.corners, cv::Scalar(0, 255, 0));
  if (d) poly(d->corners, cv::Scalar(0, 0, 255));
  fs::create_directories(dir);
  if (f.view != Frame::View::kNone) {
    // The marker's neighbourhood, magnified, with truth (green) and detection (red).
    const Eigen::Vector2d c = (f.corners[0] + f.corners[1] + f.corners[2] + f.corners[3]) / 4.0;
    const double side = (f.corners[0] - f.corners[1]).norm();
    constexpr int kZoom = 4;
    cv::Rect box(cvRound(c.x() - 1.3 * side), cvRound(c.y() - 1.3 * side), cvRound(2.6 * side), cvRound(2.6 * side));
    box &= cv::Rect(0, 0, f.grey.cols, f.grey.rows);
    if (box.area() > 0) {
      cv::Mat zoomed;
      cv::resize(f.grey(box), zoomed, cv::Size(), kZoom, kZoom, cv::INTER_NEAREST);
      cv::cvtColor(zoomed, zoomed, cv::COLOR_GRAY2BGR);
      auto zpoly = [&](const std::array<Eigen::Vector2d, 4>& q, const cv::Scalar& col) {
        for (int k = 0; k < 4; ++k) {
          const auto& a = q[static_cast<std::size_t>(k)];
          const auto& b = q[static_cast<std::size_t>((k + 1) % 4)];
          auto z = [&](const Eigen::Vector2d& p) {
            return cv::Point2d((p.x() - box.x + 0.5) * kZoom - 0.5, (p.y() - box.y + 0.5) * kZoom - 0.5);
          };
          cv::line(zoomed, z(a), z(b), col, 1, cv::LINE_AA);
        }
      };
      zpoly(f.corners, cv::Scalar(0, 255, 0));
      if (d) zpoly(d->corners, cv::Scalar(0, 0, 255));
      std::string zname = "zoom_" + tag + "_" + f.label + ".png";
      std::replace(zname.begin(), zname.end(), ' ', '_');
      std::replace(zname.begin(), zname.end(), '/', '_');
      cv::imwrite((dir / zname).string(), zoomed);
    }
  }
  std::string name = tag + "_" + f.label + ".png";
  std::replace(name.begin(), name.end(), ' ', '_');
  std::replace(name.begin(), name.end(), '/', '_');
  cv::imwrite((dir / name).string(), colour);
}

bool g_verbose = false;  // --verbose: one line per frame

// Largest angle between opposite sides (deg) and largest ratio of opposite sides'
// lengths: how far from a parallelogram a quadrilateral is (--verbose diagnostics).
double opposite_side_angle_deg(const std::array<Eigen::Vector2d, 4>& c) {
  double worst = 0.0;
  for (int s = 0; s < 2; ++s) {
    const Eigen::Vector2d a = c[static_cast<std::size_t>(s + 1)] - c[static_cast<std::size_t>(s)];
    const Eigen::Vector2d b = c[static_cast<std::size_t>(s + 2)] - c[static_cast<std::size_t>((s + 3) % 4)];
    worst = std::max(worst, std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)));
  }
  return worst * 180.0 / M_PI;
}

double opposite_length_ratio(const std::array<Eigen::Vector2d, 4>& c) {
  double worst = 1.0;
  for (int s = 0; s < 2; ++s) {
    const double a = (c[static_cast<std::size_t>(s + 1)] - c[static_cast<std::size_t>(s)]).norm();
    const double b = (c[static_cast<std::size_t>(s + 2)] - c[static_cast<std::size_t>((s + 3) % 4)]).norm();
    worst = std::max(worst, std::max(a, b) / std::max(1e-9, std::min(a, b)));
  }
  return worst;
}

Tally evaluate(const Group& group, const Detector& detector, const fs::path& dump_dir, const std::string& tag) {
  Tally t;
  for (const Frame& f : group.frames) {
    const auto start = Clock::now();
    const auto found = detector(f.grey);
    t.seconds += std::chrono::duration<double>(Clock::now() - start).count();
    ++t.frames;
    if (f.view == Frame::View::kWhole) ++t.whole;
    bool bad = false;
    if (found) {
      const double error = f.view == Frame::View::kNone ? 1e9 : marker_corner_distance(f.corners, found->corners);
      const double side = (f.corners[0] - f.corners[1]).norm();
      if (error <= kFoundFraction * side) {
        if (f.view == Frame::View::kWhole) {
          ++t.hits;
          if (error <= kAccuratePx) ++t.accurate;
        } else {
          ++t.partial_hits;
        }
        t.errors.push_back(error);
        t.hit_confidence.push_back(found->confidence);
      } else {
        ++t.false_detections;
        t.false_confidence.push_back(found->confidence);
        bad = true;
      }
    } else if (f.view == Frame::View::kWhole) {
      bad = true;
    }
    if (g_verbose && (found || f.view == Frame::View::kWhole)) {
      const double side = (f.corners[0] - f.corners[1]).norm();
      std::printf("    %s %s: %s", tag.c_str(), f.label.c_str(),
                  !found ? "miss" : bad ? "FALSE" : f.view == Frame::View::kWhole ? "hit" : "partial hit");
      if (found) {
        std::printf(" error %.2f px (side %.1f) confidence %.2f support %.2f rms %.2f satellites %d",
                    f.view == Frame::View::kNone ? -1.0 : marker_corner_distance(f.corners, found->corners), side,
                    found->confidence, found->edge_support, found->edge_rms_px, found->satellites_found);
        std::printf(" | opposite sides: angle %.1f deg, length ratio %.2f (truth %.1f deg, %.2f)",
                    opposite_side_angle_deg(found->corners), opposite_length_ratio(found->corners),
                    opposite_side_angle_deg(f.corners), opposite_length_ratio(f.corners));
      }
      std::printf("\n");
    }
    if (bad && !dump_dir.empty()) dump(dump_dir, tag + "_" + (found ? "false" : "miss"), f, found);
  }
  return t;
}

// Views of the marker: whole when every square (satellites too) is inside the image
// with a margin, none when no corner of the main square is.
Frame::View classify(const std::vector<std::array<Eigen::Vector2d, 4>>& squares_px, const CameraModel& camera) {
  bool whole = true, any = false;
  for (std::size_t s = 0; s < squares_px.size(); ++s) {
    for (const Eigen::Vector2d& p : squares_px[s]) {
      const bool in = camera.in_image(p, 3.0);
      whole = whole && in;
      if (s == 0 && camera.in_image(p, 0.0)) any = true;
    }
  }
  return whole ? Frame::View::kWhole : any ? Frame::View::kPartial : Frame::View::kNone;
}

// Frames of a simulated session: those that see any of the marker plus `extra` after
// (or, without a marker, `extra` frames spread over the session).
Group simulated_group(const std::string& name, const sim::SimulationOptions& options, int extra) {
  const sim::SimulatedScene scene(options);
  Group group{name, {}, true};
  const CameraModel& camera = scene.camera();
  std::vector<std::size_t> chosen;
  std::vector<std::vector<std::array<Eigen::Vector2d, 4>>> projected(scene.frame_count());
  const std::size_t n = scene.frame_count();
  if (scene.marker() != nullptr) {
    std::size_t last_seen = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const Rigid3 camera_from_world = scene.world_from_camera(i).inverse();
      bool seen = false;
      for (const auto& square : scene.marker()->squares_uv()) {
        std::array<Eigen::Vector2d, 4> px;
        for (int k = 0; k < 4; ++k) {
          const Eigen::Vector2d& uv = square[static_cast<std::size_t>(k)];
          const auto p = camera.project(camera_from_world * scene.surface().point(uv.x(), uv.y()));
          px[static_cast<std::size_t>(k)] = p ? *p : Eigen::Vector2d(-1e6, -1e6);
          seen = seen || (p && camera.in_image(*p, 0.0));
        }
        projected[i].push_back(px);
      }
      if (seen) last_seen = i;
    }
    for (std::size_t i = 0; i < n && i <= last_seen + static_cast<std::size_t>(extra); ++i) chosen.push_back(i);
  } else {
    for (int k = 0; k < extra; ++k) chosen.push_back(static_cast<std::size_t>(k) * (n - 1) / static_cast<std::size_t>(extra - 1));
  }
  for (std::size_t i : chosen) {
    Frame f;
    f.label = name + " frame " + std::to_string(i);
    f.grey = marker_grey(scene.render_camera(i));
    if (!projected[i].empty()) {
      f.view = classify(projected[i], camera);
      f.corners = projected[i][0];
    }
    group.frames.push_back(std::move(f));
  }
  return group;
}

// A real sample session: the marker's squares on its surface (plane z = 0, or the
// cylinder whose texture coordinates are (x, R atan2(y, R - z))), projected with the
// ground-truth camera poses.
Group sample_group(const std::string& name, const fs::path& dir) {
  SessionBundle bundle = SessionBundle::open(dir, {}, Progress::none());
  const CameraModel camera = camera_model(bundle.session());
  const nlohmann::json& extra = bundle.ground_truth()->extra;
  const nlohmann::json& marker = extra["marker"];
  const nlohmann::json& surface = extra["surface"];
  const bool cylinder = surface.value("type", "plane") == "cylinder";
  const double radius = cylinder ? surface["radius_mm"].get<double>() : 0.0;
  auto point = [&](const Eigen::Vector2d& uv) -> Eigen::Vector3d {
    if (!cylinder) return {uv.x(), uv.y(), 0.0};
    const double a = uv.y() / radius;
    return {uv.x(), radius * std::sin(a), radius - radius * std::cos(a)};
  };
  sim::ScaleMarker m;
  m.center_uv = Eigen::Vector2d(marker["skin_uv_mm"][0].get<double>(), marker["skin_uv_mm"][1].get<double>());
  m.rotation_deg = marker["rotation_deg"].get<double>();
  m.size_mm = marker["size_mm"].get<double>();
  m.satellite_mm = marker["satellites"]["size_mm"].get<double>();
  m.satellite_offset_mm = marker["satellites"]["centres_uv_offset_mm"].get<double>();
  Group group{name, {}, true};
  for (std::size_t i = 0; i < bundle.frame_count(); ++i) {
    const Rigid3 camera_from_world = bundle.ground_truth()->world_from_camera[i].inverse();
    std::vector<std::array<Eigen::Vector2d, 4>> squares;
    for (const auto& square : m.squares_uv()) {
      std::array<Eigen::Vector2d, 4> px;
      for (int k = 0; k < 4; ++k) {
        const auto p = camera.project(camera_from_world * point(square[static_cast<std::size_t>(k)]));
        px[static_cast<std::size_t>(k)] = p ? *p : Eigen::Vector2d(-1e6, -1e6);
      }
      squares.push_back(px);
    }
    Frame f;
    f.label = name + " frame " + std::to_string(i);
    f.grey = marker_grey(bundle.camera_frame(i));
    f.view = classify(squares, camera);
    f.corners = squares[0];
    group.frames.push_back(std::move(f));
  }
  return group;
}

Group photo_group(const fs::path& dir) {
  Group group{"dermoscopy photos (no marker)", {}, false};
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".jpg") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    cv::Mat grey = marker_grey(cv::imread(file.string(), cv::IMREAD_COLOR));
    cv::resize(grey, grey, cv::Size(640, grey.rows * 640 / grey.cols), 0, 0, cv::INTER_AREA);
    group.frames.push_back({file.stem().string(), grey, Frame::View::kNone, {}});
  }
  return group;
}

// Development aid: groups saved once (PNG frames and their truth) and read back, so
// detector changes can be measured without rendering again.
std::string file_name(std::string s) {
  for (char& c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return s;
}

void save_group(const fs::path& dir, const Group& group) {
  const fs::path folder = dir / file_name(group.name);
  fs::create_directories(folder);
  nlohmann::json frames = nlohmann::json::array();
  for (std::size_t i = 0; i < group.frames.size(); ++i) {
    const Frame& f = group.frames[i];
    cv::imwrite((folder / (std::to_string(i) + ".png")).string(), f.grey);
    nlohmann::json corners = nlohmann::json::array();
    for (const auto& c : f.corners) corners.push_back({c.x(), c.y()});
    frames.push_back({{"label", f.label}, {"view", static_cast<int>(f.view)}, {"corners", corners}});
  }
  std::ofstream(folder / "truth.json") << nlohmann::json{{"has_truth", group.has_truth}, {"frames", frames}}.dump();
}

std::optional<Group> load_group(const fs::path& dir, const std::string& name) {
  const fs::path folder = dir / file_name(name);
  if (dir.empty() || !fs::exists(folder / "truth.json")) return std::nullopt;
  nlohmann::json truth;
  std::ifstream(folder / "truth.json") >> truth;
  Group group{name, {}, truth["has_truth"].get<bool>()};
  for (std::size_t i = 0; i < truth["frames"].size(); ++i) {
    const nlohmann::json& j = truth["frames"][i];
    Frame f;
    f.label = j["label"].get<std::string>();
    f.view = static_cast<Frame::View>(j["view"].get<int>());
    for (int k = 0; k < 4; ++k) {
      const nlohmann::json& c = j["corners"][k];
      f.corners[static_cast<std::size_t>(k)] =
          c[0].is_number() ? Eigen::Vector2d(c[0].get<double>(), c[1].get<double>()) : Eigen::Vector2d::Zero();
    }
    f.grey = cv::imread((folder / (std::to_string(i) + ".png")).string(), cv::IMREAD_GRAYSCALE);
    group.frames.push_back(std::move(f));
  }
  return group;
}

double load_average() {
  std::ifstream in("/proc/loadavg");
  double one = -1.0;
  in >> one;
  return one;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path data = fs::path(SKINMAP_SOURCE_DIR) / ".." / "shared" / "data";
  fs::path results = bench::default_results_dir();
  fs::path dump_dir, cache_dir;
  std::string only, frame_only;
  bool quick = false, baseline = true;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    else if (i + 1 < argc && std::strcmp(argv[i], "--data") == 0) data = argv[++i];
    else if (i + 1 < argc && std::strcmp(argv[i], "--results") == 0) results = argv[++i];
    else if (i + 1 < argc && std::strcmp(argv[i], "--dump") == 0) dump_dir = argv[++i];
    else if (i + 1 < argc && std::strcmp(argv[i], "--cache") == 0) cache_dir = argv[++i];
    else if (i + 1 < argc && std::strcmp(argv[i], "--only") == 0) only = argv[++i];
    else if (std::strcmp(argv[i], "--no-baseline") == 0) baseline = false;
    else if (std::strcmp(argv[i], "--verbose") == 0) g_verbose = true;
    else if (i + 1 < argc && std::strcmp(argv[i], "--frame") == 0) frame_only = std::string(" frame ") + argv[++i];
  }
  const double load_start = load_average();
  std::vector<Group> groups;
  // Simulated: realistic defaults, one patient (seed) per case so marker placement and
  // rotation vary.
  struct SimCase {
    std::string name;
    sim::SurfaceType surface;
    sim::PathType path;
    sim::TextureKind texture;
    int tone;
    bool marker;
    bool clean_optics;
  };
  std::vector<SimCase> cases = {
      {"plane linear natural tone 1", sim::SurfaceType::kPlane, sim::PathType::kLinear, sim::TextureKind::kNatural, 1, true, false},
      {"plane linear natural tone 2", sim::SurfaceType::kPlane, sim::PathType::kLinear, sim::TextureKind::kNatural, 2, true, false},
      {"plane linear natural tone 3", sim::SurfaceType::kPlane, sim::PathType::kLinear, sim::TextureKind::kNatural, 3, true, false},
      {"plane linear natural tone 4", sim::SurfaceType::kPlane, sim::PathType::kLinear, sim::TextureKind::kNatural, 4, true, false},
      {"plane linear artificial", sim::SurfaceType::kPlane, sim::PathType::kLinear, sim::TextureKind::kArtificial, 2, true, false},
      {"cylinder freehand artificial", sim::SurfaceType::kCylinder, sim::PathType::kFreehand, sim::TextureKind::kArtificial, 2, true, false},
      {"curved freehand natural tone 3", sim::SurfaceType::kCurved, sim::PathType::kFreehand, sim::TextureKind::kNatural, 3, true, false},
      {"plane tilt natural tone 2", sim::SurfaceType::kPlane, sim::PathType::kTilt, sim::TextureKind::kNatural, 2, true, false},
      {"plane linear natural (no gel refraction or focus breathing) tone 2", sim::SurfaceType::kPlane, sim::PathType::kLinear,
       sim::TextureKind::kNatural, 2, true, true},
  };
  for (int tone = 1; tone <= 4; ++tone) {
    cases.push_back({"no marker, natural tone " + std::to_string(tone), sim::SurfaceType::kPlane, sim::PathType::kFreehand,
                     sim::TextureKind::kNatural, tone, false, false});
  }
  cases.push_back({"no marker, artificial", sim::SurfaceType::kCylinder, sim::PathType::kFreehand,
                   sim::TextureKind::kArtificial, 2, false, false});
  if (quick) cases = {cases[1], cases[4], cases[cases.size() - 1]};
  std::uint32_t seed = 11;
  for (const SimCase& c : cases) {
    sim::SimulationOptions o;
    o.seed = seed++;
    o.surface = c.surface;
    o.path.type = c.path;
    o.texture.kind = c.texture;
    o.texture.tone = c.tone;
    o.marker = c.marker;
    if (c.clean_optics) {
      o.camera.gel_thickness_mm = 0.0;
      o.camera.focus_breathing_mm = 0.0;
      o.camera.skin_motion_mm = 0.0;
    }
    const std::string name = "sim " + c.name;
    if (!only.empty() && name.find(only) == std::string::npos) continue;
    if (auto cached = load_group(cache_dir, name)) {
      groups.push_back(std::move(*cached));
      continue;
    }
    std::fprintf(stderr, "rendering %s\n", c.name.c_str());
    groups.push_back(simulated_group(name, o, c.marker ? 6 : 30));
    if (!cache_dir.empty()) save_group(cache_dir, groups.back());
  }
  for (const char* session : {"plane-natural-linear", "cylinder-artificial-freehand"}) {
    const std::string name = std::string("sample ") + session;
    if (!only.empty() && name.find(only) == std::string::npos) continue;
    if (fs::exists(data / "sessions" / session)) groups.push_back(sample_group(name, data / "sessions" / session));
  }
  if (fs::exists(data / "skin") && (only.empty() || std::string("dermoscopy").find(only) != std::string::npos)) {
    groups.push_back(photo_group(data / "skin"));
  }

  if (!frame_only.empty()) {
    for (Group& g : groups) {
      g.frames.erase(std::remove_if(g.frames.begin(), g.frames.end(), [&](const Frame& f) {
        return f.label.size() < frame_only.size() ||
               f.label.compare(f.label.size() - frame_only.size(), frame_only.size(), frame_only) != 0;
      }), g.frames.end());
    }
  }
  // Detection runs on one core, as it does inside each feature worker.
  cv::setNumThreads(1);
  const ScaleMarkerOptions options;
  std::vector<std::pair<std::string, Detector>> detectors = {
      {"baseline (contour)", [](const cv::Mat& g) { return contour_baseline::detect(g); }},
      {"edge-verified", [&](const cv::Mat& g) { return detect_scale_marker(g, options); }},
  };
  if (!baseline) detectors.erase(detectors.begin());
  bench::BenchReport report(
      "marker",
      "Scale marker detection against ground-truth corners projected with the true poses: hits over frames showing "
      "the whole marker (every corner within a fifth of the side of the truth), hits within 6 px, false detections "
      "(anything else), worst-corner error of hits (px) and time per frame on one core. Baseline: the previous "
      "contour detector, same run. Simulated sessions at realistic defaults (gel refraction, focus breathing and "
      "tissue motion move the ink several px from the projected truth; one case without them), plain skin without "
      "a marker, "
      "the real sample sessions and 14 dermoscopy photos.");
  report.set_parameter("hit_max_corner_error_in_sides", kFoundFraction);
  report.set_parameter("accurate_max_corner_error_px", kAccuratePx);
  report.set_parameter("load_average_1min_at_start", load_start);
  std::vector<Tally> totals(detectors.size());
  for (const Group& group : groups) {
    std::printf("%s: %zu frames\n", group.name.c_str(), group.frames.size());
    for (std::size_t d = 0; d < detectors.size(); ++d) {
      const Tally t = evaluate(group, detectors[d].second, dump_dir, detectors[d].first.substr(0, 4));
      totals[d].merge(t);
      std::printf("  %-20s whole %3d hits %3d (<= 6 px %3d, partial %2d) false %2d | err median %.2f p90 %.2f max %.2f px | "
                  "%.2f ms/frame\n",
                  detectors[d].first.c_str(), t.whole, t.hits, t.accurate, t.partial_hits, t.false_detections,
                  percentile(t.errors, 0.5), percentile(t.errors, 0.9), percentile(t.errors, 1.0),
                  1e3 * t.seconds / std::max(1, t.frames));
      const std::string prefix = group.name + ", " + detectors[d].first;
      const std::string base = group.name + ", " + detectors[0].first;
      if (group.has_truth && t.whole > 0) {
        report.add({prefix + ": hits / frames with the whole marker", static_cast<double>(t.hits) / t.whole, "",
                    d ? base + ": hits / frames with the whole marker" : "",
                    std::to_string(t.hits) + " of " + std::to_string(t.whole)});
        report.add({prefix + ": median worst-corner error", percentile(t.errors, 0.5), "px",
                    d ? base + ": median worst-corner error" : "", ""});
        report.add({prefix + ": hits within 6 px / frames with the whole marker", static_cast<double>(t.accurate) / t.whole,
                    "", d ? base + ": hits within 6 px / frames with the whole marker" : "",
                    std::to_string(t.accurate) + " of " + std::to_string(t.whole)});
      }
      report.add({prefix + ": false detections", static_cast<double>(t.false_detections), "frames",
                  d ? base + ": false detections" : "", "of " + std::to_string(t.frames) + " frames"});
    }
  }
  for (std::size_t d = 0; d < detectors.size(); ++d) {
    const Tally& t = totals[d];
    const std::string prefix = "all, " + detectors[d].first;
    const std::string base = "all, " + detectors[0].first;
    std::printf("ALL %-20s whole %d hits %d (<= 6 px %d) false %d err median %.2f p90 %.2f max %.2f; confidence hits min %.2f, "
                "false max %.2f; %.2f ms/frame\n",
                detectors[d].first.c_str(), t.whole, t.hits, t.accurate, t.false_detections, percentile(t.errors, 0.5),
                percentile(t.errors, 0.9), percentile(t.errors, 1.0), percentile(t.hit_confidence, 0.0),
                percentile(t.false_confidence, 1.0), 1e3 * t.seconds / std::max(1, t.frames));
    report.add({prefix + ": hits / frames with the whole marker", static_cast<double>(t.hits) / std::max(1, t.whole), "",
                d ? base + ": hits / frames with the whole marker" : "",
                std::to_string(t.hits) + " of " + std::to_string(t.whole)});
    report.add({prefix + ": hits within 6 px / frames with the whole marker", static_cast<double>(t.accurate) / std::max(1, t.whole),
                "", d ? base + ": hits within 6 px / frames with the whole marker" : "",
                std::to_string(t.accurate) + " of " + std::to_string(t.whole)});
    report.add({prefix + ": false detections", static_cast<double>(t.false_detections), "frames",
                d ? base + ": false detections" : "", "of " + std::to_string(t.frames) + " frames"});
    report.add({prefix + ": median worst-corner error", percentile(t.errors, 0.5), "px",
                d ? base + ": median worst-corner error" : "", ""});
    report.add({prefix + ": 90th percentile worst-corner error", percentile(t.errors, 0.9), "px",
                d ? base + ": 90th percentile worst-corner error" : "", ""});
    report.add({prefix + ": time per frame (1 core)", 1e3 * t.seconds / std::max(1, t.frames), "ms",
                d ? base + ": time per frame (1 core)" : "", "640x480 grey"});
  }
  report.set_parameter("load_average_1min_at_end", load_average());
  report.set_parameter("note", "2-core machine shared with other builds while measured");
  if (!quick && only.empty() && frame_only.empty() && baseline) report.write(results);
  return 0;
}
