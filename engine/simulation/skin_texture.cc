#include "engine/simulation/skin_texture.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"

namespace skinmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Linear reflectance (B, G, R) of the four tones, light to dark (Fitzpatrick I-II,
// III, IV-V, VI); the ratios follow measured skin spectra (melanin absorbs blue most).
const std::array<cv::Vec3f, 4> kToneAlbedo = {cv::Vec3f(0.46f, 0.56f, 0.74f), cv::Vec3f(0.30f, 0.41f, 0.60f),
                                              cv::Vec3f(0.15f, 0.23f, 0.38f), cv::Vec3f(0.055f, 0.085f, 0.15f)};
// Mean melanin optical density of the tones relative to tone 2, from the blue albedos
// above against a melanin-free ~0.6: pigment mottling is a fluctuation of that density,
// so darker skin shows proportionally more of it (its relative contrast grows).
const std::array<float, 4> kToneMelanin = {0.45f, 1.0f, 1.9f, 3.2f};
// Relative absorption of a melanin change per channel (B, G, R).
const cv::Vec3f kMelanin(1.35f, 1.1f, 0.65f);
const cv::Vec3f kHaemoglobin(0.5f, 1.2f, 0.15f);

// Zero-mean, unit-variance noise correlated over about `scale_mm`.
cv::Mat octave(cv::RNG& rng, cv::Size size, double texel_mm, double scale_mm) {
  const int w = std::max(2, static_cast<int>(size.width * texel_mm / scale_mm) + 3);
  const int h = std::max(2, static_cast<int>(size.height * texel_mm / scale_mm) + 3);
  cv::Mat small(h, w, CV_32F);
  rng.fill(small, cv::RNG::NORMAL, 0.0, 1.0);
  cv::Mat big;
  cv::resize(small, big, size, 0, 0, cv::INTER_CUBIC);
  cv::Scalar mean, sd;
  cv::meanStdDev(big, mean, sd);
  big = (big - mean[0]) / std::max(sd[0], 1e-6);
  return big;
}

cv::Point to_fixed(double x, double y) {
  constexpr double kShift = 16.0;  // 4 fractional bits
  return {static_cast<int>(std::lround(x * kShift)), static_cast<int>(std::lround(y * kShift))};
}

// Skin microrelief: the furrows of the stratum corneum form an irregular polygonal
// mesh (cells ~0.3-0.6 mm, elongated along the body's tension lines) with a finer
// secondary mesh inside; under CLAHE it is the dominant texture of real skin
// close-ups, and its self-similarity is what makes many SIFT matches ambiguous.
// Drawn as the edges of a jittered-grid Voronoi diagram (Worley's F2 - F1 is small
// near an edge), stretched along a random tension direction.
cv::Mat skin_lines(cv::RNG& rng, cv::Size size, double texel_mm) {
  cv::Mat g(size, CV_32F, cv::Scalar(0));
  const double angle = rng.uniform(0.0, kPi);
  const double ca = std::cos(angle), sa = std::sin(angle);
  struct Mesh {
    double cell_mm, stretch, width_mm, depth;
    unsigned salt;
  };
  const Mesh meshes[2] = {{0.45, 1.6, 0.035, 1.0, static_cast<unsigned>(rng.next())},
                          {0.18, 1.2, 0.02, 0.45, static_cast<unsigned>(rng.next())}};
  auto site = [](int ia, int ib, unsigned salt, double& ja, double& jb) {
    std::uint32_t hsh = static_cast<std::uint32_t>(ia) * 0x8DA6B343u ^ static_cast<std::uint32_t>(ib) * 0xD8163841u ^ salt;
    hsh ^= hsh >> 15;
    hsh *= 0x2C1B3C6Du;
    hsh ^= hsh >> 12;
    hsh *= 0x297A2D39u;
    hsh ^= hsh >> 15;
    ja = (hsh & 0xFFFF) / 65536.0;
    jb = (hsh >> 16) / 65536.0;
  };
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      float* out = g.ptr<float>(y);
      for (int x = 0; x < size.width; ++x) out[x] = 0.0f;
      for (const Mesh& m : meshes) {
        // The 3 x 3 sites around the current cell (mm, in the stretched frame), redone
        // only when a row of texels crosses into the next cell.
        double sa_mm[9] = {}, sb_mm[9] = {};
        int cached_a = std::numeric_limits<int>::min(), cached_b = cached_a;
        const double ua = m.cell_mm * m.stretch, ub = m.cell_mm;
        for (int x = 0; x < size.width; ++x) {
          const double px = (x + 0.5) * texel_mm, py = (y + 0.5) * texel_mm;
          // Rotate into the tension frame; cells are stretched along it.
          const double a = ca * px + sa * py, b = -sa * px + ca * py;
          const int ia = static_cast<int>(std::floor(a / ua)), ib = static_cast<int>(std::floor(b / ub));
          if (ia != cached_a || ib != cached_b) {
            for (int k = 0; k < 9; ++k) {
              double ja = 0.0, jb = 0.0;
              site(ia + k % 3 - 1, ib + k / 3 - 1, m.salt, ja, jb);
              sa_mm[k] = (ia + k % 3 - 1 + ja) * ua;
              sb_mm[k] = (ib + k / 3 - 1 + jb) * ub;
            }
            cached_a = ia;
            cached_b = ib;
          }
          double f1 = 1e9, f2 = 1e9;
          for (int k = 0; k < 9; ++k) {
            const double da = sa_mm[k] - a, db = sb_mm[k] - b;
            const double d2 = da * da + db * db;
            if (d2 < f1) {
              f2 = f1;
              f1 = d2;
            } else if (d2 < f2) {
              f2 = d2;
            }
          }
          // Distance to the bisector between the two nearest sites.
          const double edge = (f2 - f1) / (2.0 * (std::sqrt(f1) + std::sqrt(f2)));
          const double t = edge / m.width_mm;
          if (t < 3.0) out[x] = std::min(1.0f, out[x] + static_cast<float>(m.depth * std::exp(-t * t)));
        }
      }
    }
  });
  return g;
}

