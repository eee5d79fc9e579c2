// Unit and property tests of engram/core/transform.hpp.
#include "engram/core/transform.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <unsupported/Eigen/MatrixFunctions>

#include "engram/core/errors.hpp"

namespace engram {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kSamples = 200;
constexpr unsigned kSeed = 20240611U;

// Smallest signed difference between two angles, in (-pi, pi].
double angleDifference(double a, double b) { return std::remainder(a - b, 2.0 * kPi); }

Eigen::Vector3d randomUnitVector(std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  } while (v.norm() < 1e-6);
  return v.normalized();
}

Eigen::Vector3d randomTranslation(std::mt19937& rng, double half_extent = 10.0) {
  std::uniform_real_distribution<double> coordinate(-half_extent, half_extent);
  return {coordinate(rng), coordinate(rng), coordinate(rng)};
}

// A rigid transform with a uniformly random axis, an angle in [0, max_angle] and a translation
// in the cube [-10, 10]^3.
Transform randomTransform(std::mt19937& rng, double max_angle = kPi - 1e-3) {
  std::uniform_real_distribution<double> angle(0.0, max_angle);
  Transform transform = Transform::Identity();
  transform.linear() = Eigen::AngleAxisd(angle(rng), randomUnitVector(rng)).toRotationMatrix();
  transform.translation() = randomTranslation(rng);
  return transform;
}

// Independent reference: the matrix exponential of the 4x4 twist [phi^ rho; 0 0].
Eigen::Matrix4d referenceExp(const Vector6d& xi) {
  Eigen::Matrix4d twist = Eigen::Matrix4d::Zero();
  twist(0, 1) = -xi(5);
  twist(0, 2) = xi(4);
  twist(1, 0) = xi(5);
  twist(1, 2) = -xi(3);
  twist(2, 0) = -xi(4);
  twist(2, 1) = xi(3);
  twist.topRightCorner<3, 1>() = xi.head<3>();
  return twist.exp();
}

Vector6d twist(const Eigen::Vector3d& rho, const Eigen::Vector3d& phi) {
  Vector6d xi;
  xi << rho, phi;
  return xi;
}

// Hand-written elementary rotations, independent of Eigen::AngleAxis.
Eigen::Matrix3d rotX(double a) {
  Eigen::Matrix3d m;
  m << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return m;
}
Eigen::Matrix3d rotY(double a) {
  Eigen::Matrix3d m;
  m << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return m;
}
Eigen::Matrix3d rotZ(double a) {
  Eigen::Matrix3d m;
  m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return m;
}

// ---------------------------------------------------------------------------------------------
// Frame convention and construction

