// Options shared by the RANSAC estimators (homography, essential matrix, PnP).
#pragma once

#include <string>

namespace skinmap {

struct RansacOptions {
  // Inlier threshold in pixels (the thesis used 2 px for the five-point algorithm).
  double threshold_px = 2.0;
  // Probability that at least one sample is all inliers; sets the adaptive sample count.
  double confidence = 0.999;
  int max_iterations = 10000;
  // Seed of the sampler, so the same input always gives the same estimate.
  int seed = 0;

  std::string check() const;
};

}  // namespace skinmap
