#include "engine/features/scale_marker_detector.h"

#include <algorithm>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"

namespace skinmap {
namespace {

struct DarkBlob {
  double area = 0.0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
};

// Satellites around a candidate: dark blobs at a marker-like distance and size, in the
// candidate's frame (unit square, centre (0.5, 0.5)). Counts the largest set that is
// symmetric (each blob has one roughly opposite) - four for a whole marker.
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

// Homography from the unit square's corners (0,0),(1,0),(1,1),(0,1) to `corners`.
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

// Orders four corners clockwise (image y down) from the one nearest the top-left.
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

// Sub-pixel corners: the outline at the half-way grey level, a line fitted to each
// side's points (away from the rounded corners), neighbouring lines intersected.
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
  // Upsampling by 4 before thresholding gives the contour sub-pixel resolution.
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
    // Back to image pixels, then to the nearest side of the rough square.
    const Eigen::Vector2d q((p.x + 0.5) / kScale - 0.5 + box.x, (p.y + 0.5) / kScale - 0.5 + box.y);
    int best = -1;
    double best_distance = 1e9;
    for (int s = 0; s < 4; ++s) {
      const Eigen::Vector2d a = rough[s], b = rough[(s + 1) % 4];
      const double t = (q - a).dot(b - a) / (b - a).squaredNorm();
      if (t < 0.15 || t > 0.85) continue;  // corners are rounded by blur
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
    // Corner s lies between side s-1 and side s.
    const Eigen::Vector3d x = lines[static_cast<std::size_t>((s + 3) % 4)].cross(lines[static_cast<std::size_t>(s)]);
    if (std::abs(x.z()) < 1e-12) return std::nullopt;
    refined[static_cast<std::size_t>(s)] = x.hnormalized();
    if ((refined[static_cast<std::size_t>(s)] - rough[static_cast<std::size_t>(s)]).norm() > 0.2 * side) return std::nullopt;
  }
  return refined;
}

}  // namespace

std::string ScaleMarkerOptions::check() const {
  if (!(min_satellite_area > 0.0 && max_satellite_area > min_satellite_area && max_satellite_area < 1.0))
    return "need 0 < min_satellite_area < max_satellite_area < 1";
  if (!(min_satellite_distance > 0.5 && max_satellite_distance > min_satellite_distance))
    return "need 0.5 < min_satellite_distance < max_satellite_distance";
  if (!(min_side_px >= 6.0 && max_side_px > min_side_px)) return "need 6 <= min_side_px < max_side_px";
  if (min_satellites < 0 || min_satellites > 4) return "min_satellites must be in [0, 4]";
  if (!(min_confidence >= 0.0 && min_confidence <= 1.0)) return "min_confidence must be in [0, 1]";
  return {};
}

std::optional<ScaleMarkerDetection> detect_scale_marker(const cv::Mat& grey, const ScaleMarkerOptions& options) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "detect scale marker", "ScaleMarkerOptions", bad);
  }
  if (grey.type() != CV_8UC1) throw Error(ErrorKind::kInvalidArgument, "detect scale marker", "image", "expected 8-bit grey");
  // Ink is far darker than skin under any exposure: local adaptive thresholding finds
  // it despite vignetting and illumination gradients.
  cv::Mat dark;
  const int block = std::max(31, static_cast<int>(options.max_side_px) | 1);
  cv::adaptiveThreshold(grey, dark, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV, block, 25);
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
    if (area < options.min_side_px * options.min_side_px * 0.5 || area > options.max_side_px * options.max_side_px) continue;
    std::vector<cv::Point> hull, quad;
    cv::convexHull(contour, hull);
    cv::approxPolyDP(hull, quad, 0.06 * cv::arcLength(hull, true), true);
    if (quad.size() != 4 || !cv::isContourConvex(quad)) continue;
    // Squareness: a square seen at moderate tilt has sides within a factor 1.6 and a
    // filled outline.
    std::array<Eigen::Vector2d, 4> rough;
    for (int i = 0; i < 4; ++i) rough[static_cast<std::size_t>(i)] = Eigen::Vector2d(quad[static_cast<std::size_t>(i)].x, quad[static_cast<std::size_t>(i)].y);
    double shortest = 1e9, longest = 0.0;
    for (int i = 0; i < 4; ++i) {
      const double side = (rough[static_cast<std::size_t>(i)] - rough[static_cast<std::size_t>((i + 1) % 4)]).norm();
      shortest = std::min(shortest, side);
      longest = std::max(longest, side);
    }
    if (shortest < options.min_side_px || longest > options.max_side_px || longest > 1.6 * shortest) continue;
    const double fill = area / cv::contourArea(quad);
    if (fill < 0.85) continue;
    const cv::Matx33d H = unit_square_homography(rough);
    // Ink and surrounding skin levels: inside the square, and a ring around it halfway
    // to the satellites.
    const double ink = mean_in_polygon(grey, mapped_square(H, 0.5, 0.5, 0.35));
    const double ring = mean_in_polygon(grey, mapped_square(H, 0.5, 0.5, 0.75));
    const double skin = (ring * 1.5 * 1.5 - ink * 1.0 * 1.0) / (1.5 * 1.5 - 1.0);  // ring area minus the square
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
    detection.side_px = 0.25 * ((detection.corners[0] - detection.corners[1]).norm() +
                                (detection.corners[1] - detection.corners[2]).norm() +
                                (detection.corners[2] - detection.corners[3]).norm() +
                                (detection.corners[3] - detection.corners[0]).norm());
    detection.confidence = confidence;
    best = detection;
  }
  return best;
}

}  // namespace skinmap
