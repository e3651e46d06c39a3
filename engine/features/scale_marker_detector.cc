#include "engine/features/scale_marker_detector.h"


#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"

namespace skinmap {
namespace {

using Corners = std::array<Eigen::Vector2d, 4>;

struct DarkBlob {
  double area = 0.0;  // before erosion: (sqrt(eroded area) + 2 depth)^2
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
};

// A satellite is a filled quadrilateral at some erosion depth (eroding a square leaves
// a square). A dot is not: the quadrilateral its outline simplifies to covers only
// about 2/pi of it, and dots run together are no quadrilateral at all.
bool quadrilateral_like(const std::vector<cv::Point>& contour, double area) {
  if (area < 9.0) return true;  // too few pixels to tell
  std::vector<cv::Point> hull, quad;
  cv::convexHull(contour, hull);
  cv::approxPolyDP(hull, quad, 0.06 * cv::arcLength(hull, true), true);
  if (quad.size() != 4) return false;
  const double quad_area = cv::contourArea(quad);
  return area > 0.8 * quad_area && area < 1.25 * quad_area;
}

// Homography from the unit square's corners (0,0),(1,0),(1,1),(0,1) to `corners`.
cv::Matx33d unit_square_homography(const Corners& corners) {
  const std::vector<cv::Point2f> unit = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  std::vector<cv::Point2f> image;
  for (const auto& c : corners) image.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  return cv::Matx33d(cv::getPerspectiveTransform(unit, image));
}

Eigen::Vector2d map(const cv::Matx33d& H, double u, double v) {
  const cv::Vec3d q = H * cv::Vec3d(u, v, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

Eigen::Vector2d centre_of(const Corners& c) { return (c[0] + c[1] + c[2] + c[3]) / 4.0; }

// Least-squares affine map from the unit square's corners to `corners`, as a 3x3: the
// satellites lie beyond the square, where a homography through four corners would
// extrapolate one corner's error (a gel lump over it) into a large offset, and the
// perspective across one small marker is negligible.
cv::Matx33d unit_square_affine(const Corners& corners) {
  // Unit corners (0,0),(1,0),(1,1),(0,1): the normal equations have a closed form.
  const Eigen::Vector2d centre = centre_of(corners);
  const Eigen::Vector2d ex = 0.5 * ((corners[1] - corners[0]) + (corners[2] - corners[3]));
  const Eigen::Vector2d ey = 0.5 * ((corners[3] - corners[0]) + (corners[2] - corners[1]));
  const Eigen::Vector2d origin = centre - 0.5 * ex - 0.5 * ey;
  return cv::Matx33d(ex.x(), ey.x(), origin.x(), ex.y(), ey.y(), origin.y(), 0.0, 0.0, 1.0);
}

double polygon_area(const Corners& c) {
  double a = 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d& p = c[i];
    const Eigen::Vector2d& q = c[(i + 1) % 4];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return std::abs(a) / 2.0;
}

// Shortest and longest side.
std::pair<double, double> side_range(const Corners& c) {
  double shortest = 1e18, longest = 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    const double side = (c[i] - c[(i + 1) % 4]).norm();
    shortest = std::min(shortest, side);
    longest = std::max(longest, side);
  }
  return {shortest, longest};
}

// Largest |cos| of the four corner angles: 0 for a rectangle. A square seen 45 degrees
// obliquely still has corners within 60 to 120 degrees.
double max_corner_cosine(const Corners& c) {
  double worst = 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d a = (c[(i + 3) % 4] - c[i]).normalized(), b = (c[(i + 1) % 4] - c[i]).normalized();
    worst = std::max(worst, std::abs(a.dot(b)));
  }
  return worst;
}

// Orders four corners clockwise (image y down) from the one nearest the top-left.
Corners order_corners(Corners c) {
  const Eigen::Vector2d centre = centre_of(c);
  std::sort(c.begin(), c.end(), [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return std::atan2(a.y() - centre.y(), a.x() - centre.x()) < std::atan2(b.y() - centre.y(), b.x() - centre.x());
  });
  const auto first = std::min_element(c.begin(), c.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() + a.y() < b.x() + b.y();
  });
  std::rotate(c.begin(), first, c.end());
  return c;
}

// Line a x + b y + c = 0 through two points, (a, b) of unit length.
Eigen::Vector3d line_through(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  const Eigen::Vector2d d = (q - p).normalized();
  const Eigen::Vector2d n(-d.y(), d.x());
  return {n.x(), n.y(), -n.dot(p)};
}

std::optional<Eigen::Vector2d> intersect(const Eigen::Vector3d& l, const Eigen::Vector3d& m) {
  const Eigen::Vector3d x = l.cross(m);
  if (std::abs(x.z()) < 1e-9) return std::nullopt;
  return x.hnormalized();
}

// The quadrilateral with every side moved outwards by `distance`.
std::optional<Corners> grow(const Corners& c, double distance) {
  if (distance <= 0.0) return c;
  const Eigen::Vector2d centre = centre_of(c);
  std::array<Eigen::Vector3d, 4> lines;
  for (std::size_t i = 0; i < 4; ++i) {
    Eigen::Vector3d l = line_through(c[i], c[(i + 1) % 4]);
    if (l.head<2>().dot(centre) + l.z() > 0.0) l = -l;  // centre on the negative side
    l.z() -= distance;
    lines[i] = l;
  }
  Corners out;
  for (std::size_t i = 0; i < 4; ++i) {
    const auto x = intersect(lines[(i + 3) % 4], lines[i]);
    if (!x) return std::nullopt;
    out[i] = *x;
  }
  return out;
}

// Bilinear sample of a float image; NaN outside.
double sample(const cv::Mat& image, const Eigen::Vector2d& p) {
  const double x = p.x(), y = p.y();
  if (!(x >= 0.0 && y >= 0.0 && x < image.cols - 1.0 && y < image.rows - 1.0)) return std::nan("");
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const float* r0 = image.ptr<float>(y0) + x0;
  const float* r1 = image.ptr<float>(y0 + 1) + x0;
  return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
}

// A window of the grey image in linear light (grey^gamma), smoothed there.
struct LinearLight {
  cv::Mat image;
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // of the window in the image
  double at(const Eigen::Vector2d& p) const { return sample(image, p - origin); }
};

LinearLight linear_light(const cv::Mat& grey, const cv::Rect& window, double gamma) {
  LinearLight out;
  out.origin = Eigen::Vector2d(window.x, window.y);
  grey(window).convertTo(out.image, CV_32F, 1.0 / 255.0);
  if (gamma != 1.0) cv::pow(out.image, gamma, out.image);
  cv::GaussianBlur(out.image, out.image, cv::Size(0, 0), 1.0);
  return out;
}

// Skewness of the edge's derivative across the four sides of `outline` (positive
// when its tail reaches out into the skin). A blurred edge is symmetric in radiance: a
// gamma-encoded one leans, and the gamma that straightens it is the camera's.
double edge_skew(const LinearLight& light, const Corners& outline) {
  constexpr double kStep = 0.5;
  const double longest = std::max({(outline[1] - outline[0]).norm(), (outline[2] - outline[1]).norm(),
                                   (outline[3] - outline[2]).norm(), (outline[0] - outline[3]).norm()});
  const int half = static_cast<int>(std::ceil(std::max(4.0, 0.15 * longest) / kStep));
  const int tail = static_cast<int>(4.0 / kStep);
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& c : outline) centre += c / 4.0;
  std::vector<double> profile(static_cast<std::size_t>(2 * half + 1));
  std::vector<double> skews;
  for (std::size_t s = 0; s < 4; ++s) {
    const Eigen::Vector2d& a = outline[s];
    const Eigen::Vector2d& b = outline[(s + 1) % 4];
    Eigen::Vector2d outward = Eigen::Vector2d(-(b - a).y(), (b - a).x()).normalized();
    if (outward.dot(0.5 * (a + b) - centre) < 0.0) outward = -outward;
    for (int j = 0; j < 16; ++j) {
      const Eigen::Vector2d p0 = a + (b - a) * (0.15 + 0.7 * j / 15.0);
      bool inside = true;
      for (int k = -half; k <= half && inside; ++k) {
        profile[static_cast<std::size_t>(k + half)] = light.at(p0 + (k * kStep) * outward);
        inside = !std::isnan(profile[static_cast<std::size_t>(k + half)]);
      }
      if (!inside) continue;
      int peak = -1;
      double peak_slope = 0.0;
      for (int k = 1; k + 1 < static_cast<int>(profile.size()); ++k) {
        const double d = profile[static_cast<std::size_t>(k + 1)] - profile[static_cast<std::size_t>(k - 1)];
        if (d > peak_slope) peak_slope = d, peak = k;
      }
      if (peak - tail < 1 || peak + tail + 1 >= static_cast<int>(profile.size())) continue;
      double w = 0.0, m1 = 0.0;
      for (int k = peak - tail; k <= peak + tail; ++k) {
        const double d = std::max(0.0, profile[static_cast<std::size_t>(k + 1)] - profile[static_cast<std::size_t>(k - 1)]);
        w += d;
        m1 += d * k;
      }
      if (!(w > 0.0)) continue;
      const double c = m1 / w;
      double m2 = 0.0, m3 = 0.0;
      for (int k = peak - tail; k <= peak + tail; ++k) {
        const double d = std::max(0.0, profile[static_cast<std::size_t>(k + 1)] - profile[static_cast<std::size_t>(k - 1)]);
        m2 += d * (k - c) * (k - c) / w;
        m3 += d * (k - c) * (k - c) * (k - c) / w;
      }
      if (!(m2 > 0.0)) continue;
      skews.push_back(m3 / std::pow(m2, 1.5));
    }
  }
  // The mean of the middle half: a dot or a skin line touching the side skews its own
  // profiles only.
  if (skews.size() < 8) return std::nan("");
  std::sort(skews.begin(), skews.end());
  double sum = 0.0;
  const std::size_t lo = skews.size() / 4, hi = skews.size() - skews.size() / 4;
  for (std::size_t i = lo; i < hi; ++i) sum += skews[i];
  return sum / static_cast<double>(hi - lo);
}

