#include "engine/geometry/rotation.h"

#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "engine/core/error.h"

namespace skinmap {
namespace {

Eigen::Vector3d random_unit_vector(std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

TEST(Rotation, DegreesAndRadiansConvertBothWays) {
  EXPECT_DOUBLE_EQ(deg_to_rad(180.0), kPi);
  EXPECT_DOUBLE_EQ(deg_to_rad(90.0), kPi / 2.0);
  EXPECT_DOUBLE_EQ(rad_to_deg(kPi / 4.0), 45.0);
  EXPECT_NEAR(rad_to_deg(deg_to_rad(37.25)), 37.25, 1e-12);
}

TEST(Rotation, HatMatrixComputesCrossProduct) {
  const Eigen::Vector3d w(0.3, -1.2, 2.0);
  const Eigen::Vector3d v(-0.7, 0.4, 1.5);
  EXPECT_LT((hat(w) * v - w.cross(v)).norm(), 1e-15);
}

TEST(Rotation, ExpOfZeroIsIdentity) {
  EXPECT_EQ(rotation_from_angle_axis(Eigen::Vector3d::Zero()), Eigen::Matrix3d::Identity());
  EXPECT_EQ(angle_axis_from_rotation(Eigen::Matrix3d::Identity()), Eigen::Vector3d::Zero());
}

TEST(Rotation, ExpMatchesEigenAngleAxisOnRandomRotations) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(0.0, kPi);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d axis = random_unit_vector(rng);
    const double a = angle(rng);
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(a, axis).toRotationMatrix();
    EXPECT_LT((rotation_from_angle_axis(a * axis) - expected).cwiseAbs().maxCoeff(), 1e-14);
  }
}

TEST(Rotation, QuarterTurnAboutZMapsXToY) {
  const Eigen::Matrix3d r = rotation_from_angle_axis(Eigen::Vector3d(0.0, 0.0, kPi / 2.0));
  EXPECT_LT((r * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
}

TEST(Rotation, LogInvertsExpOnRandomRotations) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(0.0, kPi - 1e-3);
  double worst = 0.0;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d w = angle(rng) * random_unit_vector(rng);
    worst = std::max(worst, (angle_axis_from_rotation(rotation_from_angle_axis(w)) - w).norm());
  }
  EXPECT_LT(worst, 1e-13);
}

TEST(Rotation, LogInvertsExpAtSmallAnglesWithRelativeAccuracy) {
  std::mt19937 rng(13);
  for (double a : {1e-15, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3}) {
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d w = a * random_unit_vector(rng);
      const Eigen::Vector3d back = angle_axis_from_rotation(rotation_from_angle_axis(w));
      EXPECT_LT((back - w).norm(), 1e-9 * a + 1e-16) << "angle " << a;
    }
  }
}

TEST(Rotation, LogIsAccurateNearPi) {
  std::mt19937 rng(17);
  for (double gap : {1e-3, 1e-6, 1e-9, 1e-12}) {
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d axis = random_unit_vector(rng);
      const double a = kPi - gap;
      const Eigen::Vector3d back = angle_axis_from_rotation(rotation_from_angle_axis(a * axis));
      EXPECT_NEAR(back.norm(), a, 1e-13) << "pi - " << gap;
      EXPECT_LT((back.normalized() - axis).norm(), 1e-8) << "pi - " << gap;
    }
  }
}

TEST(Rotation, LogAtExactlyPiGivesAngle180AndTheAxisUpToSign) {
  std::mt19937 rng(19);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d axis = random_unit_vector(rng);
    const Eigen::Matrix3d r = 2.0 * axis * axis.transpose() - Eigen::Matrix3d::Identity();
    const Eigen::Vector3d back = angle_axis_from_rotation(r);
    EXPECT_NEAR(back.norm(), kPi, 1e-12);
    EXPECT_NEAR(std::abs(back.normalized().dot(axis)), 1.0, 1e-12);
    EXPECT_LT((rotation_from_angle_axis(back) - r).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Rotation, LogOfQuaternionTakesTheShortWay) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()));
  const Eigen::Quaterniond negated(-q.w(), -q.x(), -q.y(), -q.z());
  EXPECT_LT((angle_axis_from_quaternion(negated) - Eigen::Vector3d(0.0, 0.5, 0.0)).norm(), 1e-15);
}

TEST(Rotation, AngleBetweenRotationsIsInDegrees) {
  const Eigen::Matrix3d a = rotation_from_angle_axis(Eigen::Vector3d(0.0, 0.0, deg_to_rad(10.0)));
  const Eigen::Matrix3d b = rotation_from_angle_axis(Eigen::Vector3d(0.0, 0.0, deg_to_rad(40.0)));
  EXPECT_NEAR(angle_between_deg(a, b), 30.0, 1e-12);
  EXPECT_NEAR(angle_between_deg(b, a), 30.0, 1e-12);
  EXPECT_NEAR(angle_between_deg(Eigen::Quaterniond(a), Eigen::Quaterniond(b)), 30.0, 1e-12);
}