TEST(Transform, FrameConventionMapsPointsOfBIntoA) {
  // Frame b sits at (1, 0, 0) in frame a: the origin of b is (1, 0, 0) in a.
  const Transform T_a_b = makeTransform(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
  EXPECT_TRUE((T_a_b * Eigen::Vector3d::Zero()).isApprox(Eigen::Vector3d(1.0, 0.0, 0.0)));

  // b rotated by +90 deg about z and placed at (1, 2, 0): b's x axis points along a's y axis.
  const Transform T_a_b2 = makePlanarTransform(1.0, 2.0, kPi / 2.0);
  const Eigen::Vector3d p_a = T_a_b2 * Eigen::Vector3d(1.0, 0.0, 0.0);
  EXPECT_NEAR(p_a.x(), 1.0, 1e-12);
  EXPECT_NEAR(p_a.y(), 3.0, 1e-12);
  EXPECT_NEAR(p_a.z(), 0.0, 1e-12);
}

TEST(Transform, CompositionChainsFrames) {
  std::mt19937 rng(kSeed);
  for (int i = 0; i < kSamples; ++i) {
    const Transform T_a_b = randomTransform(rng);
    const Transform T_b_c = randomTransform(rng);
    const Eigen::Vector3d p_c = randomTranslation(rng);
    const Transform T_a_c = T_a_b * T_b_c;
    EXPECT_TRUE((T_a_c * p_c).isApprox(T_a_b * (T_b_c * p_c), 1e-12)) << "sample " << i;
  }
}

TEST(Transform, MakeTransformIsIntrinsicZYX) {
  const double roll = 0.3;
  const double pitch = -0.7;
  const double yaw = 1.9;
  const Transform t = makeTransform(1.0, -2.0, 3.0, roll, pitch, yaw);
  const Eigen::Matrix3d expected = rotZ(yaw) * rotY(pitch) * rotX(roll);
  EXPECT_TRUE(t.linear().isApprox(expected, 1e-12));
  EXPECT_TRUE(t.translation().isApprox(Eigen::Vector3d(1.0, -2.0, 3.0)));

  // Order matters: yaw then roll (both 90 deg) sends y to z; the other order would give -x.
  const Transform yaw_roll = makeTransform(0, 0, 0, kPi / 2.0, 0.0, kPi / 2.0);
  EXPECT_TRUE((yaw_roll.linear() * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ(), 1e-12));

  XyzRpy pose;
  pose.x = 1.0;
  pose.y = -2.0;
  pose.z = 3.0;
  pose.roll = roll;
  pose.pitch = pitch;
  pose.yaw = yaw;
  EXPECT_TRUE(isApprox(makeTransform(pose), t));
}

TEST(Transform, MakePlanarTransformIsYawOnly) {
  const Transform t = makePlanarTransform(2.0, -1.0, 0.4);
  EXPECT_TRUE(t.linear().isApprox(rotZ(0.4), 1e-12));
  EXPECT_TRUE(t.translation().isApprox(Eigen::Vector3d(2.0, -1.0, 0.0)));
}

// ---------------------------------------------------------------------------------------------
// Euler decomposition

TEST(Transform, XyzRpyRoundTripAwayFromGimbalLock) {
  std::mt19937 rng(kSeed + 1);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::uniform_real_distribution<double> pitch(-kPi / 2.0 + 0.05, kPi / 2.0 - 0.05);
  std::uniform_real_distribution<double> coordinate(-50.0, 50.0);
  for (int i = 0; i < kSamples; ++i) {
    XyzRpy in;
    in.x = coordinate(rng);
    in.y = coordinate(rng);
    in.z = coordinate(rng);
    in.roll = angle(rng);
    in.pitch = pitch(rng);
    in.yaw = angle(rng);
    const Transform t = makeTransform(in);
    const XyzRpy out = toXyzRpy(t);
    EXPECT_DOUBLE_EQ(out.x, in.x);
    EXPECT_DOUBLE_EQ(out.y, in.y);
    EXPECT_DOUBLE_EQ(out.z, in.z);
    EXPECT_NEAR(angleDifference(out.roll, in.roll), 0.0, 1e-9) << "sample " << i;
    EXPECT_NEAR(out.pitch, in.pitch, 1e-9) << "sample " << i;
    EXPECT_NEAR(angleDifference(out.yaw, in.yaw), 0.0, 1e-9) << "sample " << i;
    EXPECT_TRUE(isApprox(makeTransform(out), t, 1e-12, 1e-9)) << "sample " << i;
  }
}

TEST(Transform, XyzRpyOfAnyRotationRecomposes) {
  std::mt19937 rng(kSeed + 2);
  for (int i = 0; i < kSamples; ++i) {
    const Transform t = randomTransform(rng, kPi);
    const XyzRpy out = toXyzRpy(t);
    EXPECT_GE(out.pitch, -kPi / 2.0);
    EXPECT_LE(out.pitch, kPi / 2.0);
    EXPECT_TRUE(isApprox(makeTransform(out), t, 1e-12, 1e-8)) << "sample " << i;
  }
}

TEST(Transform, XyzRpyAtGimbalLockRecomposesTheSameRotation) {
  for (const double pitch : {kPi / 2.0, -kPi / 2.0}) {
    for (const double roll : {0.0, 0.3, -2.0}) {
      for (const double yaw : {0.0, 0.5, 2.9}) {
        const Transform t = makeTransform(0.1, 0.2, 0.3, roll, pitch, yaw);
        const XyzRpy out = toXyzRpy(t);
        EXPECT_NEAR(out.pitch, pitch, 1e-12) << "pitch " << pitch << " roll " << roll << " yaw " << yaw;
        EXPECT_TRUE(std::isfinite(out.roll) && std::isfinite(out.yaw));
        EXPECT_TRUE(isApprox(makeTransform(out), t, 1e-12, 1e-12))
            << "pitch " << pitch << " roll " << roll << " yaw " << yaw;
      }
    }
  }
}

TEST(Transform, XyzRpyNearGimbalLockRecomposes) {
  // Just inside and outside the decomposition's gimbal-lock threshold.
  for (const double offset : {1e-3, 1e-5, 1e-6, 1e-7, 1e-9}) {
    for (const double sign : {1.0, -1.0}) {
      const Transform t = makeTransform(0.0, 0.0, 0.0, 0.4, sign * (kPi / 2.0 - offset), -1.2);
      EXPECT_TRUE(isApprox(makeTransform(toXyzRpy(t)), t, 1e-12, 1e-6))
          << "offset " << offset << " sign " << sign;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Quaternions

TEST(Transform, MakeTransformFromQuaternionMatchesEigen) {
  std::mt19937 rng(kSeed + 3);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int i = 0; i < kSamples; ++i) {
    Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
    q.normalize();
    const Transform t = makeTransformFromQuaternion(1.0, 2.0, 3.0, q.x(), q.y(), q.z(), q.w());
    EXPECT_TRUE(t.linear().isApprox(q.toRotationMatrix(), 1e-12)) << "sample " << i;
    EXPECT_TRUE(t.translation().isApprox(Eigen::Vector3d(1.0, 2.0, 3.0)));
    EXPECT_TRUE(isValidRigid(t));
  }
}

TEST(Transform, MakeTransformFromQuaternionNormalises) {
  std::mt19937 rng(kSeed + 4);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int i = 0; i < kSamples; ++i) {
    Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
    q.normalize();
    const Transform unit = makeTransformFromQuaternion(0, 0, 0, q.x(), q.y(), q.z(), q.w());
    const Transform scaled =
        makeTransformFromQuaternion(0, 0, 0, 3 * q.x(), 3 * q.y(), 3 * q.z(), 3 * q.w());
    const Transform negated = makeTransformFromQuaternion(0, 0, 0, -q.x(), -q.y(), -q.z(), -q.w());
    EXPECT_TRUE(isValidRigid(scaled, 1e-12)) << "sample " << i;
    EXPECT_TRUE(isApprox(scaled, unit, 1e-12, 1e-9)) << "sample " << i;
    EXPECT_TRUE(isApprox(negated, unit, 1e-12, 1e-9)) << "sample " << i;
  }
  // A quaternion rounded to 4 digits, as in a trajectory file.
  const Transform rounded = makeTransformFromQuaternion(0, 0, 0, 0.1826, 0.3651, 0.5477, 0.7303);
  EXPECT_TRUE(isValidRigid(rounded, 1e-12));
}

TEST(Transform, MakeTransformFromQuaternionRejectsZeroAndNonFinite) {
  EXPECT_THROW(makeTransformFromQuaternion(0, 0, 0, 0, 0, 0, 0), LogicError);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(makeTransformFromQuaternion(0, 0, 0, nan, 0, 0, 1), LogicError);
  EXPECT_THROW(makeTransformFromQuaternion(0, 0, 0, 0, 0, inf, 1), LogicError);
  try {
    makeTransformFromQuaternion(0, 0, 0, 0, 0, 0, 0);
    FAIL() << "expected LogicError";
  } catch (const LogicError& error) {
    EXPECT_NE(std::string(error.what()).find("quaternion norm"), std::string::npos) << error.what();
  }
}

// ---------------------------------------------------------------------------------------------
// SE(3) exponential and logarithm

TEST(Transform, ExpSe3MatchesMatrixExponential) {
  std::mt19937 rng(kSeed + 5);
  std::uniform_real_distribution<double> angle(0.0, kPi - 1e-3);
  for (int i = 0; i < kSamples; ++i) {
    const Vector6d xi = twist(randomTranslation(rng, 5.0), angle(rng) * randomUnitVector(rng));
    const Transform t = expSe3(xi);
    EXPECT_TRUE(isValidRigid(t, 1e-12)) << "sample " << i;
    EXPECT_TRUE(t.matrix().isApprox(referenceExp(xi), 1e-10)) << "sample " << i << "\n" << xi.transpose();
  }
}

TEST(Transform, ExpSe3OfPureTranslationIsTheTranslation) {
  const Vector6d xi = twist(Eigen::Vector3d(1.5, -2.0, 0.25), Eigen::Vector3d::Zero());
  const Transform t = expSe3(xi);
  EXPECT_TRUE(t.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-15));
  EXPECT_TRUE(t.translation().isApprox(Eigen::Vector3d(1.5, -2.0, 0.25), 1e-15));
  EXPECT_TRUE(logSe3(t).isApprox(xi, 1e-15));
}

TEST(Transform, ExpSe3OfPureRotationIsAngleAxis) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, -2.0, 0.5).normalized();
  const Transform t = expSe3(twist(Eigen::Vector3d::Zero(), 1.2 * axis));
  EXPECT_TRUE(t.linear().isApprox(Eigen::AngleAxisd(1.2, axis).toRotationMatrix(), 1e-12));
  EXPECT_LT(t.translation().norm(), 1e-15);
  // Rotating about z by 90 deg while moving along x traces a quarter circle of length 1:
  // the end point is (sin(pi/2), 1 - cos(pi/2)) / (pi/2) = (2/pi, 2/pi).
  const Transform arc = expSe3(twist(Eigen::Vector3d(1.0, 0.0, 0.0), Eigen::Vector3d(0, 0, kPi / 2.0)));
  EXPECT_NEAR(arc.translation().x(), 2.0 / kPi, 1e-12);
  EXPECT_NEAR(arc.translation().y(), 2.0 / kPi, 1e-12);
  EXPECT_NEAR(arc.translation().z(), 0.0, 1e-12);
}

