// Unit tests of engram/core/pose_graph.hpp: linkError and chi2 in the g2o convention.
#include "engram/core/pose_graph.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace engram {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr unsigned kSeed = 4242U;

Transform randomTransform(std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> angle(0.0, kPi);
  std::uniform_real_distribution<double> coordinate(-5.0, 5.0);
  Transform t = Transform::Identity();
  t.linear() = Eigen::AngleAxisd(angle(rng), Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized())
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(coordinate(rng), coordinate(rng), coordinate(rng));
  return t;
}

Transform randomPlanarTransform(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::uniform_real_distribution<double> coordinate(-5.0, 5.0);
  return makePlanarTransform(coordinate(rng), coordinate(rng), angle(rng));
}

Link makeLink(NodeId from, NodeId to, const Transform& measurement, const Matrix6d& information) {
  Link link;
  link.from = from;
  link.to = to;
  link.transform = measurement;
  link.information = information;
  return link;
}

Matrix6d diagonalInformation(double x, double y, double z, double rx, double ry, double rz) {
  Matrix6d information = Matrix6d::Zero();
  information.diagonal() << x, y, z, rx, ry, rz;
  return information;
}

// ---------------------------------------------------------------------------------------------
// linkError

TEST(LinkError, ZeroAtTheExactSolution2D) {
  std::mt19937 rng(kSeed);
  for (int i = 0; i < 200; ++i) {
    const Transform Xi = randomPlanarTransform(rng);
    const Transform Z = randomPlanarTransform(rng);
    const Vector6d e = linkError(GraphDimension::k2D, Xi, Xi * Z, Z);
    EXPECT_LT(e.norm(), 1e-12) << "sample " << i << ": " << e.transpose();
  }
}

TEST(LinkError, ZeroAtTheExactSolution3D) {
  std::mt19937 rng(kSeed + 1);
  for (int i = 0; i < 200; ++i) {
    const Transform Xi = randomTransform(rng);
    const Transform Z = randomTransform(rng);
    const Vector6d e = linkError(GraphDimension::k3D, Xi, Xi * Z, Z);
    EXPECT_LT(e.norm(), 1e-12) << "sample " << i << ": " << e.transpose();
  }
}

TEST(LinkError, PlanarErrorIsInTheFromFrame) {
  // Xi at (1, 1) facing +y; Xj one metre ahead of it; the measurement says 0.5 m ahead.
  const Transform Xi = makePlanarTransform(1.0, 1.0, kPi / 2.0);
  const Transform Xj = makePlanarTransform(1.0, 2.0, kPi / 2.0);
  const Vector6d e = linkError(GraphDimension::k2D, Xi, Xj, makePlanarTransform(0.5, 0.0, 0.0));
  EXPECT_NEAR(e(0), 0.5, 1e-12);
  EXPECT_NEAR(e(1), 0.0, 1e-12);
  EXPECT_NEAR(e(5), 0.0, 1e-12);
  EXPECT_EQ(e(2), 0.0);
  EXPECT_EQ(e(3), 0.0);
  EXPECT_EQ(e(4), 0.0);
}

TEST(LinkError, PlanarErrorUsesIndices015) {
  // E = Z^-1 Xj with a measurement without rotation: E = (0.2, 0.1, 0.3) exactly.
  const Vector6d e = linkError(GraphDimension::k2D, Transform::Identity(), makePlanarTransform(1.0, 0.5, 0.3),
                               makePlanarTransform(0.8, 0.4, 0.0));
  EXPECT_NEAR(e(0), 0.2, 1e-12);
  EXPECT_NEAR(e(1), 0.1, 1e-12);
  EXPECT_NEAR(e(5), 0.3, 1e-12);
  EXPECT_EQ(e(2), 0.0);
  EXPECT_EQ(e(3), 0.0);
  EXPECT_EQ(e(4), 0.0);
}

TEST(LinkError, PlanarAngleIsNormalised) {
  // Pose yaw pi - 0.05, measured yaw -pi + 0.05: the raw difference 2 pi - 0.1 is -0.1.
  const Transform Xi = Transform::Identity();
  const Transform Xj = makePlanarTransform(0.0, 0.0, kPi - 0.05);
  const Transform Z = makePlanarTransform(0.0, 0.0, -kPi + 0.05);
  const Vector6d e = linkError(GraphDimension::k2D, Xi, Xj, Z);
  EXPECT_NEAR(e(5), -0.1, 1e-12);
  // And the reverse, -(2 pi - 0.1) counts as +0.1.
  EXPECT_NEAR(linkError(GraphDimension::k2D, Xi, Z, Xj)(5), 0.1, 1e-12);

  PoseGraph graph;
  graph.dimension = GraphDimension::k2D;
  graph.poses[1] = Xi;
  graph.poses[2] = Xj;
  graph.links.push_back(makeLink(1, 2, Z, Matrix6d::Identity()));
  EXPECT_NEAR(chi2(graph), 0.01, 1e-12);
}