// The candidate's surroundings in linear light at the camera's gamma: `gamma` when
// given (other than 1, which `smooth` already is), else the one (in [1, 2.8]) under
// which its edges are symmetric.
LinearLight linear_light_around(const cv::Mat& grey, const Corners& outline, double gamma) {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const Eigen::Vector2d& c : outline) {
    x0 = std::min(x0, c.x()), y0 = std::min(y0, c.y()), x1 = std::max(x1, c.x()), y1 = std::max(y1, c.y());
  }
  const double margin = 0.5 * std::max(x1 - x0, y1 - y0) + 8.0;
  const cv::Rect window = cv::Rect(cv::Point(static_cast<int>(x0 - margin), static_cast<int>(y0 - margin)),
                                   cv::Point(static_cast<int>(x1 + margin) + 1, static_cast<int>(y1 + margin) + 1)) &
                          cv::Rect(0, 0, grey.cols, grey.rows);
  if (gamma > 0.0) return linear_light(grey, window, gamma);
  // Skewness falls steadily with gamma: the root between the two tried gammas where it
  // changes sign, else the end nearer zero.
  constexpr std::array<double, 4> kGammas = {1.0, 1.6, 2.2, 2.8};
  std::array<double, 4> skew;
  for (std::size_t i = 0; i < kGammas.size(); ++i) skew[i] = edge_skew(linear_light(grey, window, kGammas[i]), outline);
  double chosen = 2.2;  // a video camera's when the edges cannot tell
  if (std::none_of(skew.begin(), skew.end(), [](double v) { return std::isnan(v); })) {
    chosen = std::abs(skew.front()) < std::abs(skew.back()) ? kGammas.front() : kGammas.back();
    for (std::size_t i = 0; i + 1 < kGammas.size(); ++i) {
      if ((skew[i] > 0.0) != (skew[i + 1] > 0.0)) {
        chosen = kGammas[i] + (kGammas[i + 1] - kGammas[i]) * skew[i] / (skew[i] - skew[i + 1]);
        break;
      }
    }
  }
  return linear_light(grey, window, chosen);
}

