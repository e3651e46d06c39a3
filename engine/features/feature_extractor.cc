#include "engine/features/feature_extractor.h"

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/features/keypoint_order.h"

namespace skinmap {

std::string SiftOptions::check() const {
  if (max_features < 0) return "sift.max_features must be 0 (all) or positive";
  if (octave_layers < 1 || octave_layers > 10) return "sift.octave_layers must be in [1, 10]";
  if (!(contrast_threshold > 0.0 && contrast_threshold < 1.0)) return "sift.contrast_threshold must be in (0, 1)";
  if (!(edge_threshold > 1.0)) return "sift.edge_threshold must be above 1";
  if (!(sigma > 0.1 && sigma < 10.0)) return "sift.sigma must be in (0.1, 10)";
  if (!(image_scale > 0.1 && image_scale <= 2.0)) return "sift.image_scale must be in (0.1, 2]";
  return {};
}

std::string FeatureOptions::check() const {
  if (std::string bad = clahe.check(); !bad.empty()) return "clahe." + bad;
  if (std::string bad = sift.check(); !bad.empty()) return bad;
  if (border_px < 0 || border_px > 200) return "border_px must be in [0, 200]";
  return {};
}

FeatureExtractor::FeatureExtractor(FeatureOptions options, CameraModel camera)
    : options_(std::move(options)), camera_(std::move(camera)) {
  if (const std::string bad = options_.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "configure feature extraction", "FeatureOptions", bad);
  }
}

cv::Mat FeatureExtractor::prepare(const cv::Mat& frame) const {
  if (frame.cols != camera_.width() || frame.rows != camera_.height()) {
    throw Error(ErrorKind::kInvalidArgument, "extract features", "frame",
                "the frame is " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
                    " but the camera model is " + std::to_string(camera_.width()) + "x" +
                    std::to_string(camera_.height()));
  }
  return enhance_contrast(to_grey(frame, options_.grey), options_.clahe);
}

FrameFeatures FeatureExtractor::extract(const cv::Mat& frame) const { return extract_prepared(prepare(frame)); }

FrameFeatures FeatureExtractor::extract_prepared(const cv::Mat& prepared) const {
  const SiftOptions& s = options_.sift;
  // A SIFT object per call: OpenCV's SIFT is not documented as safe to share across threads.
  const cv::Ptr<cv::SIFT> sift =
      cv::SIFT::create(s.max_features, s.octave_layers, s.contrast_threshold, s.edge_threshold, s.sigma);
  cv::Mat image = prepared;
  if (s.image_scale != 1.0) cv::resize(prepared, image, cv::Size(), s.image_scale, s.image_scale, cv::INTER_AREA);
  const int border = static_cast<int>(options_.border_px * s.image_scale);
  cv::Mat mask(image.size(), CV_8U, cv::Scalar(0));
  if (image.cols > 2 * border && image.rows > 2 * border) {
    mask(cv::Rect(border, border, image.cols - 2 * border, image.rows - 2 * border)).setTo(255);
  }
  FrameFeatures features;
  sift->detectAndCompute(image, mask, features.keypoints, features.descriptors);
  // OpenCV's SIFT merges its threads' keypoints in whatever order they finish.
  const auto& kps = features.keypoints;
  const std::vector<int> order = strongest_first(kps);
  std::vector<cv::KeyPoint> sorted(kps.size());
  cv::Mat descriptors(features.descriptors.rows, features.descriptors.cols, features.descriptors.type());
  for (std::size_t i = 0; i < order.size(); ++i) {
    sorted[i] = kps[static_cast<std::size_t>(order[i])];
    features.descriptors.row(order[i]).copyTo(descriptors.row(static_cast<int>(i)));
  }
  features.keypoints = std::move(sorted);
  features.descriptors = descriptors;
  features.undistorted.reserve(features.keypoints.size());
  for (cv::KeyPoint& k : features.keypoints) {
    if (s.image_scale != 1.0) {
      // Pixel centres: x_full = (x_scaled + 0.5) / scale - 0.5.
      k.pt.x = static_cast<float>((k.pt.x + 0.5) / s.image_scale - 0.5);
      k.pt.y = static_cast<float>((k.pt.y + 0.5) / s.image_scale - 0.5);
      k.size = static_cast<float>(k.size / s.image_scale);
    }
    features.undistorted.push_back(camera_.undistort_pixels({Eigen::Vector2d(k.pt.x, k.pt.y)}).front());
  }
  return features;
}

}  // namespace skinmap
