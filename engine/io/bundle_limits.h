// Safety limits applied to untrusted session bundles before and while they are read.
//
// The defaults admit a two-hour recording at 10 fps with room to spare and stop a
// zip/tar bomb or a forged image header long before memory or disk run out.
#pragma once

#include <cstdint>
#include <string>

namespace skinmap {

struct BundleLimits {
  // Archive entries (files, folders, links) in one bundle.
  std::uint64_t max_entries = 200000;
  // Bytes of all extracted files together, counted while inflating (headers can lie).
  std::uint64_t max_total_bytes = 16ULL << 30;
  // Bytes of one extracted file (a camera video is the largest legitimate entry).
  std::uint64_t max_entry_bytes = 4ULL << 30;
  // Uncompressed bytes per compressed byte for the whole archive; 0 turns it off.
  // Bundles hold already-compressed PNG/JPEG/video, so real ratios stay near 1.
  double max_compression_ratio = 200.0;
  // Images: each side and the pixel count, checked from the header before decoding.
  int max_image_side = 8192;
  std::uint64_t max_image_pixels = 40ULL * 1000 * 1000;
  // Entries in session.json's frames[].
  std::uint64_t max_frames = 500000;
  // Size of session.json and ground_truth.json.
  std::uint64_t max_json_bytes = 256ULL << 20;

  // Empty when every limit is usable, else the name of the bad field and why.
  std::string check() const;
};

}  // namespace skinmap
