#include "engine/simulation/camera_renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/simulation/counter_hash.h"
#include "engine/simulation/probe_hairs.h"
#include "engine/simulation/surface.h"

namespace skinmap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Approximately standard normal: the sum of four uniforms (Irwin-Hall), rescaled.
inline float gaussian(std::uint64_t key) {
  const std::uint64_t h = counter_hash(key);
  float s = 0.0f;
  for (int i = 0; i < 4; ++i) s += static_cast<float>((h >> (16 * i)) & 0xFFFF) * (1.0f / 65536.0f);
  return (s - 2.0f) * 1.7320508f;
}

// 12-bit linear -> 8-bit gamma-encoded, the camera's output curve.
std::array<std::uint8_t, 4096> gamma_table() {
  std::array<std::uint8_t, 4096> t{};
  for (int i = 0; i < 4096; ++i) {
    t[static_cast<std::size_t>(i)] =
        static_cast<std::uint8_t>(std::lround(255.0 * std::pow(i / 4095.0, 1.0 / 2.2)));
  }
  return t;
}

// Film reflections are mirror images of the LED's emitting area (about 1.5 mm at twice
// the working distance, ~0.03 rad): a lobe about that wide in half-vector angle.
constexpr double kFilmShininess = 2500.0;

// Colour filter of the pixel (B = 0, G = 1, R = 2) in the RGGB layout that
// cv::COLOR_BayerBG2BGR demosaics: R on even rows and columns, B on odd ones.
inline int bayer_channel(int x, int y) { return (y & 1) == 0 ? ((x & 1) == 0 ? 2 : 1) : ((x & 1) == 0 ? 1 : 0); }

// The gel is a periodic tile of kGelCells^2 cells of kGelStep mm (41 mm, wider than the
// view, so no repeat is seen in one frame): it can drift without running off an edge.
constexpr int kGelCells = 512;
constexpr double kGelStep = 0.08;

// Low-passes a kGelCells^2 field by a Gaussian of sigma (cells) along u and v,
// periodically (in the Fourier domain).
void blur_periodic(cv::Mat& f, double sigma_u, double sigma_v) {
  cv::Mat spectrum;
  cv::dft(f, spectrum, cv::DFT_COMPLEX_OUTPUT);
  const int n = f.rows;
  for (int y = 0; y < n; ++y) {
    auto* row = spectrum.ptr<cv::Vec2f>(y);
    const double fy = (y <= n / 2 ? y : y - n) / static_cast<double>(n);
    for (int x = 0; x < n; ++x) {
      const double fx = (x <= n / 2 ? x : x - n) / static_cast<double>(n);
      const float g = static_cast<float>(
          std::exp(-2.0 * kPi * kPi * (sigma_u * sigma_u * fx * fx + sigma_v * sigma_v * fy * fy)));
      row[x] *= g;
    }
  }
  cv::dft(spectrum, f, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
}

// Periodic central-difference slopes of `z`, scaled to an RMS slope of `rms` per axis.
void periodic_slopes(const cv::Mat& z, double rms, cv::Mat& su, cv::Mat& sv) {
  const int n = z.rows;
  su.create(n, n, CV_32F);
  sv.create(n, n, CV_32F);
  double sum2 = 0.0;
  for (int y = 0; y < n; ++y) {
    const float* up = z.ptr<float>((y + n - 1) % n);
    const float* row = z.ptr<float>(y);
    const float* down = z.ptr<float>((y + 1) % n);
    float* a = su.ptr<float>(y);
    float* b = sv.ptr<float>(y);
    for (int x = 0; x < n; ++x) {
      a[x] = 0.5f * (row[(x + 1) % n] - row[(x + n - 1) % n]);
      b[x] = 0.5f * (down[x] - up[x]);
      sum2 += 0.5 * (static_cast<double>(a[x]) * a[x] + static_cast<double>(b[x]) * b[x]);
    }
  }
  const double norm = rms / std::max(1e-12, std::sqrt(sum2 / (static_cast<double>(n) * n)));
  su *= norm;
  sv *= norm;
}

constexpr double kPi2 = 2.0 * kPi;

}  // namespace