// Mean of `image` over the part of the square (in the unit frame of H) [lo, hi]^2, by
// a regular grid of samples.
double mean_over(const cv::Mat& image, const cv::Matx33d& H, double lo, double hi, int n,
                 double* dark_fraction = nullptr, double threshold = 0.0) {
  double sum = 0.0;
  int count = 0, dark = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double v = sample(image, map(H, lo + (hi - lo) * (i + 0.5) / n, lo + (hi - lo) * (j + 0.5) / n));
      if (std::isnan(v)) continue;
      sum += v;
      ++count;
      if (v < threshold) ++dark;
    }
  }
  if (dark_fraction != nullptr) *dark_fraction = count > 0 ? static_cast<double>(dark) / count : 0.0;
  return count > 0 ? sum / count : std::nan("");
}

struct SideFit {
  Eigen::Vector3d line = Eigen::Vector3d::Zero();
  double support = 0.0;  // inliers over points sampled
  double rms = 0.0;
  std::vector<Eigen::Vector2d> edge_points;  // every edge point found across the side
  int samples = 0;                           // places along the side looked at
};

// Total least squares line through `points[k]` for the selected k.
Eigen::Vector3d fit_line(const std::vector<Eigen::Vector2d>& points, const std::vector<int>& selected) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int k : selected) mean += points[static_cast<std::size_t>(k)];
  mean /= static_cast<double>(selected.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (int k : selected) {
    const Eigen::Vector2d d = points[static_cast<std::size_t>(k)] - mean;
    scatter += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(scatter);
  const Eigen::Vector2d normal = solver.eigenvectors().col(0);
  return {normal.x(), normal.y(), -normal.dot(mean)};
}

constexpr double kInlierPx = 0.8;

// The offset c of the line n.p + c = 0 (n = `normal`, unit) that most of `points` lie
// within kInlierPx of, and how many do.
std::pair<double, int> offset_along(const std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& normal) {
  std::vector<double> offsets;
  offsets.reserve(points.size());
  for (const Eigen::Vector2d& p : points) offsets.push_back(normal.dot(p));
  std::sort(offsets.begin(), offsets.end());
  std::size_t best_begin = 0, best_count = 0;
  for (std::size_t i = 0, j = 0; i < offsets.size(); ++i) {
    while (offsets[j] < offsets[i] - 2.0 * kInlierPx) ++j;
    if (i - j + 1 > best_count) {
      best_count = i - j + 1;
      best_begin = j;
    }
  }
  double mean = 0.0;
  for (std::size_t k = best_begin; k < best_begin + best_count; ++k) mean += offsets[k] / static_cast<double>(best_count);
  return {-mean, static_cast<int>(best_count)};
}

// Angle (rad) between two lines.
double line_angle(const Eigen::Vector3d& l, const Eigen::Vector3d& m) {
  return std::acos(std::min(1.0, std::abs(l.head<2>().normalized().dot(m.head<2>().normalized()))));
}

// One side of a candidate, from corner a to corner b with `outward` its normal away
// from the square: at points along it, the first dark-to-light step across it going
// out from `window` px inside (a quarter of the way up from ink to skin: below the grey
// of skin furrows along the side, whose outer edge would otherwise be taken), located to sub-pixel by a parabola through the
// derivative peak,
// kept when the ink side is darker and the skin side lighter than `mid` by `min_step`
// overall (a dot or hair touching the side leaves no such step). RANSAC along the side
// then finds the line most points agree on; glints and refraction lumps are outliers.
//
// The derivative peak is taken on `radiance` (the image in linear light, smoothed
// there): a blurred edge is symmetric in radiance, while in gamma-encoded grey its
// steepest point lies on the dark side, so every side would move inward by a fraction
// of the blur - a defocused 3 mm square measured ~3% small, the metric scale 3% large.
SideFit fit_side(const cv::Mat& smooth, const LinearLight& radiance, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                 const Eigen::Vector2d& outward, double window, double ink_level, double skin_level) {
  SideFit fit;
  const double mid = 0.5 * (ink_level + skin_level), min_step = 0.35 * (skin_level - ink_level);

  const double length = (b - a).norm();
  const int n = std::clamp(static_cast<int>(length / 1.5), 8, 64);
  constexpr double kStep = 0.5;
  const int half = static_cast<int>(std::ceil(window / kStep));
  std::vector<double> profile(static_cast<std::size_t>(2 * half + 1)), light(profile.size());
  std::vector<Eigen::Vector2d> points;
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector2d p0 = a + (b - a) * (0.12 + 0.76 * j / (n - 1.0));
    bool inside = true;
    for (int k = -half; k <= half; ++k) {
      const double v = sample(smooth, p0 + (k * kStep) * outward);
      if (std::isnan(v)) inside = false;
      profile[static_cast<std::size_t>(k + half)] = v;
      light[static_cast<std::size_t>(k + half)] = radiance.at(p0 + (k * kStep) * outward);
    }
    // Relative to the ink where the profile starts: light scattered in the gel and
    // vignetting lift the ink's grey near some sides.
    if (!inside || profile[0] >= mid) continue;
    const double first_step = profile[0] + 0.25 * (skin_level - profile[0]);
    // The ink's edge is its first step up to skin going out from inside: a skin line or
    // dot lying along the side, further out, can have the stronger step.
    int crossing = 1;
    while (crossing < static_cast<int>(profile.size()) && profile[static_cast<std::size_t>(crossing)] < first_step) ++crossing;
    if (crossing >= static_cast<int>(profile.size())) continue;
    auto slope_at = [&](int k) {
      return light[static_cast<std::size_t>(k + 1)] - light[static_cast<std::size_t>(k - 1)];
    };
    int best = -1;
    double best_slope = 0.0;
    const int reach = static_cast<int>(2.0 / kStep);
    for (int k = std::max(1, crossing - reach); k <= std::min(crossing + reach, static_cast<int>(profile.size()) - 2); ++k) {
      const double slope = slope_at(k);
      if (slope > best_slope) {
        best_slope = slope;
        best = k;
      }
    }
    if (best < 2 || best + 2 >= static_cast<int>(profile.size())) continue;
    const double s0 = slope_at(best - 1), s1 = slope_at(best), s2 = slope_at(best + 1);
    const double curvature = s0 - 2.0 * s1 + s2;
    const double offset = curvature < 0.0 ? std::clamp(0.5 * (s0 - s2) / curvature, -0.5, 0.5) : 0.0;
    const double edge = ((best - half) + offset) * kStep;
    const double ink = sample(smooth, p0 + (edge - 2.5) * outward);
    const double skin = sample(smooth, p0 + (edge + 2.5) * outward);
    if (std::isnan(ink) || std::isnan(skin) || skin - ink < min_step || ink > mid || skin < mid) continue;
    points.push_back(p0 + edge * outward);
  }
  fit.edge_points = points;
  fit.samples = n;
  if (points.size() < 4) return fit;
  std::mt19937 random(12345u);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(points.size()) - 1);
  std::vector<int> best_inliers;
  for (int iteration = 0; iteration < 48; ++iteration) {
    const int i = pick(random), j = pick(random);
    if ((points[static_cast<std::size_t>(i)] - points[static_cast<std::size_t>(j)]).norm() < 0.25 * length) continue;
    const Eigen::Vector3d l = line_through(points[static_cast<std::size_t>(i)], points[static_cast<std::size_t>(j)]);
    std::vector<int> inliers;
    for (int k = 0; k < static_cast<int>(points.size()); ++k) {
      if (std::abs(l.head<2>().dot(points[static_cast<std::size_t>(k)]) + l.z()) < kInlierPx) inliers.push_back(k);
    }
    if (inliers.size() > best_inliers.size()) best_inliers = std::move(inliers);
  }
  if (best_inliers.size() < 4) return fit;
  // Refit on the consensus, then once more on the points the refit line keeps.
  for (int round = 0; round < 2; ++round) {
    fit.line = fit_line(points, best_inliers);
    std::vector<int> kept;
    for (int k = 0; k < static_cast<int>(points.size()); ++k) {
      if (std::abs(fit.line.head<2>().dot(points[static_cast<std::size_t>(k)]) + fit.line.z()) < kInlierPx) kept.push_back(k);
    }
    if (kept.size() < 4) break;
    best_inliers = std::move(kept);
  }
  double sum = 0.0;
  for (int k : best_inliers) {
    const double r = fit.line.head<2>().dot(points[static_cast<std::size_t>(k)]) + fit.line.z();
    sum += r * r;
  }
  fit.rms = std::sqrt(sum / static_cast<double>(best_inliers.size()));
  fit.support = static_cast<double>(best_inliers.size()) / n;
  return fit;
}

