#include "engine/calibration/wall_line_extraction.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/core/format.h"

namespace skinmap {
namespace {

struct Candidate {
  int column_index = 0;
  double column = 0.0, row = 0.0, strength = 0.0;
};

struct LineFit {
  double intercept = 0.0, slope = 0.0, score = 0.0;
  std::vector<const Candidate*> support;  // at most one per column
};

double robust_threshold(const cv::Mat& smooth, double sigmas) {
  std::vector<float> values(smooth.begin<float>(), smooth.end<float>());
  auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  const float median = *mid;
  for (float& v : values) v = std::abs(v - median);
  std::nth_element(values.begin(), mid, values.end());
  return median + sigmas * std::max(1.0, 1.4826 * *mid);
}

// The strongest local maxima of each sampled column, refined by a parabola.
std::vector<Candidate> column_candidates(const cv::Mat& smooth, const WallLineOptions& o, double threshold,
                                         int* columns) {
  std::vector<Candidate> out;
  int index = 0;
  for (int c = o.column_step / 2; c < smooth.cols; c += o.column_step, ++index) {
    std::vector<Candidate> column;
    for (int r = std::max(1, o.top_margin_px); r + 1 < smooth.rows; ++r) {
      const float a = smooth.at<float>(r - 1, c), b = smooth.at<float>(r, c), d = smooth.at<float>(r + 1, c);
      if (!(b > a && b >= d && b > threshold)) continue;
      const double curvature = a - 2.0 * b + d;
      const double offset = curvature < 0 ? std::clamp(0.5 * (a - d) / curvature, -0.5, 0.5) : 0.0;
      column.push_back({index, static_cast<double>(c), r + offset, b});
    }
    std::sort(column.begin(), column.end(), [](const Candidate& x, const Candidate& y) { return x.strength > y.strength; });
    if (static_cast<int>(column.size()) > o.candidates_per_column) column.resize(static_cast<std::size_t>(o.candidates_per_column));
    out.insert(out.end(), column.begin(), column.end());
  }
  *columns = index;
  return out;
}

// For each column, the strongest candidate within the band of the line.
LineFit score_line(double intercept, double slope, const std::vector<const Candidate*>& pool, double band) {
  LineFit fit{intercept, slope, 0.0, {}};
  std::vector<const Candidate*> best_per_column;
  for (const Candidate* c : pool) {
    if (std::abs(c->row - (intercept + slope * c->column)) > band) continue;
    if (!fit.support.empty() && fit.support.back()->column_index == c->column_index) {
      if (c->strength > fit.support.back()->strength) fit.support.back() = c;
    } else {
      fit.support.push_back(c);
    }
  }
  for (const Candidate* c : fit.support) fit.score += c->strength;
  return fit;
}

bool least_squares(const std::vector<const Candidate*>& points, double* intercept, double* slope) {
  if (points.size() < 2) return false;
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const Candidate* p : points) {
    n += 1;
    sx += p->column;
    sy += p->row;
    sxx += p->column * p->column;
    sxy += p->column * p->row;
  }
  const double det = n * sxx - sx * sx;
  if (std::abs(det) < 1e-9) return false;
  *slope = (n * sxy - sx * sy) / det;
  *intercept = (sy - *slope * sx) / n;
  return true;
}

// RANSAC over candidate pairs from different columns, then least-squares refinement
// on the support. Pool candidates are ordered by column index.
LineFit best_line(const std::vector<const Candidate*>& pool, const WallLineOptions& o, std::mt19937& rng) {
  LineFit best;
  if (pool.size() < 2) return best;
  std::uniform_int_distribution<std::size_t> pick(0, pool.size() - 1);
  for (int it = 0; it < o.ransac_iterations; ++it) {
    const Candidate* a = pool[pick(rng)];
    const Candidate* b = pool[pick(rng)];
    if (a->column_index == b->column_index) continue;
    const double slope = (b->row - a->row) / (b->column - a->column);
    if (std::abs(slope) > 1.0) continue;  // steeper than 45 degrees: the echo would be too weak anyway
    LineFit fit = score_line(a->row - slope * a->column, slope, pool, o.inlier_band_px);
    if (fit.score > best.score) best = std::move(fit);
  }
  for (int refine = 0; refine < 3 && best.support.size() >= 2; ++refine) {
    double intercept = best.intercept, slope = best.slope;
    if (!least_squares(best.support, &intercept, &slope)) break;
    best = score_line(intercept, slope, pool, o.inlier_band_px);
  }
  return best;
}

double mean_strength(const LineFit& fit) {
  return fit.support.empty() ? 0.0 : fit.score / static_cast<double>(fit.support.size());
}

}  // namespace