std::string CameraLook::check() const {
  if (exposure_level < 1 || exposure_level > 4) return "exposure_level";
  if (!(base_exposure_ms > 0 && base_exposure_ms < 100)) return "base_exposure_ms";
  if (!(focus_mm > 1 && focus_mm < 200)) return "focus_mm";
  if (!(aperture_mm >= 0 && aperture_mm < 10)) return "aperture_mm";
  if (!(lens_blur_px >= 0 && lens_blur_px < 10)) return "lens_blur_px";
  if (!(full_well_e >= 50 && full_well_e < 1e6)) return "full_well_e";
  if (!(read_noise_e >= 0 && read_noise_e < 1000)) return "read_noise_e";
  if (!(led_power > 0 && led_power < 100)) return "led_power";
  if (!(ambient >= 0 && ambient < 10)) return "ambient";
  if (!(gel_specular >= 0 && gel_specular < 10)) return "gel_specular";
  if (!(gel_shininess >= 1 && gel_shininess < 1e5)) return "gel_shininess";
  if (!(gel_slope >= 0 && gel_slope < 1)) return "gel_slope";
  if (!(vignetting >= 0 && vignetting < 1)) return "vignetting";
  if (!(qe_blue > 0.05 && qe_blue <= 1)) return "qe_blue";
  if (!(qe_red > 0.05 && qe_red <= 1)) return "qe_red";
  if (!(gel_film_specular >= 0 && gel_film_specular < 100)) return "gel_film_specular";
  if (!(gel_film_slope >= 0 && gel_film_slope < 0.5)) return "gel_film_slope";
  if (!(gel_haze >= 0 && gel_haze < 1)) return "gel_haze";
  if (!(gel_thickness_mm >= 0 && gel_thickness_mm < 10)) return "gel_thickness_mm";
  if (!(gel_streak_slope >= 0 && gel_streak_slope < 1)) return "gel_streak_slope";
  if (!(gel_drift >= 0 && gel_drift <= 1)) return "gel_drift";
  if (!(gel_renewal_s > 0.01 && gel_renewal_s < 1e4)) return "gel_renewal_s";
  if (!(skin_motion_mm >= 0 && skin_motion_mm < 1)) return "skin_motion_mm";
  if (!(led_beam_exponent >= 0 && led_beam_exponent < 50)) return "led_beam_exponent";
  if (!(focus_breathing_mm >= 0 && focus_breathing_mm < 5)) return "focus_breathing_mm";
  if (!(focus_breathing_period_s > 0.05 && focus_breathing_period_s < 1e4)) return "focus_breathing_period_s";
  if (!(rolling_shutter_ms >= 0 && rolling_shutter_ms <= 100)) return "rolling_shutter_ms";
  if (!(lens_focal_mm > 0.5 && lens_focal_mm < focus_mm - focus_breathing_mm - 0.5)) return "lens_focal_mm";
  return "";
}

struct CameraRenderer::Node {
  double u = 0.0, v = 0.0;
  float eu = 0.0f, ev = 0.0f;  // where the ray to the camera leaves the gel, from (u, v), mm
  // log2 of the filter width in texels; irradiance x vignetting; LED glint scale; and
  // the terms of (gel normal . half vector) = (a0 + a1 su + a2 sv) / |(1, su, sv)|.
  float lod = 0.0f, shade = 0.0f, glint = 0.0f, a0 = 0.0f, a1 = 0.0f, a2 = 0.0f;
  bool hit = false;
};

struct CameraRenderer::Moment {
  double t = 0.0;
  double gel_du = 0.0, gel_dv = 0.0;  // how far the gel has drifted over the skin, mm
  float film_a = 1.0f, film_b = 0.0f;  // weights of the film's two ripple realisations
  double focus_mm = 27.5;
  double zoom = 1.0;                   // image scale against K (focus breathing)
};