struct Refined {
  Corners corners;
  double support = 0.0, min_support = 0.0, rms = 0.0;
  double ink = 0.0, skin = 0.0, ink_fill = 0.0;
};

// Ink level inside a candidate, skin level just outside (the upper quartile around the
// square: touching ink covers less than three quarters of its border); nothing when
// they are not clearly apart.
std::optional<std::pair<double, double>> ink_and_skin(const cv::Mat& smooth, const Corners& rough) {
  const cv::Matx33d H = unit_square_homography(rough);
  const double ink = mean_over(smooth, H, 0.2, 0.8, 8);
  std::vector<double> outside;
  for (int i = 0; i < 32; ++i) {
    const double t = (i % 8 + 0.5) / 8.0;
    const int side = i / 8;
    const double u = side == 0 ? t : side == 1 ? 1.0 : side == 2 ? 1.0 - t : 0.0;
    const double v = side == 0 ? 0.0 : side == 1 ? t : side == 2 ? 1.0 : 1.0 - t;
    const double value = sample(smooth, map(H, 0.5 + (u - 0.5) * 1.4, 0.5 + (v - 0.5) * 1.4));
    if (!std::isnan(value)) outside.push_back(value);
  }
  if (outside.size() < 16 || std::isnan(ink)) return std::nullopt;
  std::nth_element(outside.begin(), outside.begin() + static_cast<long>(outside.size() * 3 / 4), outside.end());
  const double skin = outside[outside.size() * 3 / 4];
  if (!(skin - ink > 15.0)) return std::nullopt;
  return std::pair{ink, skin};
}

// Ink and skin levels along one side (median just inside, upper quartile just outside):
// light from a gel reflection on one side of the marker lifts the skin there far above
// the other sides', and vignetting darkens the skin along others (dark skin: grey ink 56
// against skin 64 along two sides, 85 along the rest). The square's own levels where
// the side's are not clearly apart - by under 0.3 of the square's own ink/skin contrast
// (ink or a glint all along the side); a fixed grey difference would refuse the dim
// sides of a low-contrast marker and leave them the square's midpoint, above their skin.
std::pair<double, double> side_levels(const cv::Mat& smooth, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                      const Eigen::Vector2d& outward, double offset, double ink, double skin) {
  std::vector<double> inside, outside;
  for (int k = 0; k < 16; ++k) {
    const Eigen::Vector2d p = a + (b - a) * (0.1 + 0.8 * k / 15.0);
    const double i = sample(smooth, p - offset * outward), o = sample(smooth, p + offset * outward);
    if (!std::isnan(i)) inside.push_back(i);
    if (!std::isnan(o)) outside.push_back(o);
  }
  if (inside.size() < 8 || outside.size() < 8) return {ink, skin};
  std::nth_element(inside.begin(), inside.begin() + static_cast<long>(inside.size() / 2), inside.end());
  std::nth_element(outside.begin(), outside.begin() + static_cast<long>(outside.size() * 3 / 4), outside.end());
  const double side_ink = inside[inside.size() / 2], side_skin = outside[outside.size() * 3 / 4];
  if (!(side_skin - side_ink > 0.3 * (skin - ink))) return {ink, skin};
  return {side_ink, side_skin};
}

