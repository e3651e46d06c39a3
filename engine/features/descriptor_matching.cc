#include "engine/features/descriptor_matching.h"

#include <opencv2/features2d.hpp>

#include "engine/core/error.h"

namespace skinmap {

std::string MatchOptions::check() const {
  if (!(ratio > 0.0 && ratio <= 1.0)) return "ratio must be in (0, 1]";
  return {};
}

std::vector<cv::DMatch> match_descriptors(const cv::Mat& query, const cv::Mat& train, const MatchOptions& options) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "match descriptors", "MatchOptions", bad);
  }
  std::vector<cv::DMatch> matches;
  if (query.rows < 1 || train.rows < 2) return matches;
  if (query.cols != train.cols || query.type() != train.type()) {
    throw Error(ErrorKind::kInvalidArgument, "match descriptors", "descriptors",
                "the two sets differ in length or type");
  }
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> forward;
  matcher.knnMatch(query, train, forward, 2);
  std::vector<int> backward_best;
  if (options.mutual) {
    std::vector<cv::DMatch> backward;
    matcher.match(train, query, backward);
    backward_best.assign(static_cast<std::size_t>(train.rows), -1);
    for (const cv::DMatch& m : backward) backward_best[static_cast<std::size_t>(m.queryIdx)] = m.trainIdx;
  }
  for (const auto& pair : forward) {
    if (pair.size() < 2 || pair[0].distance >= options.ratio * pair[1].distance) continue;
    if (options.mutual && backward_best[static_cast<std::size_t>(pair[0].trainIdx)] != pair[0].queryIdx) continue;
    matches.push_back(pair[0]);
  }
  return matches;
}

}  // namespace skinmap
