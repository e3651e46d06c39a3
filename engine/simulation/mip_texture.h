// A texture in physical skin coordinates (mm), mip-mapped so that it can be sampled
// with a filter as wide as a camera pixel's footprint on the skin: without it a tilted
// or distant view would alias (moire, sparkling pores) in a way no real lens produces.
//
// Storage: 16-bit linear reflectance (65535 = 1), 1 or 3 channels (BGR). Texel (i, j)
// of level l is centred at uv = origin + (i + 0.5, j + 0.5) * texel_mm * 2^l; each
// level is the 2x2 box average of the one below, so the centres nest exactly.
// Immutable after construction: concurrent sampling is safe.
#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

namespace skinmap::sim {

class MipTexture {
 public:
  MipTexture() = default;
  // `base` is CV_16UC1 or CV_16UC3; (u0, v0) is the corner of texel (0, 0).
  MipTexture(cv::Mat base, double u0, double v0, double texel_mm);

  // Trilinear sample at (u, v) with a filter about `footprint_mm` wide; writes
  // channels() values in [0, 1]. Outside the texture the border texels repeat.
  void sample(double u, double v, double footprint_mm, float* out) const;
  // The same with the level of detail log2(footprint / texel) >= 0 given, for callers
  // that interpolate it instead of taking a logarithm per sample.
  void sample_lod(double u, double v, float lod, float* out) const;

  int channels() const { return levels_.empty() ? 0 : levels_[0].channels(); }
  double texel_mm() const { return texel_; }
  double u0() const { return u0_; }
  double v0() const { return v0_; }
  double width_mm() const { return levels_.empty() ? 0.0 : levels_[0].cols * texel_; }
  double height_mm() const { return levels_.empty() ? 0.0 : levels_[0].rows * texel_; }
  const cv::Mat& level(int i) const { return levels_[static_cast<std::size_t>(i)]; }
  int level_count() const { return static_cast<int>(levels_.size()); }
  std::size_t bytes() const;

 private:
  void sample_level(int level, double u, double v, float* out) const;

  std::vector<cv::Mat> levels_;
  // What sampling needs of each level, unpacked from its cv::Mat.
  struct Level {
    const std::uint8_t* data;
    std::size_t step;
    int channels;
    float max_x, max_y;  // largest texel coordinate with a right/lower neighbour
    double inv_size;     // texels per mm
  };
  std::vector<Level> fast_;
  double u0_ = 0.0, v0_ = 0.0, texel_ = 0.05;
};

}  // namespace skinmap::sim
