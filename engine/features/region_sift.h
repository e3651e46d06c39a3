// SIFT on rectangles of a prepared (grey, CLAHE) image, each searched with a margin of
// context around it so its points and descriptors match what SIFT on the whole image
// finds there; points are kept only inside their rectangle and the image's border.
//
// Detection and description are separate steps: on CLAHE skin a 640x480 frame holds
// thousands of SIFT points and describing them costs about three times detecting them,
// while a tracker keeps a few hundred. Detect, choose, then describe only the chosen.
//
// Thread-safety: pure functions; OpenCV's SIFT object is made per call.
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

#include "engine/features/feature_extractor.h"
#include "engine/features/frame_features.h"

namespace skinmap {

// SIFT points found in rectangles, not yet described.
struct RegionKeypoints {
  // Full-image pixels, strongest first (as FeatureExtractor orders them); with
  // sift.max_features, the strongest of all rectangles.
  std::vector<cv::KeyPoint> keypoints;
  // Per keypoint: the analysed crop it came from (index into `crops`) and the point as
  // SIFT found it there (crop pixels, scaled), which is what describing it needs.
  std::vector<int> crop_index;
  std::vector<cv::KeyPoint> in_crop;
  std::vector<cv::Rect> crops;  // image rectangles analysed (a region and its margin)
  // One row per keypoint when detection described them all in the same pass; empty
  // otherwise.
  cv::Mat descriptors;

  std::size_t size() const { return keypoints.size(); }
};

// Detection, and with `describe_all` description of every point in the same pass
// (one Gaussian pyramid per crop instead of two: cheaper when most points are kept).
// `margin_px` of image around each rectangle is analysed too (SIFT's blur and
// descriptor windows reach that far).
RegionKeypoints detect_sift_in_regions(const cv::Mat& prepared, const std::vector<cv::Rect>& regions,
                                       const SiftOptions& sift, int border_px, int margin_px,
                                       bool describe_all = false);

// Descriptors (one CV_32F row of 128 per index, in `chosen`'s order) of the chosen
// detected points, each computed on the crop it was detected in: those detection and
// description in one pass give (close only in a crop without a point of SIFT's
// upsampled octave, whose pyramid then starts an octave higher). Costs one Gaussian pyramid per crop
// holding a chosen point plus a descriptor per point, or nothing but copies when
// detection described them all. Throws
// Error(kInvalidArgument) for an index outside `detected`.
cv::Mat describe_sift_points(const cv::Mat& prepared, const RegionKeypoints& detected, const std::vector<int>& chosen,
                             const SiftOptions& sift);

// Both steps for every point: keypoints strongest first with descriptors;
// `undistorted` is left empty for the caller.
FrameFeatures sift_in_regions(const cv::Mat& prepared, const std::vector<cv::Rect>& regions, const SiftOptions& sift,
                              int border_px, int margin_px);

}  // namespace skinmap
