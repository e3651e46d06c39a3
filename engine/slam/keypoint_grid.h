// Keypoints bucketed by ideal pixel position, for window queries in guided searches.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>

namespace skinmap {

class KeypointGrid {
 public:
  // `members` are the indices into `pixels` to hold; all of them when empty.
  KeypointGrid(const std::vector<Eigen::Vector2d>& pixels, double cell, const std::vector<int>& members = {})
      : cell_(cell) {
    std::vector<int> all;
    const std::vector<int>* held = &members;
    if (members.empty()) {
      all.resize(pixels.size());
      for (std::size_t i = 0; i < pixels.size(); ++i) all[i] = static_cast<int>(i);
      held = &all;
    }
    double max_x = 1.0, max_y = 1.0, min_x = 0.0, min_y = 0.0;
    for (int i : *held) {
      const Eigen::Vector2d& p = pixels[static_cast<std::size_t>(i)];
      max_x = std::max(max_x, p.x());
      max_y = std::max(max_y, p.y());
      min_x = std::min(min_x, p.x());
      min_y = std::min(min_y, p.y());
    }
    origin_ = Eigen::Vector2d(min_x, min_y);
    cols_ = static_cast<int>((max_x - min_x) / cell_) + 1;
    rows_ = static_cast<int>((max_y - min_y) / cell_) + 1;
    cells_.resize(static_cast<std::size_t>(cols_ * rows_));
    for (int i : *held) cells_[static_cast<std::size_t>(index(pixels[static_cast<std::size_t>(i)]))].push_back(i);
  }

  // Visits every held keypoint in the cells overlapping the square of half side
  // `radius` around `centre` (callers check the exact distance).
  template <typename Visit>
  void for_each_near(const Eigen::Vector2d& centre, double radius, Visit&& visit) const {
    const int c0 = std::max(0, static_cast<int>(std::floor((centre.x() - radius - origin_.x()) / cell_)));
    const int c1 = std::min(cols_ - 1, static_cast<int>(std::floor((centre.x() + radius - origin_.x()) / cell_)));
    const int r0 = std::max(0, static_cast<int>(std::floor((centre.y() - radius - origin_.y()) / cell_)));
    const int r1 = std::min(rows_ - 1, static_cast<int>(std::floor((centre.y() + radius - origin_.y()) / cell_)));
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        for (int i : cells_[static_cast<std::size_t>(r * cols_ + c)]) visit(i);
      }
    }
  }

 private:
  int index(const Eigen::Vector2d& p) const {
    const int c = std::clamp(static_cast<int>((p.x() - origin_.x()) / cell_), 0, cols_ - 1);
    const int r = std::clamp(static_cast<int>((p.y() - origin_.y()) / cell_), 0, rows_ - 1);
    return r * cols_ + c;
  }
  double cell_;
  Eigen::Vector2d origin_;
  int cols_ = 1, rows_ = 1;
  std::vector<std::vector<int>> cells_;
};

}  // namespace skinmap