// A small marker is seen almost affinely, so its opposite sides are parallel (within
// ~2 degrees even at 45 degrees of tilt). Where they are not, ink touching one of them
// (a tattoo blob merged with the square) has had its outer outline taken for that side
// over part of its length. The pair is then refitted as two parallel lines: the
// direction most edge points of both sides agree on (RANSAC over directions through
// pairs of either side's points, each side taking its best offset), then least squares
// with one shared normal. The bent side keeps its points on the true edge.
void fit_parallel_pair(SideFit& a, SideFit& b) {
  std::vector<Eigen::Vector2d> directions = {a.line.head<2>(), b.line.head<2>()};
  std::mt19937 random(54321u);
  for (const SideFit* side : {&a, &b}) {
    const std::vector<Eigen::Vector2d>& p = side->edge_points;
    if (p.size() < 2) continue;
    std::uniform_int_distribution<std::size_t> pick(0, p.size() - 1);
    for (int k = 0; k < 24; ++k) {
      const std::size_t i = pick(random), j = pick(random);
      if ((p[i] - p[j]).norm() < 8.0) continue;
      directions.push_back(line_through(p[i], p[j]).head<2>());
    }
  }
  Eigen::Vector2d normal = directions[0];
  int best = -1;
  for (const Eigen::Vector2d& n : directions) {
    const int count = offset_along(a.edge_points, n).second + offset_along(b.edge_points, n).second;
    if (count > best) {
      best = count;
      normal = n;
    }
  }
  // Least squares on the inliers, one normal for both: the eigenvector of the summed
  // scatter of each side's inliers about their own mean.
  for (int round = 0; round < 2; ++round) {
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (const SideFit* side : {&a, &b}) {
      const double c = offset_along(side->edge_points, normal).first;
      std::vector<Eigen::Vector2d> inliers;
      for (const Eigen::Vector2d& p : side->edge_points) {
        if (std::abs(normal.dot(p) + c) < kInlierPx) inliers.push_back(p);
      }
      if (inliers.size() < 2) continue;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const Eigen::Vector2d& p : inliers) mean += p / static_cast<double>(inliers.size());
      for (const Eigen::Vector2d& p : inliers) scatter += (p - mean) * (p - mean).transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(scatter);
    normal = solver.eigenvectors().col(0);
  }
  for (SideFit* side : {&a, &b}) {
    const auto [c, count] = offset_along(side->edge_points, normal);
    double sum = 0.0;
    for (const Eigen::Vector2d& p : side->edge_points) {
      const double r = normal.dot(p) + c;
      if (std::abs(r) < kInlierPx) sum += r * r;
    }
    side->line = Eigen::Vector3d(normal.x(), normal.y(), c);
    side->support = static_cast<double>(count) / std::max(1, side->samples);
    side->rms = count > 0 ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
  }
}

void make_opposite_sides_parallel(std::array<SideFit, 4>& fits, const ScaleMarkerOptions& options) {
  for (std::size_t s = 0; s < 2; ++s) {
    if (line_angle(fits[s].line, fits[s + 2].line) <= options.max_opposite_side_angle_deg * M_PI / 180.0) continue;
    fit_parallel_pair(fits[s], fits[s + 2]);
  }
}

// Sub-pixel corners of a candidate from its four fitted sides: a wide search around
// the rough outline, then a narrow one around the first fit.
std::optional<Refined> refine(const cv::Mat& smooth, const LinearLight& radiance, const Corners& rough,
                              const ScaleMarkerOptions& options) {
  const double longest = side_range(rough).second;
  const auto level = ink_and_skin(smooth, rough);
  if (!level) return std::nullopt;
  const auto [ink, skin] = *level;
  const double mid = 0.5 * (ink + skin);
  Corners current = rough;
  Refined result;
  for (int pass = 0; pass < 2; ++pass) {
    const double window = pass == 0 ? std::max(3.0, 0.15 * longest) : 2.5;
    const Eigen::Vector2d centre = centre_of(current);
    std::array<SideFit, 4> fits;
    for (std::size_t s = 0; s < 4; ++s) {
      const Eigen::Vector2d& a = current[s];
      const Eigen::Vector2d& b = current[(s + 1) % 4];
      Eigen::Vector2d outward = Eigen::Vector2d(-(b - a).y(), (b - a).x()).normalized();
      if (outward.dot(0.5 * (a + b) - centre) < 0.0) outward = -outward;
      const auto [side_ink, side_skin] = side_levels(smooth, a, b, outward, std::max(3.0, 0.12 * longest), ink, skin);
      fits[s] = fit_side(smooth, radiance, a, b, outward, window, side_ink, side_skin);
      // Which levels hold for a side half under a reflection, or dim only along part of
      // its length, the edge itself tells: the square's where they find more of it.
      if (side_ink != ink || side_skin != skin) {
        SideFit with_square_levels = fit_side(smooth, radiance, a, b, outward, window, ink, skin);
        if (with_square_levels.support > fits[s].support) fits[s] = std::move(with_square_levels);
      }
      if (fits[s].support < options.min_side_support) return std::nullopt;
    }
    make_opposite_sides_parallel(fits, options);
    std::array<Eigen::Vector3d, 4> lines;
    double support = 0.0, min_support = 1.0, rms = 0.0;
    for (std::size_t s = 0; s < 4; ++s) {
      lines[s] = fits[s].line;
      support += fits[s].support / 4.0;
      min_support = std::min(min_support, fits[s].support);
      rms += fits[s].rms * fits[s].rms / 4.0;
    }
    Corners next;
    for (std::size_t s = 0; s < 4; ++s) {
      const auto x = intersect(lines[(s + 3) % 4], lines[s]);
      if (!x || (*x - rough[s]).norm() > 0.4 * longest) return std::nullopt;
      next[s] = *x;
    }
    current = next;
    result.support = support;
    result.min_support = min_support;
    result.rms = std::sqrt(rms);
  }
  const auto [refined_shortest, refined_longest] = side_range(current);
  if (refined_shortest < options.min_side_px || refined_longest > 1.6 * refined_shortest) return std::nullopt;
  result.corners = current;
  result.ink = ink;
  result.skin = skin;
  const cv::Matx33d H = unit_square_homography(current);
  mean_over(smooth, H, 0.1, 0.9, 10, &result.ink_fill, mid);
  return result;
}

