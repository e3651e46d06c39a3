// Skin reflectance in physical skin coordinates: procedural natural skin, an
// artificial binary pattern (a temporary tattoo), or an image file of known size;
// the scale marker is printed on top.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/simulation/mip_texture.h"
#include "engine/simulation/scale_marker.h"

namespace skinmap::sim {

enum class TextureKind { kNatural, kArtificial, kFile };

struct TextureOptions {
  TextureKind kind = TextureKind::kNatural;
  std::string file;               // kFile: image mapped to file_width_mm, mirrored to tile
  double file_width_mm = 40.0;    // physical width of the image file
  int tone = 2;                   // 1 (light) .. 4 (dark)
  double hairs_per_cm2 = 0.3;     // 0: hairless
  double texel_mm = 0.04;         // finer than the camera's ~0.045 mm footprint at 27.5 mm
  // Natural skin only. Diffusion length of red light in the dermis (blue and green
  // travel 0.3 and 0.5 of it): it blurs the pigment's fine mottling, not the relief.
  double scattering_mm = 0.25;
  // Light the unpigmented stratum corneum scatters straight back: it veils the pigment,
  // which lowers the contrast of dark skin far more than of light skin.
  double surface_reflectance = 0.03;
  // Hairs are left out of the texture and drawn by the camera renderer where the
  // transducer has combed them at each moment (ProbeHairs); false prints them at rest.
  bool probe_moves_hairs = false;
  // Returns the first bad field's name, or "" when all are valid.
  std::string check() const;
};

struct TextureRegion {
  double u0 = 0, v0 = 0, u1 = 0, v1 = 0;  // mm
};

// One hair lying on the skin: nodes from the root to the tip in skin (u, v) mm,
// kHairSegmentMm apart, drawn with coverage 0.9 (230 of 255) and this width.
struct HairStrand {
  std::vector<Eigen::Vector2d> nodes;
  double width_mm = 0.05;
};
constexpr double kHairSegmentMm = 0.25;
// Linear reflectance (B, G, R) of a dark hair shaft.
constexpr float kHairAlbedo[3] = {0.025f, 0.028f, 0.035f};

// The patient's hairs (natural skin, options.hairs_per_cm2) that can reach `region`,
// position-defined like the texture, in the order they are drawn.
std::vector<HairStrand> skin_hairs(const TextureOptions& options, const TextureRegion& region, unsigned seed);
// Draws the strands' coverage into `coverage` (CV_8U, 0..255), whose texel (0, 0) has
// its corner at (u0, v0) and is `texel_mm` wide; later strands cover earlier ones.
void draw_hairs(const std::vector<HairStrand>& strands, double u0, double v0, double texel_mm, cv::Mat& coverage);

// Deterministic for `seed`, and position-defined: the texture of any region agrees texel
// for texel with that of any other region of the same patient (the region is widened to
// whole blocks of 64 texels). `marker` (may be null) is drawn with exact 4x4-supersampled
// coverage, so its corners are where ScaleMarker says to a fraction of a texel.
MipTexture make_skin_texture(const TextureOptions& options, const TextureRegion& region, unsigned seed,
                             const ScaleMarker* marker);

}  // namespace skinmap::sim
