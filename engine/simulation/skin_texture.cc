#include "engine/simulation/skin_texture.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/simulation/counter_hash.h"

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
// Diffusion length in the dermis per channel (B, G, R) relative to red's: shorter
// wavelengths are absorbed (blood, melanin) before they travel far.
constexpr float kScatterRelative[3] = {0.3f, 0.5f, 1.0f};

// Position-defined randomness: every random quantity of the skin is a hash of the
// patient seed, a salt naming the quantity, and integer coordinates (a lattice node or
// a cell) in absolute skin millimetres. Any region of the skin can then be made on its
// own and agrees texel for texel with any other region made for the same patient, so
// a visit only makes the skin its camera can see.
class SkinHash {
 public:
  explicit SkinHash(unsigned seed) : seed_(counter_hash(0x5EEDull ^ seed)) {}
  std::uint64_t operator()(std::uint64_t salt, std::int64_t i, std::int64_t j = 0, std::int64_t k = 0) const {
    std::uint64_t h = counter_hash(seed_ ^ (salt * 0x9E3779B97F4A7C15ull));
    h = counter_hash(h ^ static_cast<std::uint64_t>(i));
    h = counter_hash(h ^ static_cast<std::uint64_t>(j) * 0xD6E8FEB86659FD93ull);
    return counter_hash(h ^ static_cast<std::uint64_t>(k) * 0xA0761D6478BD642Full);
  }
  double uniform(std::uint64_t salt, std::int64_t i, std::int64_t j = 0, std::int64_t k = 0) const {
    return static_cast<double>((*this)(salt, i, j, k) >> 11) * (1.0 / 9007199254740992.0);
  }
  // Approximately standard normal (Irwin-Hall of four 16-bit uniforms).
  float normal(std::uint64_t salt, std::int64_t i, std::int64_t j) const {
    const std::uint64_t h = (*this)(salt, i, j);
    float s = 0.0f;
    for (int b = 0; b < 4; ++b) s += static_cast<float>((h >> (16 * b)) & 0xFFFF) * (1.0f / 65536.0f);
    return (s - 2.0f) * 1.7320508f;
  }
  // Poisson count with mean `mean` (small) in cell (i, j).
  int poisson(std::uint64_t salt, std::int64_t i, std::int64_t j, double mean) const {
    const double u = uniform(salt, i, j, 7);
    double p = std::exp(-mean), cdf = p;
    int n = 0;
    while (u > cdf && n < 64) {
      ++n;
      p *= mean / n;
      cdf += p;
    }
    return n;
  }

 private:
  std::uint64_t seed_;
};

// The region's texel grid: texel (x, y) is centred at (u0 + (x + 0.5) t, v0 + (y + 0.5) t).
struct Grid {
  double u0, v0, t;
  cv::Size size;
};

// Catmull-Rom weights of the four lattice nodes around fraction f.
inline void cubic_weights(double f, double w[4]) {
  const double f2 = f * f, f3 = f2 * f;
  w[0] = 0.5 * (-f + 2 * f2 - f3);
  w[1] = 0.5 * (2 - 5 * f2 + 3 * f3);
  w[2] = 0.5 * (f + 4 * f2 - 3 * f3);
  w[3] = 0.5 * (-f2 + f3);
}

