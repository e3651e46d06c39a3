#include "engine/simulation/mip_texture.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"

namespace skinmap::sim {

MipTexture::MipTexture(cv::Mat base, double u0, double v0, double texel_mm) : u0_(u0), v0_(v0), texel_(texel_mm) {
  if (base.empty() || base.depth() != CV_16U || (base.channels() != 1 && base.channels() != 3) || !(texel_mm > 0)) {
    throw Error(ErrorKind::kInvalidArgument, "build a mip-mapped texture", "base",
                "it must be a non-empty 16-bit 1- or 3-channel image with a positive texel size");
  }
  levels_.push_back(base);
  while (levels_.back().cols >= 4 && levels_.back().rows >= 4 && levels_.size() < 10) {
    const cv::Mat& prev = levels_.back();
    // Crop to even sizes so every coarse texel averages exactly 2x2 fine ones.
    const cv::Mat even = prev(cv::Rect(0, 0, prev.cols & ~1, prev.rows & ~1));
    cv::Mat next;
    cv::resize(even, next, cv::Size(even.cols / 2, even.rows / 2), 0, 0, cv::INTER_AREA);
    levels_.push_back(next);
  }
  for (std::size_t i = 0; i < levels_.size(); ++i) {
    const cv::Mat& m = levels_[i];
    fast_.push_back({m.data, m.step[0], m.channels(), static_cast<float>(m.cols - 1.0001),
                     static_cast<float>(m.rows - 1.0001), 1.0 / (texel_mm * static_cast<double>(1 << i))});
  }
}

std::size_t MipTexture::bytes() const {
  std::size_t total = 0;
  for (const cv::Mat& m : levels_) total += m.total() * m.elemSize();
  return total;
}

void MipTexture::sample_level(int level, double u, double v, float* out) const {
  const Level& l = fast_[static_cast<std::size_t>(level)];
  const float fx = std::clamp(static_cast<float>((u - u0_) * l.inv_size) - 0.5f, 0.0f, l.max_x);
  const float fy = std::clamp(static_cast<float>((v - v0_) * l.inv_size) - 0.5f, 0.0f, l.max_y);
  const int i = static_cast<int>(fx), j = static_cast<int>(fy);
  const float a = fx - static_cast<float>(i), b = fy - static_cast<float>(j);
  const int c = l.channels;
  const auto* r0 = reinterpret_cast<const std::uint16_t*>(l.data + static_cast<std::size_t>(j) * l.step) + i * c;
  const auto* r1 = reinterpret_cast<const std::uint16_t*>(reinterpret_cast<const std::uint8_t*>(r0) + l.step);
  constexpr float kScale = 1.0f / 65535.0f;
  const float w00 = (1 - a) * (1 - b) * kScale, w01 = a * (1 - b) * kScale, w10 = (1 - a) * b * kScale,
              w11 = a * b * kScale;
  for (int k = 0; k < c; ++k) {
    out[k] = w00 * static_cast<float>(r0[k]) + w01 * static_cast<float>(r0[c + k]) + w10 * static_cast<float>(r1[k]) +
             w11 * static_cast<float>(r1[c + k]);
  }
}

void MipTexture::sample(double u, double v, double footprint_mm, float* out) const {
  sample_lod(u, v, static_cast<float>(std::log2(std::max(footprint_mm / texel_, 1.0))), out);
}

void MipTexture::sample_lod(double u, double v, float lod, float* out) const {
  const int top = level_count() - 1;
  if (lod >= static_cast<float>(top)) {
    sample_level(top, u, v, out);
    return;
  }
  const int l0 = std::max(0, static_cast<int>(lod));
  const float f = lod - static_cast<float>(l0);
  if (f < 1e-3f) {
    sample_level(l0, u, v, out);
    return;
  }
  float a[3], b[3];
  sample_level(l0, u, v, a);
  sample_level(l0 + 1, u, v, b);
  for (int k = 0; k < channels(); ++k) out[k] = (1 - f) * a[k] + f * b[k];
}

}  // namespace skinmap::sim
