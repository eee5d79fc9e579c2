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
  const RelationsResult result = evaluateRelations(relations, estimate);
  EXPECT_EQ(result.relations, 2u);
  EXPECT_EQ(result.evaluated, 1u);
  EXPECT_NEAR(result.translation.max, 0.0, 1e-15);
  relations.erase(relations.begin());
  EXPECT_THROW(evaluateRelations(relations, estimate), DataError);
  RelationsOptions options;
  options.max_difference = 0.0;
  EXPECT_THROW(evaluateRelations(relations, estimate, options), InvalidOptionsError);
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