// Zero-mean, unit-variance noise correlated over about `scale_mm`: Gaussian values on
// an absolute lattice of that spacing, interpolated bicubically.
cv::Mat octave(const SkinHash& hash, std::uint64_t salt, const Grid& g, double scale_mm) {
  // Variance of the interpolant relative to the lattice's, averaged over the phase.
  static const double kStd = [] {
    double v = 0.0;
    for (int i = 0; i < 256; ++i) {
      double w[4];
      cubic_weights((i + 0.5) / 256.0, w);
      v += (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3]) / 256.0;
    }
    return v;  // per axis; the 2D standard deviation is sqrt(v * v)
  }();
  const auto m_lo = static_cast<std::int64_t>(std::floor(g.u0 / scale_mm)) - 2;
  const auto n_lo = static_cast<std::int64_t>(std::floor(g.v0 / scale_mm)) - 2;
  const int mw = static_cast<int>(std::floor((g.u0 + g.size.width * g.t) / scale_mm) - m_lo) + 4;
  const int nh = static_cast<int>(std::floor((g.v0 + g.size.height * g.t) / scale_mm) - n_lo) + 4;
  // Along u first: each lattice row interpolated at every texel column.
  std::vector<int> col_node(static_cast<std::size_t>(g.size.width));
  std::vector<float> col_w(static_cast<std::size_t>(g.size.width) * 4);
  for (int x = 0; x < g.size.width; ++x) {
    const double s = (g.u0 + (x + 0.5) * g.t) / scale_mm;
    const double fl = std::floor(s);
    double w[4];
    cubic_weights(s - fl, w);
    col_node[static_cast<std::size_t>(x)] = static_cast<int>(static_cast<std::int64_t>(fl) - 1 - m_lo);
    for (int k = 0; k < 4; ++k) col_w[static_cast<std::size_t>(4 * x + k)] = static_cast<float>(w[k] / kStd);
  }
  cv::Mat rows(nh, g.size.width, CV_32F);
  cv::parallel_for_(cv::Range(0, nh), [&](const cv::Range& r) {
    std::vector<float> lattice(static_cast<std::size_t>(mw));
    for (int n = r.start; n < r.end; ++n) {
      for (int m = 0; m < mw; ++m) lattice[static_cast<std::size_t>(m)] = hash.normal(salt, m_lo + m, n_lo + n);
      float* out = rows.ptr<float>(n);
      for (int x = 0; x < g.size.width; ++x) {
        const float* l = &lattice[static_cast<std::size_t>(col_node[static_cast<std::size_t>(x)])];
        const float* w = &col_w[static_cast<std::size_t>(4 * x)];
        out[x] = w[0] * l[0] + w[1] * l[1] + w[2] * l[2] + w[3] * l[3];
      }
    }
  });
  cv::Mat big(g.size, CV_32F);
  cv::parallel_for_(cv::Range(0, g.size.height), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      const double s = (g.v0 + (y + 0.5) * g.t) / scale_mm;
      const double fl = std::floor(s);
      double wd[4];
      cubic_weights(s - fl, wd);
      const int n0 = static_cast<int>(static_cast<std::int64_t>(fl) - 1 - n_lo);
      const float w[4] = {static_cast<float>(wd[0] / kStd), static_cast<float>(wd[1] / kStd),
                          static_cast<float>(wd[2] / kStd), static_cast<float>(wd[3] / kStd)};
      const float *a = rows.ptr<float>(n0), *b = rows.ptr<float>(n0 + 1), *c = rows.ptr<float>(n0 + 2),
                  *d = rows.ptr<float>(n0 + 3);
      float* out = big.ptr<float>(y);
      for (int x = 0; x < g.size.width; ++x) out[x] = w[0] * a[x] + w[1] * b[x] + w[2] * c[x] + w[3] * d[x];
    }
  });
  return big;
}

cv::Point to_fixed(double x, double y) {
  constexpr double kShift = 16.0;  // 4 fractional bits
  return {static_cast<int>(std::lround(x * kShift)), static_cast<int>(std::lround(y * kShift))};
}

// Texel coordinates (cv drawing convention: integer = texel centre) of skin point (u, v).
inline cv::Point at_texel(const Grid& g, double u, double v) {
  return to_fixed((u - g.u0) / g.t - 0.5, (v - g.v0) / g.t - 0.5);
}

// Round dots scattered as a Poisson process of `per_mm2` over absolute cells of `cell_mm`,
// with radii in [r0, r1] mm and 8-bit intensities in [i0, i1], drawn anti-aliased.
cv::Mat dots(const SkinHash& hash, std::uint64_t salt, const Grid& g, double cell_mm, double per_mm2, double r0,
             double r1, int i0, int i1) {
  cv::Mat p(g.size, CV_8U, cv::Scalar(0));
  const double reach = r1 + g.t;
  const auto a0 = static_cast<std::int64_t>(std::floor((g.u0 - reach) / cell_mm));
  const auto a1 = static_cast<std::int64_t>(std::floor((g.u0 + g.size.width * g.t + reach) / cell_mm));
  const auto b0 = static_cast<std::int64_t>(std::floor((g.v0 - reach) / cell_mm));
  const auto b1 = static_cast<std::int64_t>(std::floor((g.v0 + g.size.height * g.t + reach) / cell_mm));
  const double mean = per_mm2 * cell_mm * cell_mm;
  for (std::int64_t b = b0; b <= b1; ++b) {
    for (std::int64_t a = a0; a <= a1; ++a) {
      const int n = hash.poisson(salt, a, b, mean);
      for (int k = 0; k < n; ++k) {
        const double u = (a + hash.uniform(salt, a, b, 4 * k)) * cell_mm;
        const double v = (b + hash.uniform(salt, a, b, 4 * k + 1)) * cell_mm;
        const double r = (r0 + (r1 - r0) * hash.uniform(salt, a, b, 4 * k + 2)) / g.t;
        const int level = i0 + static_cast<int>((i1 - i0) * hash.uniform(salt, a, b, 4 * k + 3));
        cv::circle(p, at_texel(g, u, v), static_cast<int>(std::lround(r * 16)), cv::Scalar(level), cv::FILLED,
                   cv::LINE_AA, 4);
      }
    }
  }
  return p;
}

