// Matching SIFT descriptors between two frames: nearest neighbour with Lowe's ratio
// test and, optionally, a mutual (cross) check.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace skinmap {

struct MatchOptions {
  // Accept a match when its distance is below ratio x the second-best distance.
  double ratio = 0.8;
  // Also require that the match is the best in the other direction.
  bool mutual = true;

  std::string check() const;
};

// Matches from `query` rows to `train` rows (CV_32F descriptors), sorted by query index.
std::vector<cv::DMatch> match_descriptors(const cv::Mat& query, const cv::Mat& train, const MatchOptions& options);

}  // namespace skinmap
