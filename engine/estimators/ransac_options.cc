#include "engine/estimators/ransac_options.h"

namespace skinmap {

std::string RansacOptions::check() const {
  if (!(threshold_px > 0.0 && threshold_px < 100.0)) return "threshold_px must be in (0, 100)";
  if (!(confidence > 0.0 && confidence < 1.0)) return "confidence must be in (0, 1)";
  if (max_iterations < 1) return "max_iterations must be at least 1";
  return {};
}

}  // namespace skinmap
