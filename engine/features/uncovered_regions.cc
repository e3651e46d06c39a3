#include "engine/features/uncovered_regions.h"

#include <algorithm>
#include <cmath>

namespace skinmap {
namespace {

struct Grid {
  int cell, cols, rows;
  Grid(cv::Size image, int cell_px)
      : cell(cell_px), cols((image.width + cell_px - 1) / cell_px), rows((image.height + cell_px - 1) / cell_px) {}
  std::size_t size() const { return static_cast<std::size_t>(cols * rows); }
  std::size_t index(int x, int y) const { return static_cast<std::size_t>(y * cols + x); }
};

// Runs of uncovered cells along each row, then runs with the same span in consecutive
// rows merged into one rectangle; in pixels, clipped to the image.
std::vector<cv::Rect> merge_cells(const std::vector<char>& uncovered, const Grid& g, cv::Size image,
                                  double whole_image_fraction) {
  std::vector<cv::Rect> open, done;
  for (int y = 0; y < g.rows; ++y) {
    std::vector<cv::Rect> next;
    for (int x = 0; x < g.cols;) {
      if (!uncovered[g.index(x, y)]) {
        ++x;
        continue;
      }
      const int start = x;
      while (x < g.cols && uncovered[g.index(x, y)]) ++x;
      cv::Rect run(start, y, x - start, 1);
      const auto same = std::find_if(open.begin(), open.end(), [&](const cv::Rect& r) { return r.x == run.x && r.width == run.width; });
      if (same != open.end()) {
        run = cv::Rect(same->x, same->y, same->width, same->height + 1);
        open.erase(same);
      }
      next.push_back(run);
    }
    done.insert(done.end(), open.begin(), open.end());
    open = std::move(next);
  }
  done.insert(done.end(), open.begin(), open.end());
  std::sort(done.begin(), done.end(), [](const cv::Rect& a, const cv::Rect& b) { return a.y != b.y ? a.y < b.y : a.x < b.x; });
  const cv::Rect whole(0, 0, image.width, image.height);
  for (cv::Rect& r : done) r = cv::Rect(r.x * g.cell, r.y * g.cell, r.width * g.cell, r.height * g.cell) & whole;
  if (area_fraction(done, image) > whole_image_fraction) return {whole};
  return done;
}

}  // namespace

std::string UncoveredRegionOptions::check() const {
  if (cell_px < 8 || cell_px > 1024) return "cell_px must be in [8, 1024]";
  if (min_tracks_per_cell < 1) return "min_tracks_per_cell must be at least 1";
  if (!(lost_fraction > 0.0 && lost_fraction <= 1.0)) return "lost_fraction must be in (0, 1]";
  if (!(whole_image_fraction > 0.0 && whole_image_fraction <= 1.0)) return "whole_image_fraction must be in (0, 1]";
  return {};
}

std::vector<int> cell_counts(const std::vector<cv::Point2f>& tracks, cv::Size image, const UncoveredRegionOptions& options) {
  const Grid g(image, options.cell_px);
  std::vector<int> count(g.size(), 0);
  for (const cv::Point2f& p : tracks) {
    const int x = std::clamp(static_cast<int>(p.x) / g.cell, 0, g.cols - 1);
    const int y = std::clamp(static_cast<int>(p.y) / g.cell, 0, g.rows - 1);
    ++count[g.index(x, y)];
  }
  return count;
}

std::vector<cv::Rect> uncovered_regions(const std::vector<cv::Point2f>& tracks, cv::Size image,
                                        const UncoveredRegionOptions& options) {
  const Grid g(image, options.cell_px);
  const std::vector<int> count = cell_counts(tracks, image, options);
  std::vector<char> uncovered(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) uncovered[i] = count[i] < options.min_tracks_per_cell;
  return merge_cells(uncovered, g, image, options.whole_image_fraction);
}

std::vector<cv::Rect> uncovered_regions(const std::vector<cv::Point2f>& tracks, cv::Size image,
                                        const std::vector<int>& keyframe_counts, cv::Point2f shift,
                                        const UncoveredRegionOptions& options) {
  const Grid g(image, options.cell_px);
  if (keyframe_counts.size() != g.size()) return uncovered_regions(tracks, image, options);
  const std::vector<int> count = cell_counts(tracks, image, options);
  std::vector<char> uncovered(g.size());
  for (int y = 0; y < g.rows; ++y) {
    for (int x = 0; x < g.cols; ++x) {
      // Where this cell's skin was in the keyframe (its centre, moved back).
      const cv::Rect cell = cv::Rect(x * g.cell, y * g.cell, g.cell, g.cell) & cv::Rect(0, 0, image.width, image.height);
      const float sx = static_cast<float>(cell.x + cell.width * 0.5) - shift.x;
      const float sy = static_cast<float>(cell.y + cell.height * 0.5) - shift.y;
      if (sx < 0 || sy < 0 || sx >= image.width || sy >= image.height) {
        uncovered[g.index(x, y)] = 1;  // new skin
        continue;
      }
      const int held = keyframe_counts[g.index(static_cast<int>(sx) / g.cell, static_cast<int>(sy) / g.cell)];
      uncovered[g.index(x, y)] = count[g.index(x, y)] < std::ceil(options.lost_fraction * held);
    }
  }
  return merge_cells(uncovered, g, image, options.whole_image_fraction);
}

double area_fraction(const std::vector<cv::Rect>& regions, cv::Size image) {
  double area = 0.0;
  for (const cv::Rect& r : regions) area += r.area();
  return image.area() > 0 ? area / image.area() : 0.0;
}

}  // namespace skinmap