// Pores and follicle openings: small dark dots, denser along the lines' crossings in
// reality; uniformly scattered here.
cv::Mat pores(cv::RNG& rng, cv::Size size, double texel_mm, double per_mm2) {
  cv::Mat p(size, CV_8U, cv::Scalar(0));
  const double area = size.width * texel_mm * size.height * texel_mm;
  const int count = static_cast<int>(area * per_mm2);
  for (int i = 0; i < count; ++i) {
    const double x = rng.uniform(0.0, static_cast<double>(size.width));
    const double y = rng.uniform(0.0, static_cast<double>(size.height));
    const double r = rng.uniform(0.025, 0.07) / texel_mm;
    cv::circle(p, to_fixed(x, y), static_cast<int>(std::lround(r * 16)), cv::Scalar(rng.uniform(110, 255)),
               cv::FILLED, cv::LINE_AA, 4);
  }
  cv::Mat f;
  p.convertTo(f, CV_32F, 1.0 / 255.0);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 0.6);
  return f;
}

cv::Mat hairs(cv::RNG& rng, cv::Size size, double texel_mm, double per_cm2) {
  cv::Mat hm(size, CV_8U, cv::Scalar(0));
  const double area_cm2 = size.width * texel_mm * size.height * texel_mm / 100.0;
  const int count = static_cast<int>(area_cm2 * per_cm2 + 0.5);
  const double stream = rng.uniform(0.0, kPi);  // hairs on a body site share a direction
  for (int i = 0; i < count; ++i) {
    double x = rng.uniform(0.0, size.width * texel_mm), y = rng.uniform(0.0, size.height * texel_mm);
    double a = stream + rng.uniform(-0.45, 0.45);
    const double length = rng.uniform(3.0, 12.0), width_mm = rng.uniform(0.03, 0.07);
    const double bend = rng.uniform(-0.08, 0.08);
    std::vector<cv::Point> pts;
    for (double s = 0; s <= length; s += 0.25) {
      pts.push_back(to_fixed(x / texel_mm, y / texel_mm));
      x += 0.25 * std::cos(a);
      y += 0.25 * std::sin(a);
      a += bend * 0.25;
    }
    cv::polylines(hm, pts, false, cv::Scalar(230), std::max(1, static_cast<int>(std::lround(width_mm / texel_mm))),
                  cv::LINE_AA, 4);
  }
  cv::Mat f;
  hm.convertTo(f, CV_32F, 1.0 / 255.0);
  return f;
}

