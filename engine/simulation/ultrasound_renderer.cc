#include "engine/simulation/ultrasound_renderer.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/core/error.h"
#include "engine/simulation/counter_hash.h"
#include "engine/simulation/surface.h"

namespace skinmap::sim {
namespace {
inline float unit_noise(std::uint64_t key, int which) {
  return static_cast<float>((counter_hash(key) >> (32 * which)) & 0xFFFFFFFFull) * (1.0f / 4294967296.0f) - 0.5f;
}
}  // namespace

std::string UltrasoundLook::check() const {
  if (width < 8 || width > 4096) return "width";
  if (height < 8 || height > 4096) return "height";
  if (!(spacing_mm > 0.01 && spacing_mm < 2)) return "spacing_mm";
  if (!(gain_db > -40 && gain_db < 40)) return "gain_db";
  if (!(tgc_db_per_mm >= 0 && tgc_db_per_mm < 5)) return "tgc_db_per_mm";
  if (!(dynamic_range_db > 10 && dynamic_range_db < 120)) return "dynamic_range_db";
  if (!(electronic_noise >= 0 && electronic_noise < 1)) return "electronic_noise";
  return "";
}

UltrasoundRenderer::UltrasoundRenderer(const Phantom& phantom, const UltrasoundLook& look)
    : phantom_(phantom), look_(look) {
  if (const std::string bad = look.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "set up the ultrasound renderer", bad, "the value is out of range");
  }
}

cv::Mat UltrasoundRenderer::render(const Rigid3& world_from_image, std::uint64_t noise_seed,
                                   cv::Mat* inclusion_mask) const {
  const int w = look_.width, h = look_.height;
  cv::Mat out(h, w, CV_8U);
  if (inclusion_mask != nullptr) inclusion_mask->create(h, w, CV_8U);
  const Eigen::Matrix3d R = world_from_image.rotation_matrix();
  const Eigen::Vector3d ex = R.col(0) * look_.spacing_mm, ey = R.col(1) * look_.spacing_mm;
  const Eigen::Vector3d o = world_from_image.translation;
  const Surface& surface = phantom_.surface();
  const double top_db = 24.0 + look_.gain_db;  // a muscle echo lands near mid-grey
  const double scale = 255.0 / look_.dynamic_range_db;
  // The layer boundaries vary over millimetres: evaluated every kStep rows (0.8 mm)
  // and interpolated linearly down the scan line, which saves their sines per pixel.
  constexpr int kStep = 8;
  const bool want_mask = inclusion_mask != nullptr;
  cv::parallel_for_(cv::Range(0, w), [&](const cv::Range& cols) {
    std::vector<std::uint8_t> column(static_cast<std::size_t>(h)), mask(static_cast<std::size_t>(h));
    for (int c = cols.start; c < cols.end; ++c) {
      double loss_db = 0.0;  // round trip, accumulated down the scan line
      Phantom::Layers lo, hi;
      for (int r = 0; r < h; ++r) {
        const Eigen::Vector3d p = o + ex * c + ey * r;
        if (r % kStep == 0) {
          const Eigen::Vector3d q1 = o + ex * c + ey * (r + kStep);
          lo = r == 0 ? phantom_.layers(p.x(), p.y()) : hi;
          hi = phantom_.layers(q1.x(), q1.y());
        }
        const double f = static_cast<double>(r % kStep) / kStep;
        Phantom::Layers layers;
        layers.dermis = lo.dermis + f * (hi.dermis - lo.dermis);
        layers.fat_bottom = lo.fat_bottom + f * (hi.fat_bottom - lo.fat_bottom);
        layers.septum1 = lo.septum1 + f * (hi.septum1 - lo.septum1);
        layers.septum2 = lo.septum2 + f * (hi.septum2 - lo.septum2);
        layers.muscle_phase = lo.muscle_phase + f * (hi.muscle_phase - lo.muscle_phase);
        const double depth = surface.depth_below(p);
        float echo = 0.0f, atten = 0.0f;
        phantom_.tissue(p, depth, layers, echo, atten);
        loss_db += 2.0 * atten * look_.spacing_mm;
        const std::uint64_t key = noise_seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(r * w + c);
        const std::complex<float> s =
            phantom_.speckle(p) * echo +
            std::complex<float>(unit_noise(key, 0), unit_noise(key, 1)) * static_cast<float>(look_.electronic_noise * 3.46);
        // 20 log10 |s| = 10 log10 |s|^2, without the square root.
        const float db = 10.0f * std::log10(std::norm(s) + 1e-12f) - static_cast<float>(loss_db) +
                         static_cast<float>(look_.tgc_db_per_mm * r * look_.spacing_mm);
        const float v = (db - static_cast<float>(top_db - look_.dynamic_range_db)) * static_cast<float>(scale);
        column[static_cast<std::size_t>(r)] = static_cast<std::uint8_t>(std::clamp(v, 0.0f, 255.0f));
        if (want_mask) mask[static_cast<std::size_t>(r)] = phantom_.inclusion().inside(p) ? 255 : 0;
      }
      for (int r = 0; r < h; ++r) out.at<std::uint8_t>(r, c) = column[static_cast<std::size_t>(r)];
      if (want_mask) {
        for (int r = 0; r < h; ++r) inclusion_mask->at<std::uint8_t>(r, c) = mask[static_cast<std::size_t>(r)];
      }
    }
  });
  return out;
}

}  // namespace skinmap::sim
