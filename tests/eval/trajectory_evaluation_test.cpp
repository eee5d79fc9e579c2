// Absolute and relative trajectory errors: the TUM benchmark's figures on real data, exact
// recovery of known alignments, hand-checked relative errors.
#include "engram/eval/trajectory_evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "engram/core/errors.hpp"
#include "test_data.hpp"

namespace engram::eval {
namespace {

std::vector<Eigen::Vector3d> randomPoints(std::size_t count, std::mt19937& random) {
  std::uniform_real_distribution<double> uniform(-5.0, 5.0);
  std::vector<Eigen::Vector3d> points;
  for (std::size_t k = 0; k < count; ++k)
    points.emplace_back(uniform(random), uniform(random), uniform(random));
  return points;
}

TEST(ErrorStatistics, AreTheTumToolsFigures) {
  const ErrorStatistics s = errorStatistics({3.0, 1.0, 4.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(30.0 / 4.0));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population deviation, as numpy's std
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(errorStatistics({3.0, 1.0, 2.0}).median, 2.0);
  EXPECT_EQ(errorStatistics({}).count, 0u);
}

TEST(AlignPoints, RecoversAKnownSimilarityExactly) {
  std::mt19937 random(3);
  const std::vector<Eigen::Vector3d> source = randomPoints(50, random);
  Similarity truth;
  truth.rotation = makeTransform(0, 0, 0, 0.3, -1.1, 2.5).linear();
  truth.translation = Eigen::Vector3d(4.0, -2.0, 7.5);
  truth.scale = 2.7;
  std::vector<Eigen::Vector3d> target;
  for (const auto& p : source) target.push_back(truth(p));

  const Similarity similarity = alignPoints(source, target, true);
  EXPECT_LT((similarity.rotation - truth.rotation).norm(), 1e-12);
  EXPECT_LT((similarity.translation - truth.translation).norm(), 1e-11);
  EXPECT_NEAR(similarity.scale, truth.scale, 1e-12);

  const Similarity rigid = alignPoints(source, target, false);
  EXPECT_EQ(rigid.scale, 1.0);
  EXPECT_LT((rigid.rotation - truth.rotation).norm(), 1e-12) << "the rotation needs no scale";
}

TEST(AlignPoints, PlanarPointsGiveARotationNotAReflection) {
  // Points in a plane leave one singular value at 0, where the plain SVD solution may be a
  // reflection; Umeyama's sign correction must keep det R = +1.
  std::mt19937 random(5);
  std::vector<Eigen::Vector3d> source = randomPoints(20, random);
  for (auto& p : source) p.z() = 0.0;
  const Transform motion = makeTransform(1, 2, 3, 0.0, 0.0, -2.0);
  std::vector<Eigen::Vector3d> target;
  for (const auto& p : source) target.push_back(motion * p);
  const Similarity similarity = alignPoints(source, target, false);
  EXPECT_NEAR(similarity.rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((similarity.rotation - motion.linear()).norm(), 1e-12);
  EXPECT_LT((similarity.translation - motion.translation()).norm(), 1e-12);
}

TEST(AlignPoints, RefusesTooFewOrCollinearPoints) {
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};
  EXPECT_THROW(alignPoints(line, line, false), DataError);
  EXPECT_THROW(alignPoints({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}}, false), DataError);
  EXPECT_THROW(alignPoints(line, {{0, 0, 0}}, false), DataError);
}

io::Trajectory helix(std::size_t count) {
  io::Trajectory trajectory;
  for (std::size_t k = 0; k < count; ++k) {
    const double a = 0.1 * static_cast<double>(k);
    trajectory.push_back({a, makeTransform(std::cos(a), std::sin(a), 0.05 * a, 0.0, 0.1, a)});
  }
  return trajectory;
}

TEST(AbsoluteTrajectoryError, IsZeroForARigidlyMovedCopyAndFindsTheMotion) {
  const io::Trajectory truth = helix(200);
  const Transform offset = makeTransform(10, -3, 2, 0.2, 0.1, 1.0);
  io::Trajectory estimate = truth;
  for (auto& pose : estimate) pose.pose = offset * pose.pose;
  const AteResult result = absoluteTrajectoryError(truth, estimate);
  EXPECT_EQ(result.pairs.size(), 200u);
  EXPECT_LT(result.translation.max, 1e-10);
  EXPECT_LT((result.alignment.rotation - offset.linear().transpose()).norm(), 1e-10);

  AteOptions unaligned;
  unaligned.align = false;
  EXPECT_GT(absoluteTrajectoryError(truth, estimate, unaligned).translation.min, 1.0);
}

TEST(AbsoluteTrajectoryError, WithScaleUndoesAMonocularScale) {
  const io::Trajectory truth = helix(100);
  io::Trajectory estimate = truth;
  for (auto& pose : estimate) pose.pose.translation() *= 0.25;
  AteOptions options;
  EXPECT_GT(absoluteTrajectoryError(truth, estimate, options).translation.rmse, 0.1);
  options.with_scale = true;
  const AteResult result = absoluteTrajectoryError(truth, estimate, options);
  EXPECT_NEAR(result.alignment.scale, 4.0, 1e-12);
  EXPECT_LT(result.translation.max, 1e-12);
}

TEST(AbsoluteTrajectoryError, RefusesBadOptionsAndTooFewPairs) {
  AteOptions options;
  options.align = false;
  options.with_scale = true;
  EXPECT_THROW(absoluteTrajectoryError(helix(10), helix(10), options), InvalidOptionsError);
  io::Trajectory late = helix(10);
  for (auto& pose : late) pose.stamp += 100.0;
  EXPECT_THROW(absoluteTrajectoryError(helix(10), late), DataError);
}

TEST(AbsoluteTrajectoryError, GivesTheTumBenchmarkFiguresOnFr2Desk) {
  ENGRAM_REQUIRE_DATA(truth_file, "trajectories/fr2_desk_groundtruth.txt");
  ENGRAM_REQUIRE_DATA(estimate_file, "trajectories/fr2_desk_ORB.txt");
  const AteResult result = absoluteTrajectoryError(io::readTumTrajectory(truth_file.string()),
                                                   io::readTumTrajectory(estimate_file.string()));
  // evaluate_ate.py --verbose, as the data's SOURCE.txt records it.
  EXPECT_EQ(result.pairs.size(), 2223u);
  EXPECT_NEAR(result.translation.rmse, 0.008144, 2e-6);
  EXPECT_NEAR(result.translation.mean, 0.007514, 2e-6);
  EXPECT_NEAR(result.translation.median, 0.007432, 2e-6);
  EXPECT_NEAR(result.translation.std, 0.003140, 2e-6);
  EXPECT_NEAR(result.translation.min, 0.000332, 2e-6);
  EXPECT_NEAR(result.translation.max, 0.024329, 2e-6);
}

// A straight drive along x, 1 m per frame, and an estimate that measures every step 10 % long
// and turns 0.01 rad after each.
void straightWithDrift(io::Trajectory& truth, io::Trajectory& estimate) {
  Transform estimated = Transform::Identity();
  for (int k = 0; k < 11; ++k) {
    truth.push_back({static_cast<double>(k), makePlanarTransform(k, 0.0, 0.0)});
    estimate.push_back({static_cast<double>(k), estimated});
    estimated = estimated * makePlanarTransform(1.1, 0.0, 0.01);
  }
}

TEST(RelativePoseError, MeasuresEachStepsError) {
  io::Trajectory truth, estimate;
  straightWithDrift(truth, estimate);
  const RpeResult one = relativePoseError(truth, estimate);
  EXPECT_EQ(one.pairs, 11u);
  EXPECT_EQ(one.translation.count, 10u);
  // E = G^-1 P per step: (1 m)^-1 * (1.1 m, then 0.01 rad) = 0.1 m and 0.01 rad.
  EXPECT_NEAR(one.translation.max, 0.1, 1e-12);
  EXPECT_NEAR(one.translation.min, 0.1, 1e-12);
  EXPECT_NEAR(one.rotation.mean, 0.01, 1e-12);

  // Over two steps: P = step (0.01 rad) step (0.01 rad), G = 2 m straight.
  RpeOptions two;
  two.delta = 2.0;
  const Transform step = makePlanarTransform(1.1, 0.0, 0.01);
  const Transform error = makePlanarTransform(2.0, 0.0, 0.0).inverse() * step * step;
  const RpeResult frames = relativePoseError(truth, estimate, two);
  EXPECT_EQ(frames.translation.count, 9u);
  EXPECT_NEAR(frames.translation.mean, error.translation().norm(), 1e-12);
  EXPECT_NEAR(frames.rotation.mean, 0.02, 1e-12);
  two.unit = DeltaUnit::kSeconds;
  EXPECT_NEAR(relativePoseError(truth, estimate, two).translation.mean, error.translation().norm(),
              1e-12);
  for (auto* trajectory : {&truth, &estimate}) {  // Unix stamps: 1e9 s, 10 Hz
    for (auto& pose : *trajectory) pose.stamp = 1311868164.0 + 0.1 * pose.stamp;
  }
  two.delta = 0.2;
  EXPECT_EQ(relativePoseError(truth, estimate, two).translation.count, 9u);
  EXPECT_NEAR(relativePoseError(truth, estimate, two).translation.mean, error.translation().norm(),
              1e-12);
  two.delta = 2.0;
  two.unit = DeltaUnit::kMetres;  // along the ground truth, 1 m per frame
  EXPECT_NEAR(relativePoseError(truth, estimate, two).translation.mean, error.translation().norm(),
              1e-12);
}

TEST(RelativePoseError, IsInvariantToMovingEitherTrajectory) {
  io::Trajectory truth, estimate;
  straightWithDrift(truth, estimate);
  const RpeResult before = relativePoseError(truth, estimate);
  for (auto& pose : estimate) pose.pose = makeTransform(3, 4, 5, 0.1, 0.2, 0.3) * pose.pose;
  const RpeResult after = relativePoseError(truth, estimate);
  EXPECT_NEAR(after.translation.rmse, before.translation.rmse, 1e-12);
  EXPECT_NEAR(after.rotation.rmse, before.rotation.rmse, 1e-12);
  RpeOptions far;
  far.delta = 100.0;
  EXPECT_THROW(relativePoseError(truth, estimate, far), DataError);
  far.delta = -1.0;
  EXPECT_THROW(relativePoseError(truth, estimate, far), InvalidOptionsError);
}

TEST(RelativePoseError, NeverPairsAcrossAGapInTheGroundTruth) {
  // The ground truth misses stamps 4 to 6: the estimate's pairs (3, 4) ... (6, 7) have an end
  // without ground truth and are dropped, rather than pairing 3 with 7 as "one frame".
  io::Trajectory truth, estimate;
  straightWithDrift(truth, estimate);
  io::Trajectory gappy;
  for (const auto& pose : truth) {
    if (pose.stamp < 3.5 || pose.stamp > 6.5) gappy.push_back(pose);
  }
  const RpeResult result = relativePoseError(gappy, estimate);
  EXPECT_EQ(result.pairs, 8u) << "estimated poses with ground truth";
  EXPECT_EQ(result.translation.count, 6u) << "(0,1) (1,2) (2,3) (7,8) (8,9) (9,10)";
  EXPECT_NEAR(result.translation.max, 0.1, 1e-12) << "each pair one step long";
}

TEST(KittiOdometryError, IsTheDevkitAverageOverSegments) {
  // 1000 m straight at 1 m per frame; the estimate measures every metre 1 % long and turns
  // 0.001 rad per metre: every segment has t/len = 1 % to first order, angle/len = 0.001.
  io::Trajectory truth, estimate;
  Transform estimated = Transform::Identity();
  for (int k = 0; k <= 1000; ++k) {
    truth.push_back({static_cast<double>(k), makePlanarTransform(k, 0.0, 0.0)});
    estimate.push_back({static_cast<double>(k), estimated});
    estimated = estimated * makePlanarTransform(1.01, 0.0, 0.0);
  }
  const KittiOdometryError scale = kittiOdometryError(truth, estimate);
  // Segments start every 10th frame; a segment of L m needs L + 1 frames after its start.
  std::size_t expected_segments = 0;
  for (int first = 0; first <= 1000; first += 10) {
    for (int length = 100; length <= 800; length += 100) expected_segments += first + length < 1000;
  }
  EXPECT_EQ(scale.segments, expected_segments);
  EXPECT_NEAR(scale.rotation_deg_per_m, 0.0, 1e-9);
  EXPECT_GT(scale.translation_percent, 0.99);
  EXPECT_LT(scale.translation_percent, 1.02);  // the segment ends 1 m past its length

  io::Trajectory turning;
  estimated = Transform::Identity();
  for (int k = 0; k <= 1000; ++k) {
    turning.push_back({static_cast<double>(k), estimated});
    estimated = estimated * makePlanarTransform(1.0, 0.0, 0.001);
  }
  const KittiOdometryError turn = kittiOdometryError(truth, turning);
  EXPECT_NEAR(turn.rotation_deg_per_m, 0.001 * 180.0 / M_PI, 0.0001 * 180.0 / M_PI);
  turning.pop_back();
  EXPECT_THROW(kittiOdometryError(truth, turning), DataError);
  EXPECT_THROW(kittiOdometryError({truth.begin(), truth.begin() + 50},
                                  {turning.begin(), turning.begin() + 50}),
               DataError)
      << "49 m: no 100 m segment";
}

}  // namespace
}  // namespace engram::eval
