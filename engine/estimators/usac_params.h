// RansacOptions in OpenCV's USAC form (internal to the estimators: it pulls in calib3d).
#pragma once

#include <opencv2/calib3d.hpp>

#include "engine/estimators/ransac_options.h"

namespace skinmap {

// Single-threaded, uniformly sampled and seeded, so the same input gives the same model.
inline cv::UsacParams usac_params(const RansacOptions& options, cv::ScoreMethod score, cv::LocalOptimMethod local) {
  cv::UsacParams usac;
  usac.threshold = options.threshold_px;
  usac.confidence = options.confidence;
  usac.maxIterations = options.max_iterations;
  usac.randomGeneratorState = options.seed;
  usac.sampler = cv::SAMPLING_UNIFORM;
  usac.score = score;
  usac.loMethod = local;
  usac.isParallel = false;
  return usac;
}

}  // namespace skinmap