std::string WallLineOptions::check() const {
  if (column_step < 1) return "column_step must be at least 1";
  if (!(lateral_smoothing_px >= 0 && axial_smoothing_px >= 0)) return "smoothing must not be negative";
  if (top_margin_px < 0) return "top_margin_px must not be negative";
  if (candidates_per_column < 1) return "candidates_per_column must be at least 1";
  if (!(min_peak_sigmas > 0)) return "min_peak_sigmas must be positive";
  if (!(inlier_band_px > 0)) return "inlier_band_px must be positive";
  if (!(min_coverage > 0 && min_coverage <= 1)) return "min_coverage must be in (0, 1]";
  if (!(max_rms_px > 0)) return "max_rms_px must be positive";
  if (!(ambiguous_support_ratio > 0 && ambiguous_strength_ratio > 0)) return "ambiguity ratios must be positive";
  if (ransac_iterations < 1) return "ransac_iterations must be at least 1";
  return {};
}

WallLine extract_wall_line(const cv::Mat& image, const WallLineOptions& o) {
  if (const std::string bad = o.check(); !bad.empty()) throw Error(ErrorKind::kInvalidArgument, "extract wall line", "options", bad);
  if (image.empty() || image.type() != CV_8UC1) {
    throw Error(ErrorKind::kInvalidArgument, "extract wall line", "image", "need a non-empty 8-bit grey image");
  }
  cv::Mat smooth;
  image.convertTo(smooth, CV_32F);
  if (o.lateral_smoothing_px > 0 || o.axial_smoothing_px > 0) {
    cv::GaussianBlur(smooth, smooth, cv::Size(0, 0), std::max(1e-3, o.lateral_smoothing_px),
                     std::max(1e-3, o.axial_smoothing_px), cv::BORDER_REFLECT);
  }
  WallLine line;
  int columns = 0;
  const std::vector<Candidate> candidates = column_candidates(smooth, o, robust_threshold(smooth, o.min_peak_sigmas), &columns);
  std::vector<const Candidate*> pool;
  for (const Candidate& c : candidates) pool.push_back(&c);
  std::mt19937 rng(o.seed);
  const LineFit wall = best_line(pool, o, rng);
  line.coverage = columns > 0 ? static_cast<double>(wall.support.size()) / columns : 0.0;
  if (line.coverage < o.min_coverage) {
    line.reason = "no bright line crosses enough of the image (" + format_number(100.0 * line.coverage) +
                  "% of the columns, " + format_number(100.0 * o.min_coverage) + "% needed)";
    return line;
  }
  line.intercept_px = wall.intercept;
  line.slope = wall.slope;
  line.mean_strength = mean_strength(wall);
  double sum2 = 0.0;
  line.first_column = 1e300;
  line.last_column = -1e300;
  for (const Candidate* c : wall.support) {
    const double d = c->row - (wall.intercept + wall.slope * c->column);
    sum2 += d * d;
    line.points.emplace_back(c->column, c->row);
    line.first_column = std::min(line.first_column, c->column);
    line.last_column = std::max(line.last_column, c->column);
  }
  line.rms_px = std::sqrt(sum2 / static_cast<double>(wall.support.size()));
  if (line.rms_px > o.max_rms_px) {
    line.reason = "the line's peaks scatter by " + format_number(line.rms_px) + " px RMS (over " +
                  format_number(o.max_rms_px) + " px): not one straight wall";
    return line;
  }
  // Rival line: the best one among candidates well away from the wall.
  std::vector<const Candidate*> rest;
  for (const Candidate* c : pool) {
    if (std::abs(c->row - (wall.intercept + wall.slope * c->column)) > 3.0 * o.inlier_band_px) rest.push_back(c);
  }
  const LineFit rival = best_line(rest, o, rng);
  if (rival.support.size() >= o.ambiguous_support_ratio * static_cast<double>(wall.support.size()) &&
      mean_strength(rival) >= o.ambiguous_strength_ratio * line.mean_strength) {
    line.reason = "two lines of similar strength (the second at row " +
                  format_number(rival.intercept + rival.slope * 0.5 * image.cols) + " mid-image, " +
                  format_number(100.0 * mean_strength(rival) / line.mean_strength) + "% as bright): ambiguous";
    return line;
  }
  line.found = true;
  return line;
}

}  // namespace skinmap