// Satellites around a square: dark blobs at a marker-like distance and size, in the
// square's frame (unit square, centre (0.5, 0.5)), on its diagonals or on its axes.
// Counts, for the better of the two layouts, the blobs that have one roughly opposite
// and agree in distance and size - four for a whole marker. The same blob seen at several
// erosion depths counts once.
int count_satellites(const cv::Matx33d& H, double square_area, double side, const std::vector<DarkBlob>& blobs,
                     const ScaleMarkerOptions& options) {
  const cv::Matx33d inverse = H.inv();
  const Eigen::Vector2d centre = map(H, 0.5, 0.5);
  const double reach = (options.max_satellite_distance * 1.5 + 1.0) * side;
  struct Satellite {
    Eigen::Vector2d offset;
    double area;
  };
  std::vector<Satellite> found;
  // `blobs` is sorted by x.
  const auto first = std::lower_bound(blobs.begin(), blobs.end(), centre.x() - reach,
                                      [](const DarkBlob& b, double x) { return b.centroid.x() < x; });
  for (auto it = first; it != blobs.end() && it->centroid.x() <= centre.x() + reach; ++it) {
    const DarkBlob& blob = *it;
    if ((blob.centroid - centre).squaredNorm() > reach * reach) continue;
    const double relative_area = blob.area / square_area;
    if (relative_area < options.min_satellite_area || relative_area > options.max_satellite_area) continue;
    const Eigen::Vector2d offset = map(inverse, blob.centroid.x(), blob.centroid.y()) - Eigen::Vector2d(0.5, 0.5);
    const double distance = offset.norm();
    if (distance < options.min_satellite_distance || distance > options.max_satellite_distance) continue;
    // The same blob at several depths: the shallowest (largest) estimate of its size.
    const auto seen = std::find_if(found.begin(), found.end(),
                                   [&](const Satellite& s) { return (s.offset - offset).norm() < 0.15 * distance; });
    if (seen == found.end()) {
      found.push_back({offset, relative_area});
    } else {
      seen->area = std::max(seen->area, relative_area);
    }
  }
  int best = 0;
  for (const double phase : {0.0, M_PI / 4.0}) {  // axes, diagonals
    std::vector<Satellite> layout;
    for (const Satellite& s : found) {
      const double off = std::remainder(std::atan2(s.offset.y(), s.offset.x()) - phase, M_PI / 2.0);
      if (std::abs(off) < 0.2) layout.push_back(s);
    }
    std::vector<Satellite> symmetric;
    for (const Satellite& a : layout) {
      if (std::any_of(layout.begin(), layout.end(), [&](const Satellite& b) {
            return (a.offset + b.offset).norm() < 0.25 * a.offset.norm();
          })) {
        symmetric.push_back(a);
      }
    }
    // One print: every satellite at about the same distance and of about the same size
    // (random dots near a dot cluster are not).
    for (const Satellite& reference : symmetric) {
      const int alike = static_cast<int>(std::count_if(symmetric.begin(), symmetric.end(), [&](const Satellite& s) {
        const double ratio = s.offset.norm() / reference.offset.norm();
        return ratio > 0.85 && ratio < 1.18 && s.area < 3.0 * reference.area && reference.area < 3.0 * s.area;
      }));
      best = std::max(best, std::min(alike, 4));
    }
  }
  return best;
}

// Satellites by their darkness where a layout puts them, for prints whose satellites
// the ink mask runs into skin furrows (dark skin) or glints cut: for each layout
// (diagonals, axes) and centre distance, the satellites whose middle is ink-dark and
// darker than a ring around it by a third of the ink/skin contrast. The best count.
int satellites_by_darkness(const cv::Mat& smooth, const cv::Matx33d& A, double ink, double skin,
                           const ScaleMarkerOptions& options) {
  const double contrast = skin - ink;
  auto mean_at = [&](double u, double v, double half) {
    double sum = 0.0;
    int n = 0;
    for (int i = -1; i <= 1; ++i) {
      for (int j = -1; j <= 1; ++j) {
        const double value = sample(smooth, map(A, u + i * half, v + j * half));
        if (std::isnan(value)) return std::nan("");
        if (i == 0 && j == 0 && half > 0.2) continue;  // ring: the 8 around only
        sum += value;
        ++n;
      }
    }
    return sum / n;
  };
  int best = 0;
  for (const double phase : {0.0, M_PI / 4.0}) {
    for (double d = options.min_satellite_distance; d <= options.max_satellite_distance; d += 0.04) {
      int dark = 0;
      for (int k = 0; k < 4; ++k) {
        const double angle = phase + k * M_PI / 2.0;
        const double u = 0.5 + d * std::cos(angle), v = 0.5 + d * std::sin(angle);
        const double inner = mean_at(u, v, 0.06), ring = mean_at(u, v, 0.38);
        if (!std::isnan(inner) && !std::isnan(ring) && inner < ink + 0.4 * contrast && ring - inner > contrast / 3.0) ++dark;
      }
      best = std::max(best, dark);
    }
  }
  return best;
}