CameraRenderer::CameraRenderer(const CameraModel& camera, const Surface& surface, const MipTexture& texture,
                               const CameraLook& look, unsigned gel_seed, const ProbeHairs* hairs)
    : camera_(camera), surface_(surface), texture_(texture), hairs_(hairs), look_(look) {
  if (const std::string bad = look.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "set up the camera renderer", bad, "the value is out of range");
  }
  const int w = camera.width(), h = camera.height();
  nodes_x_ = (w - 1 + kCell - 1) / kCell + 1;
  nodes_y_ = (h - 1 + kCell - 1) / kCell + 1;
  rays_.create(nodes_y_, nodes_x_, CV_64FC3);
  node_angle_.create(nodes_y_, nodes_x_, CV_64F);
  node_vig_.create(nodes_y_, nodes_x_, CV_64F);
  for (int j = 0; j < nodes_y_; ++j) {
    for (int i = 0; i < nodes_x_; ++i) {
      double pa = 0.0, vg = 0.0;
      const Eigen::Vector3d r = ray(i * kCell, j * kCell, &pa, &vg);
      rays_.at<cv::Vec3d>(j, i) = cv::Vec3d(r.x(), r.y(), r.z());
      node_angle_.at<double>(j, i) = pa;
      node_vig_.at<double>(j, i) = vg;
    }
  }
  // Gel, fresh for every visit. Droplets and trapped bubbles (0.15-0.8 mm) are small
  // convex mirrors: each shows the LED as a sharp glint where its slope faces the
  // camera. Spreading leaves a lumpy surface (~0.3 mm lumps, as viscous gel does not
  // level out): small irregular highlights, not streaks. The film's free surface is nearly flat with long
  // ripples (2-6 mm): a mirror whose LED image lies at about twice the working
  // distance, far outside the depth of field, so it is drawn blurred.
  gel_step_ = kGelStep;
  const int n = kGelCells;
  cv::RNG rng(0xC0FFEEull ^ gel_seed);
  cv::Mat height(n, n, CV_32F, cv::Scalar(0));
  const double tile_mm = n * kGelStep;
  for (int i = 0, count = static_cast<int>(tile_mm * tile_mm * 0.12); i < count; ++i) {
    const double r = rng.uniform(0.15, 0.8) / kGelStep;
    const cv::Point c(rng.uniform(0, n), rng.uniform(0, n));
    const cv::Scalar lump(rng.uniform(0.5, 1.0) * r);
    for (int dy = -n; dy <= n; dy += n)  // drawn wrapped, so the tile is periodic
      for (int dx = -n; dx <= n; dx += n) cv::circle(height, c + cv::Point(dx, dy), static_cast<int>(r), lump, cv::FILLED);
  }
  blur_periodic(height, 0.25 / kGelStep, 0.25 / kGelStep);
  auto noise = [&rng, n](double sigma_u_mm, double sigma_v_mm) {
    cv::Mat f(n, n, CV_32F);
    rng.fill(f, cv::RNG::NORMAL, 0.0, 1.0);
    blur_periodic(f, sigma_u_mm / kGelStep, sigma_v_mm / kGelStep);
    return f;
  };
  const cv::Mat ridges = noise(0.3, 0.3);
  const cv::Mat film_a = noise(1.5, 1.5), film_b = noise(1.5, 1.5);
  std::vector<cv::Mat> ch(6);
  cv::Mat ru, rv;
  periodic_slopes(height, look.gel_slope, ch[0], ch[1]);
  periodic_slopes(ridges, look.gel_streak_slope, ru, rv);
  ch[0] += ru;
  ch[1] += rv;
  periodic_slopes(film_a, look.gel_film_slope, ch[2], ch[3]);
  periodic_slopes(film_b, look.gel_film_slope, ch[4], ch[5]);
  cv::merge(ch, gel_);
  // Tissue motion: a few travelling waves with random directions, wavelengths and
  // rates, scaled to the asked RMS displacement. Pulse and breathing move tissue
  // coherently over far more than the 28 mm field of view (the pulse wave travels at
  // metres per second), so the wavelengths are 30-120 mm: the skin in view shifts and
  // stretches by a few tenths of a percent, as measured skin surface strains are,
  // rather than rippling.
  double var = 0.0;
  for (int k = 0; k < 6; ++k) {
    const double dir = rng.uniform(0.0, kPi2), wavelength = rng.uniform(30.0, 120.0);
    Mode m{kPi2 / wavelength * std::cos(dir), kPi2 / wavelength * std::sin(dir), kPi2 * rng.uniform(0.2, 1.2),
           rng.uniform(0.0, kPi2), rng.gaussian(1.0), rng.gaussian(1.0)};
    var += 0.5 * (m.au * m.au + m.av * m.av);
    skin_modes_.push_back(m);
  }
  for (Mode& m : skin_modes_) {
    m.au *= look.skin_motion_mm / std::sqrt(std::max(var, 1e-12));
    m.av *= look.skin_motion_mm / std::sqrt(std::max(var, 1e-12));
  }
  breathing_phase_ = rng.uniform(0.0, kPi2);
  // Lobes below these cosines are < 1e-5 of their peak: pow is skipped there.
  glint_cutoff_ = std::exp(std::log(1e-5) / look.gel_shininess);
  film_cutoff_ = std::exp(std::log(1e-5) / kFilmShininess);
  // Thin lens: blur diameter A f |1/z_f - 1/z| for the LED's virtual image at 2 z_f;
  // a uniform disc of diameter D has a standard deviation of D / 4.
  film_defocus_px_ = look.aperture_mm * camera.fx() * std::abs(1.0 / look.focus_mm - 0.5 / look.focus_mm) / 4.0;
}

Eigen::Vector3d CameraRenderer::ray(double x, double y, double* pix_angle, double* vignette) const {
  const Eigen::Vector3d r = camera_.unproject(Eigen::Vector2d(x, y));
  const Eigen::Vector3d rx = camera_.unproject(Eigen::Vector2d(x + 1.0, y));
  const Eigen::Vector3d ry = camera_.unproject(Eigen::Vector2d(x, y + 1.0));
  *pix_angle = std::max(std::acos(std::min(1.0, r.dot(rx))), std::acos(std::min(1.0, r.dot(ry))));
  // cos^4 fall-off of a small lens plus the housing's extra darkening of the corners.
  const double corner = std::hypot(camera_.width() / 2.0, camera_.height() / 2.0);
  const double rr = std::hypot(x - camera_.cx(), y - camera_.cy()) / corner;
  const double c = r.z();
  *vignette = c * c * c * c * (1.0 - look_.vignetting * rr * rr);
  return r;
}

