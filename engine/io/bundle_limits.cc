#include "engine/io/bundle_limits.h"

namespace skinmap {

std::string BundleLimits::check() const {
  if (max_entries == 0) return "max_entries must be at least 1";
  if (max_total_bytes == 0) return "max_total_bytes must be at least 1";
  if (max_entry_bytes == 0) return "max_entry_bytes must be at least 1";
  if (max_compression_ratio < 0.0) return "max_compression_ratio must be 0 (off) or positive";
  if (max_compression_ratio > 0.0 && max_compression_ratio < 1.0)
    return "max_compression_ratio below 1 would reject uncompressed archives";
  if (max_image_side < 1) return "max_image_side must be at least 1";
  if (max_image_pixels == 0) return "max_image_pixels must be at least 1";
  if (max_frames == 0) return "max_frames must be at least 1";
  if (max_json_bytes < 1024) return "max_json_bytes must be at least 1024";
  return {};
}

}  // namespace skinmap