// Fraction of ink-dark samples (below `mid`) around a square (unit frame of A), out to
// the satellites and beyond: a few hundredths on plain skin (the satellites, hairs), far
// more on a tattoo.
double ink_density_around(const cv::Mat& smooth, const cv::Matx33d& A, double mid) {
  int dark = 0, n = 0;
  for (int i = 0; i < 16; ++i) {
    for (int j = 0; j < 16; ++j) {
      const double u = -1.5 + 4.0 * (i + 0.5) / 16.0, v = -1.5 + 4.0 * (j + 0.5) / 16.0;
      if (u > -0.25 && u < 1.25 && v > -0.25 && v < 1.25) continue;
      const double w = sample(smooth, map(A, u, v));
      if (std::isnan(w)) continue;
      ++n;
      if (w < mid) ++dark;
    }
  }
  return n > 0 ? static_cast<double>(dark) / n : 0.0;
}

// Erosion depths tried (px): none, then doubling from 2 px up to a quarter of
// the largest square, and no deeper than the ink's deepest point.
std::vector<float> erosion_depths(const ScaleMarkerOptions& options, double deepest) {
  std::vector<float> depths = {0.0f};
  for (double t = 2.0; t <= std::min(0.25 * options.max_side_px, 0.8 * deepest); t *= 2.0) {
    depths.push_back(static_cast<float>(t));
  }
  return depths;
}

// Candidates and dark blobs of one ink mask, at every erosion depth.
void collect_candidates(const cv::Mat& dark, const ScaleMarkerOptions& options, std::vector<DarkBlob>* blobs,
                        std::vector<std::pair<Corners, float>>& candidates) {
  cv::Mat depth;
  cv::distanceTransform(dark, depth, cv::DIST_L2, cv::DIST_MASK_3);
  double deepest = 0.0;
  cv::minMaxLoc(depth, nullptr, &deepest);
  cv::Mat mask;
  for (const float t : erosion_depths(options, deepest)) {
    if (t == 0.0f) {
      mask = dark;
    } else {
      cv::compare(depth, t, mask, cv::CMP_GT);
    }
    std::vector<std::vector<cv::Point>> contours;
    std::vector<cv::Vec4i> hierarchy;
    cv::findContours(mask, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
    for (std::size_t c = 0; c < contours.size(); ++c) {
      if (hierarchy[c][3] >= 0) continue;  // a hole's outline
      const cv::Moments m = cv::moments(contours[c]);
      if (m.m00 < 2.0) continue;
      const double grown_side = std::sqrt(m.m00) + 2.0 * t;
      if (blobs != nullptr && quadrilateral_like(contours[c], m.m00)) {
        blobs->push_back({grown_side * grown_side, Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00)});
      }
      if (grown_side < 0.8 * options.min_side_px || grown_side > 1.2 * options.max_side_px || m.m00 < 16.0) continue;
      std::vector<cv::Point> hull, quad;
      cv::convexHull(contours[c], hull);
      cv::approxPolyDP(hull, quad, 0.06 * cv::arcLength(hull, true), true);
      if (quad.size() != 4 || !cv::isContourConvex(quad)) continue;
      if (m.m00 < 0.8 * cv::contourArea(quad)) continue;  // not a filled quadrilateral
      Corners eroded;
      for (std::size_t i = 0; i < 4; ++i) eroded[i] = Eigen::Vector2d(quad[i].x, quad[i].y);
      const auto rough = grow(eroded, t);
      if (!rough) continue;
      const auto [shortest, longest] = side_range(*rough);
      if (shortest < options.min_side_px || longest > options.max_side_px || longest > 1.6 * shortest) continue;
      candidates.emplace_back(*rough, t);
    }
  }
}

// Ink mask against the local skin level: pixels darker than 60% of the brightest grey
// (after averaging 4x4 blocks, which removes small glints) within about 22 px.
cv::Mat darker_than_local_skin(const cv::Mat& grey) {
  cv::Mat small, bright;
  cv::resize(grey, small, cv::Size((grey.cols + 3) / 4, (grey.rows + 3) / 4), 0, 0, cv::INTER_AREA);
  cv::dilate(small, bright, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(11, 11)));
  cv::blur(bright, bright, cv::Size(5, 5));
  cv::resize(bright, bright, grey.size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat grey16, threshold16, dark;
  bright.convertTo(threshold16, CV_16S, 0.6);
  grey.convertTo(grey16, CV_16S);
  cv::compare(grey16, threshold16, dark, cv::CMP_LT);
  return dark;
}

// The marker among the squares that passed as one: a square at a satellite's place of a
// larger one is that satellite (merged with tattoo ink into a square of its own, with
// the marker's other satellites and dots around it); of the rest, the most confident.
std::optional<ScaleMarkerDetection> choose_marker(const std::vector<ScaleMarkerDetection>& accepted,
                                                  const ScaleMarkerOptions& options) {
  std::optional<ScaleMarkerDetection> best;
  for (const ScaleMarkerDetection& d : accepted) {
    const bool satellite_of_another = std::any_of(accepted.begin(), accepted.end(), [&](const ScaleMarkerDetection& o) {
      const double distance = (o.centre - d.centre).norm() / o.side_px;
      return o.side_px > 1.2 * d.side_px && distance > 0.7 * options.min_satellite_distance &&
             distance < options.max_satellite_distance;
    });
    if (satellite_of_another) continue;
    if (!best || d.confidence > best->confidence) best = d;
  }
  return best;
}

}  // namespace

std::string ScaleMarkerOptions::check() const {
  if (!(min_satellite_area > 0.0 && max_satellite_area > min_satellite_area && max_satellite_area < 1.0))
    return "need 0 < min_satellite_area < max_satellite_area < 1";
  if (!(min_satellite_distance > 0.5 && max_satellite_distance > min_satellite_distance))
    return "need 0.5 < min_satellite_distance < max_satellite_distance";
  if (!(min_side_px >= 6.0 && max_side_px > min_side_px)) return "need 6 <= min_side_px < max_side_px";
  if (min_satellites < 0 || min_satellites > 4) return "min_satellites must be in [0, 4]";
  if (!(min_side_support > 0.0 && min_side_support <= 1.0)) return "min_side_support must be in (0, 1]";
  if (!(max_opposite_side_angle_deg > 0.0 && max_opposite_side_angle_deg < 45.0))
    return "max_opposite_side_angle_deg must be in (0, 45)";
  if (!(min_confidence >= 0.0 && min_confidence <= 1.0)) return "min_confidence must be in [0, 1]";
  if (!(camera_gamma == 0.0 || (camera_gamma >= 1.0 && camera_gamma <= 3.0)))
    return "camera_gamma must be 0 (from the edges) or in [1, 3]";
  return {};
}

