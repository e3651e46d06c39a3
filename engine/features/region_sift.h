// SIFT on rectangles of a prepared (grey, CLAHE) image, each searched with a margin of
// context around it so its points and descriptors match what SIFT on the whole image
// finds there; points are kept only inside their rectangle and the image's border.
//
// Thread-safety: a pure function; OpenCV's SIFT object is made per call.
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

#include "engine/features/feature_extractor.h"
#include "engine/features/frame_features.h"

namespace skinmap {

// Keypoints in full-image pixels, strongest first (as FeatureExtractor orders them),
// with descriptors; `undistorted` is left empty for the caller. `margin_px` of image
// around each rectangle is analysed too (SIFT's blur and descriptor windows reach that
// far). With sift.max_features, the strongest of all rectangles are kept.
FrameFeatures sift_in_regions(const cv::Mat& prepared, const std::vector<cv::Rect>& regions, const SiftOptions& sift,
                              int border_px, int margin_px);

}  // namespace skinmap