void natural(cv::RNG& rng, const TextureOptions& o, cv::Mat& albedo) {
  const cv::Size size = albedo.size();
  const double t = o.texel_mm;
  // Melanin mottling at three scales and blood (erythema) patches: low contrast, as
  // the thesis finds skin before contrast enhancement.
  const float density = kToneMelanin[static_cast<std::size_t>(o.tone - 1)];
  cv::Mat melanin = density * (0.10f * octave(rng, size, t, 6.0) + 0.06f * octave(rng, size, t, 1.6) +
                               0.04f * octave(rng, size, t, 0.45));
  cv::Mat blood = 0.06f * octave(rng, size, t, 3.0);
  // Freckles and small naevi: sparse brown spots.
  {
    cv::Mat spots(size, CV_8U, cv::Scalar(0));
    const double area = size.width * t * size.height * t;
    for (int i = 0, n = static_cast<int>(area * 0.04); i < n; ++i) {
      const double r = rng.uniform(0.12, 0.5) / t;
      cv::circle(spots, to_fixed(rng.uniform(0.0, 1.0 * size.width), rng.uniform(0.0, 1.0 * size.height)),
                 static_cast<int>(r * 16), cv::Scalar(rng.uniform(60, 200)), cv::FILLED, cv::LINE_AA, 4);
    }
    cv::Mat f;
    spots.convertTo(f, CV_32F, 0.25 * density / 255.0);
    cv::GaussianBlur(f, f, cv::Size(0, 0), 0.12 / t);
    melanin += f;
  }
  const cv::Mat lines = skin_lines(rng, size, t);
  const cv::Mat pore = pores(rng, size, t, 1.2);
  const cv::Mat hair = o.hairs_per_cm2 > 0 ? hairs(rng, size, t, o.hairs_per_cm2) : cv::Mat();
  const cv::Vec3f base = kToneAlbedo[static_cast<std::size_t>(o.tone - 1)];
  const cv::Vec3f hair_albedo(0.025f, 0.028f, 0.035f);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* m = melanin.ptr<float>(y);
      const float* b = blood.ptr<float>(y);
      const float* l = lines.ptr<float>(y);
      const float* p = pore.ptr<float>(y);
      const float* hh = hair.empty() ? nullptr : hair.ptr<float>(y);
      auto* out = albedo.ptr<cv::Vec3f>(y);
      for (int x = 0; x < size.width; ++x) {
        // Grooves and pores hold shadow and gel: they darken all channels alike.
        const float shade = (1.0f - 0.3f * l[x]) * (1.0f - 0.35f * p[x]);
        cv::Vec3f a;
        for (int c = 0; c < 3; ++c) a[c] = base[c] * std::exp(-m[x] * kMelanin[c] - b[x] * kHaemoglobin[c]) * shade;
        if (hh != nullptr) a = a * (1.0f - hh[x]) + hair_albedo * hh[x];
        out[x] = a;
      }
    }
  });
}

void artificial(cv::RNG& rng, const TextureOptions& o, cv::Mat& albedo) {
  const cv::Size size = albedo.size();
  const cv::Mat pattern = octave(rng, size, o.texel_mm, 0.35);
  const cv::Mat mottling = 0.06f * octave(rng, size, o.texel_mm, 4.0);
  const cv::Vec3f skin = kToneAlbedo[static_cast<std::size_t>(o.tone - 1)];
  const cv::Vec3f ink(0.035f, 0.035f, 0.045f);
  // A printed dot pattern: sharp ink edges (about one texel), not a blur.
  const float steep = static_cast<float>(0.35 / o.texel_mm);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* p = pattern.ptr<float>(y);
      const float* m = mottling.ptr<float>(y);
      auto* out = albedo.ptr<cv::Vec3f>(y);
      for (int x = 0; x < size.width; ++x) {
        const float coverage = 0.92f / (1.0f + std::exp(-steep * p[x] * 0.5f));
        cv::Vec3f a;
        for (int c = 0; c < 3; ++c) a[c] = skin[c] * std::exp(-m[x] * kMelanin[c]);
        out[x] = a * (1.0f - coverage) + ink * coverage;
      }
    }
  });
}