double marker_corner_distance(const std::array<Eigen::Vector2d, 4>& a, const std::array<Eigen::Vector2d, 4>& b) {
  double best = std::numeric_limits<double>::infinity();
  for (int reverse = 0; reverse < 2; ++reverse) {
    for (int shift = 0; shift < 4; ++shift) {
      double worst = 0.0;
      for (int k = 0; k < 4; ++k) {
        const int j = reverse ? (shift - k + 8) % 4 : (shift + k) % 4;
        worst = std::max(worst, (a[static_cast<std::size_t>(k)] - b[static_cast<std::size_t>(j)]).norm());
      }
      best = std::min(best, worst);
    }
  }
  return best;
}

cv::Mat marker_grey(const cv::Mat& frame) {
  if (frame.channels() == 1) return frame;
  cv::Mat red;
  cv::extractChannel(frame, red, 2);
  return red;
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
  std::vector<DarkBlob> blobs;
  std::vector<std::pair<Corners, float>> candidates;
  collect_candidates(dark, options, &blobs, candidates);
  // Where ink is dense around the square (a tattoo's dots), the local mean falls to the
  // ink's own grey and the adaptive mask loses the square: ink against the local skin
  // level finds it.
  collect_candidates(darker_than_local_skin(grey), options, &blobs, candidates);

  std::sort(blobs.begin(), blobs.end(), [](const DarkBlob& a, const DarkBlob& b) { return a.centroid.x() < b.centroid.x(); });
  cv::Mat smooth;
  std::vector<ScaleMarkerDetection> accepted;
  std::vector<Eigen::Vector2d> verified;
  for (const auto& [rough, t] : candidates) {
    const double rough_side = std::sqrt(polygon_area(rough));
    // The same square found at several depths is verified once.
    const Eigen::Vector2d rough_centre = centre_of(rough);
    if (std::any_of(verified.begin(), verified.end(),
                    [&](const Eigen::Vector2d& v) { return (v - rough_centre).norm() < 0.1 * rough_side; })) {
      continue;
    }
    // Every candidate is refined before its satellites are looked for: in the rough
    // outline's frame, satellites that the mask merged with tattoo ink or that glints cut
    // are too far off their places to be found by darkness.
    if (smooth.empty()) {
      grey.convertTo(smooth, CV_32F);
      cv::GaussianBlur(smooth, smooth, cv::Size(0, 0), 1.0);
    }
    // Grey as it is is already smoothed in `smooth` (its scale does not move a slope's peak).
    const auto refined = refine(smooth,
                                options.camera_gamma == 1.0 ? LinearLight{smooth, Eigen::Vector2d::Zero()}
                                                            : linear_light_around(grey, rough, options.camera_gamma),
                                rough, options);
    if (!refined) continue;
    verified.push_back(rough_centre);
    if (refined->ink_fill < 0.6) continue;  // glints and reflections cover the rest
    // A side found on less than half its length needs the square filled with ink: the
    // sides of a cluster of dots are tangents to a few of them with skin between.
    if (refined->min_support < 0.45 && refined->ink_fill < 0.9) continue;
    if (max_corner_cosine(refined->corners) > 0.5) continue;  // a kite of dots, not a square seen obliquely
    const double area = polygon_area(refined->corners);
    // A satellite of a marker whose main square was missed looks like a marker itself,
    // with dots or the other satellites around it: the main square gives it away.
    const Eigen::Vector2d centre = centre_of(refined->corners);
    if (std::any_of(blobs.begin(), blobs.end(), [&](const DarkBlob& b) {
          // The main square is about 9 satellites large, its centre 4.2 satellite sides off.
          return b.area > 4.0 * area && b.area < 16.0 * area && (b.centroid - centre).squaredNorm() < 25.0 * area;
        })) {
    }
    const cv::Matx33d affine = unit_square_affine(refined->corners);
    const double density = ink_density_around(smooth, affine, 0.5 * (refined->ink + refined->skin));
    // On a tattoo, below three times the smallest side, the satellites are the size of
    // its dots and clusters of dots form small squares with satellites of their own.
    if (density > 0.15 && std::sqrt(area) < 3.0 * options.min_side_px) continue;
    int satellites = count_satellites(affine, area, std::sqrt(area), blobs, options);
    // By darkness only where the satellites are large enough not to be single dots.
    if (satellites < 4 && std::sqrt(area) >= 2.5 * options.min_side_px &&
        satellites_by_darkness(smooth, affine, refined->ink, refined->skin, options) == 4) {
      satellites = 4;
    }
    if (satellites < options.min_satellites) continue;
    const auto [shortest, longest] = side_range(refined->corners);
    const double contrast = std::clamp((refined->skin - refined->ink) / 60.0, 0.0, 1.0);
    const double confidence = (satellites / 4.0) * (0.4 + 0.6 * refined->support) * (0.6 + 0.4 * contrast) *
                              (0.6 + 0.4 * shortest / longest);
    if (confidence < options.min_confidence) continue;
    ScaleMarkerDetection detection;
    detection.corners = order_corners(refined->corners);
    detection.centre = centre_of(detection.corners);
    detection.satellites_found = satellites;
    detection.side_px = 0.0;
    for (std::size_t i = 0; i < 4; ++i) detection.side_px += 0.25 * (detection.corners[i] - detection.corners[(i + 1) % 4]).norm();
    detection.edge_support = refined->support;
    detection.edge_rms_px = refined->rms;
    detection.confidence = confidence;
    accepted.push_back(detection);
  }
  return choose_marker(accepted, options);
}

}  // namespace skinmap
