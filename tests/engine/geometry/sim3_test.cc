#include "engine/geometry/sim3.h"

#include <array>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

double max_abs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

Sim3 known_sim3() {
  return Sim3{2.5, Rigid3{quaternion_from_angle_axis(Eigen::Vector3d(0.3, -0.8, 1.4)),
                          Eigen::Vector3d(120.0, -35.0, 60.0)}};
}

template <typename F>
std::string thrown_reason(F f) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidArgument);
    return e.reason();
  }
  return "";
}

std::vector<Eigen::Vector3d> random_points(std::mt19937& rng, int count) {
  std::uniform_real_distribution<double> coordinate(-50.0, 50.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) {
    points.emplace_back(coordinate(rng), coordinate(rng), coordinate(rng));
  }
  return points;
}

TEST(Sim3, AppliesScaleThenRotationThenTranslation) {
  const Sim3 s{2.0, Rigid3{quaternion_from_angle_axis(Eigen::Vector3d(0, 0, kPi / 2)),
                           Eigen::Vector3d(1.0, 0.0, 0.0)}};
  EXPECT_LT((s * Eigen::Vector3d(1.0, 0.0, 0.0) - Eigen::Vector3d(1.0, 2.0, 0.0)).norm(), 1e-15);
  const Eigen::Vector4d h = s.to_matrix4() * Eigen::Vector4d(1.0, 0.0, 0.0, 1.0);
  EXPECT_LT((h.head<3>() - Eigen::Vector3d(1.0, 2.0, 0.0)).norm(), 1e-15);
}

TEST(Sim3, ComposesRightToLeftLikeMatrices) {
  const Sim3 b_from_c = known_sim3();
  const Sim3 c_from_a{0.7, Rigid3{quaternion_from_angle_axis(Eigen::Vector3d(-1.0, 0.1, 0.2)),
                                  Eigen::Vector3d(-5.0, 8.0, 1.0)}};
  const Sim3 b_from_a = b_from_c * c_from_a;
  EXPECT_NEAR(b_from_a.scale, 1.75, 1e-15);
  EXPECT_LT(max_abs(b_from_a.to_matrix4() - b_from_c.to_matrix4() * c_from_a.to_matrix4()),
            1e-12);
  const Eigen::Vector3d p(1.0, 2.0, 3.0);
  EXPECT_LT((b_from_a * p - b_from_c * (c_from_a * p)).norm(), 1e-12);
}

TEST(Sim3, InverseComposesToIdentity) {
  const Sim3 s = known_sim3();
  EXPECT_LT(max_abs((s * s.inverse()).to_matrix4() - Eigen::Matrix4d::Identity()), 1e-13);
  EXPECT_LT(max_abs((s.inverse() * s).to_matrix4() - Eigen::Matrix4d::Identity()), 1e-13);
  EXPECT_NEAR(s.inverse().scale, 0.4, 1e-16);
}

TEST(Sim3, RoundTripsThroughRowMajor16) {
  const Sim3 s = known_sim3();
  const std::array<double, 16> v = s.to_row_major16();
  for (const Sim3& back : {Sim3::from_row_major16(v),
                           Sim3::from_row_major16(std::vector<double>(v.begin(), v.end())),
                           Sim3::from_matrix4(s.to_matrix4())}) {
    EXPECT_NEAR(back.scale, 2.5, 1e-14);
    EXPECT_LT(max_abs(back.to_matrix4() - s.to_matrix4()), 1e-13);
  }
}

TEST(Sim3, RejectsNonUniformScale) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = 2.0;
  m(1, 1) = 2.0;
  m(2, 2) = 3.0;
  const std::string why = thrown_reason([&] { Sim3::from_matrix4(m); });
  EXPECT_NE(why.find("not uniform"), std::string::npos) << why;
}

TEST(Sim3, RejectsNegativeScaleAsReflection) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() *= -2.0;
  const std::string why = thrown_reason([&] { Sim3::from_matrix4(m); });
  EXPECT_NE(why.find("negative determinant"), std::string::npos) << why;
}

TEST(Sim3, RejectsZeroScale) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>().setZero();
  const std::string why = thrown_reason([&] { Sim3::from_matrix4(m); });
  EXPECT_NE(why.find("singular"), std::string::npos) << why;
}

TEST(Sim3, RejectsShearWithEqualColumnNorms) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() << 1.0, 0.6, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, 1.0;  // unit columns
  const std::string why = thrown_reason([&] { Sim3::from_matrix4(m); });
  EXPECT_FALSE(why.empty());
}

TEST(Sim3, RejectsAWrongLastRowAndWrongLength) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(3, 3) = 2.0;
  EXPECT_NE(thrown_reason([&] { Sim3::from_matrix4(m); }).find("last row"), std::string::npos);
  EXPECT_NE(thrown_reason([] { Sim3::from_row_major16(std::vector<double>(9, 1.0)); })
                .find("expected 16 numbers"),
            std::string::npos);
}

