#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "engine/simulation/probe_hairs.h"
#include "engine/simulation/simulator.h"

namespace skinmap::sim {
namespace {

// A dense-haired patient on the default linear sweep; everything else that changes
// with time (tissue motion, focus breathing, the gel film's ripples) is switched off,
// so that only the hairs can change between two moments.
SimulationOptions hairy(bool probe_moves_hairs) {
  SimulationOptions o;
  o.path.length_mm = 30.0;
  o.texture.hairs_per_cm2 = 4.0;
  o.texture.probe_moves_hairs = probe_moves_hairs;
  o.camera.skin_motion_mm = 0.0;
  o.camera.focus_breathing_mm = 0.0;
  o.camera.gel_film_slope = 0.0;
  o.marker = false;
  return o;
}

bool same(const HairStrand& a, const HairStrand& b) {
  if (a.nodes.size() != b.nodes.size()) return false;
  for (std::size_t i = 0; i < a.nodes.size(); ++i)
    if (a.nodes[i] != b.nodes[i]) return false;
  return true;
}

// The transducer face covers u in [c - 4, c + 4], |v| < 15 around its contact point c
// (the default sweep runs along +u from u = 42); over 4 s it slides from 42 to 62 mm.
TEST(ProbeHairs, HairsTheFaceCrossesLieAlongItsTravelAndOthersStayPut) {
  const SimulatedScene scene(hairy(true));
  const ProbeHairs* hairs = scene.probe_hairs();
  ASSERT_NE(hairs, nullptr);
  const std::vector<HairStrand> rest = hairs->rest(), at0 = hairs->at(0.0), at4 = hairs->at(4.0);
  ASSERT_EQ(at4.size(), rest.size());
  int swept = 0, swept_moved = 0, aligned = 0, far = 0, far_moved = 0;
  for (std::size_t s = 0; s < rest.size(); ++s) {
    EXPECT_TRUE(same(at0[s], rest[s]));
    const std::vector<Eigen::Vector2d>& p = at4[s].nodes;
    for (std::size_t i = 1; i < p.size(); ++i) EXPECT_NEAR((p[i] - p[i - 1]).norm(), kHairSegmentMm, 1e-9);
    const Eigen::Vector2d root = rest[s].nodes.front();
    EXPECT_EQ(root, p.front()) << "roots stay in their follicles";
    // Roots well inside the band the face swept: the whole shaft was under the face.
    if (root.x() > 44 && root.x() < 52 && std::abs(root.y()) < 12) {
      ++swept;
      swept_moved += !same(at4[s], rest[s]);
      const Eigen::Vector2d along = (p.back() - p.front()).normalized();
      aligned += along.x() > 0.95;
    }
    // Shafts that never come within 3 mm of the swept band.
    bool near = false;
    for (const Eigen::Vector2d& q : rest[s].nodes) near |= q.x() > 35 && q.x() < 69 && std::abs(q.y()) < 19.5;
    if (!near) {
      ++far;
      far_moved += !same(at4[s], rest[s]);
    }
  }
  std::printf("[ measure ] swept hairs %d (moved %d, along the travel %d); far hairs %d (moved %d)\n", swept,
              swept_moved, aligned, far, far_moved);
  ASSERT_GE(swept, 5);
  EXPECT_EQ(swept_moved, swept);
  EXPECT_GE(aligned, swept * 9 / 10);
  ASSERT_GE(far, 20);
  EXPECT_EQ(far_moved, 0);
}

// A camera held over skin the face slides across between two moments sees the hairs
// there move; one held over skin the face never reaches sees the same image.
TEST(ProbeHairs, ViewsChangeBetweenMomentsOnlyWhereTheProbePasses) {
  for (const bool moves : {true, false}) {
    const SimulatedScene scene(hairy(moves));
    const Rigid3 start = scene.world_from_camera(0);  // looking at u = 0, far behind the face
    Rigid3 crossed = start;                          // looking at u = 52, crossed over 4 s
    crossed.translation += scene.surface().point(52.0, 0.0) - scene.surface().point(0.0, 0.0);
    const CameraRenderer& r = scene.camera_renderer();
    const cv::Mat crossed_before = r.radiance(crossed, 0.0), crossed_after = r.radiance(crossed, 4.0);
    const cv::Mat start_before = r.radiance(start, 0.0), start_after = r.radiance(start, 4.0);
    cv::Mat changed;
    cv::compare(cv::abs(crossed_before - crossed_after), cv::Scalar::all(0.02), changed, cv::CMP_GT);
    cv::cvtColor(changed, changed, cv::COLOR_BGR2GRAY);
    const int changed_px = cv::countNonZero(changed);
    const double still = cv::norm(start_before, start_after, cv::NORM_INF);
    std::printf("[ measure ] probe moves hairs %d: %d px changed where the face passed; max change elsewhere %.2g\n",
                moves, changed_px, still);
    EXPECT_EQ(still, 0.0);
    if (moves) {
      EXPECT_GT(changed_px, 2000);
    } else {
      EXPECT_EQ(changed_px, 0) << "without the option nothing else changes with time in this scene";
    }
  }
}

}  // namespace
}  // namespace skinmap::sim
