#include "nearest_neighbor_index.hpp"

#include "kd_forest_index.hpp"

#include <algorithm>
#include <bitset>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <opencv2/core.hpp>

#include "internal/flann_include.hpp"  // after the standard headers, see there

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"

namespace engram::dictionary {

int DescriptorFormat::cvType() const {
  return binary ? CV_8UC1 : CV_32FC1;
}

std::string DescriptorFormat::describe() const {
  return cvTypeName(cvType()) + " with " + std::to_string(length) + " columns";
}

std::string cvTypeName(int type) {
  static const char* const kDepthNames[] = {"CV_8U",  "CV_8S",  "CV_16U", "CV_16S",
                                            "CV_32S", "CV_32F", "CV_64F", "CV_16F"};
  return std::string(kDepthNames[CV_MAT_DEPTH(type)]) + "C" + std::to_string(CV_MAT_CN(type));
}

double descriptorDistance(const cv::Mat& first_row, const cv::Mat& second_row) {
  ENGRAM_CHECK(first_row.type() == second_row.type() && first_row.cols == second_row.cols &&
                   first_row.rows == 1 && second_row.rows == 1,
               "descriptor rows of different formats: ", cvTypeName(first_row.type()), " ",
               first_row.rows, "x", first_row.cols, " and ", cvTypeName(second_row.type()), " ",
               second_row.rows, "x", second_row.cols);
  if (first_row.type() == CV_8UC1) {
    const unsigned char* first = first_row.ptr<unsigned char>();
    const unsigned char* second = second_row.ptr<unsigned char>();
    std::size_t distance = 0;
    for (int column = 0; column < first_row.cols; ++column) {
      distance += std::bitset<8>(static_cast<unsigned>(first[column] ^ second[column])).count();
    }
    return static_cast<double>(distance);
  }
  ENGRAM_CHECK(first_row.type() == CV_32FC1, "descriptors must be CV_8UC1 or CV_32FC1, got ",
               cvTypeName(first_row.type()));
  const float* first = first_row.ptr<float>();
  const float* second = second_row.ptr<float>();
  double distance = 0.0;
  for (int column = 0; column < first_row.cols; ++column) {
    const double difference = static_cast<double>(first[column]) - second[column];
    distance += difference * difference;
  }
  return distance;
}

void NearestNeighborIndex::checkRows(const cv::Mat& rows) const {
  ENGRAM_CHECK(rows.type() == format_.cvType() && rows.cols == format_.length,
               "descriptor rows are ", cvTypeName(rows.type()), " with ", rows.cols,
               " columns, the index holds ", format_.describe());
}

// Nearest first; equal distances by increasing id, so that results do not depend on the
// order in which a search structure happens to visit points.
void sortNeighbors(std::vector<Neighbor>& neighbors) {
  std::sort(neighbors.begin(), neighbors.end(), [](const Neighbor& first, const Neighbor& second) {
    return first.second != second.second ? first.second < second.second
                                         : first.first < second.first;
  });
}

void checkNewIds(const std::vector<WordId>& ids, const NearestNeighborIndex& index) {
  std::unordered_set<WordId> seen;
  for (WordId id : ids) {
    ENGRAM_CHECK(id > 0 && !index.contains(id) && seen.insert(id).second, "word id ", id,
                 " is not > 0, already in the index or repeated in the batch");
  }
}

namespace {

// Encoders: one descriptor row written as the FLANN elements of one point
// (`encoded_length` elements; whatever the row does not fill is zero).

// FLANN's Hamming distance and LSH keys read points as 64-bit words and ignore a trailing
// partial word: points are padded with zero bytes (which change no distance) to a multiple of
// 8 bytes, in blocks that operator new aligns for 64-bit reads.
void copyBytesPadded(const cv::Mat& row, unsigned char* destination, std::size_t encoded_length) {
  const unsigned char* bytes = row.ptr<unsigned char>();
  std::copy(bytes, bytes + row.cols, destination);
  std::fill(destination + row.cols, destination + encoded_length, static_cast<unsigned char>(0));
}

// A FLANN index (kd-tree with L2<float> or LSH with Hamming<unsigned char>) updated with
// addPoints()/removePoint() and rebuilt from scratch by our own rule.
template <typename Distance>
class FlannIndex final : public NearestNeighborIndex {
 public:
  using Element = typename Distance::ElementType;
  using Encoder = void (*)(const cv::Mat& row, Element* destination, std::size_t encoded_length);