double CameraRenderer::exposure_ms(int exposure_level) const {
  const int level = exposure_level >= 1 && exposure_level <= 4 ? exposure_level : look_.exposure_level;
  return look_.base_exposure_ms * static_cast<double>(1 << (level - 1));
}

bool CameraRenderer::trace(const Eigen::Matrix3d& R, const Eigen::Vector3d& C, const Eigen::Vector3d& led,
                           const Moment& m, const Eigen::Vector3d& dc_k, double pix_angle, double vignette,
                           Node& node) const {
  // Focus breathing scales the image about the principal point: a pixel sees the ray
  // K would give a point 1/zoom as far out.
  Eigen::Vector3d dc = dc_k;
  if (m.zoom != 1.0) {
    dc = Eigen::Vector3d(dc_k.x() / m.zoom, dc_k.y() / m.zoom, dc_k.z()).normalized();
    pix_angle /= m.zoom;
  }
  const Eigen::Vector3d d = R * dc;
  const auto hit = surface_.intersect(C, d);
  node.hit = hit.has_value();
  if (!node.hit) return false;
  const double t = *hit;
  const Eigen::Vector3d p = C + t * d;
  const Eigen::Vector2d uv = surface_.uv(p);
  const Eigen::Vector3d n = surface_.normal(uv.x(), uv.y());  // into the body
  const double cos_view = std::max(0.15, std::abs(n.dot(d)));
  const double depth = t * dc.z();
  // Filter width on the skin: the pixel's footprint, the defocus circle of confusion
  // (thin lens: A |z - z_f| / z_f on the object side) and lens blur.
  const double fp = t * pix_angle / cos_view;
  const double coc = look_.aperture_mm * std::abs(depth - m.focus_mm) / m.focus_mm;
  const double lens = look_.lens_blur_px / camera_.fx() * depth;
  const double filter = std::sqrt(fp * fp + coc * coc + lens * lens);
  // The skin seen here has been carried by the tissue's motion from (u, v) - s: the
  // texture is read there, while the gel (not part of the tissue) stays at (u, v).
  double su = 0.0, sv = 0.0;
  for (const Mode& w : skin_modes_) {
    const double a = std::sin(w.ku * uv.x() + w.kv * uv.y() + w.omega * m.t + w.phase);
    su += w.au * a;
    sv += w.av * a;
  }
  node.u = uv.x() - su;
  node.v = uv.y() - sv;
  const Eigen::Vector3d tu = surface_.tangent_u(uv.x(), uv.y());
  const Eigen::Vector3d tv = n.cross(tu);
  const double along = look_.gel_thickness_mm / std::max(0.15, std::abs(n.dot(d)) / d.norm()) / d.norm();
  node.eu = static_cast<float>(-along * tu.dot(d) + su - m.gel_du);
  node.ev = static_cast<float>(-along * tv.dot(d) + sv - m.gel_dv);
  node.lod = static_cast<float>(std::log2(filter / texture_.texel_mm()));
  // Probe LED: Lambertian irradiance with inverse-square fall-off, plus the housing's
  // diffuse light.
  Eigen::Vector3d l = led - p;
  const double r2 = l.squaredNorm();
  l /= std::sqrt(r2);
  const double nominal2 = look_.focus_mm * look_.focus_mm;
  const double lambert = std::max(0.0, -n.dot(l));
  const double off_axis = std::max(0.0, -l.dot(R.col(2)));  // cosine from the LED's axis (the camera's)
  const double beam = look_.led_power * std::pow(off_axis, look_.led_beam_exponent) * nominal2 / r2;
  node.shade = static_cast<float>((beam * lambert + look_.ambient) * vignette);
  node.glint = static_cast<float>(beam * vignette);
  const Eigen::Vector3d half = (l - d).normalized();
  node.a0 = static_cast<float>(-n.dot(half));
  node.a1 = static_cast<float>(-tu.dot(half));
  node.a2 = static_cast<float>(-tv.dot(half));
  return true;
}