void from_file(const TextureOptions& o, const TextureRegion& region, cv::Mat& albedo) {
  cv::Mat img = cv::imread(o.file, cv::IMREAD_COLOR);
  if (img.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "read the skin texture image", o.file,
                "it does not exist or is not an image OpenCV can decode");
  }
  cv::Mat lin;
  img.convertTo(lin, CV_32FC3, 1.0 / 255.0);
  cv::pow(lin, 2.2, lin);  // files are gamma-encoded; the renderer works in linear light
  const int w = std::max(2, static_cast<int>(std::lround(o.file_width_mm / o.texel_mm)));
  const int h = std::max(2, static_cast<int>(std::lround(w * static_cast<double>(img.rows) / img.cols)));
  cv::Mat scaled;
  cv::resize(lin, scaled, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  // Centred on the region and mirrored outside, so there is no seam.
  const int ox = static_cast<int>(std::lround(-region.u0 / o.texel_mm)) - w / 2;
  const int oy = static_cast<int>(std::lround(-region.v0 / o.texel_mm)) - h / 2;
  auto mirror = [](int i, int n) {
    int m = ((i % (2 * n)) + 2 * n) % (2 * n);
    return m < n ? m : 2 * n - 1 - m;
  };
  for (int y = 0; y < albedo.rows; ++y) {
    auto* out = albedo.ptr<cv::Vec3f>(y);
    const auto* in = scaled.ptr<cv::Vec3f>(mirror(y - oy, h));
    for (int x = 0; x < albedo.cols; ++x) out[x] = in[mirror(x - ox, w)];
  }
}

void print_marker(const ScaleMarker& marker, const TextureRegion& region, double t, cv::Mat& albedo) {
  const cv::Vec3f ink(0.03f, 0.03f, 0.035f);
  const double reach = marker.satellite_offset_mm + marker.satellite_mm + marker.size_mm;
  const int x0 = std::max(0, static_cast<int>((marker.center_uv.x() - reach - region.u0) / t));
  const int x1 = std::min(albedo.cols - 1, static_cast<int>((marker.center_uv.x() + reach - region.u0) / t));
  const int y0 = std::max(0, static_cast<int>((marker.center_uv.y() - reach - region.v0) / t));
  const int y1 = std::min(albedo.rows - 1, static_cast<int>((marker.center_uv.y() + reach - region.v0) / t));
  for (int y = y0; y <= y1; ++y) {
    auto* out = albedo.ptr<cv::Vec3f>(y);
    for (int x = x0; x <= x1; ++x) {
      int hits = 0;
      for (int sy = 0; sy < 4; ++sy) {
        for (int sx = 0; sx < 4; ++sx) {
          hits += marker.inside(region.u0 + (x + (sx + 0.5) / 4.0) * t, region.v0 + (y + (sy + 0.5) / 4.0) * t);
        }
      }
      const float c = hits / 16.0f;
      out[x] = out[x] * (1.0f - c) + ink * c;
    }
  }
}

}  // namespace

std::string TextureOptions::check() const {
  if (tone < 1 || tone > 4) return "tone";
  if (!(texel_mm >= 0.005 && texel_mm <= 0.5)) return "texel_mm";
  if (!(hairs_per_cm2 >= 0 && hairs_per_cm2 <= 50)) return "hairs_per_cm2";
  if (kind == TextureKind::kFile && file.empty()) return "file";
  if (kind == TextureKind::kFile && !(file_width_mm > 1 && file_width_mm < 1000)) return "file_width_mm";
  return "";
}

MipTexture make_skin_texture(const TextureOptions& options, const TextureRegion& region, unsigned seed,
                             const ScaleMarker* marker) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "make the skin texture", bad, "the value is out of range");
  }
  const int w = static_cast<int>(std::ceil((region.u1 - region.u0) / options.texel_mm));
  const int h = static_cast<int>(std::ceil((region.v1 - region.v0) / options.texel_mm));
  if (w < 8 || h < 8 || static_cast<double>(w) * h > 4.0e8) {
    throw Error(ErrorKind::kInvalidArgument, "make the skin texture", "region",
                "the scanned region is empty or too large for the texel size");
  }
  cv::RNG rng(0x9E3779B97F4A7C15ull ^ seed);
  cv::Mat albedo(h, w, CV_32FC3);
  switch (options.kind) {
    case TextureKind::kNatural: natural(rng, options, albedo); break;
    case TextureKind::kArtificial: artificial(rng, options, albedo); break;
    case TextureKind::kFile: from_file(options, region, albedo); break;
  }
  if (marker != nullptr) print_marker(*marker, region, options.texel_mm, albedo);
  cv::Mat base;
  albedo.convertTo(base, CV_16UC3, 65535.0);
  return MipTexture(base, region.u0, region.v0, options.texel_mm);
}

}  // namespace skinmap::sim
