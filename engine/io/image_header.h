// Reads an image's size from its header without decoding it, so a forged
// 100000 x 100000 PNG is rejected before a decoder allocates for it.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

namespace skinmap {

struct ImageHeader {
  enum class Format { kPng, kJpeg };
  Format format = Format::kPng;
  int width = 0;
  int height = 0;
  int channels = 0;   // as decoded by OpenCV with IMREAD_UNCHANGED (palette PNG -> 3)
  int bit_depth = 0;  // bits per sample
};

// Parses a PNG (IHDR) or JPEG (first SOFn) header. Returns nothing and sets `why` when
// the file is neither, or its header is truncated or inconsistent.
std::optional<ImageHeader> read_image_header(const std::filesystem::path& path, std::string* why);

}  // namespace skinmap
