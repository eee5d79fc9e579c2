// Unit tests of engram/core/link.hpp.
#include "engram/core/link.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <limits>
#include <optional>
#include <random>
#include <string>

namespace engram {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr unsigned kSeed = 7031U;

Link goodLink() {
  Link link;
  link.from = 3;
  link.to = 8;
  link.kind = LinkKind::kGlobalLoopClosure;
  link.transform = makeTransform(1.0, -0.5, 0.2, 0.1, -0.2, 0.7);
  link.information = Matrix6d::Identity() * 100.0;
  return link;
}

// Expects `link.validate()` to fail with a message containing every one of `parts`.
void expectInvalid(const Link& link, std::initializer_list<const char*> parts) {
  const std::optional<std::string> error = link.validate();
  ASSERT_TRUE(error.has_value());
  for (const char* part : parts) {
    EXPECT_NE(error->find(part), std::string::npos) << "missing \"" << part << "\" in: " << *error;
  }
}

Eigen::Vector3d randomUnitVector(std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

Transform randomTransform(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(0.0, 3.0);
  std::uniform_real_distribution<double> coordinate(-3.0, 3.0);
  Transform t = Transform::Identity();
  t.linear() = Eigen::AngleAxisd(angle(rng), randomUnitVector(rng)).toRotationMatrix();
  t.translation() = Eigen::Vector3d(coordinate(rng), coordinate(rng), coordinate(rng));
  return t;
}

// A random symmetric positive-definite 6x6 matrix with strong off-diagonal terms and a spread
// of scales between translation and rotation.
Matrix6d randomInformation(std::mt19937& rng) {
  std::uniform_real_distribution<double> entry(-1.0, 1.0);
  Matrix6d a;
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) a(r, c) = entry(rng);
  }
  Eigen::Matrix<double, 6, 1> scale;
  scale << 10.0, 20.0, 5.0, 100.0, 50.0, 200.0;
  const Matrix6d information = scale.asDiagonal() * (a * a.transpose() + 0.1 * Matrix6d::Identity()) *
                               scale.asDiagonal();
  return 0.5 * (information + information.transpose());
}

// The logSe3-based error of a link measurement Z between poses Xi and Xj.
Vector6d se3Error(const Transform& Z, const Transform& Xi, const Transform& Xj) {
  return logSe3(Z.inverse() * Xi.inverse() * Xj);
}

// ---------------------------------------------------------------------------------------------
// LinkKind names

TEST(LinkKind, ToStringNames) {
  EXPECT_EQ(toString(LinkKind::kNeighbor), "neighbor");
  EXPECT_EQ(toString(LinkKind::kGlobalLoopClosure), "global_loop_closure");
  EXPECT_EQ(toString(LinkKind::kProximityLoopClosure), "proximity_loop_closure");
  EXPECT_EQ(toString(LinkKind::kMerged), "merged");
}

TEST(LinkKind, FromStringRoundTripsEveryKind) {
  for (const LinkKind kind : {LinkKind::kNeighbor, LinkKind::kGlobalLoopClosure,
                              LinkKind::kProximityLoopClosure, LinkKind::kMerged}) {
    const std::optional<LinkKind> parsed = linkKindFromString(toString(kind));
    ASSERT_TRUE(parsed.has_value()) << toString(kind);
    EXPECT_EQ(*parsed, kind) << toString(kind);
  }
}

TEST(LinkKind, FromStringRejectsUnknownNames) {
  EXPECT_FALSE(linkKindFromString("").has_value());
  EXPECT_FALSE(linkKindFromString("loop").has_value());
  EXPECT_FALSE(linkKindFromString("Neighbor").has_value());
  EXPECT_FALSE(linkKindFromString("neighbor ").has_value());
  EXPECT_FALSE(linkKindFromString("unknown").has_value());
}

// ---------------------------------------------------------------------------------------------
// Link::validate

TEST(Link, ValidateAcceptsAWellFormedLink) {
  const std::optional<std::string> error = goodLink().validate();
  EXPECT_FALSE(error.has_value()) << *error;
}

TEST(Link, ValidateAcceptsSemiDefiniteInformation) {
  Link link = goodLink();
  link.information.setZero();
  link.information(0, 0) = 1.0;  // Only x is constrained.
  EXPECT_FALSE(link.validate().has_value());
  link.information.setZero();
  EXPECT_FALSE(link.validate().has_value());
  std::mt19937 rng(kSeed);
  for (int i = 0; i < 50; ++i) {
    link.information = randomInformation(rng);
    EXPECT_FALSE(link.validate().has_value()) << "sample " << i;
  }
}

TEST(Link, ValidateRejectsNonPositiveIds) {
  Link link = goodLink();
  link.from = 0;
  expectInvalid(link, {"Link 0->8", "from/to", "> 0"});
  link = goodLink();
  link.to = kInvalidNodeId;
  expectInvalid(link, {"from/to"});
  link = goodLink();
  link.from = -4;
  expectInvalid(link, {"Link -4->8", "from/to"});
}

TEST(Link, ValidateRejectsEqualIds) {
  Link link = goodLink();
  link.to = link.from;
  expectInvalid(link, {"Link 3->3", "from == to", "distinct"});
}

TEST(Link, ValidateRejectsNonRigidTransform) {
  Link link = goodLink();
  link.transform.linear() *= 2.0;
  expectInvalid(link, {"Link 3->8", "transform", "rigid"});
  link = goodLink();
  link.transform.translation().x() = std::numeric_limits<double>::quiet_NaN();
  expectInvalid(link, {"transform"});
  link = goodLink();
  link.transform.linear() = Eigen::Vector3d(1.0, -1.0, 1.0).asDiagonal();
  expectInvalid(link, {"transform"});
}