  FlannIndex(const DescriptorFormat& format, const flann::IndexParams& index_params,
             const flann::SearchParams& search_params, Encoder encoder, std::size_t encoded_length,
             double rebuild_factor)
      : NearestNeighborIndex(format),
        index_params_(index_params),
        search_params_(search_params),
        encoder_(encoder),
        encoded_length_(encoded_length),
        rebuild_factor_(rebuild_factor) {}

  void addAll(const std::vector<WordId>& ids, const cv::Mat& rows) override;
  bool remove(WordId id) override;
  std::vector<Neighbor> knn(const cv::Mat& row, int k) const override;
  std::size_t size() const override { return position_of_word_.size(); }
  bool contains(WordId id) const override { return position_of_word_.count(id) > 0; }
  std::size_t rebuildCount() const override { return rebuild_count_; }

 private:
  struct Point {
    WordId word;
    const Element* values;  // encoded_length_ elements inside one of blocks_
    bool removed;
  };

  void rebuild();
  void clear();

  flann::IndexParams index_params_;
  flann::SearchParams search_params_;
  Encoder encoder_;
  std::size_t encoded_length_;
  double rebuild_factor_;
  // The point data FLANN keeps pointers to: one block per build and one per added batch,
  // never reallocated. Removed points stay until the next build because FLANN still reads
  // them (addPoints splits kd-tree leaves using the leaf's point). Declared before index_ so
  // that the index is destroyed first.
  std::vector<std::unique_ptr<Element[]>> blocks_;
  // Position == FLANN point id: FLANN numbers points 0, 1, ... in insertion order from a
  // build on and keeps the numbers through removePoint(); only a build renumbers.
  std::vector<Point> points_;
  std::unordered_map<WordId, std::size_t> position_of_word_;
  std::unique_ptr<flann::Index<Distance>> index_;  // null while the index holds no word
  std::size_t size_at_last_build_ = 0;
  std::size_t rebuild_count_ = 0;
};

template <typename Distance>
void FlannIndex<Distance>::addAll(const std::vector<WordId>& ids, const cv::Mat& rows) {
  if (ids.empty() && rows.empty()) return;
  checkRows(rows);
  ENGRAM_CHECK(static_cast<int>(ids.size()) == rows.rows, ids.size(), " ids for ", rows.rows,
               " rows");
  checkNewIds(ids, *this);

  auto block = std::make_unique<Element[]>(ids.size() * encoded_length_);
  const std::size_t first_position = points_.size();
  for (std::size_t i = 0; i < ids.size(); ++i) {
    Element* destination = block.get() + i * encoded_length_;
    encoder_(rows.row(static_cast<int>(i)), destination, encoded_length_);
    points_.push_back(Point{ids[i], destination, false});
    position_of_word_[ids[i]] = first_position + i;
  }
  Element* block_data = block.get();
  blocks_.push_back(std::move(block));

  // The first build is lazy because FLANN cannot build an index over no point (LSH).
  const bool rebuild_due =
      !index_ || static_cast<double>(points_.size()) >=
                     rebuild_factor_ * static_cast<double>(size_at_last_build_);
  if (rebuild_due) {
    rebuild();
    return;
  }
  flann::Matrix<Element> new_points(block_data, ids.size(), encoded_length_);
  // A threshold FLANN never reaches: the rebuild rule above is ours, so rebuildCount() is exact.
  index_->addPoints(new_points, std::numeric_limits<float>::max());
}

template <typename Distance>
bool FlannIndex<Distance>::remove(WordId id) {
  const auto found = position_of_word_.find(id);
  if (found == position_of_word_.end()) return false;
  const std::size_t position = found->second;
  position_of_word_.erase(found);
  points_[position].removed = true;
  if (position_of_word_.empty()) {
    clear();  // nothing left to search: no FLANN index over removed points only
  } else {
    index_->removePoint(position);
  }
  return true;
}

template <typename Distance>
std::vector<Neighbor> FlannIndex<Distance>::knn(const cv::Mat& row, int k) const {
  ENGRAM_CHECK(k >= 0, "k = ", k);
  checkRows(row);
  ENGRAM_CHECK(row.rows == 1, "one query row expected, got ", row.rows);
  if (k == 0 || position_of_word_.empty()) return {};

  std::vector<Element> query(encoded_length_);
  encoder_(row, query.data(), encoded_length_);
  const flann::Matrix<Element> query_matrix(query.data(), 1, encoded_length_);
  const std::size_t wanted = std::min(static_cast<std::size_t>(k), size());
  std::vector<std::size_t> flann_ids(wanted);
  std::vector<typename Distance::ResultType> distances(wanted);
  flann::Matrix<std::size_t> id_matrix(flann_ids.data(), 1, wanted);
  flann::Matrix<typename Distance::ResultType> distance_matrix(distances.data(), 1, wanted);
  // The Matrix overload, because it is the virtual one: through flann::Index the vector
  // overload runs NNIndex's generic search, whose result set keeps the copies of a point
  // that several LSH tables return, while LshIndex's own search drops them.
  const int found =
      index_->knnSearch(query_matrix, id_matrix, distance_matrix, wanted, search_params_);

  std::vector<Neighbor> neighbors;
  std::unordered_set<std::size_t> seen;  // defensive: never the same word twice
  for (std::size_t j = 0; j < static_cast<std::size_t>(std::max(found, 0)) && j < wanted; ++j) {
    const std::size_t position = flann_ids[j];
    ENGRAM_CHECK(position < points_.size() && !points_[position].removed, "FLANN returned point ",
                 position, " that is not a live word");
    if (!seen.insert(position).second) continue;
    neighbors.emplace_back(points_[position].word, static_cast<double>(distances[j]));
  }
  sortNeighbors(neighbors);
  return neighbors;
}

template <typename Distance>
void FlannIndex<Distance>::rebuild() {
  const std::size_t count = position_of_word_.size();
  auto block = std::make_unique<Element[]>(count * encoded_length_);
  std::vector<Point> fresh_points;
  fresh_points.reserve(count);
  for (const Point& point : points_) {
    if (point.removed) continue;
    Element* destination = block.get() + fresh_points.size() * encoded_length_;
    std::copy(point.values, point.values + encoded_length_, destination);
    fresh_points.push_back(Point{point.word, destination, false});
  }
  const flann::Matrix<Element> dataset(block.get(), count, encoded_length_);
  auto fresh_index = std::make_unique<flann::Index<Distance>>(dataset, index_params_);
  fresh_index->buildIndex();

  index_ = std::move(fresh_index);  // the old index goes before the blocks it points into
  blocks_.clear();
  blocks_.push_back(std::move(block));
  points_ = std::move(fresh_points);
  position_of_word_.clear();
  for (std::size_t position = 0; position < points_.size(); ++position) {
    position_of_word_[points_[position].word] = position;
  }
  size_at_last_build_ = count;
  ++rebuild_count_;
}

template <typename Distance>
void FlannIndex<Distance>::clear() {
  index_.reset();
  blocks_.clear();
  points_.clear();
  position_of_word_.clear();
  size_at_last_build_ = 0;
}

// Exhaustive search over rows kept in id order (deterministic scan).
class BruteForceIndex final : public NearestNeighborIndex {
 public:
  using NearestNeighborIndex::NearestNeighborIndex;