TEST(LinkError, SpatialErrorIsTranslationAndQuaternionVector) {
  // E: translation (0.1, 0.2, 0.3), rotation 0.2 rad about z: q = (cos 0.1, 0, 0, sin 0.1).
  const Transform Xi = makeTransform(2.0, -1.0, 0.5, 0.3, 0.2, -0.4);
  const Transform Z = makeTransform(0.5, 0.5, 0.0, 0.0, 0.1, 0.2);
  const Transform E = makeTransform(0.1, 0.2, 0.3, 0.0, 0.0, 0.2);
  const Transform Xj = Xi * Z * E;
  const Vector6d e = linkError(GraphDimension::k3D, Xi, Xj, Z);
  EXPECT_NEAR(e(0), 0.1, 1e-12);
  EXPECT_NEAR(e(1), 0.2, 1e-12);
  EXPECT_NEAR(e(2), 0.3, 1e-12);
  EXPECT_NEAR(e(3), 0.0, 1e-12);
  EXPECT_NEAR(e(4), 0.0, 1e-12);
  EXPECT_NEAR(e(5), std::sin(0.1), 1e-12);
}

TEST(LinkError, SpatialQuaternionHasNonNegativeW) {
  // A rotation of 2.5 rad about -x: its quaternion with w >= 0 is (cos 1.25, -sin 1.25, 0, 0).
  Transform E = Transform::Identity();
  E.linear() = Eigen::AngleAxisd(2.5, -Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Vector6d e = linkError(GraphDimension::k3D, Transform::Identity(), E, Transform::Identity());
  EXPECT_NEAR(e(3), -std::sin(1.25), 1e-12);
  EXPECT_NEAR(e(4), 0.0, 1e-12);
  EXPECT_NEAR(e(5), 0.0, 1e-12);

  // For any rotation, the vector part is sin(angle / 2) * axis with angle in [0, pi].
  std::mt19937 rng(kSeed + 2);
  for (int i = 0; i < 200; ++i) {
    const Transform Xi = randomTransform(rng);
    const Transform Xj = randomTransform(rng);
    const Transform Z = randomTransform(rng);
    const Transform error_transform = Z.inverse() * Xi.inverse() * Xj;
    const Eigen::AngleAxisd angle_axis(error_transform.linear());
    const Eigen::Vector3d expected_vector = std::sin(0.5 * angle_axis.angle()) * angle_axis.axis();
    const Vector6d error = linkError(GraphDimension::k3D, Xi, Xj, Z);
    EXPECT_TRUE(error.head<3>().isApprox(error_transform.translation(), 1e-12)) << "sample " << i;
    EXPECT_LT((error.tail<3>() - expected_vector).norm(), 1e-9) << "sample " << i;
    EXPECT_LE(error.tail<3>().norm(), 1.0 + 1e-12);
  }
}

// ---------------------------------------------------------------------------------------------
// chi2

TEST(Chi2, EmptyGraphIsZero) {
  PoseGraph graph;
  EXPECT_EQ(chi2(graph), 0.0);
  graph.dimension = GraphDimension::k2D;
  EXPECT_EQ(chi2(graph), 0.0);
}

TEST(Chi2, ZeroAtTheExactSolution) {
  std::mt19937 rng(kSeed + 3);
  PoseGraph graph;
  graph.poses[1] = randomTransform(rng);
  for (NodeId id = 2; id <= 20; ++id) {
    const Transform Z = randomTransform(rng);
    graph.poses[id] = graph.poses[id - 1] * Z;
    graph.links.push_back(makeLink(id - 1, id, Z, Matrix6d::Identity() * 1e4));
  }
  EXPECT_LT(chi2(graph), 1e-18);
}

TEST(Chi2, HandComputed2D) {
  // Pose 1 at the origin, pose 2 at (1, 0.5, 0.3), measurement (0.8, 0.4, 0):
  // e = (0.2, 0.1, 0.3); information diag (x 10, y 20, theta 100):
  // chi2 = 10 * 0.04 + 20 * 0.01 + 100 * 0.09 = 0.4 + 0.2 + 9 = 9.6.
  PoseGraph graph;
  graph.dimension = GraphDimension::k2D;
  graph.poses[1] = Transform::Identity();
  graph.poses[2] = makePlanarTransform(1.0, 0.5, 0.3);
  graph.links.push_back(
      makeLink(1, 2, makePlanarTransform(0.8, 0.4, 0.0), diagonalInformation(10, 20, 1e6, 1e6, 1e6, 100)));
  EXPECT_NEAR(chi2(graph), 9.6, 1e-10);

  // An off-diagonal x-y term of 2 adds 2 * 2 * 0.2 * 0.1 = 0.08.
  graph.links[0].information(0, 1) = graph.links[0].information(1, 0) = 2.0;
  EXPECT_NEAR(chi2(graph), 9.68, 1e-10);
  // An x-theta term of 5 adds 2 * 5 * 0.2 * 0.3 = 0.6 (column 5 is theta in 2D).
  graph.links[0].information(0, 5) = graph.links[0].information(5, 0) = 5.0;
  EXPECT_NEAR(chi2(graph), 10.28, 1e-10);
  // Terms of the unused rows and columns 2, 3, 4 do not count in 2D.
  graph.links[0].information(0, 2) = graph.links[0].information(2, 0) = 1e3;
  graph.links[0].information(1, 4) = graph.links[0].information(4, 1) = 1e3;
  EXPECT_NEAR(chi2(graph), 10.28, 1e-10);
}

TEST(Chi2, HandComputed2DInTheFromFrame) {
  // Pose 1 at (1, 1) facing +y, pose 2 at (1, 2): 1 m ahead; measured 0.5 m ahead:
  // e = (0.5, 0, 0), x information 4: chi2 = 4 * 0.25 = 1.
  PoseGraph graph;
  graph.dimension = GraphDimension::k2D;
  graph.poses[1] = makePlanarTransform(1.0, 1.0, kPi / 2.0);
  graph.poses[2] = makePlanarTransform(1.0, 2.0, kPi / 2.0);
  graph.links.push_back(makeLink(1, 2, makePlanarTransform(0.5, 0.0, 0.0), diagonalInformation(4, 1, 1, 1, 1, 1)));
  EXPECT_NEAR(chi2(graph), 1.0, 1e-12);
}

TEST(Chi2, HandComputed3D) {
  // e = (0.1, 0.2, 0.3, 0, 0, sin 0.1), information diag (1, 2, 3, 4, 5, 6):
  // chi2 = 0.01 + 0.08 + 0.27 + 6 sin^2(0.1).
  PoseGraph graph;
  graph.poses[1] = makeTransform(2.0, -1.0, 0.5, 0.3, 0.2, -0.4);
  const Transform Z = makeTransform(0.5, 0.5, 0.0, 0.0, 0.1, 0.2);
  graph.poses[2] = graph.poses[1] * Z * makeTransform(0.1, 0.2, 0.3, 0.0, 0.0, 0.2);
  graph.links.push_back(makeLink(1, 2, Z, diagonalInformation(1, 2, 3, 4, 5, 6)));
  const double s = std::sin(0.1);
  EXPECT_NEAR(chi2(graph), 0.01 + 0.08 + 0.27 + 6.0 * s * s, 1e-12);
}

TEST(Chi2, SumsOverLinks) {
  PoseGraph graph;
  graph.dimension = GraphDimension::k2D;
  graph.poses[1] = Transform::Identity();
  graph.poses[2] = makePlanarTransform(1.0, 0.0, 0.0);
  graph.poses[3] = makePlanarTransform(2.0, 0.0, 0.0);
  // 1->2 measured 0.9 m (e_x = 0.1), 2->3 measured 1.2 m (e_x = -0.2), 1->3 exact.
  graph.links.push_back(makeLink(1, 2, makePlanarTransform(0.9, 0.0, 0.0), Matrix6d::Identity() * 100.0));
  graph.links.push_back(makeLink(2, 3, makePlanarTransform(1.2, 0.0, 0.0), Matrix6d::Identity() * 10.0));
  graph.links.push_back(makeLink(1, 3, makePlanarTransform(2.0, 0.0, 0.0), Matrix6d::Identity() * 1e6));
  EXPECT_NEAR(chi2(graph), 100.0 * 0.01 + 10.0 * 0.04, 1e-10);
}

TEST(Chi2, SkipsLinksToMissingPoses) {
  PoseGraph graph;
  graph.dimension = GraphDimension::k2D;
  graph.poses[1] = Transform::Identity();
  graph.poses[2] = makePlanarTransform(1.0, 0.0, 0.0);
  graph.links.push_back(makeLink(1, 2, makePlanarTransform(0.9, 0.0, 0.0), Matrix6d::Identity()));
  const double expected = 0.01;
  EXPECT_NEAR(chi2(graph), expected, 1e-12);
  // Links whose `to`, `from` or both ends have no pose are skipped, whatever their error.
  graph.links.push_back(makeLink(2, 3, makePlanarTransform(50.0, 0.0, 0.0), Matrix6d::Identity()));
  graph.links.push_back(makeLink(4, 1, makePlanarTransform(50.0, 0.0, 0.0), Matrix6d::Identity()));
  graph.links.push_back(makeLink(5, 6, makePlanarTransform(50.0, 0.0, 0.0), Matrix6d::Identity()));
  EXPECT_NEAR(chi2(graph), expected, 1e-12);
  graph.dimension = GraphDimension::k3D;
  EXPECT_NEAR(chi2(graph), expected, 1e-12);
}

}  // namespace
}  // namespace engram
