#include "engine/fusion/fusion_options.h"

namespace skinmap {

std::string FusionOptions::check() const {
  if (!(prior_translation_mm >= 0.0)) return "prior_translation_mm must not be negative (0: measured)";
  if (!(prior_rotation_deg >= 0.0)) return "prior_rotation_deg must not be negative (0: measured)";
  if (!(reprojection_px >= 0.0)) return "reprojection_px must not be negative (0: the frame's RMS)";
  if (!(min_reprojection_px > 0.0)) return "min_reprojection_px must be positive";
  if (!(huber_px > 0.0)) return "huber_px must be positive";
  if (!(ultrasound_grey >= 0.0)) return "ultrasound_grey must not be negative (0: measured)";
  if (!(ultrasound_samples_per_independent == 0.0 || ultrasound_samples_per_independent >= 1.0)) {
    return "ultrasound_samples_per_independent must be 0 (measured) or at least 1";
  }
  if (!(ultrasound_smooth_grey > 0.0)) return "ultrasound_smooth_grey must be positive";
  if (!(roi_top >= 0.0 && roi_bottom >= 0.0 && roi_top + roi_bottom < 0.9)) {
    return "roi_top and roi_bottom must not be negative and must leave at least a tenth of the height";
  }
  if (!(roi_sides >= 0.0 && roi_sides < 0.45)) return "roi_sides must be in [0, 0.45)";
  if (!(blur_sigma_px > 0.0 && blur_sigma_px <= 20.0)) return "blur_sigma_px must be in (0, 20]";
  if (stride_px < 1) return "stride_px must be at least 1";
  if (!(outside_grey >= 0.0 && outside_grey <= 255.0)) return "outside_grey must be in [0, 255]";
  if (max_iterations < 1) return "max_iterations must be at least 1";
  if (!(max_rms_increase >= 0.0)) return "max_rms_increase must not be negative";
  if (!(max_sigma > 0.0)) return "max_sigma must be positive";
  return {};
}

}  // namespace skinmap
