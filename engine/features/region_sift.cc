#include "engine/features/region_sift.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/features/keypoint_order.h"

namespace skinmap {
namespace {

cv::Ptr<cv::SIFT> make_sift(const SiftOptions& s) {
  return cv::SIFT::create(0, s.octave_layers, s.contrast_threshold, s.edge_threshold, s.sigma);
}

// The image SIFT analyses for a crop: the crop itself, scaled by image_scale.
cv::Mat analysed(const cv::Mat& prepared, const cv::Rect& crop, const SiftOptions& s) {
  cv::Mat image = prepared(crop);
  if (s.image_scale != 1.0) cv::resize(image, image, cv::Size(), s.image_scale, s.image_scale, cv::INTER_AREA);
  return image;
}

}  // namespace

RegionKeypoints detect_sift_in_regions(const cv::Mat& prepared, const std::vector<cv::Rect>& regions,
                                       const SiftOptions& s, int border_px, int margin_px, bool describe_all) {
  const cv::Rect inner = cv::Rect(border_px, border_px, prepared.cols - 2 * border_px, prepared.rows - 2 * border_px) &
                         cv::Rect(0, 0, prepared.cols, prepared.rows);
  RegionKeypoints found;
  std::vector<cv::KeyPoint> keypoints, in_crop;
  std::vector<int> crop_index;
  std::vector<cv::Mat> blocks;
  const cv::Ptr<cv::SIFT> sift = make_sift(s);
  for (const cv::Rect& region : regions) {
    const cv::Rect core = region & inner;
    if (core.empty()) continue;
    const cv::Rect crop = cv::Rect(core.x - margin_px, core.y - margin_px, core.width + 2 * margin_px,
                                   core.height + 2 * margin_px) &
                          cv::Rect(0, 0, prepared.cols, prepared.rows);
    const cv::Mat image = analysed(prepared, crop, s);
    // The mask keeps the core's points only: the margin's belong to other rectangles
    // or to the border.
    cv::Mat mask(image.size(), CV_8U, cv::Scalar(0));
    const cv::Rect core_in_crop(core.x - crop.x, core.y - crop.y, core.width, core.height);
    const cv::Rect scaled(cv::Point(static_cast<int>(std::ceil(core_in_crop.x * s.image_scale)),
                                    static_cast<int>(std::ceil(core_in_crop.y * s.image_scale))),
                          cv::Point(static_cast<int>(std::ceil(core_in_crop.br().x * s.image_scale)),
                                    static_cast<int>(std::ceil(core_in_crop.br().y * s.image_scale))));
    mask(scaled & cv::Rect(0, 0, image.cols, image.rows)).setTo(255);
    std::vector<cv::KeyPoint> points;
    cv::Mat block;
    if (describe_all) sift->detectAndCompute(image, mask, points, block);
    else sift->detect(image, points, mask);
    if (points.empty()) continue;
    if (describe_all) blocks.push_back(block);
    const int index = static_cast<int>(found.crops.size());
    found.crops.push_back(crop);
    for (const cv::KeyPoint& p : points) {
      cv::KeyPoint k = p;
      k.pt.x = static_cast<float>((k.pt.x + 0.5) / s.image_scale - 0.5) + static_cast<float>(crop.x);
      k.pt.y = static_cast<float>((k.pt.y + 0.5) / s.image_scale - 0.5) + static_cast<float>(crop.y);
      k.size = static_cast<float>(k.size / s.image_scale);
      keypoints.push_back(k);
      in_crop.push_back(p);
      crop_index.push_back(index);
    }
  }
  // Not in the rectangles' order: as whole-image SIFT gives them.
  std::vector<int> order = strongest_first(keypoints);
  if (s.max_features > 0 && order.size() > static_cast<std::size_t>(s.max_features)) order.resize(static_cast<std::size_t>(s.max_features));
  found.keypoints.reserve(order.size());
  found.in_crop.reserve(order.size());
  found.crop_index.reserve(order.size());
  cv::Mat all;
  if (describe_all && !blocks.empty()) {
    cv::vconcat(blocks, all);
    found.descriptors.create(static_cast<int>(order.size()), all.cols, all.type());
  }
  for (std::size_t r = 0; r < order.size(); ++r) {
    const std::size_t u = static_cast<std::size_t>(order[r]);
    found.keypoints.push_back(keypoints[u]);
    found.in_crop.push_back(in_crop[u]);
    found.crop_index.push_back(crop_index[u]);
    if (!all.empty()) all.row(order[r]).copyTo(found.descriptors.row(static_cast<int>(r)));
  }
  return found;
}

cv::Mat describe_sift_points(const cv::Mat& prepared, const RegionKeypoints& detected, const std::vector<int>& chosen,
                             const SiftOptions& s) {
  cv::Mat descriptors(static_cast<int>(chosen.size()), 128, CV_32F);
  std::vector<std::vector<int>> rows_of_crop(detected.crops.size());
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    if (chosen[r] < 0 || static_cast<std::size_t>(chosen[r]) >= detected.size()) {
      throw Error(ErrorKind::kInvalidArgument, "describe SIFT points", "chosen[" + std::to_string(r) + "]",
                  "index " + std::to_string(chosen[r]) + " is outside the " + std::to_string(detected.size()) +
                      " detected points");
    }
    rows_of_crop[static_cast<std::size_t>(detected.crop_index[static_cast<std::size_t>(chosen[r])])].push_back(
        static_cast<int>(r));
  }
  if (!detected.descriptors.empty()) {
    for (std::size_t r = 0; r < chosen.size(); ++r) detected.descriptors.row(chosen[r]).copyTo(descriptors.row(static_cast<int>(r)));
    return descriptors;
  }
  const cv::Ptr<cv::SIFT> sift = make_sift(s);
  for (std::size_t c = 0; c < detected.crops.size(); ++c) {
    const std::vector<int>& rows = rows_of_crop[c];
    if (rows.empty()) continue;
    std::vector<cv::KeyPoint> points;
    points.reserve(rows.size() + 1);
    for (const int r : rows) points.push_back(detected.in_crop[static_cast<std::size_t>(chosen[static_cast<std::size_t>(r)])]);
    // OpenCV starts the pyramid it describes from at the lowest octave among the points
    // it is given, detection always at the upsampled one (-1). A crop's point from
    // there, described and dropped, makes the descriptors those detection would have
    // given.
    const auto upsampled = [](const cv::KeyPoint& k) { return (k.octave & 255) == 255; };
    if (std::none_of(points.begin(), points.end(), upsampled)) {
      for (std::size_t i = 0; i < detected.size(); ++i) {
        if (detected.crop_index[i] == static_cast<int>(c) && upsampled(detected.in_crop[i])) {
          points.push_back(detected.in_crop[i]);
          break;
        }
      }
    }
    cv::Mat block;
    sift->compute(analysed(prepared, detected.crops[c], s), points, block);
    // SIFT describes every point it is given (it drops none, unlike some extractors);
    // a mismatch would put descriptors on the wrong tracks.
    if (block.rows != static_cast<int>(points.size())) {
      throw Error(ErrorKind::kInternal, "describe SIFT points", "crop " + std::to_string(c),
                  "OpenCV returned " + std::to_string(block.rows) + " descriptors for " + std::to_string(points.size()) +
                      " points");
    }
    for (std::size_t i = 0; i < rows.size(); ++i) block.row(static_cast<int>(i)).copyTo(descriptors.row(rows[i]));
  }
  return descriptors;
}

FrameFeatures sift_in_regions(const cv::Mat& prepared, const std::vector<cv::Rect>& regions, const SiftOptions& s,
                              int border_px, int margin_px) {
  // Every point is described, so in detection's own pass (one pyramid per crop).
  RegionKeypoints detected = detect_sift_in_regions(prepared, regions, s, border_px, margin_px, true);
  FrameFeatures features;
  features.keypoints = std::move(detected.keypoints);
  features.descriptors = detected.descriptors;
  if (features.descriptors.empty()) features.descriptors.create(0, 128, CV_32F);  // the shape SIFT's descriptors have
  return features;
}

}  // namespace skinmap