// Skin microrelief: the furrows of the stratum corneum form an irregular polygonal
// mesh (cells ~0.3-0.6 mm, elongated along the body's tension lines) with a finer
// secondary mesh inside; under CLAHE it is the dominant texture of real skin
// close-ups, and its self-similarity is what makes many SIFT matches ambiguous.
// Drawn as the edges of a jittered-grid Voronoi diagram (Worley's F2 - F1 is small
// near an edge), stretched along the patient's tension direction.
cv::Mat skin_lines(const SkinHash& hash, const Grid& grid) {
  cv::Mat g(grid.size, CV_32F, cv::Scalar(0));
  const double angle = hash.uniform(11, 0) * kPi;
  const double ca = std::cos(angle), sa = std::sin(angle);
  struct Mesh {
    double cell_mm, stretch, width_mm, depth;
    unsigned salt;
  };
  const Mesh meshes[2] = {{0.45, 1.6, 0.035, 1.0, static_cast<unsigned>(hash(12, 0))},
                          {0.18, 1.2, 0.02, 0.45, static_cast<unsigned>(hash(13, 0))}};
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
  cv::parallel_for_(cv::Range(0, grid.size.height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      float* out = g.ptr<float>(y);
      for (const Mesh& m : meshes) {
        // The 3 x 3 sites around the current cell (mm, in the stretched frame), redone
        // only when a row of texels crosses into the next cell.
        double sa_mm[9] = {}, sb_mm[9] = {};
        int cached_a = std::numeric_limits<int>::min(), cached_b = cached_a;
        const double ua = m.cell_mm * m.stretch, ub = m.cell_mm;
        const double py = grid.v0 + (y + 0.5) * grid.t;
        for (int x = 0; x < grid.size.width; ++x) {
          const double px = grid.u0 + (x + 0.5) * grid.t;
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
cv::Mat pores(const SkinHash& hash, const Grid& g, double per_mm2) {
  cv::Mat f;
  dots(hash, 21, g, 1.0, per_mm2, 0.025, 0.07, 110, 255).convertTo(f, CV_32F, 1.0 / 255.0);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 0.6);
  return f;
}

// `hair`: coverage of the hairs printed in the texture (CV_32F), or empty.
void natural(const SkinHash& hash, const Grid& g, const TextureOptions& o, const cv::Mat& hair, cv::Mat& albedo) {
  const cv::Size size = albedo.size();
  // Melanin mottling at three scales and blood (erythema) patches: low contrast, as
  // the thesis finds skin before contrast enhancement.
  const float density = kToneMelanin[static_cast<std::size_t>(o.tone - 1)];
  cv::Mat melanin = density * (0.10f * octave(hash, 1, g, 6.0) + 0.06f * octave(hash, 2, g, 1.6) +
                               0.04f * octave(hash, 3, g, 0.45));
  cv::Mat blood = 0.06f * octave(hash, 4, g, 3.0);
  // Freckles and small naevi: sparse brown spots.
  {
    cv::Mat f;
    dots(hash, 5, g, 5.0, 0.04, 0.12, 0.5, 60, 200).convertTo(f, CV_32F, 0.25 * density / 255.0);
    cv::GaussianBlur(f, f, cv::Size(0, 0), 0.12 / g.t);
    melanin += f;
  }
  const cv::Mat lines = skin_lines(hash, g);
  const cv::Mat pore = pores(hash, g, 1.2);
  const cv::Vec3f base = kToneAlbedo[static_cast<std::size_t>(o.tone - 1)];
  // Subsurface scattering: light crosses the pigmented epidermis once going in and once
  // coming out, and diffuses in the dermis between (red a few tenths of a millimetre,
  // blue far less). The pigment seen at a point is therefore its own single-pass
  // transmittance times the transmittance blurred by that diffusion, which halves the
  // fine mottling's contrast; the surface relief above stays sharp.
  std::vector<cv::Mat> pass(3);
  for (int c = 0; c < 3; ++c) {
    cv::Mat d = melanin * (0.5f * kMelanin[c]) + blood * (0.5f * kHaemoglobin[c]);
    cv::exp(-d, pass[static_cast<std::size_t>(c)]);
  }
  std::vector<cv::Mat> diffused(3);
  for (int c = 0; c < 3; ++c) {
    const double sigma = o.scattering_mm * kScatterRelative[c] / g.t;
    if (sigma > 0.3) {
      cv::GaussianBlur(pass[static_cast<std::size_t>(c)], diffused[static_cast<std::size_t>(c)], cv::Size(0, 0), sigma);
    } else {
      diffused[static_cast<std::size_t>(c)] = pass[static_cast<std::size_t>(c)];
    }
  }
  const cv::Vec3f hair_albedo(kHairAlbedo[0], kHairAlbedo[1], kHairAlbedo[2]);
  const float sc = static_cast<float>(o.surface_reflectance);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* l = lines.ptr<float>(y);
      const float* p = pore.ptr<float>(y);
      const float* hh = hair.empty() ? nullptr : hair.ptr<float>(y);
      const float* in[3] = {pass[0].ptr<float>(y), pass[1].ptr<float>(y), pass[2].ptr<float>(y)};
      const float* df[3] = {diffused[0].ptr<float>(y), diffused[1].ptr<float>(y), diffused[2].ptr<float>(y)};
      auto* out = albedo.ptr<cv::Vec3f>(y);
      for (int x = 0; x < size.width; ++x) {
        // Grooves and pores hold shadow and gel: they darken all channels alike.
        const float shade = (1.0f - 0.3f * l[x]) * (1.0f - 0.35f * p[x]);
        // The unpigmented stratum corneum scatters a little light straight back: an
        // even veil that hardly matters on light skin and flattens dark skin's pigment.
        cv::Vec3f a;
        for (int c = 0; c < 3; ++c) a[c] = (sc + (1.0f - sc) * (1.0f - sc) * base[c] * in[c][x] * df[c][x]) * shade;
        if (hh != nullptr) a = a * (1.0f - hh[x]) + hair_albedo * hh[x];
        out[x] = a;
      }
    }
  });
}

void artificial(const SkinHash& hash, const Grid& g, const TextureOptions& o, cv::Mat& albedo) {
  const cv::Size size = albedo.size();
  const cv::Mat pattern = octave(hash, 41, g, 0.35);
  const cv::Mat mottling = 0.06f * octave(hash, 42, g, 4.0);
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

// Hairs of a body site share a direction (the patient's hair stream); each starts in
// a 10 mm cell and may reach 12 mm out of it, so a region draws the hairs of the cells
// around it too.
std::vector<HairStrand> skin_hairs(const TextureOptions& options, const TextureRegion& region, unsigned seed) {
  std::vector<HairStrand> strands;
  if (options.kind != TextureKind::kNatural || !(options.hairs_per_cm2 > 0)) return strands;
  const SkinHash hash(seed);
  constexpr double kCell = 10.0, kReach = 13.0;
  const double stream = hash.uniform(31, 0) * kPi;
  const auto a0 = static_cast<std::int64_t>(std::floor((region.u0 - kReach) / kCell));
  const auto a1 = static_cast<std::int64_t>(std::floor((region.u1 + kReach) / kCell));
  const auto b0 = static_cast<std::int64_t>(std::floor((region.v0 - kReach) / kCell));
  const auto b1 = static_cast<std::int64_t>(std::floor((region.v1 + kReach) / kCell));
  for (std::int64_t b = b0; b <= b1; ++b) {
    for (std::int64_t a = a0; a <= a1; ++a) {
      const int n = hash.poisson(32, a, b, options.hairs_per_cm2 * kCell * kCell / 100.0);
      for (int k = 0; k < n; ++k) {
        auto uni = [&](int which) { return hash.uniform(33, a, b, 8 * k + which); };
        double x = (a + uni(0)) * kCell, y = (b + uni(1)) * kCell;
        double dir = stream + (uni(2) - 0.5) * 0.9;
        const double length = 3.0 + 9.0 * uni(3);
        HairStrand h;
        h.width_mm = 0.03 + 0.04 * uni(4);
        const double bend = (uni(5) - 0.5) * 0.16;
        for (double s = 0; s <= length; s += kHairSegmentMm) {
          h.nodes.emplace_back(x, y);
          x += kHairSegmentMm * std::cos(dir);
          y += kHairSegmentMm * std::sin(dir);
          dir += bend * kHairSegmentMm;
        }
        strands.push_back(std::move(h));
      }
    }
  }
  return strands;
}

void draw_hairs(const std::vector<HairStrand>& strands, double u0, double v0, double texel_mm, cv::Mat& coverage) {
  const Grid g{u0, v0, texel_mm, coverage.size()};
  std::vector<cv::Point> pts;
  for (const HairStrand& h : strands) {
    pts.clear();
    for (const Eigen::Vector2d& p : h.nodes) pts.push_back(at_texel(g, p.x(), p.y()));
    cv::polylines(coverage, pts, false, cv::Scalar(230), std::max(1, static_cast<int>(std::lround(h.width_mm / g.t))),
                  cv::LINE_AA, 4);
  }
}

std::string TextureOptions::check() const {
  if (tone < 1 || tone > 4) return "tone";
  if (!(texel_mm >= 0.005 && texel_mm <= 0.5)) return "texel_mm";
  if (!(hairs_per_cm2 >= 0 && hairs_per_cm2 <= 50)) return "hairs_per_cm2";
  if (!(scattering_mm >= 0 && scattering_mm <= 2)) return "scattering_mm";
  if (!(surface_reflectance >= 0 && surface_reflectance < 0.5)) return "surface_reflectance";
  if (kind == TextureKind::kFile && file.empty()) return "file";
  if (kind == TextureKind::kFile && !(file_width_mm > 1 && file_width_mm < 1000)) return "file_width_mm";
  return "";
}

MipTexture make_skin_texture(const TextureOptions& options, const TextureRegion& region, unsigned seed,
                             const ScaleMarker* marker) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "make the skin texture", bad, "the value is out of range");
  }
  // The texel grid is anchored at whole multiples of 64 texels in absolute skin
  // coordinates, so every region of a patient shares texels and coarse mip levels.
  const double t = options.texel_mm, anchor = 64.0 * t;
  TextureRegion snapped;
  snapped.u0 = std::floor(region.u0 / anchor) * anchor;
  snapped.v0 = std::floor(region.v0 / anchor) * anchor;
  snapped.u1 = std::ceil(region.u1 / anchor) * anchor;
  snapped.v1 = std::ceil(region.v1 / anchor) * anchor;
  const int w = static_cast<int>(std::lround((snapped.u1 - snapped.u0) / t));
  const int h = static_cast<int>(std::lround((snapped.v1 - snapped.v0) / t));
  if (!(region.u1 > region.u0 && region.v1 > region.v0) || w < 8 || h < 8 || static_cast<double>(w) * h > 4.0e8) {
    throw Error(ErrorKind::kInvalidArgument, "make the skin texture", "region",
                "the scanned region is empty or too large for the texel size");
  }
  const SkinHash hash(seed);
  const Grid grid{snapped.u0, snapped.v0, t, cv::Size(w, h)};
  cv::Mat albedo(h, w, CV_32FC3);
  switch (options.kind) {
    case TextureKind::kNatural: {
      cv::Mat hair;
      if (options.hairs_per_cm2 > 0 && !options.probe_moves_hairs) {
        cv::Mat coverage(h, w, CV_8U, cv::Scalar(0));
        draw_hairs(skin_hairs(options, snapped, seed), snapped.u0, snapped.v0, t, coverage);
        coverage.convertTo(hair, CV_32F, 1.0 / 255.0);
      }
      natural(hash, grid, options, hair, albedo);
      break;
    }
    case TextureKind::kArtificial: artificial(hash, grid, options, albedo); break;
    case TextureKind::kFile: from_file(options, snapped, albedo); break;
  }
  if (marker != nullptr) print_marker(*marker, snapped, t, albedo);
  cv::Mat base;
  albedo.convertTo(base, CV_16UC3, 65535.0);
  return MipTexture(base, snapped.u0, snapped.v0, t);
}

}  // namespace skinmap::sim