void CameraRenderer::shade(const Node& n, const Moment& m, const MipTexture* hair, float* bgr,
                           float& film_glint) const {
  // The gel surface where this pixel's ray crosses it, bilinearly on the periodic tile.
  using Vec6f = cv::Vec<float, 6>;
  const double gu = (n.u + n.eu) / gel_step_ - 0.5, gv = (n.v + n.ev) / gel_step_ - 0.5;
  const int fu = cvFloor(gu), fv = cvFloor(gv);
  constexpr int kMask = kGelCells - 1;
  const int gi = fu & kMask, gj = fv & kMask;
  const int gi1 = (gi + 1) & kMask, gj1 = (gj + 1) & kMask;
  const float fa = static_cast<float>(gu - fu), fb = static_cast<float>(gv - fv);
  const Vec6f* g0 = gel_.ptr<Vec6f>(gj);
  const Vec6f* g1 = gel_.ptr<Vec6f>(gj1);
  const Vec6f q = (g0[gi] * (1 - fa) + g0[gi1] * fa) * (1 - fb) + (g1[gi] * (1 - fa) + g1[gi1] * fa) * fb;
  // Droplets and ridges (0, 1); the film's ripples as they are re-forming (2, 3).
  const cv::Vec4f s(q[0], q[1], m.film_a * q[2] + m.film_b * q[4], m.film_a * q[3] + m.film_b * q[5]);
  // Refraction at that surface (gel index 1.336) shifts the skin point seen.
  const float k = static_cast<float>(look_.gel_thickness_mm * (1.0 - 1.0 / 1.336));
  float albedo[3];
  const double su = n.u - k * (s[0] + s[2]), sv = n.v - k * (s[1] + s[3]);
  texture_.sample_lod(su, sv, std::max(0.0f, n.lod), albedo);
  if (hair != nullptr) {
    float h = 0.0f;
    hair->sample_lod(su, sv, std::max(0.0f, n.lod), &h);
    for (int c = 0; c < 3; ++c) albedo[c] += h * (kHairAlbedo[c] - albedo[c]);
  }
  // Blinn-Phong on the outward gel normal (-n - su tu - sv tv) / |.|.
  const float nh = (n.a0 + n.a1 * s[0] + n.a2 * s[1]) / std::sqrt(1.0f + s[0] * s[0] + s[1] * s[1]);
  float glint = 0.0f;
  if (nh > glint_cutoff_) {
    glint = static_cast<float>(look_.gel_specular) * n.glint *
            std::exp(static_cast<float>(look_.gel_shininess) * std::log(nh));
  }
  const float nf = (n.a0 + n.a1 * s[2] + n.a2 * s[3]) / std::sqrt(1.0f + s[2] * s[2] + s[3] * s[3]);
  film_glint = 0.0f;
  if (nf > film_cutoff_) {
    film_glint = static_cast<float>(look_.gel_film_specular) * n.glint *
                 std::exp(static_cast<float>(kFilmShininess) * std::log(nf));
  }
  // Light scattered back inside the film veils the skin evenly in colour.
  const float veil = static_cast<float>(look_.gel_haze) * n.shade + glint;
  for (int c = 0; c < 3; ++c) bgr[c] = albedo[c] * n.shade + veil;
}

CameraRenderer::Moment CameraRenderer::moment(const Rigid3& world_from_camera, double t,
                                              const std::function<Rigid3(double)>& pose_at) const {
  Moment m;
  m.t = t;
  // Two ripple realisations in quadrature keep the film's statistics while it changes.
  const double phase = t / look_.gel_renewal_s;
  m.film_a = static_cast<float>(std::cos(phase));
  m.film_b = static_cast<float>(std::sin(phase));
  m.focus_mm = look_.focus_mm +
               look_.focus_breathing_mm * std::sin(kPi2 * t / look_.focus_breathing_period_s + breathing_phase_);
  // Thin lens: the image distance that focuses at u is f u / (u - f); the image scale
  // of the skin is proportional to it.
  const double f = look_.lens_focal_mm;
  m.zoom = (f * m.focus_mm / (m.focus_mm - f)) / (f * look_.focus_mm / (look_.focus_mm - f));
  if (pose_at && look_.gel_drift > 0.0) {
    auto centre_uv = [this](const Rigid3& pose) -> std::optional<Eigen::Vector2d> {
      const Eigen::Vector3d axis = pose.rotate(Eigen::Vector3d::UnitZ());
      const auto hit = surface_.intersect(pose.translation, axis);
      if (!hit) return std::nullopt;
      return surface_.uv(pose.translation + *hit * axis);
    };
    const auto now = centre_uv(world_from_camera), start = centre_uv(pose_at(0.0));
    if (now && start) {
      m.gel_du = look_.gel_drift * (now->x() - start->x());
      m.gel_dv = look_.gel_drift * (now->y() - start->y());
    }
  }
  return m;
}

