// align_visits on pose pairs with a known visit-to-visit transform, noise and
// relocalization failures.
#include <gtest/gtest.h>

#include <random>

#include "engine/geometry/rotation.h"
#include "server/visit_alignment.h"

namespace skinmap::server {
namespace {

TEST(VisitAlignment, RecoversTheTransformDespiteNoiseAndWrongRelocalizations) {
  const Rigid3 truth{quaternion_from_angle_axis(Eigen::Vector3d(0.05, -0.2, 0.3)), Eigen::Vector3d(12.0, -4.0, 2.5)};
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<std::pair<Rigid3, Rigid3>> pairs;
  for (int i = 0; i < 30; ++i) {
    // A straight sweep: the camera centres alone would leave the roll about it open.
    const Rigid3 b{quaternion_from_angle_axis(Eigen::Vector3d(0.0, 0.01 * i, 0.0)), Eigen::Vector3d(0.5 * i, 0.0, 20.0)};
    Rigid3 a = truth * b;
    a.translation += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    if (i % 7 == 3) a.translation += Eigen::Vector3d(8.0, 3.0, -5.0);  // relocalized at the wrong place
    pairs.emplace_back(a, b);
  }
  const std::optional<VisitAlignment> found = align_visits(pairs);
  ASSERT_TRUE(found);
  EXPECT_EQ(found->frames_paired, 30u);
  EXPECT_EQ(found->frames_used, 26u);  // the four wrong frames dropped
  EXPECT_LT(translation_distance(found->first_from_this, truth), 0.1);
  EXPECT_LT(rotation_distance_deg(found->first_from_this, truth), 0.2);
  EXPECT_LT(found->residual_mm, 0.15);
}

TEST(VisitAlignment, NothingWithoutPairs) { EXPECT_FALSE(align_visits({})); }

}  // namespace
}  // namespace skinmap::server
