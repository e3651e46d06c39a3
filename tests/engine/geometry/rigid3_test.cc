#include "engine/geometry/rigid3.h"

#include <array>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/geometry/rotation.h"

namespace skinmap {
namespace {

Rigid3 random_rigid(std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d w(normal(rng), normal(rng), normal(rng));
  const Eigen::Vector3d t(100.0 * normal(rng), 100.0 * normal(rng), 100.0 * normal(rng));
  return Rigid3{quaternion_from_angle_axis(w), t};
}

double max_abs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

// Message of the Error that `f` throws, or "" when it does not throw.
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

TEST(Rigid3, DefaultAndIdentityMapPointsToThemselves) {
  const Eigen::Vector3d p(1.5, -2.0, 30.0);
  EXPECT_EQ(Rigid3{} * p, p);
  EXPECT_EQ(Rigid3::identity() * p, p);
  EXPECT_EQ(Rigid3::identity().to_matrix4(), Eigen::Matrix4d::Identity());
}

TEST(Rigid3, AppliesRotationThenTranslationToPoints) {
  const Rigid3 b_from_a = Rigid3::from_rotation_matrix(
      rotation_from_angle_axis(Eigen::Vector3d(0.0, 0.0, kPi / 2.0)), Eigen::Vector3d(10, 20, 30));
  EXPECT_LT((b_from_a * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(10, 21, 30)).norm(), 1e-14);
  EXPECT_LT((b_from_a.rotate(Eigen::Vector3d(1, 0, 0)) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-15);
}

TEST(Rigid3, RowMajorLayoutPutsTranslationInTheLastColumn) {
  const Rigid3 t{Eigen::Quaterniond::Identity(), Eigen::Vector3d(4.0, 5.0, 6.0)};
  const std::array<double, 16> v = t.to_row_major16();
  EXPECT_EQ(v[3], 4.0);
  EXPECT_EQ(v[7], 5.0);
  EXPECT_EQ(v[11], 6.0);
  EXPECT_EQ(v[15], 1.0);
  EXPECT_EQ(v[12], 0.0);
}

TEST(Rigid3, RowMajorOrderMatchesTheMatrix) {
  std::mt19937 rng(1);
  const Rigid3 t = random_rigid(rng);
  const Eigen::Matrix4d m = t.to_matrix4();
  const std::array<double, 16> v = t.to_row_major16();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) EXPECT_EQ(v[static_cast<std::size_t>(4 * r + c)], m(r, c));
  }
  EXPECT_EQ(matrix4_from_row_major16(v.data()), m);
}

TEST(Rigid3, RoundTripsThroughMatrix4AndRowMajor16) {
  std::mt19937 rng(2);
  for (int i = 0; i < 100; ++i) {
    const Rigid3 t = random_rigid(rng);
    const Rigid3 from_matrix = Rigid3::from_matrix4(t.to_matrix4());
    const std::array<double, 16> array = t.to_row_major16();
    const Rigid3 from_array = Rigid3::from_row_major16(array);
    const Rigid3 from_vector =
        Rigid3::from_row_major16(std::vector<double>(array.begin(), array.end()));
    for (const Rigid3& back : {from_matrix, from_array, from_vector}) {
      EXPECT_LT(max_abs(back.to_matrix4() - t.to_matrix4()), 1e-13);
      EXPECT_NEAR(back.rotation.norm(), 1.0, 1e-15);
    }
  }
}

TEST(Rigid3, ComposesRightToLeftLikeMatrices) {
  std::mt19937 rng(3);
  const Rigid3 b_from_c = random_rigid(rng);
  const Rigid3 c_from_a = random_rigid(rng);
  const Rigid3 b_from_a = b_from_c * c_from_a;
  const Eigen::Vector3d p_a(3.0, -4.0, 12.0);
  EXPECT_LT((b_from_a * p_a - b_from_c * (c_from_a * p_a)).norm(), 1e-12);
  EXPECT_LT(max_abs(b_from_a.to_matrix4() - b_from_c.to_matrix4() * c_from_a.to_matrix4()),
            1e-12);
  // The other order is a different transform.
  EXPECT_GT(max_abs((c_from_a * b_from_c).to_matrix4() - b_from_a.to_matrix4()), 1e-3);
}

TEST(Rigid3, InverseComposesToIdentity) {
  std::mt19937 rng(4);
  for (int i = 0; i < 50; ++i) {
    const Rigid3 t = random_rigid(rng);
    // Translations of ~100 mm leave rounding of a few 1e-14 mm.
    EXPECT_LT(max_abs((t * t.inverse()).to_matrix4() - Eigen::Matrix4d::Identity()), 1e-12);
    EXPECT_LT(max_abs((t.inverse() * t).to_matrix4() - Eigen::Matrix4d::Identity()), 1e-12);
    EXPECT_LT(max_abs(t.inverse().to_matrix4() - t.to_matrix4().inverse()), 1e-12);
  }
}

TEST(Rigid3, QuaternionStaysUnitOverLongChains) {
  std::mt19937 rng(5);
  Rigid3 chain;
  for (int i = 0; i < 100000; ++i) chain = chain * random_rigid(rng).inverse();
  EXPECT_NEAR(chain.rotation.norm(), 1.0, 1e-15);
  EXPECT_TRUE(is_rotation(chain.rotation_matrix(), 1e-14, nullptr));
}

TEST(Rigid3, FromMatrix4ProjectsSlightlyNoisyRotations) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_from_angle_axis(Eigen::Vector3d(0.1, 0.2, 0.3));
  m(0, 1) += 2e-7;  // as if written with 7 digits
  const Rigid3 t = Rigid3::from_matrix4(m);
  EXPECT_TRUE(is_rotation(t.rotation_matrix(), 1e-15, nullptr));
  EXPECT_LT(max_abs(t.to_matrix4() - m), 1e-6);
}