void CameraRenderer::render_radiance(const Rigid3& world_from_camera, const Moment& m, cv::Mat& diffuse,
                                     cv::Mat& film, const std::function<Rigid3(double)>* pose_at) const {
  const int w = camera_.width(), h = camera_.height();
  diffuse.create(h, w, CV_32FC3);
  film.create(h, w, CV_32F);
  // The probe's pose for each row of nodes: the frame's, or with a rolling shutter the
  // pose when that row was read out (the frame's time is the middle row's).
  struct RowPose {
    Eigen::Matrix3d R;
    Eigen::Vector3d C, led;
  };
  std::vector<RowPose> row_pose(static_cast<std::size_t>(nodes_y_));
  const bool rolling = pose_at != nullptr && *pose_at && look_.rolling_shutter_ms > 0.0;
  for (int j = 0; j < nodes_y_; ++j) {
    const Rigid3 pose =
        rolling ? (*pose_at)(m.t + (std::min(1.0, j * kCell / (h - 1.0)) - 0.5) * look_.rolling_shutter_ms / 1000.0)
                : world_from_camera;
    row_pose[static_cast<std::size_t>(j)] = {pose.rotation_matrix(), pose.translation,
                                             pose * Eigen::Vector3d(look_.led_x_mm, look_.led_y_mm, 0.0)};
  }
  std::vector<Node> nodes(static_cast<std::size_t>(nodes_x_) * static_cast<std::size_t>(nodes_y_));
  cv::parallel_for_(cv::Range(0, nodes_y_), [&](const cv::Range& rows) {
    for (int j = rows.start; j < rows.end; ++j) {
      const Eigen::Matrix3d& R = row_pose[static_cast<std::size_t>(j)].R;
      const Eigen::Vector3d& C = row_pose[static_cast<std::size_t>(j)].C;
      const Eigen::Vector3d& led = row_pose[static_cast<std::size_t>(j)].led;
      for (int i = 0; i < nodes_x_; ++i) {
        const cv::Vec3d r = rays_.at<cv::Vec3d>(j, i);
        trace(R, C, led, m, Eigen::Vector3d(r[0], r[1], r[2]), node_angle_.at<double>(j, i),
              node_vig_.at<double>(j, i), nodes[static_cast<std::size_t>(j * nodes_x_ + i)]);
      }
    }
  });
  const MipTexture hair = hairs_ != nullptr ? hair_layer(nodes, m) : MipTexture();
  const MipTexture* hair_ptr = hair.level_count() > 0 ? &hair : nullptr;
  const int cells_y = nodes_y_ - 1;
  cv::parallel_for_(cv::Range(0, cells_y), [&](const cv::Range& cell_rows) {
    for (int cj = cell_rows.start; cj < cell_rows.end; ++cj) {
      const Eigen::Matrix3d& R = row_pose[static_cast<std::size_t>(cj)].R;
      const Eigen::Vector3d& C = row_pose[static_cast<std::size_t>(cj)].C;
      const Eigen::Vector3d& led = row_pose[static_cast<std::size_t>(cj)].led;
      for (int ci = 0; ci + 1 < nodes_x_; ++ci) {
        const Node* n00 = &nodes[static_cast<std::size_t>(cj * nodes_x_ + ci)];
        const Node* n10 = n00 + 1;
        const Node* n01 = n00 + nodes_x_;
        const Node* n11 = n01 + 1;
        const int x0 = ci * kCell, y0 = cj * kCell;
        const int x1 = std::min(w, x0 + kCell), y1 = std::min(h, y0 + kCell);
        const bool exact = !(n00->hit && n10->hit && n01->hit && n11->hit);
        for (int y = y0; y < y1; ++y) {
          auto* o = diffuse.ptr<cv::Vec3f>(y);
          float* fo = film.ptr<float>(y);
          const float b = static_cast<float>(y - y0) / kCell;
          for (int x = x0; x < x1; ++x) {
            Node n;
            if (exact) {
              // Near the surface's silhouette: trace this pixel itself.
              double pa = 0.0, vg = 0.0;
              const Eigen::Vector3d dc = ray(x, y, &pa, &vg);
              if (!trace(R, C, led, m, dc, pa, vg, n)) {
                o[x] = cv::Vec3f(0, 0, 0);
                fo[x] = 0.0f;
                continue;
              }
            } else {
              const float a = static_cast<float>(x - x0) / kCell;
              const float w00 = (1 - a) * (1 - b), w10 = a * (1 - b), w01 = (1 - a) * b, w11 = a * b;
              n.u = w00 * n00->u + w10 * n10->u + w01 * n01->u + w11 * n11->u;
              n.v = w00 * n00->v + w10 * n10->v + w01 * n01->v + w11 * n11->v;
              n.lod = w00 * n00->lod + w10 * n10->lod + w01 * n01->lod + w11 * n11->lod;
              n.shade = w00 * n00->shade + w10 * n10->shade + w01 * n01->shade + w11 * n11->shade;
              n.glint = w00 * n00->glint + w10 * n10->glint + w01 * n01->glint + w11 * n11->glint;
              n.a0 = w00 * n00->a0 + w10 * n10->a0 + w01 * n01->a0 + w11 * n11->a0;
              n.a1 = w00 * n00->a1 + w10 * n10->a1 + w01 * n01->a1 + w11 * n11->a1;
              n.a2 = w00 * n00->a2 + w10 * n10->a2 + w01 * n01->a2 + w11 * n11->a2;
              n.eu = w00 * n00->eu + w10 * n10->eu + w01 * n01->eu + w11 * n11->eu;
              n.ev = w00 * n00->ev + w10 * n10->ev + w01 * n01->ev + w11 * n11->ev;
            }
            shade(n, m, hair_ptr, &o[x][0], fo[x]);
          }
        }
      }
    }
  });
  // The film's LED image is out of focus (see film_defocus_px_).
  if (film_defocus_px_ > 0.3) cv::GaussianBlur(film, film, cv::Size(0, 0), film_defocus_px_);
}