  void addAll(const std::vector<WordId>& ids, const cv::Mat& rows) override {
    if (ids.empty() && rows.empty()) return;
    checkRows(rows);
    ENGRAM_CHECK(static_cast<int>(ids.size()) == rows.rows, ids.size(), " ids for ", rows.rows,
                 " rows");
    checkNewIds(ids, *this);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      rows_.emplace(ids[i], rows.row(static_cast<int>(i)).clone());
    }
  }

  bool remove(WordId id) override { return rows_.erase(id) > 0; }

  std::vector<Neighbor> knn(const cv::Mat& row, int k) const override {
    ENGRAM_CHECK(k >= 0, "k = ", k);
    checkRows(row);
    ENGRAM_CHECK(row.rows == 1, "one query row expected, got ", row.rows);
    std::vector<Neighbor> neighbors;
    neighbors.reserve(rows_.size());
    for (const auto& [id, word_row] : rows_) {
      neighbors.emplace_back(id, descriptorDistance(row, word_row));
    }
    sortNeighbors(neighbors);
    neighbors.resize(std::min(neighbors.size(), static_cast<std::size_t>(k)));
    return neighbors;
  }

  std::size_t size() const override { return rows_.size(); }
  bool contains(WordId id) const override { return rows_.count(id) > 0; }
  std::size_t rebuildCount() const override { return 0; }

