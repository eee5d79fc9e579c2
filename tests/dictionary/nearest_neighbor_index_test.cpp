// Tests of the private NearestNeighborIndex (src/dictionary/nearest_neighbor_index.hpp):
// The seeded kd-forest, FLANN LSH and brute force, updated incrementally, against exact search.
#include "nearest_neighbor_index.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <ostream>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"

namespace engram::dictionary {

// Found by argument-dependent lookup when gtest prints a parameter.
void PrintTo(const DescriptorFormat& format, std::ostream* stream) {
  *stream << format.describe();
}

namespace {

// Uniform random rows: bytes in [0, 255] or floats in [0, 1), from a stream seeded by `rng`.
cv::Mat randomMatrix(std::mt19937& rng, int rows, int columns, int type) {
  cv::Mat descriptors(rows, columns, type);
  cv::RNG stream(rng());
  stream.fill(descriptors, cv::RNG::UNIFORM, 0, type == CV_8UC1 ? 256 : 1);
  return descriptors;
}

cv::Mat randomBinary(std::mt19937& rng, int rows, int bytes) {
  return randomMatrix(rng, rows, bytes, CV_8UC1);
}

cv::Mat randomFloat(std::mt19937& rng, int rows, int dimension) {
  return randomMatrix(rng, rows, dimension, CV_32FC1);
}

cv::Mat randomRows(std::mt19937& rng, const DescriptorFormat& format, int rows) {
  return format.binary ? randomBinary(rng, rows, format.length)
                       : randomFloat(rng, rows, format.length);
}

// A copy of `row` with `bits` distinct random bits flipped (binary rows).
cv::Mat flipBits(std::mt19937& rng, const cv::Mat& row, int bits) {
  cv::Mat flipped = row.clone();
  std::vector<int> positions(static_cast<std::size_t>(8 * row.cols));
  for (std::size_t i = 0; i < positions.size(); ++i) positions[i] = static_cast<int>(i);
  std::shuffle(positions.begin(), positions.end(), rng);
  for (int i = 0; i < bits; ++i) {
    const int position = positions[static_cast<std::size_t>(i)];
    flipped.at<unsigned char>(0, position / 8) ^= static_cast<unsigned char>(1U << (position % 8));
  }
  return flipped;
}

// A copy of `row` moved by small noise (float rows).
cv::Mat perturb(std::mt19937& rng, const cv::Mat& row) {
  std::normal_distribution<float> noise(0.0F, 0.02F);
  cv::Mat moved = row.clone();
  for (int column = 0; column < row.cols; ++column) moved.at<float>(0, column) += noise(rng);
  return moved;
}

DictionaryOptions optionsFor(NearestNeighborStrategy strategy, int kdtree_checks = 32) {
  DictionaryOptions options;
  options.strategy = strategy;
  options.kdtree_checks = kdtree_checks;
  options.kdtree_checks_binary = kdtree_checks;
  return options;
}

std::vector<WordId> idRange(WordId first, int count) {
  std::vector<WordId> ids;
  for (int i = 0; i < count; ++i) ids.push_back(first + i);
  return ids;
}

// An index and the brute-force reference fed the same words, plus what is still live.
struct Mirrored {
  Mirrored(const DictionaryOptions& options, const DescriptorFormat& format)
      : index(NearestNeighborIndex::create(options, format)),
        exact(NearestNeighborIndex::create(optionsFor(NearestNeighborStrategy::kBruteForce),
                                           format)) {}

  void addAll(const std::vector<WordId>& ids, const cv::Mat& rows) {
    index->addAll(ids, rows);
    exact->addAll(ids, rows);
    for (std::size_t i = 0; i < ids.size(); ++i)
      live[ids[i]] = rows.row(static_cast<int>(i)).clone();
  }
  void remove(WordId id) {
    EXPECT_TRUE(index->remove(id));
    EXPECT_TRUE(exact->remove(id));
    live.erase(id);
  }

