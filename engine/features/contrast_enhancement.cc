#include "engine/features/contrast_enhancement.h"

#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"

namespace skinmap {

std::string ClaheOptions::check() const {
  if (!(clip_limit > 0.0 && clip_limit <= 100.0)) return "clip_limit must be in (0, 100]";
  if (tiles_x < 1 || tiles_x > 64) return "tiles_x must be in [1, 64]";
  if (tiles_y < 1 || tiles_y > 64) return "tiles_y must be in [1, 64]";
  return {};
}

cv::Mat enhance_contrast(const cv::Mat& grey, const ClaheOptions& options) {
  if (!options.enabled) return grey;
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "enhance contrast", "ClaheOptions", bad);
  }
  if (grey.type() != CV_8UC1) {
    throw Error(ErrorKind::kInvalidArgument, "enhance contrast", "image", "expected an 8-bit grey image");
  }
  cv::Mat out;
  cv::createCLAHE(options.clip_limit, cv::Size(options.tiles_x, options.tiles_y))->apply(grey, out);
  return out;
}

}  // namespace skinmap
