// CLAHE (contrast-limited adaptive histogram equalisation), which makes natural skin
// features under ultrasound gel pronounced enough for SIFT (thesis 3.2).
#pragma once

#include <string>

#include <opencv2/core/mat.hpp>

namespace skinmap {

struct ClaheOptions {
  bool enabled = true;
  // Contrast limit per tile, in multiples of the uniform histogram height: higher
  // enhances more and amplifies noise more.
  double clip_limit = 3.0;
  // Tiles across and down; each is equalised with its own histogram.
  int tiles_x = 8;
  int tiles_y = 8;

  // Empty when usable, else the bad field and why.
  std::string check() const;
};

// Returns `grey` (8-bit) enhanced, or unchanged when CLAHE is disabled.
cv::Mat enhance_contrast(const cv::Mat& grey, const ClaheOptions& options);

}  // namespace skinmap
