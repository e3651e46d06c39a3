// The thesis' feature-quality study (3.2.1, 3.2.2; figures 3-4 and 3-6): over frame
// pairs at a fixed spacing, how many SIFT correspondences, how many five-point RANSAC
// inliers at 2 px, and the inlier ratio, per grey channel and with or without CLAHE.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/core/progress.h"
#include "engine/features/descriptor_matching.h"
#include "engine/features/feature_extractor.h"
#include "engine/io/camera_frame_source.h"
#include "engine/estimators/ransac_options.h"

namespace skinmap {

struct FeatureStudyOptions {
  std::vector<GreyChannel> channels = {GreyChannel::kY, GreyChannel::kI, GreyChannel::kQ, GreyChannel::kR,
                                       GreyChannel::kG, GreyChannel::kB, GreyChannel::kH, GreyChannel::kS,
                                       GreyChannel::kV};
  bool with_and_without_clahe = true;
  int pair_step = 5;  // frames between the two frames of a pair
  int max_pairs = 10;  // the thesis used ten pairs 5 mm apart
  FeatureOptions features;
  MatchOptions matching;
  RansacOptions ransac;  // threshold 2 px as in the thesis

  std::string check() const;
};

struct FeatureStudyRow {
  GreyChannel channel = GreyChannel::kY;
  bool clahe = true;
  int pairs = 0;
  double matches_mean = 0.0, matches_std = 0.0;
  double inliers_mean = 0.0, inliers_std = 0.0;
  double ratio_mean = 0.0, ratio_std = 0.0;
};

std::vector<FeatureStudyRow> run_feature_study(CameraFrameSource& frames, const CameraModel& camera,
                                               const FeatureStudyOptions& options, Progress& progress);

nlohmann::json feature_study_to_json(const std::vector<FeatureStudyRow>& rows);
std::string feature_study_table(const std::vector<FeatureStudyRow>& rows);  // markdown
// Bar charts of matches, inliers and inlier ratio per channel, CLAHE on and off.
cv::Mat feature_study_plot(const std::vector<FeatureStudyRow>& rows);

}  // namespace skinmap