 private:
  std::map<WordId, cv::Mat> rows_;
};

// FLANN 1.9's randomized kd-trees shuffle their points with std::random_device, so their
// approximate results change from run to run; our seeded forest implements the same
// algorithm reproducibly.
std::unique_ptr<NearestNeighborIndex> createKdTree(const DictionaryOptions& options,
                                                   const DescriptorFormat& format) {
  const int checks = format.binary ? options.kdtree_checks_binary : options.kdtree_checks;
  return makeKdForestIndex(format, options.kdtree_trees, checks, options.rebuild_factor);
}

std::unique_ptr<NearestNeighborIndex> createLsh(const DictionaryOptions& options,
                                                const DescriptorFormat& format) {
  if (!format.binary) {
    throw DataError("VisualDictionary: strategy '" + std::string(toString(options.strategy)) +
                    "' needs binary (CV_8UC1) descriptors, got " + format.describe() +
                    "; use 'kdtree' or 'brute_force' for float descriptors");
  }
  if (options.lsh_key_bits > 8 * format.length) {
    throw DataError("VisualDictionary: strategy 'lsh' with lsh_key_bits = " +
                    std::to_string(options.lsh_key_bits) +
                    " needs descriptors of at least that "
                    "many bits, got " +
                    format.describe() + " (" + std::to_string(8 * format.length) + " bits)");
  }
  const std::size_t padded_length = (static_cast<std::size_t>(format.length) + 7) / 8 * 8;
  const flann::LshIndexParams index_params(static_cast<unsigned>(options.lsh_tables),
                                           static_cast<unsigned>(options.lsh_key_bits),
                                           static_cast<unsigned>(options.lsh_multi_probe_level));
  return std::make_unique<FlannIndex<flann::Hamming<unsigned char>>>(
      format, index_params, flann::SearchParams(), &copyBytesPadded, padded_length,
      options.rebuild_factor);
}

}  // namespace

std::unique_ptr<NearestNeighborIndex> NearestNeighborIndex::create(const DictionaryOptions& options,
                                                                   const DescriptorFormat& format) {
  const std::optional<std::string> error = options.validate();
  ENGRAM_CHECK(!error, error.value_or(""));
  ENGRAM_CHECK(format.length > 0, "descriptor length = ", format.length);
  switch (options.strategy) {
    case NearestNeighborStrategy::kKdTree: return createKdTree(options, format);
    case NearestNeighborStrategy::kLsh: return createLsh(options, format);
    case NearestNeighborStrategy::kBruteForce: break;
  }
  return std::make_unique<BruteForceIndex>(format);
}

}  // namespace engram::dictionary