MipTexture CameraRenderer::hair_layer(const std::vector<Node>& nodes, const Moment& m) const {
  // The skin in view (plus what refraction and blur bring in), on the texture's texel
  // grid so that the layer's texels coincide with the texture's.
  double u0 = 1e18, v0 = 1e18, u1 = -1e18, v1 = -1e18;
  for (const Node& n : nodes) {
    if (!n.hit) continue;
    u0 = std::min(u0, n.u);
    v0 = std::min(v0, n.v);
    u1 = std::max(u1, n.u);
    v1 = std::max(v1, n.v);
  }
  if (!(u1 > u0 && v1 > v0)) return MipTexture();
  constexpr double kMargin = 1.5;
  const double t = texture_.texel_mm(), anchor = 16.0 * t;
  u0 = texture_.u0() + std::floor((u0 - kMargin - texture_.u0()) / anchor) * anchor;
  v0 = texture_.v0() + std::floor((v0 - kMargin - texture_.v0()) / anchor) * anchor;
  const int w = static_cast<int>(std::ceil((u1 + kMargin - u0) / anchor)) * 16;
  const int h = static_cast<int>(std::ceil((v1 + kMargin - v0) / anchor)) * 16;
  std::vector<HairStrand> seen;
  for (HairStrand& s : hairs_->at(m.t)) {
    const bool near = std::any_of(s.nodes.begin(), s.nodes.end(), [&](const Eigen::Vector2d& p) {
      return p.x() > u0 - 1 && p.y() > v0 - 1 && p.x() < u0 + w * t + 1 && p.y() < v0 + h * t + 1;
    });
    if (near) seen.push_back(std::move(s));
  }
  if (seen.empty()) return MipTexture();
  cv::Mat coverage(h, w, CV_8U, cv::Scalar(0));
  draw_hairs(seen, u0, v0, t, coverage);
  cv::Mat base;
  coverage.convertTo(base, CV_16U, 257.0);
  return MipTexture(base, u0, v0, t);
}

cv::Mat CameraRenderer::radiance(const Rigid3& world_from_camera, double t,
                                 const std::function<Rigid3(double)>& pose_at) const {
  cv::Mat diffuse, film;
  render_radiance(world_from_camera, moment(world_from_camera, t, pose_at), diffuse, film);
  cv::Mat film3;
  cv::cvtColor(film, film3, cv::COLOR_GRAY2BGR);
  return diffuse + film3;
}