TEST(Rigid3, RejectsAWrongLastRowSayingWhatItIs) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(3, 2) = 0.5;
  const std::string why = thrown_reason([&] { Rigid3::from_matrix4(m); });
  EXPECT_NE(why.find("last row is [0 0 0.5 1]"), std::string::npos) << why;
}

TEST(Rigid3, RejectsAScaledRotationAsNotOrthonormal) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() *= 2.0;
  const std::string why = thrown_reason([&] { Rigid3::from_matrix4(m); });
  EXPECT_NE(why.find("rotation part"), std::string::npos) << why;
  EXPECT_NE(why.find("not orthonormal"), std::string::npos) << why;
}

TEST(Rigid3, RejectsAReflection) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(2, 2) = -1.0;
  const std::string why = thrown_reason([&] { Rigid3::from_matrix4(m); });
  EXPECT_NE(why.find("reflection"), std::string::npos) << why;
}

TEST(Rigid3, RejectsNonFiniteEntries) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 3) = std::numeric_limits<double>::infinity();
  const std::string why = thrown_reason([&] { Rigid3::from_matrix4(m); });
  EXPECT_NE(why.find("non-finite"), std::string::npos) << why;
}

TEST(Rigid3, RejectsRowMajorInputOfTheWrongLength) {
  const std::string why =
      thrown_reason([] { Rigid3::from_row_major16(std::vector<double>(12, 0.0)); });
  EXPECT_NE(why.find("expected 16 numbers"), std::string::npos) << why;
  EXPECT_NE(why.find("got 12"), std::string::npos) << why;
}

TEST(Rigid3, ToleranceDecidesHowMuchRoundingIsAccepted) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = 1.0 + 1e-4;
  EXPECT_THROW(Rigid3::from_matrix4(m), Error);
  EXPECT_NO_THROW(Rigid3::from_matrix4(m, 1e-3));
}

TEST(Rigid3, IsRigidTransformExplainsFailuresForValidators) {
  std::string why;
  EXPECT_TRUE(is_rigid_transform(Eigen::Matrix4d::Identity(), 1e-9, &why));
  EXPECT_TRUE(why.empty());
  Eigen::Matrix4d shear = Eigen::Matrix4d::Identity();
  shear(0, 1) = 0.3;
  EXPECT_FALSE(is_rigid_transform(shear, 1e-6, &why));
  EXPECT_NE(why.find("not orthonormal"), std::string::npos) << why;
  EXPECT_FALSE(is_rigid_transform(shear, 1e-6, nullptr));
}

TEST(Rigid3, DistancesBetweenPosesAreInMillimetresAndDegrees) {
  const Rigid3 a{quaternion_from_angle_axis(Eigen::Vector3d(0.0, deg_to_rad(5.0), 0.0)),
                 Eigen::Vector3d(1.0, 2.0, 3.0)};
  const Rigid3 b{quaternion_from_angle_axis(Eigen::Vector3d(0.0, deg_to_rad(-7.0), 0.0)),
                 Eigen::Vector3d(4.0, 6.0, 3.0)};
  EXPECT_NEAR(translation_distance(a, b), 5.0, 1e-14);
  EXPECT_NEAR(rotation_distance_deg(a, b), 12.0, 1e-12);
  EXPECT_EQ(translation_distance(a, a), 0.0);
  EXPECT_NEAR(rotation_distance_deg(a, a), 0.0, 1e-14);
}

TEST(Rigid3, InterpolateHitsEndpointsAndTheGeodesicMidpoint) {
  const Rigid3 a{quaternion_from_angle_axis(Eigen::Vector3d(0.0, 0.0, 0.2)),
                 Eigen::Vector3d(0.0, 0.0, 0.0)};
  const Rigid3 b{quaternion_from_angle_axis(Eigen::Vector3d(0.0, 0.0, 1.0)),
                 Eigen::Vector3d(10.0, -4.0, 2.0)};
  EXPECT_LT(max_abs(interpolate(a, b, 0.0).to_matrix4() - a.to_matrix4()), 1e-15);
  EXPECT_LT(max_abs(interpolate(a, b, 1.0).to_matrix4() - b.to_matrix4()), 1e-15);
  const Rigid3 mid = interpolate(a, b, 0.5);
  EXPECT_LT((angle_axis_from_quaternion(mid.rotation) - Eigen::Vector3d(0, 0, 0.6)).norm(), 1e-14);
  EXPECT_LT((mid.translation - Eigen::Vector3d(5.0, -2.0, 1.0)).norm(), 1e-15);
  EXPECT_NEAR(mid.rotation.norm(), 1.0, 1e-15);
}

TEST(Rigid3, InterpolateTakesTheShortArcWhateverTheQuaternionSign) {
  const Eigen::Quaterniond qa = quaternion_from_angle_axis(Eigen::Vector3d(0.0, 0.0, 0.1));
  Eigen::Quaterniond qb = quaternion_from_angle_axis(Eigen::Vector3d(0.0, 0.0, 0.3));
  qb.coeffs() = -qb.coeffs();
  const Rigid3 mid = interpolate(Rigid3{qa, {}}, Rigid3{qb, {}}, 0.5);
  EXPECT_NEAR(rotation_distance_deg(mid, Rigid3{qa, {}}), rad_to_deg(0.1), 1e-12);
}

}  // namespace
}  // namespace skinmap