TEST(Umeyama, RecoversAnExactSim3) {
  std::mt19937 rng(31);
  const Sim3 truth = known_sim3();
  const std::vector<Eigen::Vector3d> source = random_points(rng, 10);
  std::vector<Eigen::Vector3d> target;
  for (const auto& p : source) target.push_back(truth * p);
  const Sim3 found = align_umeyama(source, target, true);
  EXPECT_NEAR(found.scale, truth.scale, 1e-12);
  EXPECT_LT(rotation_distance_deg(found.rigid, truth.rigid), 1e-10);
  EXPECT_LT(translation_distance(found.rigid, truth.rigid), 1e-10);
}

TEST(Umeyama, RecoversAKnownSim3FromNoisyPoints) {
  std::mt19937 rng(37);
  std::normal_distribution<double> noise(0.0, 0.1);  // mm, on a 100 mm cloud
  const Sim3 truth = known_sim3();
  const std::vector<Eigen::Vector3d> source = random_points(rng, 500);
  std::vector<Eigen::Vector3d> target;
  for (const auto& p : source) {
    target.push_back(truth * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  const Sim3 found = align_umeyama(source, target, true);
  EXPECT_NEAR(found.scale, truth.scale, 1e-3);
  EXPECT_LT(rotation_distance_deg(found.rigid, truth.rigid), 0.01);
  EXPECT_LT(translation_distance(found.rigid, truth.rigid), 0.05);
  double rms = 0.0;
  for (std::size_t i = 0; i < source.size(); ++i) rms += (found * source[i] - target[i]).squaredNorm();
  rms = std::sqrt(rms / static_cast<double>(source.size()));
  EXPECT_NEAR(rms, 0.1 * std::sqrt(3.0), 0.02);  // the residual is the noise
}

TEST(Umeyama, WithoutScaleRecoversARigidTransform) {
  std::mt19937 rng(41);
  const Sim3 truth{1.0, known_sim3().rigid};
  const std::vector<Eigen::Vector3d> source = random_points(rng, 20);
  std::vector<Eigen::Vector3d> target;
  for (const auto& p : source) target.push_back(truth * p);
  const Sim3 found = align_umeyama(source, target, false);
  EXPECT_EQ(found.scale, 1.0);
  EXPECT_LT(max_abs(found.to_matrix4() - truth.to_matrix4()), 1e-10);
}

TEST(Umeyama, WithoutScaleKeepsScaleOneEvenWhenTheSetsDifferInSize) {
  std::mt19937 rng(43);
  const std::vector<Eigen::Vector3d> source = random_points(rng, 20);
  std::vector<Eigen::Vector3d> target;
  for (const auto& p : source) target.push_back(3.0 * p);
  EXPECT_EQ(align_umeyama(source, target, false).scale, 1.0);
  EXPECT_NEAR(align_umeyama(source, target, true).scale, 3.0, 1e-12);
}

TEST(Umeyama, HandlesCoplanarPointsWithoutReflecting) {
  const std::vector<Eigen::Vector3d> source = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {10, 10, 0}};
  const Sim3 truth = known_sim3();
  std::vector<Eigen::Vector3d> target;
  for (const auto& p : source) target.push_back(truth * p);
  const Sim3 found = align_umeyama(source, target, true);
  EXPECT_LT(max_abs(found.to_matrix4() - truth.to_matrix4()), 1e-10);
  EXPECT_NEAR(found.rigid.rotation_matrix().determinant(), 1.0, 1e-12);
}

TEST(Umeyama, ThrowsOnFewerThanThreePoints) {
  const std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  const std::string why = thrown_reason([&] { align_umeyama(two, two, true); });
  EXPECT_NE(why.find("at least 3"), std::string::npos) << why;
}

TEST(Umeyama, ThrowsOnCollinearPoints) {
  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 10; ++i) line.push_back(Eigen::Vector3d(1, 2, 3) + i * Eigen::Vector3d(0.3, -0.1, 0.7));
  std::mt19937 rng(47);
  const std::vector<Eigen::Vector3d> cloud = random_points(rng, 10);
  const std::string why = thrown_reason([&] { align_umeyama(line, cloud, true); });
  EXPECT_NE(why.find("one line"), std::string::npos) << why;
  EXPECT_NE(thrown_reason([&] { align_umeyama(cloud, line, true); }).find("one line"),
            std::string::npos);
}

TEST(Umeyama, ThrowsOnCoincidentPoints) {
  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(4.0, 5.0, 6.0));
  std::mt19937 rng(53);
  const std::string why = thrown_reason([&] { align_umeyama(same, random_points(rng, 5), true); });
  EXPECT_NE(why.find("coincide"), std::string::npos) << why;
}

TEST(Umeyama, ThrowsOnMismatchedSizesAndNaN) {
  std::mt19937 rng(59);
  const std::vector<Eigen::Vector3d> a = random_points(rng, 5);
  const std::vector<Eigen::Vector3d> b = random_points(rng, 6);
  EXPECT_NE(thrown_reason([&] { align_umeyama(a, b, true); }).find("differ in size"),
            std::string::npos);
  std::vector<Eigen::Vector3d> with_nan = a;
  with_nan[2].y() = std::nan("");
  EXPECT_NE(thrown_reason([&] { align_umeyama(a, with_nan, true); }).find("non-finite"),
            std::string::npos);
}

}  // namespace
}  // namespace skinmap
