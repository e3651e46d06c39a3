#include "engine/slam/surface_consistency.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace skinmap {
namespace {

// Points of a skin surface 27.5 mm away, tilted by `slope` (mm of depth per px) and
// curved like a limb; a `ghost_fraction` of them 18% deeper, as gel drifting at 15% of
// the probe's speed triangulates.
struct Scene {
  DepthSamples samples;
  std::vector<bool> ghost;
};

Scene make_scene(int count, double ghost_fraction, double slope, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 640.0), v(0.0, 480.0), unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.15);
  Scene s;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector2d p(u(rng), v(rng));
    const double x_mm = (p.x() - 320.0) * 27.5 / 617.0;
    const double depth = 27.5 + slope * (p.y() - 240.0) + (40.0 - std::sqrt(40.0 * 40.0 - x_mm * x_mm)) + noise(rng);
    const bool ghost = unit(rng) < ghost_fraction;
    s.samples.pixels.push_back(p);
    s.samples.depths.push_back(ghost ? depth * 1.18 : depth);
    s.ghost.push_back(ghost);
  }
  return s;
}

void expect_separates(const Scene& s, const std::vector<bool>& consistent, double min_kept, double min_rejected) {
  int real = 0, kept = 0, ghosts = 0, rejected = 0;
  for (std::size_t i = 0; i < s.ghost.size(); ++i) {
    if (s.ghost[i]) {
      ++ghosts;
      rejected += consistent[i] ? 0 : 1;
    } else {
      ++real;
      kept += consistent[i] ? 1 : 0;
    }
  }
  EXPECT_GE(kept, min_kept * real) << kept << " of " << real << " skin points kept";
  if (ghosts > 0) {
    EXPECT_GE(rejected, min_rejected * ghosts) << rejected << " of " << ghosts << " ghosts rejected";
  }
}

TEST(SurfaceConsistency, RejectsAGelLayerAmongSkinPointsOnATiltedLimb) {
  const Scene s = make_scene(1200, 0.3, 0.01, 1);
  // Measured: ~94% of the skin points kept, the rest lost to neighbourhoods the ghosts skew.
  expect_separates(s, consistent_with_local_surface({}, s.samples, {}), 0.9, 0.9);
}

TEST(SurfaceConsistency, KeepsCleanSkinWhateverItsShape) {
  const Scene s = make_scene(800, 0.0, 0.02, 2);  // 45% tilt-like depth slope across the view
  expect_separates(s, consistent_with_local_surface({}, s.samples, {}), 0.97, 0.0);
}

TEST(SurfaceConsistency, ChecksCandidatesAgainstTrustedReferences) {
  const Scene references = make_scene(600, 0.0, 0.0, 3);
  const Scene candidates = make_scene(200, 0.5, 0.0, 4);  // half ghosts: only the references can tell
  expect_separates(candidates, consistent_with_local_surface(references.samples, candidates.samples, {}), 0.95, 0.9);
}

TEST(SurfaceConsistency, KeepsIsolatedPointsItHasNoEvidenceAgainst) {
  DepthSamples lone;
  lone.pixels = {{10.0, 10.0}, {600.0, 400.0}};
  lone.depths = {27.5, 40.0};
  const std::vector<bool> consistent = consistent_with_local_surface({}, lone, {});
  EXPECT_TRUE(consistent[0]);
  EXPECT_TRUE(consistent[1]);
}

TEST(SurfaceConsistency, OptionsNameTheBadField) {
  SurfaceConsistencyOptions o;
  o.min_neighbours = 2;
  EXPECT_NE(o.check().find("min_neighbours"), std::string::npos);
}

}  // namespace
}  // namespace skinmap