  std::unique_ptr<NearestNeighborIndex> index;
  std::unique_ptr<NearestNeighborIndex> exact;
  std::map<WordId, cv::Mat> live;
};

// 3000 words added in random batches with random removals of live words in between.
void fillWithChurn(std::mt19937& rng, Mirrored& mirrored, const DescriptorFormat& format) {
  std::uniform_int_distribution<int> batch_size(1, 150);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  WordId next_id = 1;
  while (next_id <= 3000) {
    const int count = std::min<int>(batch_size(rng), static_cast<int>(3001 - next_id));
    mirrored.addAll(idRange(next_id, count), randomRows(rng, format, count));
    next_id += count;
    std::vector<WordId> removed;
    for (const auto& entry : mirrored.live) {
      if (unit(rng) < 0.05) removed.push_back(entry.first);
    }
    for (WordId id : removed) mirrored.remove(id);
  }
}

// A query near a live word (so that the true nearest is close) or, every other time, random.
cv::Mat makeQuery(std::mt19937& rng, const Mirrored& mirrored, const DescriptorFormat& format,
                  int i) {
  if (i % 2 == 1) return randomRows(rng, format, 1);
  std::uniform_int_distribution<std::size_t> pick(0, mirrored.live.size() - 1);
  auto word = mirrored.live.begin();
  std::advance(word, static_cast<std::ptrdiff_t>(pick(rng)));
  return format.binary ? flipBits(rng, word->second, 3) : perturb(rng, word->second);
}

bool sameDistance(double first, double second) {
  return std::abs(first - second) <= 1e-4 * (1.0 + std::abs(second));
}

// Same two nearest distances as the exact search; same ids unless the exact distances tie
// (then either word is a right answer).
void expectSameTwoNearest(const std::vector<Neighbor>& actual, const std::vector<Neighbor>& exact,
                          const std::map<WordId, cv::Mat>& live) {
  ASSERT_EQ(actual.size(), 2U);
  ASSERT_EQ(exact.size(), 3U);
  for (std::size_t rank = 0; rank < 2; ++rank) {
    EXPECT_TRUE(live.count(actual[rank].first)) << "word " << actual[rank].first << " was removed";
    EXPECT_TRUE(sameDistance(actual[rank].second, exact[rank].second))
        << "rank " << rank << ": " << actual[rank].second << " vs exact " << exact[rank].second;
    const bool tied = (rank > 0 && sameDistance(exact[rank].second, exact[rank - 1].second)) ||
                      sameDistance(exact[rank].second, exact[rank + 1].second);
    if (!tied) {
      EXPECT_EQ(actual[rank].first, exact[rank].first) << "rank " << rank;
    }
  }
}

struct IndexCase {
  std::string name;
  NearestNeighborStrategy strategy;
  DescriptorFormat format;
};

void PrintTo(const IndexCase& index_case, std::ostream* stream) {
  *stream << index_case.name;
}

class EveryIndex : public ::testing::TestWithParam<IndexCase> {
 protected:
  std::unique_ptr<NearestNeighborIndex> make() const {
    return NearestNeighborIndex::create(optionsFor(GetParam().strategy), GetParam().format);
  }
};

TEST_P(EveryIndex, EmptyIndexFindsNothing) {
  std::mt19937 rng(1);
  const auto index = make();
  EXPECT_EQ(index->size(), 0U);
  EXPECT_TRUE(index->knn(randomRows(rng, GetParam().format, 1), 2).empty());
}

TEST_P(EveryIndex, ReturnsAtMostSizeNeighborsNearestFirst) {
  std::mt19937 rng(2);
  const auto index = make();
  const cv::Mat rows = randomRows(rng, GetParam().format, 3);
  index->addAll({10, 20, 30}, rows);
  EXPECT_EQ(index->size(), 3U);
  EXPECT_TRUE(index->contains(20));
  const std::vector<Neighbor> neighbors = index->knn(rows.row(1), 5);
  ASSERT_FALSE(neighbors.empty());
  EXPECT_LE(neighbors.size(), 3U);
  EXPECT_EQ(neighbors[0].first, 20);
  EXPECT_EQ(neighbors[0].second, 0.0);
  for (std::size_t i = 1; i < neighbors.size(); ++i) {
    EXPECT_LE(neighbors[i - 1].second, neighbors[i].second);
    const double exact =
        descriptorDistance(rows.row(1), rows.row(static_cast<int>(neighbors[i].first / 10 - 1)));
    EXPECT_NEAR(neighbors[i].second, exact, 1e-5 * exact);  // sums of squares in floating point
  }
  EXPECT_TRUE(index->knn(rows.row(0), 0).empty());
}

TEST_P(EveryIndex, NeverReturnsAWordTwice) {
  // LSH finds an exact copy in every hash table; each word must still come once.
  std::mt19937 rng(7);
  const auto index = make();
  const cv::Mat rows = randomRows(rng, GetParam().format, 40);
  index->addAll(idRange(1, 40), rows);
  for (int row = 0; row < rows.rows; ++row) {
    const std::vector<Neighbor> neighbors = index->knn(rows.row(row), 40);
    std::set<WordId> distinct;
    for (const Neighbor& neighbor : neighbors) distinct.insert(neighbor.first);
    EXPECT_EQ(distinct.size(), neighbors.size()) << "query " << row;
    ASSERT_FALSE(neighbors.empty());
    EXPECT_EQ(neighbors[0], (Neighbor{row + 1, 0.0}));
  }
}

TEST_P(EveryIndex, RemovedWordsAreNeverReturned) {
  std::mt19937 rng(3);
  const auto index = make();
  const cv::Mat rows = randomRows(rng, GetParam().format, 50);
  index->addAll(idRange(1, 50), rows);
  for (WordId id = 2; id <= 50; id += 2) EXPECT_TRUE(index->remove(id));
  EXPECT_FALSE(index->remove(2));
  EXPECT_FALSE(index->remove(999));
  EXPECT_EQ(index->size(), 25U);
  for (int row = 0; row < 50; ++row) {
    for (const Neighbor& neighbor : index->knn(rows.row(row), 50)) {
      EXPECT_EQ(neighbor.first % 2, 1) << "removed word " << neighbor.first << " returned";
    }
  }
}

TEST_P(EveryIndex, RemovingEveryWordEmptiesTheIndexAndAddingWorksAgain) {
  std::mt19937 rng(4);
  const auto index = make();
  const cv::Mat rows = randomRows(rng, GetParam().format, 5);
  index->addAll(idRange(1, 5), rows);
  for (WordId id = 1; id <= 5; ++id) EXPECT_TRUE(index->remove(id));
  EXPECT_EQ(index->size(), 0U);
  EXPECT_TRUE(index->knn(rows.row(0), 2).empty());
  index->add(6, rows.row(3));
  const std::vector<Neighbor> neighbors = index->knn(rows.row(3), 2);
  ASSERT_EQ(neighbors.size(), 1U);
  EXPECT_EQ(neighbors[0].first, 6);
}

TEST_P(EveryIndex, RejectsRepeatedIdsAndWrongRows) {
  std::mt19937 rng(5);
  const auto index = make();
  const cv::Mat rows = randomRows(rng, GetParam().format, 2);
  index->add(1, rows.row(0));
  EXPECT_THROW(index->add(1, rows.row(1)), LogicError);
  EXPECT_THROW(index->addAll({2, 2}, rows), LogicError);
  EXPECT_THROW(index->add(0, rows.row(1)), LogicError);
  EXPECT_THROW(index->addAll({2}, rows), LogicError);
  const cv::Mat other_type(1, GetParam().format.length,
                           GetParam().format.binary ? CV_32FC1 : CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(index->add(3, other_type), LogicError);
  EXPECT_THROW(index->knn(other_type, 1), LogicError);
  EXPECT_THROW(index->knn(rows.row(0), -1), LogicError);
  EXPECT_EQ(index->size(), 1U);
}

INSTANTIATE_TEST_SUITE_P(
    Strategies, EveryIndex,
    ::testing::Values(
        IndexCase{"KdTreeFloat", NearestNeighborStrategy::kKdTree, {false, 32}},
        IndexCase{"KdTreeBinary", NearestNeighborStrategy::kKdTree, {true, 32}},
        IndexCase{"LshBinary", NearestNeighborStrategy::kLsh, {true, 32}},
        IndexCase{"LshOddLengthBinary", NearestNeighborStrategy::kLsh, {true, 5}},
        IndexCase{"BruteForceFloat", NearestNeighborStrategy::kBruteForce, {false, 32}},
        IndexCase{"BruteForceBinary", NearestNeighborStrategy::kBruteForce, {true, 32}}),
    [](const ::testing::TestParamInfo<IndexCase>& info) { return info.param.name; });

TEST(DescriptorDistance, IsHammingForBinaryAndSquaredL2ForFloat) {
  const cv::Mat first_binary = (cv::Mat_<unsigned char>(1, 3) << 0x00, 0xFF, 0x0F);
  const cv::Mat second_binary = (cv::Mat_<unsigned char>(1, 3) << 0x01, 0xFF, 0xF0);
  EXPECT_EQ(descriptorDistance(first_binary, second_binary), 9.0);
  const cv::Mat first_float = (cv::Mat_<float>(1, 3) << 1.0F, 2.0F, 3.0F);
  const cv::Mat second_float = (cv::Mat_<float>(1, 3) << 2.0F, 4.0F, 3.0F);
  EXPECT_EQ(descriptorDistance(first_float, second_float), 5.0);
  EXPECT_THROW(descriptorDistance(first_binary, first_float), LogicError);
}

TEST(NearestNeighborIndex, BinaryKdTreeDistanceIsTheHammingDistance) {
  std::mt19937 rng(6);
  const DescriptorFormat format{true, 32};
  const auto index =
      NearestNeighborIndex::create(optionsFor(NearestNeighborStrategy::kKdTree, 0), format);
  const cv::Mat rows = randomBinary(rng, 20, 32);
  index->addAll(idRange(1, 20), rows);
  const cv::Mat query = randomBinary(rng, 1, 32);
  for (const Neighbor& neighbor : index->knn(query, 20)) {
    EXPECT_EQ(neighbor.second,
              descriptorDistance(query, rows.row(static_cast<int>(neighbor.first - 1))));
  }
}

TEST(NearestNeighborIndex, CreateRejectsLshForFloatAndKeysLongerThanDescriptors) {
  const DictionaryOptions lsh = optionsFor(NearestNeighborStrategy::kLsh);
  try {
    NearestNeighborIndex::create(lsh, DescriptorFormat{false, 32});
    FAIL() << "LSH accepted float descriptors";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("lsh"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("CV_32FC1"), std::string::npos) << error.what();
  }
  EXPECT_THROW(NearestNeighborIndex::create(lsh, DescriptorFormat{true, 2}), DataError);
  EXPECT_NO_THROW(NearestNeighborIndex::create(lsh, DescriptorFormat{true, 3}));
}

class ExhaustiveKdTree : public ::testing::TestWithParam<DescriptorFormat> {};

TEST_P(ExhaustiveKdTree, EqualsBruteForceAfterManyAddsAndRemovals) {
  const DescriptorFormat format = GetParam();
  std::mt19937 rng(format.binary ? 11 : 12);
  Mirrored mirrored(optionsFor(NearestNeighborStrategy::kKdTree, 0), format);
  fillWithChurn(rng, mirrored, format);
  // A last incremental batch and removals so that the searched index is not a fresh build.
  const std::size_t rebuilds = mirrored.index->rebuildCount();
  EXPECT_GE(rebuilds, 4U);
  mirrored.addAll(idRange(5000, 20), randomRows(rng, format, 20));
  for (WordId id = 5000; id < 5020; id += 3) mirrored.remove(id);
  EXPECT_EQ(mirrored.index->rebuildCount(), rebuilds);
  ASSERT_EQ(mirrored.index->size(), mirrored.live.size());

  for (int i = 0; i < 200; ++i) {
    SCOPED_TRACE("query " + std::to_string(i));
    const cv::Mat query = makeQuery(rng, mirrored, format, i);
    expectSameTwoNearest(mirrored.index->knn(query, 2), mirrored.exact->knn(query, 3),
                         mirrored.live);
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, ExhaustiveKdTree,
                         ::testing::Values(DescriptorFormat{false, 32}, DescriptorFormat{true, 32}),
                         [](const ::testing::TestParamInfo<DescriptorFormat>& info) {
                           return std::string(info.param.binary ? "Binary32Bytes" : "Float32");
                         });

TEST(NearestNeighborIndex, LshFindsATrueNearestNeighborForMostCloseQueries) {
  const DescriptorFormat format{true, 32};
  std::mt19937 rng(13);
  Mirrored mirrored(optionsFor(NearestNeighborStrategy::kLsh), format);
  fillWithChurn(rng, mirrored, format);
  std::uniform_int_distribution<int> flipped_bits(0, 8);
  std::uniform_int_distribution<std::size_t> pick(0, mirrored.live.size() - 1);
  int close_queries = 0;
  int found = 0;
  for (int i = 0; i < 200; ++i) {
    auto word = mirrored.live.begin();
    std::advance(word, static_cast<std::ptrdiff_t>(pick(rng)));
    const cv::Mat query = flipBits(rng, word->second, flipped_bits(rng));
    const std::vector<Neighbor> exact = mirrored.exact->knn(query, 1);
    if (exact.empty() || exact[0].second > 10.0) continue;
    ++close_queries;
    const std::vector<Neighbor> approximate = mirrored.index->knn(query, 2);
    if (!approximate.empty() && approximate[0].second == exact[0].second) ++found;
    for (const Neighbor& neighbor : approximate) EXPECT_TRUE(mirrored.live.count(neighbor.first));
  }
  EXPECT_GE(close_queries, 190);
  EXPECT_GE(found, close_queries * 8 / 10) << found << " of " << close_queries;
}

class RebuildRule : public ::testing::TestWithParam<IndexCase> {};

TEST_P(RebuildRule, RebuildsWhenTheSizeDoublesAndNotBefore) {
  std::mt19937 rng(14);
  const auto index =
      NearestNeighborIndex::create(optionsFor(GetParam().strategy), GetParam().format);
  EXPECT_EQ(index->rebuildCount(), 0U);
  index->addAll(idRange(1, 100), randomRows(rng, GetParam().format, 100));
  EXPECT_EQ(index->rebuildCount(), 1U);  // the first (lazy) build
  for (WordId id = 101; id <= 199; ++id) index->add(id, randomRows(rng, GetParam().format, 1));
  EXPECT_EQ(index->rebuildCount(), 1U);
  index->add(200, randomRows(rng, GetParam().format, 1));
  EXPECT_EQ(index->rebuildCount(), 2U);
  // Removed points still count until a build drops them, as the index keeps them.
  for (WordId id = 1; id <= 100; ++id) index->remove(id);
  index->addAll(idRange(201, 199), randomRows(rng, GetParam().format, 199));
  EXPECT_EQ(index->rebuildCount(), 2U);
  index->add(400, randomRows(rng, GetParam().format, 1));
  EXPECT_EQ(index->rebuildCount(), 3U);
  EXPECT_EQ(index->size(), 300U);
}

INSTANTIATE_TEST_SUITE_P(
    FlannStrategies, RebuildRule,
    ::testing::Values(IndexCase{"KdTreeFloat", NearestNeighborStrategy::kKdTree, {false, 16}},
                      IndexCase{"KdTreeBinary", NearestNeighborStrategy::kKdTree, {true, 16}},
                      IndexCase{"LshBinary", NearestNeighborStrategy::kLsh, {true, 16}}),
    [](const ::testing::TestParamInfo<IndexCase>& info) { return info.param.name; });

TEST(NearestNeighborIndex, RebuildFactorIsHonoredAndBruteForceNeverRebuilds) {
  std::mt19937 rng(15);
  DictionaryOptions options = optionsFor(NearestNeighborStrategy::kKdTree);
  options.rebuild_factor = 1.5;
  const DescriptorFormat format{false, 8};
  const auto index = NearestNeighborIndex::create(options, format);
  index->addAll(idRange(1, 100), randomFloat(rng, 100, 8));
  index->addAll(idRange(101, 49), randomFloat(rng, 49, 8));
  EXPECT_EQ(index->rebuildCount(), 1U);
  index->add(150, randomFloat(rng, 1, 8));
  EXPECT_EQ(index->rebuildCount(), 2U);

  const auto brute_force =
      NearestNeighborIndex::create(optionsFor(NearestNeighborStrategy::kBruteForce), format);
  brute_force->addAll(idRange(1, 100), randomFloat(rng, 100, 8));
  EXPECT_EQ(brute_force->rebuildCount(), 0U);
}

}  // namespace
}  // namespace engram::dictionary