cv::Mat CameraRenderer::render(const std::function<Rigid3(double)>& pose_at, double t, std::uint64_t noise_seed,
                               int exposure_level) const {
  if (exposure_level < 0 || exposure_level > 4) {
    throw Error(ErrorKind::kInvalidArgument, "render a camera frame", "exposure_level", "it must be 0 or 1..4");
  }
  const Rigid3 pose = pose_at(t);
  // Per-thread scratch: fresh multi-megabyte buffers every frame cost more in page
  // faults than the arithmetic that fills them.
  // (Local references: worker threads must use this thread's buffers, not their own.)
  struct Scratch {
    cv::Mat rad, film, raw, rgb16;
  };
  thread_local Scratch scratch;
  cv::Mat &rad = scratch.rad, &film = scratch.film, &raw = scratch.raw, &rgb16 = scratch.rgb16;
  render_radiance(pose, moment(pose, t, pose_at), rad, film, &pose_at);
  // Motion blur: the image motion of the view centre over the exposure, as a line PSF
  // (bilinear taps along the segment). The film glint is left out: its defocus blur
  // is several times wider than the motion.
  struct Tap {
    int dx, dy;
    float w;
  };
  std::vector<Tap> taps = {{0, 0, 1.0f}};
  const double e = exposure_ms(exposure_level) / 1000.0;
  const Eigen::Vector3d axis = pose.rotate(Eigen::Vector3d::UnitZ());
  if (const auto hit = surface_.intersect(pose.translation, axis)) {
    const Eigen::Vector3d X = pose.translation + *hit * axis;
    const auto a = camera_.project(pose_at(t - e / 2).inverse() * X);
    const auto b = camera_.project(pose_at(t + e / 2).inverse() * X);
    if (a && b) {
      const Eigen::Vector2d m = *b - *a;
      const double len = m.norm();
      if (len > 0.3) {
        const int k = 2 * static_cast<int>(std::ceil(len / 2 + 1)) + 1;
        cv::Mat kernel(k, k, CV_32F, cv::Scalar(0));
        const int steps = std::max(8, static_cast<int>(len * 8));
        for (int i = 0; i <= steps; ++i) {
          const double s = static_cast<double>(i) / steps - 0.5;
          const double px = k / 2 + s * m.x(), py = k / 2 + s * m.y();
          const int ix = static_cast<int>(std::floor(px)), iy = static_cast<int>(std::floor(py));
          const float fx = static_cast<float>(px - ix), fy = static_cast<float>(py - iy);
          kernel.at<float>(iy, ix) += (1 - fx) * (1 - fy);
          kernel.at<float>(iy, ix + 1) += fx * (1 - fy);
          kernel.at<float>(iy + 1, ix) += (1 - fx) * fy;
          kernel.at<float>(iy + 1, ix + 1) += fx * fy;
        }
        const double sum = cv::sum(kernel)[0];
        taps.clear();
        for (int y = 0; y < k; ++y)
          for (int x = 0; x < k; ++x)
            if (kernel.at<float>(y, x) > 0) taps.push_back({x - k / 2, y - k / 2, static_cast<float>(kernel.at<float>(y, x) / sum)});
      }
    }
  }
  // Sensor: each pixel sees one colour through its Bayer filter and collects
  // photo-electrons with shot noise (Poisson, as a Gaussian of variance = mean) and
  // read noise; the ADC clips at full scale; white balance then scales red and blue
  // up, amplifying their noise; demosaicing interpolates the missing colours, which
  // correlates the noise over neighbouring pixels as in any colour camera.
  const int w = rad.cols, h = rad.rows;
  const double level_gain = exposure_ms(exposure_level) / (4.0 * look_.base_exposure_ms);  // 1 at level 3
  const float qe[3] = {static_cast<float>(look_.qe_blue), 1.0f, static_cast<float>(look_.qe_red)};
  float electrons[3], wb_dn[3];
  for (int c = 0; c < 3; ++c) {
    electrons[c] = static_cast<float>(look_.full_well_e * level_gain) * qe[c];
    wb_dn[c] = 4095.0f / (static_cast<float>(look_.full_well_e) * qe[c]);
  }
  const float adc = 4095.0f / static_cast<float>(look_.full_well_e);
  const float read2 = static_cast<float>(look_.read_noise_e * look_.read_noise_e);
  raw.create(h, w, CV_16U);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& rows) {
    std::vector<const cv::Vec3f*> lines(taps.size());
    for (int y = rows.start; y < rows.end; ++y) {
      for (std::size_t k = 0; k < taps.size(); ++k) lines[k] = rad.ptr<cv::Vec3f>(std::clamp(y + taps[k].dy, 0, h - 1));
      const float* fl = film.ptr<float>(y);
      auto* o = raw.ptr<std::uint16_t>(y);
      for (int x = 0; x < w; ++x) {
        const int c = bayer_channel(x, y);
        float r = fl[x];
        for (std::size_t k = 0; k < taps.size(); ++k) r += taps[k].w * lines[k][std::clamp(x + taps[k].dx, 0, w - 1)][c];
        const float e_signal = std::max(0.0f, r * electrons[c]);
        const std::uint64_t key = noise_seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(y * w + x);
        const float noisy = e_signal + std::sqrt(e_signal + read2) * gaussian(key);
        const float dn = std::min(std::max(noisy * adc, 0.0f), 4095.0f);  // the ADC's range
        o[x] = static_cast<std::uint16_t>(std::min(dn * wb_dn[c] / adc, 4095.0f) + 0.5f);
      }
    }
  });
  cv::demosaicing(raw, rgb16, cv::COLOR_BayerBG2BGR);
  static const std::array<std::uint8_t, 4096> kGamma = gamma_table();
  cv::Mat out(h, w, CV_8UC3);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const auto* in = rgb16.ptr<std::uint16_t>(y);
      auto* o = out.ptr<std::uint8_t>(y);
      for (int i = 0; i < 3 * w; ++i) o[i] = kGamma[std::min<std::size_t>(in[i], 4095)];
    }
  });
  return out;
}

}  // namespace skinmap::sim
