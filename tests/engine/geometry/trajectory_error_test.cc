#include "engine/geometry/trajectory_error.h"

#include <gtest/gtest.h>

namespace skinmap {
namespace {

std::vector<Rigid3> straight_sweep(int frames, double step_mm) {
  std::vector<Rigid3> poses;
  for (int i = 0; i < frames; ++i) {
    Rigid3 p;
    p.translation = Eigen::Vector3d(10.0 + step_mm * i, 5.0, -27.5);
    poses.push_back(p);
  }
  return poses;
}

TEST(TrajectoryError, MeasuresDriftAsTheSlopeOfErrorOverTravel) {
  const auto truth = straight_sweep(41, 1.0);
  std::vector<std::optional<Rigid3>> estimate;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    Rigid3 e = truth[i];
    e.translation.y() += 0.03 * static_cast<double>(i);  // 0.3 mm of sideways error per 10 mm
    e.translation += Eigen::Vector3d(100, -50, 3);       // another world frame
    estimate.push_back(i == 7 ? std::nullopt : std::optional<Rigid3>(e));
  }
  const auto error = trajectory_error(estimate, truth);
  ASSERT_TRUE(error);
  EXPECT_EQ(error->frames.size(), 40u);
  EXPECT_NEAR(error->drift_mm_per_10mm, 0.3, 1e-9);
  EXPECT_NEAR(error->max_translation_mm, 1.2, 1e-9);
  EXPECT_NEAR(error->travel_mm, 40.0, 1e-9);
  EXPECT_NEAR(error->max_rotation_deg, 0.0, 1e-9);
}

TEST(TrajectoryError, AlignsAnArbitraryScaleWhenAsked) {
  const auto truth = straight_sweep(20, 0.5);
  std::vector<std::optional<Rigid3>> estimate;
  for (const Rigid3& t : truth) {
    Rigid3 e = t;
    e.translation *= 0.04;  // map units of 25 mm
    estimate.emplace_back(e);
  }
  const auto error = trajectory_error(estimate, truth, true);
  ASSERT_TRUE(error);
  EXPECT_NEAR(error->scale, 25.0, 1e-9);
  EXPECT_LT(error->max_translation_mm, 1e-9);
  EXPECT_FALSE(trajectory_error(std::vector<std::optional<Rigid3>>(3), truth));
}

}  // namespace
}  // namespace skinmap
