// The Freiburg relations metric on a hand example, and the relations file format.
#include "engram/eval/relations.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "engram/core/errors.hpp"
#include "test_data.hpp"

namespace engram::eval {
namespace {

TEST(EvaluateRelations, GivesTheHandComputedErrors) {
  // Reference: (0, 0, 0) -> (1, 0, 0) -> (1, 1, pi/2). The estimate overshoots the first move
  // by 0.1 m and over-turns the second by 0.1 rad; relation errors are e = δ*^-1 δ.
  const io::Trajectory reference = {{0.0, makePlanarTransform(0, 0, 0)},
                                    {1.0, makePlanarTransform(1, 0, 0)},
                                    {2.0, makePlanarTransform(1, 1, M_PI / 2)}};
  const io::Trajectory estimate = {{0.0, makePlanarTransform(0, 0, 0)},
                                   {1.0, makePlanarTransform(1.1, 0, 0)},
                                   {2.0, makePlanarTransform(1.1, 1, M_PI / 2 + 0.1)}};
  const std::vector<Relation> relations = consecutiveRelations(reference);
  ASSERT_EQ(relations.size(), 2u);
  EXPECT_TRUE(isApprox(relations[1].motion, makePlanarTransform(0, 1, M_PI / 2), 1e-12, 1e-12));

  const RelationsResult result = evaluateRelations(relations, estimate);
  EXPECT_EQ(result.relations, 2u);
  EXPECT_EQ(result.evaluated, 2u);
  // Translational errors 0.1 and 0; rotational 0 and 0.1.
  EXPECT_NEAR(result.translation.mean, 0.05, 1e-12);
  EXPECT_NEAR(result.translation.std, 0.05, 1e-12);
  EXPECT_NEAR(result.translation.max, 0.1, 1e-12);
  EXPECT_NEAR(result.rotation.mean, 0.05, 1e-12);
  EXPECT_NEAR(result.rotation.max, 0.1, 1e-12);
  EXPECT_NEAR(result.translation_squared.mean, 0.005, 1e-12);
  EXPECT_NEAR(result.rotation_squared.mean, 0.005, 1e-12);
}

TEST(EvaluateRelations, SkipsRelationsWithoutPosesAndRefusesWhenNoneIsLeft) {
  const io::Trajectory estimate = {{0.0, makePlanarTransform(0, 0, 0)},
                                   {1.0, makePlanarTransform(1, 0, 0)}};
  std::vector<Relation> relations = {{0.0, 1.0, makePlanarTransform(1, 0, 0)},
                                     {1.0, 5.0, makePlanarTransform(1, 0, 0)}};
  RelationsOptions lenient;
  lenient.min_coverage = 0.5;
  const RelationsResult result = evaluateRelations(relations, estimate, lenient);
  EXPECT_EQ(result.relations, 2u);
  EXPECT_EQ(result.evaluated, 1u);
  EXPECT_NEAR(result.translation.max, 0.0, 1e-15);
  relations.erase(relations.begin());
  EXPECT_THROW(evaluateRelations(relations, estimate, lenient), DataError);
  RelationsOptions options;
  options.max_difference = 0.0;
  EXPECT_THROW(evaluateRelations(relations, estimate, options), InvalidOptionsError);
}

TEST(EvaluateRelations, RefusesWhenFewerThan95PercentFindTheirPoses) {
  io::Trajectory estimate;
  for (int k = 0; k <= 20; ++k) estimate.push_back({double(k), makePlanarTransform(k, 0, 0)});
  std::vector<Relation> relations;
  for (int k = 0; k < 20; ++k)
    relations.push_back({double(k), double(k + 1), makePlanarTransform(1, 0, 0)});
  EXPECT_EQ(evaluateRelations(relations, estimate).evaluated, 20u);
  relations.back().second_stamp = 100.0;  // 19 of 20 = 95 %: accepted
  EXPECT_EQ(evaluateRelations(relations, estimate).evaluated, 19u);
  relations[0].first_stamp = -50.0;  // 18 of 20 = 90 %
  try {
    evaluateRelations(relations, estimate);
    FAIL() << "90 % of the relations were accepted";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("18 of 20"), std::string::npos) << error.what();
  }
}

TEST(LongRangeRelations, PairsTheRevisitsOnly) {
  // Out along x at 1 m/s for 40 s, then back (turned around), then out again facing +x.
  io::Trajectory reference;
  double t = 0.0;
  for (int k = 0; k <= 40; ++k) reference.push_back({t++, makePlanarTransform(k, 0, 0)});
  for (int k = 40; k >= 0; --k) reference.push_back({t++, makePlanarTransform(k, 0.5, M_PI)});
  for (int k = 0; k <= 40; ++k) reference.push_back({t++, makePlanarTransform(k, 0, 0)});
  const auto pairs = longRangePairs(reference);
  ASSERT_FALSE(pairs.empty());
  for (const auto& [i, j] : pairs) {
    ASSERT_LT(i, j);
    EXPECT_GE(reference[j].stamp - reference[i].stamp, 30.0);
    // Only the third leg revisits the first facing the same way: the way back faces pi.
    EXPECT_LE(i, 40u);
    EXPECT_GE(j, 82u);
    const Transform motion = reference[i].pose.inverse() * reference[j].pose;
    EXPECT_LE(motion.translation().norm(), 2.0);
  }
  // Pose k of the first leg and pose k' of the third within 2 m, 30 s apart: k' - k in [-2, 2]
  // and (k' + 82) - k >= 30.
  std::size_t expected = 0;
  for (int k = 0; k <= 40; ++k)
    for (int l = std::max(0, k - 2); l <= std::min(40, k + 2); ++l) expected += (l + 82 - k) >= 30;
  EXPECT_EQ(pairs.size(), expected);
  const std::vector<Relation> relations = relationsOfPairs(reference, pairs);
  ASSERT_EQ(relations.size(), pairs.size());
  EXPECT_EQ(relations[0].first_stamp, reference[pairs[0].first].stamp);
  EXPECT_TRUE(isApprox(relations[0].motion,
                       reference[pairs[0].first].pose.inverse() * reference[pairs[0].second].pose,
                       1e-12, 1e-12));
  LongRangeRelationsOptions bad;
  bad.max_distance = 0.0;
  EXPECT_THROW(longRangePairs(reference, bad), InvalidOptionsError);
}

TEST(IndexRelationsByStamp, FindsTheClockTheRelationsAreOn) {
  // Five laser lines: an ipc clock in Unix time, a logger clock from the start of the log,
  // repeating as the Intel log's does.
  const std::vector<double> ipc = {976052857.10, 976052857.30, 976052857.50, 976052857.70,
                                   976052857.90};
  const std::vector<double> logger = {0.0, 0.2, 0.2, 0.6, 0.8};
  const Transform step = makePlanarTransform(0.1, 0, 0);
  const std::vector<Relation> on_ipc = {{976052857.10, 976052857.50, step},
                                        {976052857.50, 976052857.90, step}};
  const IndexedRelations found = indexRelationsByStamp(on_ipc, ipc, logger, LogClock::kAuto, 0.05);
  EXPECT_EQ(found.clock, LogClock::kIpc);
  EXPECT_EQ(found.unmatched, 0u);
  ASSERT_EQ(found.relations.size(), 2u);
  EXPECT_EQ(found.relations[0].first_stamp, 0.0);
  EXPECT_EQ(found.relations[0].second_stamp, 2.0);
  EXPECT_EQ(found.relations[1].second_stamp, 4.0);
  // On the logger clock none of them finds its lines.
  const IndexedRelations forced = indexRelationsByStamp(on_ipc, ipc, logger, LogClock::kLogger, 0.05);
  EXPECT_EQ(forced.relations.size(), 0u);
  EXPECT_EQ(forced.unmatched, 2u);
  const std::vector<Relation> on_logger = {{0.0, 0.6, step}};
  const IndexedRelations logged = indexRelationsByStamp(on_logger, ipc, logger, LogClock::kAuto, 0.05);
  EXPECT_EQ(logged.clock, LogClock::kLogger);
  ASSERT_EQ(logged.relations.size(), 1u);
  EXPECT_EQ(logged.relations[0].second_stamp, 3.0);
  EXPECT_THROW(indexRelationsByStamp(on_logger, ipc, {0.0}, LogClock::kAuto, 0.05), DataError);
}

TEST(RelationsFile, RoundTripsAndNamesTheBadLine) {
  testing::TemporaryDirectory folder;
  const std::vector<Relation> relations = {
      {10.25, 11.5, makeTransform(0.5, -0.25, 0.0, 0.0, 0.0, 0.3)},
      {11.5, 13.0, makeTransform(1.0, 0.1, 0.2, 0.01, -0.02, -2.9)}};
  io::writeRelations(relations, folder.file("a.relations"));
  const std::vector<Relation> back = io::readRelations(folder.file("a.relations"));
  ASSERT_EQ(back.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(back[k].first_stamp, relations[k].first_stamp);
    EXPECT_EQ(back[k].second_stamp, relations[k].second_stamp);
    EXPECT_TRUE(isApprox(back[k].motion, relations[k].motion, 1e-12, 1e-12)) << k;
  }
  std::ofstream(folder.file("bad.relations")) << "# t1 t2 x y z roll pitch yaw\n"
                                              << "1 2 0 0 0 0 0 0\n"
                                              << "2 3 0.5 0 0 0 0\n";
  try {
    io::readRelations(folder.file("bad.relations"));
    FAIL() << "a line of 7 fields was accepted";
  } catch (const ParseError& error) {
    EXPECT_EQ(error.line(), 3u);
    EXPECT_NE(std::string(error.what()).find("bad.relations"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace engram::eval