TEST(Rotation, AngleBetweenRotationsResolvesMicroradians) {
  // acos of the trace would give 0 (or noise of ~1e-6 deg) here.
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, 2.0, -0.5).normalized();
  const double angle = 1e-9;
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond b = a * Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis));
  EXPECT_NEAR(angle_between_deg(a, b), rad_to_deg(angle), 1e-15);
}

TEST(Rotation, AngleBetweenIgnoresQuaternionSign) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond negated(-q.w(), -q.x(), -q.y(), -q.z());
  EXPECT_NEAR(angle_between_deg(q, negated), 0.0, 1e-12);
}

TEST(Rotation, NearestRotationOfARotationIsItself) {
  const Eigen::Matrix3d r = rotation_from_angle_axis(Eigen::Vector3d(0.4, -0.2, 1.1));
  EXPECT_LT((nearest_rotation(r) - r).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Rotation, NearestRotationOfANoisyRotationIsProperAndClose) {
  std::mt19937 rng(23);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Matrix3d r = rotation_from_angle_axis(2.5 * random_unit_vector(rng));
    Eigen::Matrix3d noisy = r;
    for (int k = 0; k < 9; ++k) noisy(k / 3, k % 3) += noise(rng);
    const Eigen::Matrix3d cleaned = nearest_rotation(noisy);
    EXPECT_TRUE(is_rotation(cleaned, 1e-12, nullptr));
    EXPECT_NEAR(cleaned.determinant(), 1.0, 1e-12);
    // Removing the symmetric part of the noise leaves an error below the noise itself.
    EXPECT_LT(angle_between_deg(cleaned, r), rad_to_deg(5e-3));
    EXPECT_LE((cleaned - noisy).norm(), (r - noisy).norm() + 1e-12);
  }
}

TEST(Rotation, NearestRotationOfAReflectionHasDeterminantPlusOne) {
  const Eigen::Matrix3d mirror = Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal();
  const Eigen::Matrix3d cleaned = nearest_rotation(2.0 * mirror);
  EXPECT_NEAR(cleaned.determinant(), 1.0, 1e-12);
  EXPECT_TRUE(is_rotation(cleaned, 1e-12, nullptr));
}

TEST(Rotation, NearestRotationOfAScaledRotationRemovesTheScale) {
  const Eigen::Matrix3d r = rotation_from_angle_axis(Eigen::Vector3d(-1.0, 0.5, 0.25));
  EXPECT_LT((nearest_rotation(3.7 * r) - r).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(Rotation, NearestRotationRejectsNonFiniteInput) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  m(1, 2) = std::nan("");
  EXPECT_THROW(nearest_rotation(m), Error);
}

TEST(Rotation, IsRotationAcceptsARotation) {
  std::string why = "unchanged";
  EXPECT_TRUE(is_rotation(rotation_from_angle_axis(Eigen::Vector3d(1.0, 2.0, 3.0)), 1e-9, &why));
  EXPECT_EQ(why, "unchanged");
}

TEST(Rotation, IsRotationSaysByHowMuchAMatrixIsNotOrthonormal) {
  std::string why;
  EXPECT_FALSE(is_rotation(1.01 * Eigen::Matrix3d::Identity(), 1e-6, &why));
  EXPECT_NE(why.find("not orthonormal"), std::string::npos) << why;
  EXPECT_NE(why.find("0.0201"), std::string::npos) << why;  // 1.01^2 - 1
}

TEST(Rotation, IsRotationNamesAReflection) {
  std::string why;
  const Eigen::Matrix3d mirror = Eigen::Vector3d(1.0, -1.0, 1.0).asDiagonal();
  EXPECT_FALSE(is_rotation(mirror, 1e-6, &why));
  EXPECT_NE(why.find("reflection"), std::string::npos) << why;
  EXPECT_EQ(why.find("orthonormal"), std::string::npos) << why;
}

TEST(Rotation, IsRotationRejectsNaN) {
  std::string why;
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  m(0, 0) = std::nan("");
  EXPECT_FALSE(is_rotation(m, 1e-6, &why));
  EXPECT_NE(why.find("finite"), std::string::npos) << why;
}

TEST(Rotation, IsRotationWorksWithoutAReasonString) {
  EXPECT_FALSE(is_rotation(Eigen::Matrix3d::Zero(), 1e-6, nullptr));
}

}  // namespace
}  // namespace skinmap
