// B-mode frames of the phantom: each pixel samples the phantom where it lies in the
// world at the true pose, so neighbouring frames share speckle as real ones do. Along
// each scan line (image column) the echo is attenuated by the tissue crossed, partly
// compensated by time-gain compensation, then log-compressed to 8 bits.
#pragma once

#include <opencv2/core/mat.hpp>

#include "engine/geometry/rigid3.h"
#include "engine/simulation/phantom.h"

namespace skinmap::sim {

struct UltrasoundLook {
  int width = 300, height = 400;   // pixels
  double spacing_mm = 0.1;
  double gain_db = 0.0;
  double tgc_db_per_mm = 0.6;      // compensates most of the 0.75 dB/mm round trip
  double dynamic_range_db = 50.0;
  double electronic_noise = 0.015;  // amplitude of frame-to-frame thermal noise
  std::string check() const;
};

class UltrasoundRenderer {
 public:
  UltrasoundRenderer(const Phantom& phantom, const UltrasoundLook& look);
  // 8-bit grey frame. `inclusion_mask` (optional) receives a CV_8U mask, 255 where the
  // pixel centre is inside the inclusion: the ground truth of its cross-section.
  cv::Mat render(const Rigid3& world_from_image, std::uint64_t noise_seed, cv::Mat* inclusion_mask = nullptr) const;

 private:
  const Phantom& phantom_;
  UltrasoundLook look_;
};

}  // namespace skinmap::sim