TEST(Transform, LogSe3InvertsExpSe3) {
  std::mt19937 rng(kSeed + 6);
  std::uniform_real_distribution<double> angle(0.0, kPi - 1e-3);
  for (int i = 0; i < kSamples; ++i) {
    const Vector6d xi = twist(randomTranslation(rng, 5.0), angle(rng) * randomUnitVector(rng));
    const Vector6d back = logSe3(expSe3(xi));
    EXPECT_LT((back - xi).norm(), 1e-9 * (1.0 + xi.norm())) << "sample " << i << "\n"
                                                            << xi.transpose() << "\n"
                                                            << back.transpose();
  }
}

TEST(Transform, ExpSe3InvertsLogSe3) {
  std::mt19937 rng(kSeed + 7);
  for (int i = 0; i < kSamples; ++i) {
    const Transform t = randomTransform(rng);
    EXPECT_TRUE(isApprox(expSe3(logSe3(t)), t, 1e-9, 1e-9)) << "sample " << i;
  }
}

TEST(Transform, ExpLogSe3AtSmallAndLargeAngles) {
  std::mt19937 rng(kSeed + 8);
  for (const double angle : {0.0, 1e-12, 1e-10, 1e-9, 5e-9, 1e-8, 2e-8, 1e-6, 1e-4, 1e-2, 1.0, 3.0,
                             kPi - 1e-2, kPi - 1e-3}) {
    for (int i = 0; i < 10; ++i) {
      const Vector6d xi = twist(randomTranslation(rng, 2.0), angle * randomUnitVector(rng));
      const Transform t = expSe3(xi);
      EXPECT_TRUE(isValidRigid(t, 1e-12)) << "angle " << angle;
      EXPECT_TRUE(t.matrix().isApprox(referenceExp(xi), 1e-10)) << "angle " << angle;
      const Vector6d back = logSe3(t);
      EXPECT_LT((back - xi).norm(), 1e-9 * (1.0 + xi.norm())) << "angle " << angle;
      // The rotation part must keep its magnitude even when tiny.
      EXPECT_NEAR(back.tail<3>().norm(), angle, 1e-9 * angle + 1e-15) << "angle " << angle;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Composition and inverse

TEST(Transform, InverseComposesToIdentity) {
  std::mt19937 rng(kSeed + 9);
  for (int i = 0; i < kSamples; ++i) {
    const Transform a = randomTransform(rng);
    const Transform b = randomTransform(rng);
    EXPECT_TRUE(isApprox(a * a.inverse(), Transform::Identity(), 1e-12, 1e-9)) << "sample " << i;
    EXPECT_TRUE(isApprox(a.inverse() * a, Transform::Identity(), 1e-12, 1e-9)) << "sample " << i;
    EXPECT_TRUE(isApprox((a * b).inverse(), b.inverse() * a.inverse(), 1e-12, 1e-9)) << "sample " << i;
    // exp(-xi) is the inverse of exp(xi).
    const Vector6d xi = logSe3(a);
    EXPECT_TRUE(isApprox(expSe3(-xi), a.inverse(), 1e-9, 1e-9)) << "sample " << i;
  }
}

// ---------------------------------------------------------------------------------------------
// Angles

TEST(Transform, NormalizeAngleExactValues) {
  EXPECT_DOUBLE_EQ(normalizeAngle(0.0), 0.0);
  EXPECT_DOUBLE_EQ(normalizeAngle(kPi), kPi);
  EXPECT_DOUBLE_EQ(normalizeAngle(-kPi), kPi);
  EXPECT_NEAR(normalizeAngle(2.0 * kPi), 0.0, 1e-15);
  EXPECT_NEAR(normalizeAngle(-2.0 * kPi), 0.0, 1e-15);
  EXPECT_NEAR(normalizeAngle(4.0 * kPi), 0.0, 1e-14);
  EXPECT_NEAR(normalizeAngle(-6.0 * kPi), 0.0, 1e-14);
  EXPECT_NEAR(normalizeAngle(2.0 * kPi - 0.1), -0.1, 1e-15);
  EXPECT_NEAR(normalizeAngle(-2.0 * kPi + 0.1), 0.1, 1e-15);
  EXPECT_NEAR(normalizeAngle(kPi + 0.1), -kPi + 0.1, 1e-15);
  EXPECT_NEAR(normalizeAngle(-kPi - 0.1), kPi - 0.1, 1e-15);
  EXPECT_NEAR(normalizeAngle(0.5), 0.5, 1e-15);
  EXPECT_NEAR(normalizeAngle(-0.5), -0.5, 1e-15);
  // Odd multiples of pi land on the boundary: the result is +-pi up to rounding and in range.
  for (const double k : {3.0, -3.0, 5.0, -7.0}) {
    const double wrapped = normalizeAngle(k * kPi);
    EXPECT_GT(wrapped, -kPi) << k;
    EXPECT_LE(wrapped, kPi) << k;
    EXPECT_NEAR(std::abs(wrapped), kPi, 1e-14) << k;
  }
}

TEST(Transform, NormalizeAngleRangeProperty) {
  std::mt19937 rng(kSeed + 10);
  std::uniform_real_distribution<double> angle(-100.0, 100.0);
  for (int i = 0; i < kSamples; ++i) {
    const double in = angle(rng);
    const double out = normalizeAngle(in);
    EXPECT_GT(out, -kPi) << in;
    EXPECT_LE(out, kPi) << in;
    // out differs from in by a whole number of turns.
    const double turns = (in - out) / (2.0 * kPi);
    EXPECT_NEAR(turns, std::round(turns), 1e-12) << in;
    EXPECT_NEAR(std::cos(out), std::cos(in), 1e-12) << in;
    EXPECT_NEAR(std::sin(out), std::sin(in), 1e-12) << in;
  }
}

TEST(Transform, YawOfPlanarAndNonPlanar) {
  std::mt19937 rng(kSeed + 11);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::uniform_real_distribution<double> tilt(-1.2, 1.2);
  for (int i = 0; i < kSamples; ++i) {
    const double yaw = angle(rng);
    EXPECT_NEAR(angleDifference(yawOf(makePlanarTransform(1.0, 2.0, yaw)), yaw), 0.0, 1e-12);
    // With Z-Y-X angles the projected x axis has exactly the yaw, whatever the roll and pitch.
    const Transform tilted = makeTransform(1.0, 2.0, 3.0, angle(rng), tilt(rng), yaw);
    EXPECT_NEAR(angleDifference(yawOf(tilted), yaw), 0.0, 1e-12) << "sample " << i;
  }
}

TEST(Transform, ToPlanarVectorAndProjectToPlane) {
  const Transform planar = makePlanarTransform(1.5, -0.5, 2.0);
  EXPECT_TRUE(toPlanarVector(planar).isApprox(Eigen::Vector3d(1.5, -0.5, 2.0), 1e-12));
  EXPECT_TRUE(isApprox(projectToPlane(planar), planar, 1e-12, 1e-12));

  const Transform tilted = makeTransform(1.5, -0.5, 4.0, 0.3, -0.2, 2.0);
  EXPECT_TRUE(toPlanarVector(tilted).isApprox(Eigen::Vector3d(1.5, -0.5, 2.0), 1e-12));
  const Transform projected = projectToPlane(tilted);
  EXPECT_TRUE(isValidRigid(projected, 1e-12));
  EXPECT_TRUE(isApprox(projected, planar, 1e-12, 1e-12));
  EXPECT_DOUBLE_EQ(projected.translation().z(), 0.0);
  EXPECT_NEAR(projected.linear()(2, 2), 1.0, 1e-15);
  // Idempotent.
  EXPECT_TRUE(isApprox(projectToPlane(projected), projected, 1e-15, 1e-12));
}

TEST(Transform, RotationAngle) {
  EXPECT_DOUBLE_EQ(rotationAngle(Transform::Identity()), 0.0);
  std::mt19937 rng(kSeed + 12);
  std::uniform_real_distribution<double> angle(0.0, kPi);
  for (int i = 0; i < kSamples; ++i) {
    const double a = angle(rng);
    Transform t = Transform::Identity();
    t.linear() = Eigen::AngleAxisd(a, randomUnitVector(rng)).toRotationMatrix();
    t.translation() = randomTranslation(rng);
    EXPECT_NEAR(rotationAngle(t), a, 1e-9) << "sample " << i;
    // The angle of the inverse rotation is the same.
    EXPECT_NEAR(rotationAngle(t.inverse()), a, 1e-9) << "sample " << i;
  }
  EXPECT_NEAR(rotationAngle(makeTransform(0, 0, 0, kPi, 0, 0)), kPi, 1e-12);
  EXPECT_NEAR(rotationAngle(makePlanarTransform(0, 0, -0.5)), 0.5, 1e-12);
}

TEST(Transform, RotationAngleResolvesTinyAngles) {
  // Needed for isApprox's default 1e-9 rad tolerance to mean what it says.
  for (const double a : {1e-12, 1e-10, 1e-9, 3e-9, 1e-8, 1e-7, 1e-5}) {
    Transform t = Transform::Identity();
    t.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d(1.0, 2.0, -1.0).normalized()).toRotationMatrix();
    EXPECT_NEAR(rotationAngle(t), a, 1e-6 * a) << "angle " << a;
  }
}

// ---------------------------------------------------------------------------------------------
// Validity and comparison

TEST(Transform, IsValidRigidAcceptsRigidTransforms) {
  EXPECT_TRUE(isValidRigid(Transform::Identity()));
  std::mt19937 rng(kSeed + 13);
  for (int i = 0; i < kSamples; ++i) EXPECT_TRUE(isValidRigid(randomTransform(rng), 1e-12));
}

TEST(Transform, IsValidRigidRejectsNonFinite) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Transform t = makeTransform(1, 2, 3, 0.1, 0.2, 0.3);
  t.translation().y() = nan;
  EXPECT_FALSE(isValidRigid(t));
  t = makeTransform(1, 2, 3, 0.1, 0.2, 0.3);
  t.linear()(1, 2) = nan;
  EXPECT_FALSE(isValidRigid(t));
  t = makeTransform(1, 2, 3, 0.1, 0.2, 0.3);
  t.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(isValidRigid(t));
  EXPECT_FALSE(isValidRigid(makeTransform(0, 0, 0, nan, 0, 0)));
}

TEST(Transform, IsValidRigidRejectsScaleShearAndReflection) {
  Transform scaled = makeTransform(1, 2, 3, 0.1, 0.2, 0.3);
  scaled.linear() *= 1.001;
  EXPECT_FALSE(isValidRigid(scaled));
  EXPECT_TRUE(isValidRigid(scaled, 1e-2)) << "within a loose tolerance";

  Transform sheared = Transform::Identity();
  sheared.linear()(0, 1) = 1e-3;
  EXPECT_FALSE(isValidRigid(sheared));

  Transform reflected = Transform::Identity();
  reflected.linear() = Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal();
  EXPECT_FALSE(isValidRigid(reflected));  // Orthonormal, but determinant -1.
  reflected.linear() = -makeTransform(0, 0, 0, 0.3, 0.2, 0.1).linear();
  EXPECT_FALSE(isValidRigid(reflected));

  Transform projective = Transform::Identity();
  projective.matrix()(3, 0) = 0.5;
  EXPECT_FALSE(isValidRigid(projective));

  Transform zero = Transform::Identity();
  zero.linear().setZero();
  EXPECT_FALSE(isValidRigid(zero));
}

TEST(Transform, IsValidRigidTolerance) {
  Transform t = Transform::Identity();
  t.linear()(0, 0) = 1.0 + 1e-8;
  EXPECT_TRUE(isValidRigid(t));          // default 1e-6
  EXPECT_FALSE(isValidRigid(t, 1e-10));  // stricter
}

TEST(Transform, IsApproxTranslationTolerance) {
  const Transform a = makeTransform(1, 2, 3, 0.1, 0.2, 0.3);
  Transform b = a;
  EXPECT_TRUE(isApprox(a, b));
  b.translation().x() += 1e-10;
  EXPECT_TRUE(isApprox(a, b));
  b = a;
  b.translation().z() += 1e-6;
  EXPECT_FALSE(isApprox(a, b));
  EXPECT_TRUE(isApprox(a, b, 2e-6));
  EXPECT_FALSE(isApprox(a, b, 5e-7));
  // The bound is inclusive ("at most").
  EXPECT_TRUE(isApprox(Transform::Identity(), makeTransform(0.5, 0, 0, 0, 0, 0), 0.5));
  // Translation tolerance does not excuse a rotation and vice versa.
  EXPECT_FALSE(isApprox(Transform::Identity(), makeTransform(0, 0, 0, 0, 0, 0.1), 10.0, 1e-3));
  EXPECT_FALSE(isApprox(Transform::Identity(), makeTransform(0.1, 0, 0, 0, 0, 0), 1e-3, 10.0));
}

TEST(Transform, IsApproxAngleTolerance) {
  const Transform a = makeTransform(1, 2, 3, 0.1, 0.2, 0.3);
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -1.0, 2.0).normalized();
  for (const double angle : {1e-3, 1e-5, 1e-7, 1e-8, 5e-9}) {
    Transform b = a;
    b.linear() = a.linear() * Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    EXPECT_FALSE(isApprox(a, b, 1e-9, 0.5 * angle)) << "angle " << angle;
    EXPECT_TRUE(isApprox(a, b, 1e-9, 2.0 * angle)) << "angle " << angle;
    EXPECT_FALSE(isApprox(a, b)) << "angle " << angle << " above the default 1e-9";
  }
  Transform b = a;
  b.linear() = a.linear() * Eigen::AngleAxisd(1e-10, axis).toRotationMatrix();
  EXPECT_TRUE(isApprox(a, b));
  // Symmetric in its arguments.
  b.linear() = a.linear() * Eigen::AngleAxisd(0.2, axis).toRotationMatrix();
  EXPECT_EQ(isApprox(a, b, 1e-9, 0.19), isApprox(b, a, 1e-9, 0.19));
  EXPECT_EQ(isApprox(a, b, 1e-9, 0.21), isApprox(b, a, 1e-9, 0.21));
  EXPECT_TRUE(isApprox(b, a, 1e-9, 0.21));
}

}  // namespace
}  // namespace engram
