// The skin feature front end: grey conversion, CLAHE, SIFT, keypoint undistortion.
//
// Thread-safety: extract() may be called from several threads at once on one extractor.
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

#include "engine/camera/camera_model.h"
#include "engine/features/contrast_enhancement.h"
#include "engine/features/frame_features.h"
#include "engine/features/grey_conversion.h"

namespace skinmap {

struct SiftOptions {
  // Keep the strongest N keypoints (0: all). Bounds matching time on textured skin.
  int max_features = 0;
  int octave_layers = 3;
  // Lowe's thresholds: contrast (on [0,1] intensities, divided by octave_layers inside
  // OpenCV) and edge-response ratio.
  double contrast_threshold = 0.04;
  double edge_threshold = 10.0;
  double sigma = 1.6;
  // Analyse a copy scaled by this factor (1: full size). Keypoints are mapped back.
  double image_scale = 1.0;

  std::string check() const;
};

struct FeatureOptions {
  GreyChannel grey = GreyChannel::kY;
  ClaheOptions clahe;
  SiftOptions sift;
  // Ignore this many pixels at the image border (vignetting and distortion are worst there).
  int border_px = 8;

  std::string check() const;
};

class FeatureExtractor {
 public:
  // Throws Error(kInvalidArgument) naming the bad option.
  FeatureExtractor(FeatureOptions options, CameraModel camera);

  const FeatureOptions& options() const { return options_; }
  const CameraModel& camera() const { return camera_; }

  // Grey conversion and CLAHE only: the image SIFT sees.
  cv::Mat prepare(const cv::Mat& frame) const;
  FrameFeatures extract(const cv::Mat& frame) const;
  // Detection on an image already prepared.
  FrameFeatures extract_prepared(const cv::Mat& prepared) const;

 private:
  FeatureOptions options_;
  CameraModel camera_;
};

}  // namespace skinmap
