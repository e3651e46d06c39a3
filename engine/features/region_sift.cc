#include "engine/features/region_sift.h"

#include <cmath>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/features/keypoint_order.h"

namespace skinmap {

FrameFeatures sift_in_regions(const cv::Mat& prepared, const std::vector<cv::Rect>& regions, const SiftOptions& s,
                              int border_px, int margin_px) {
  const cv::Rect inner = cv::Rect(border_px, border_px, prepared.cols - 2 * border_px, prepared.rows - 2 * border_px) &
                         cv::Rect(0, 0, prepared.cols, prepared.rows);
  std::vector<cv::KeyPoint> keypoints;
  std::vector<cv::Mat> descriptor_blocks;
  const cv::Ptr<cv::SIFT> sift = cv::SIFT::create(0, s.octave_layers, s.contrast_threshold, s.edge_threshold, s.sigma);
  for (const cv::Rect& region : regions) {
    const cv::Rect core = region & inner;
    if (core.empty()) continue;
    const cv::Rect crop = cv::Rect(core.x - margin_px, core.y - margin_px, core.width + 2 * margin_px,
                                   core.height + 2 * margin_px) &
                          cv::Rect(0, 0, prepared.cols, prepared.rows);
    cv::Mat image = prepared(crop);
    if (s.image_scale != 1.0) cv::resize(image, image, cv::Size(), s.image_scale, s.image_scale, cv::INTER_AREA);
    // The mask keeps the core's points only, before they are described: descriptors
    // are much of SIFT's cost on CLAHE skin, and the margin's points belong to other
    // rectangles or to the border.
    cv::Mat mask(image.size(), CV_8U, cv::Scalar(0));
    const cv::Rect core_in_crop(core.x - crop.x, core.y - crop.y, core.width, core.height);
    const cv::Rect scaled(cv::Point(static_cast<int>(std::ceil(core_in_crop.x * s.image_scale)),
                                    static_cast<int>(std::ceil(core_in_crop.y * s.image_scale))),
                          cv::Point(static_cast<int>(std::ceil(core_in_crop.br().x * s.image_scale)),
                                    static_cast<int>(std::ceil(core_in_crop.br().y * s.image_scale))));
    mask(scaled & cv::Rect(0, 0, image.cols, image.rows)).setTo(255);
    std::vector<cv::KeyPoint> kept;
    cv::Mat descriptors;
    sift->detectAndCompute(image, mask, kept, descriptors);
    if (kept.empty()) continue;
    for (cv::KeyPoint& k : kept) {
      k.pt.x = static_cast<float>((k.pt.x + 0.5) / s.image_scale - 0.5) + static_cast<float>(crop.x);
      k.pt.y = static_cast<float>((k.pt.y + 0.5) / s.image_scale - 0.5) + static_cast<float>(crop.y);
      k.size = static_cast<float>(k.size / s.image_scale);
    }
    keypoints.insert(keypoints.end(), kept.begin(), kept.end());
    descriptor_blocks.push_back(descriptors);
  }
  FrameFeatures features;
  features.descriptors.create(0, 128, CV_32F);  // the shape SIFT's descriptors have
  if (keypoints.empty()) return features;
  cv::Mat all;
  cv::vconcat(descriptor_blocks, all);
  // Not in the rectangles' order: as whole-image SIFT gives them.
  std::vector<int> order = strongest_first(keypoints);
  if (s.max_features > 0 && order.size() > static_cast<std::size_t>(s.max_features)) order.resize(static_cast<std::size_t>(s.max_features));
  features.keypoints.reserve(order.size());
  features.descriptors.create(static_cast<int>(order.size()), all.cols, all.type());
  for (std::size_t i = 0; i < order.size(); ++i) {
    features.keypoints.push_back(keypoints[static_cast<std::size_t>(order[i])]);
    all.row(order[i]).copyTo(features.descriptors.row(static_cast<int>(i)));
  }
  return features;
}

}  // namespace skinmap
