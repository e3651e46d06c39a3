#include "engine/volume/reconstruction_options.h"

#include <cmath>

namespace skinmap {

std::string ReconstructionOptions::check() const {
  if (!(spacing_mm >= 0.0) || !std::isfinite(spacing_mm)) return "spacing_mm: must be a finite number >= 0";
  if (spacing_mm > 0.0 && spacing_mm < 0.01) return "spacing_mm: below 0.01 mm is not supported";
  if (threads < 1 || threads > 256) return "threads: must be 1..256";
  if (clip.x < 0 || clip.y < 0) return "clip: origin must not be negative";
  if (fan.enabled) {
    if (!std::isfinite(fan.angle_left_deg) || !std::isfinite(fan.angle_right_deg) ||
        std::fabs(fan.angle_left_deg) >= 90.0 || std::fabs(fan.angle_right_deg) >= 90.0)
      return "fan: angles must be within (-90, 90) degrees";
    if (!(fan.radius_start >= 0.0) || !(fan.radius_stop > fan.radius_start))
      return "fan: need 0 <= radius_start < radius_stop";
  }
  if (fill.method == HoleFillMethod::kStick) {
    if (fill.stick_length < 2 || fill.stick_length > 255) return "fill.stick_length: must be 2..255";
    if (fill.sticks_to_use < 1 || fill.sticks_to_use > 13) return "fill.sticks_to_use: must be 1..13";
  }
  if (fill.method == HoleFillMethod::kBoxAverage) {
    if (fill.kernel_size < 3 || fill.kernel_size % 2 == 0 || fill.kernel_size > 63)
      return "fill.kernel_size: must be odd, 3..63";
    if (!(fill.min_support >= 0.0 && fill.min_support < 1.0)) return "fill.min_support: must be in [0, 1)";
  }
  if (max_memory_bytes == 0) return "max_memory_bytes: must be > 0";
  return {};
}

const char* to_string(Interpolation value) {
  return value == Interpolation::kLinear ? "linear" : "nearest";
}
const char* to_string(Compounding value) {
  switch (value) {
    case Compounding::kMean: return "mean";
    case Compounding::kMaximum: return "maximum";
    case Compounding::kLatest: return "latest";
  }
  return "?";
}
const char* to_string(HoleFillMethod value) {
  switch (value) {
    case HoleFillMethod::kNone: return "none";
    case HoleFillMethod::kStick: return "stick";
    case HoleFillMethod::kBoxAverage: return "box";
  }
  return "?";
}

}  // namespace skinmap