TEST(Link, ValidateRejectsNonFiniteInformation) {
  Link link = goodLink();
  link.information(4, 4) = std::numeric_limits<double>::quiet_NaN();
  expectInvalid(link, {"Link 3->8", "information", "finite"});
  link = goodLink();
  link.information(0, 0) = std::numeric_limits<double>::infinity();
  expectInvalid(link, {"information", "finite"});
}

TEST(Link, ValidateRejectsAsymmetricInformation) {
  Link link = goodLink();
  link.information(0, 1) = 5.0;
  expectInvalid(link, {"Link 3->8", "information", "symmetric"});
}

TEST(Link, ValidateRejectsAsymmetryRelativeToALargeInformation) {
  // An asymmetry of 1e-3 relative to the matrix is far beyond the check's 1e-9 tolerance, also
  // when the information is large (as for precise measurements).
  Link link = goodLink();
  link.information = Matrix6d::Identity() * 1e6;
  link.information(0, 1) = 1e3;
  expectInvalid(link, {"information", "symmetric"});
  // Round-off-level asymmetry is accepted.
  link.information(1, 0) = 1e3;
  link.information(0, 1) = 1e3 * (1.0 + 1e-13);
  EXPECT_FALSE(link.validate().has_value()) << *link.validate();
}

TEST(Link, ValidateRejectsNegativeDefiniteInformation) {
  Link link = goodLink();
  link.information = -Matrix6d::Identity();
  expectInvalid(link, {"Link 3->8", "information", "positive semi-definite", "min eigenvalue"});
  // Indefinite: positive diagonal, but an off-diagonal term makes one eigenvalue negative.
  link = goodLink();
  link.information = Matrix6d::Identity();
  link.information(1, 5) = link.information(5, 1) = 2.0;
  expectInvalid(link, {"information", "positive semi-definite"});
}

// ---------------------------------------------------------------------------------------------
// Link::inverse

TEST(Link, InverseSwapsEndsAndInvertsTransform) {
  const Link link = goodLink();
  const Link inverse = link.inverse();
  EXPECT_EQ(inverse.from, link.to);
  EXPECT_EQ(inverse.to, link.from);
  EXPECT_EQ(inverse.kind, link.kind);
  EXPECT_TRUE(isApprox(inverse.transform * link.transform, Transform::Identity(), 1e-12, 1e-12));
  EXPECT_TRUE(isApprox(inverse.transform, link.transform.inverse(), 1e-15, 1e-12));
  EXPECT_FALSE(inverse.validate().has_value());
}

TEST(Link, InverseOfIdentityMeasurementKeepsInformation) {
  std::mt19937 rng(kSeed + 1);
  Link link = goodLink();
  link.transform = Transform::Identity();
  link.information = randomInformation(rng);
  EXPECT_TRUE(link.inverse().information.isApprox(link.information, 1e-12));
}

TEST(Link, InverseInformationRotatesWithTheFrame) {
  // A pure 90 deg yaw: x of `from` is y of `to`, so the x and y variances swap.
  Link link = goodLink();
  link.transform = makePlanarTransform(0.0, 0.0, kPi / 2.0);
  link.information = Matrix6d::Zero();
  link.information.diagonal() << 1.0, 4.0, 9.0, 16.0, 25.0, 36.0;
  const Matrix6d inverted = link.inverse().information;
  Eigen::Matrix<double, 6, 1> expected;
  expected << 4.0, 1.0, 9.0, 25.0, 16.0, 36.0;
  EXPECT_TRUE(inverted.diagonal().isApprox(expected, 1e-12)) << inverted;
  EXPECT_NEAR((inverted - Matrix6d(expected.asDiagonal())).norm(), 0.0, 1e-12) << inverted;
}

TEST(Link, InverseTwiceIsTheOriginal) {
  std::mt19937 rng(kSeed + 2);
  for (int i = 0; i < 100; ++i) {
    Link link = goodLink();
    link.transform = randomTransform(rng);
    link.information = randomInformation(rng);
    const Link twice = link.inverse().inverse();
    EXPECT_EQ(twice.from, link.from);
    EXPECT_EQ(twice.to, link.to);
    EXPECT_TRUE(isApprox(twice.transform, link.transform, 1e-12, 1e-12)) << "sample " << i;
    EXPECT_TRUE(twice.information.isApprox(link.information, 1e-9)) << "sample " << i;
  }
}

TEST(Link, InverseInformationPreservesChi2) {
  // For poses near the solution, the error of the inverse link seen from `to` must weigh the
  // same as the error of the original link seen from `from`.
  std::mt19937 rng(kSeed + 3);
  std::normal_distribution<double> perturbation(0.0, 1e-3);
  for (int i = 0; i < 200; ++i) {
    Link link = goodLink();
    link.transform = randomTransform(rng);
    link.information = randomInformation(rng);
    const Link inverse = link.inverse();
    ASSERT_FALSE(inverse.validate().has_value()) << *inverse.validate();

    const Transform Xi = randomTransform(rng);
    Vector6d delta;
    for (int k = 0; k < 6; ++k) delta(k) = perturbation(rng);
    const Transform Xj = Xi * link.transform * expSe3(delta);

    const Vector6d e = se3Error(link.transform, Xi, Xj);
    const Vector6d e_inverse = se3Error(inverse.transform, Xj, Xi);
    const double chi2 = e.dot(link.information * e);
    const double chi2_inverse = e_inverse.dot(inverse.information * e_inverse);
    ASSERT_GT(chi2, 0.0);
    EXPECT_LT(std::abs(chi2_inverse - chi2) / chi2, 1e-3)
        << "sample " << i << ": chi2 " << chi2 << " vs inverse " << chi2_inverse;
  }
}

}  // namespace
}  // namespace engram
