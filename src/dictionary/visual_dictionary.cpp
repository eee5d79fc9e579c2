#include "engram/dictionary/visual_dictionary.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <opencv2/core.hpp>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "nearest_neighbor_index.hpp"

namespace engram::dictionary {

std::string_view toString(NearestNeighborStrategy strategy) {
  switch (strategy) {
    case NearestNeighborStrategy::kKdTree: return "kdtree";
    case NearestNeighborStrategy::kLsh: return "lsh";
    case NearestNeighborStrategy::kBruteForce: return "brute_force";
  }
  return "unknown";
}

std::optional<NearestNeighborStrategy> nearestNeighborStrategyFromString(std::string_view name) {
  for (NearestNeighborStrategy strategy :
       {NearestNeighborStrategy::kKdTree, NearestNeighborStrategy::kLsh,
        NearestNeighborStrategy::kBruteForce}) {
    if (toString(strategy) == name) return strategy;
  }
  return std::nullopt;
}

std::optional<std::string> DictionaryOptions::validate() const {
  // Negated comparisons so that NaN fails too.
  if (!(nndr_ratio > 0.0 && nndr_ratio <= 1.0)) {
    return optionViolation("DictionaryOptions::nndr_ratio", nndr_ratio, "in (0, 1]");
  }
  if (toString(strategy) == "unknown") {
    return optionViolation("DictionaryOptions::strategy", static_cast<int>(strategy),
                           "one of kdtree, lsh, brute_force");
  }
  if (kdtree_trees < 1)
    return optionViolation("DictionaryOptions::kdtree_trees", kdtree_trees, ">= 1");
  if (kdtree_checks < 0) {
    return optionViolation("DictionaryOptions::kdtree_checks", kdtree_checks,
                           ">= 0 (0: exhaustive search)");
  }
  if (kdtree_checks_binary < 0) {
    return optionViolation("DictionaryOptions::kdtree_checks_binary", kdtree_checks_binary,
                           ">= 0 (0: exhaustive search)");
  }
  if (lsh_tables < 1) return optionViolation("DictionaryOptions::lsh_tables", lsh_tables, ">= 1");
  if (lsh_key_bits < 1 || lsh_key_bits > 32) {
    return optionViolation("DictionaryOptions::lsh_key_bits", lsh_key_bits, "in [1, 32]");
  }
  if (lsh_multi_probe_level < 0) {
    return optionViolation("DictionaryOptions::lsh_multi_probe_level", lsh_multi_probe_level,
                           ">= 0");
  }
  if (!(rebuild_factor > 1.0) || !std::isfinite(rebuild_factor)) {
    return optionViolation("DictionaryOptions::rebuild_factor", rebuild_factor, "> 1 and finite");
  }
  return std::nullopt;
}

namespace {

struct Word {
  cv::Mat descriptor;  // one row, owned
  WordReferences references;
};

// The format of `descriptors`; DataError when they are neither binary nor float rows.
DescriptorFormat formatOf(const cv::Mat& descriptors, const char* where) {
  if (descriptors.type() != CV_8UC1 && descriptors.type() != CV_32FC1) {
    throw DataError(std::string(where) +
                    ": descriptors must be CV_8UC1 (binary) or CV_32FC1 (float), got " +
                    cvTypeName(descriptors.type()));
  }
  return DescriptorFormat{descriptors.type() == CV_8UC1, descriptors.cols};
}

// A NaN would make every NNDR comparison false and corrupt the kd-tree splits.
void requireFinite(const cv::Mat& descriptors, const char* where) {
  cv::Point bad;
  if (descriptors.type() == CV_32FC1 && !cv::checkRange(descriptors, true, &bad)) {
    throw DataError(std::string(where) + ": descriptor row " + std::to_string(bad.y) +
                    " holds a non-finite value at column " + std::to_string(bad.x));
  }
}

// Keeps the two nearest candidates (nearest first, equal distances by increasing id).
void keepTwoNearest(std::vector<Neighbor>& candidates) {
  const std::size_t kept = std::min<std::size_t>(2, candidates.size());
  std::partial_sort(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(kept),
                    candidates.end(), [](const Neighbor& first, const Neighbor& second) {
                      return first.second != second.second ? first.second < second.second
                                                           : first.first < second.first;
                    });
  candidates.resize(kept);
}

}  // namespace

struct VisualDictionary::Impl {
  explicit Impl(const DictionaryOptions& dictionary_options) : options(dictionary_options) {}

  // Fixes the format and creates the index at the first call; DataError on a later mismatch.
  void requireFormat(const DescriptorFormat& actual, const char* where);
  // The words created earlier in the current quantize() call, searched by brute force (a
  // few hundred at most) since they join the index only at the end of the call.
  void addNewWordCandidates(const cv::Mat& row, const cv::Mat& descriptors,
                            const std::vector<WordId>& new_ids, const std::vector<int>& new_rows,
                            std::vector<Neighbor>& candidates) const;
  void commitNewWords(const cv::Mat& descriptors, const std::vector<WordId>& new_ids,
                      const std::vector<int>& new_rows);

  DictionaryOptions options;
  std::optional<DescriptorFormat> format;  // fixed by the first non-empty quantize()
  std::unique_ptr<NearestNeighborIndex> index;
  std::map<WordId, Word> words;
  WordId next_word_id = 1;
};

void VisualDictionary::Impl::requireFormat(const DescriptorFormat& actual, const char* where) {
  if (!format) {
    // The index first: when the strategy rejects the format, nothing is fixed.
    index = NearestNeighborIndex::create(options, actual);
    format = actual;
    return;
  }
  if (actual != *format) {
    throw DataError(std::string(where) + ": descriptors are " + actual.describe() + ", expected " +
                    format->describe() + " (fixed by the first quantize call)");
  }
}

void VisualDictionary::Impl::addNewWordCandidates(const cv::Mat& row, const cv::Mat& descriptors,
                                                  const std::vector<WordId>& new_ids,
                                                  const std::vector<int>& new_rows,
                                                  std::vector<Neighbor>& candidates) const {
  for (std::size_t j = 0; j < new_ids.size(); ++j) {
    candidates.emplace_back(new_ids[j], descriptorDistance(row, descriptors.row(new_rows[j])));
  }
}

void VisualDictionary::Impl::commitNewWords(const cv::Mat& descriptors,
                                            const std::vector<WordId>& new_ids,
                                            const std::vector<int>& new_rows) {
  if (new_ids.empty()) return;
  cv::Mat new_descriptors(static_cast<int>(new_ids.size()), descriptors.cols, descriptors.type());
  for (std::size_t j = 0; j < new_ids.size(); ++j) {
    descriptors.row(new_rows[j]).copyTo(new_descriptors.row(static_cast<int>(j)));
  }
  index->addAll(new_ids, new_descriptors);
  for (std::size_t j = 0; j < new_ids.size(); ++j) {
    words.emplace(new_ids[j], Word{new_descriptors.row(static_cast<int>(j)).clone(), {}});
  }
}

VisualDictionary::VisualDictionary(const DictionaryOptions& options) {
  requireValid(options);
  impl_ = std::make_unique<Impl>(options);
}

VisualDictionary::~VisualDictionary() = default;

std::vector<WordId> VisualDictionary::quantize(const cv::Mat& descriptors) {
  if (descriptors.empty()) return {};
  const char* const where = "VisualDictionary::quantize";
  impl_->requireFormat(formatOf(descriptors, where), where);
  requireFinite(descriptors, where);

  std::vector<WordId> word_ids;
  word_ids.reserve(static_cast<std::size_t>(descriptors.rows));
  std::vector<WordId> new_ids;  // words created by this call, in creation order
  std::vector<int> new_rows;    // their rows in `descriptors`
  for (int i = 0; i < descriptors.rows; ++i) {
    const cv::Mat row = descriptors.row(i);
    std::vector<Neighbor> candidates = impl_->index->knn(row, 2);
    impl_->addNewWordCandidates(row, descriptors, new_ids, new_rows, candidates);
    keepTwoNearest(candidates);
    // NNDR: only a word clearly nearer than the second one is a match; with a single
    // candidate there is no ratio to test, so the descriptor starts a new word.
    if (candidates.size() == 2 &&
        candidates[0].second <= impl_->options.nndr_ratio * candidates[1].second) {
      word_ids.push_back(candidates[0].first);
    } else {
      const WordId id = impl_->next_word_id++;
      new_ids.push_back(id);
      new_rows.push_back(i);
      word_ids.push_back(id);
    }
  }
  impl_->commitNewWords(descriptors, new_ids, new_rows);
  return word_ids;
}

void VisualDictionary::addReference(WordId word, NodeId node, int occurrences) {
  const auto found = impl_->words.find(word);
  ENGRAM_CHECK(found != impl_->words.end(), "word ", word, " is not in the dictionary");
  ENGRAM_CHECK(occurrences > 0, "occurrences = ", occurrences, " of word ", word);
  found->second.references[node] += occurrences;
}

void VisualDictionary::removeReferences(WordId word, NodeId node) {
  const auto found = impl_->words.find(word);
  ENGRAM_CHECK(found != impl_->words.end(), "word ", word, " is not in the dictionary");
  found->second.references.erase(node);
}

std::size_t VisualDictionary::removeUnreferenced() {
  std::size_t removed = 0;
  for (auto word = impl_->words.begin(); word != impl_->words.end();) {
    if (word->second.references.empty()) {
      impl_->index->remove(word->first);
      word = impl_->words.erase(word);
      ++removed;
    } else {
      ++word;
    }
  }
  return removed;
}

std::size_t VisualDictionary::removeUnreferenced(const std::vector<WordId>& candidates) {
  std::size_t removed = 0;
  for (WordId id : candidates) {
    const auto word = impl_->words.find(id);
    if (word == impl_->words.end() || !word->second.references.empty()) continue;
    impl_->index->remove(id);
    impl_->words.erase(word);
    ++removed;
  }
  return removed;
}

void VisualDictionary::restore(const std::vector<WordId>& ids, const cv::Mat& descriptors) {
  if (ids.empty()) return;
  const char* const where = "VisualDictionary::restore";
  ENGRAM_CHECK(static_cast<std::size_t>(descriptors.rows) == ids.size(), where, ": ", ids.size(),
               " ids for ", descriptors.rows, " descriptor rows");
  impl_->requireFormat(formatOf(descriptors, where), where);
  requireFinite(descriptors, where);
  for (WordId id : ids) {
    ENGRAM_CHECK(id > 0 && !impl_->words.count(id), where, ": word ", id,
                 " is invalid or already in the dictionary");
  }
  std::vector<int> rows(ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) rows[i] = static_cast<int>(i);
  impl_->commitNewWords(descriptors, ids, rows);
  reserveIdsUpTo(*std::max_element(ids.begin(), ids.end()));
}

std::vector<WordId> VisualDictionary::reactivate(const std::vector<WordId>& ids,
                                                 const cv::Mat& descriptors) {
  if (ids.empty()) return {};
  const char* const where = "VisualDictionary::reactivate";
  ENGRAM_CHECK(static_cast<std::size_t>(descriptors.rows) == ids.size(), where, ": ", ids.size(),
               " ids for ", descriptors.rows, " descriptor rows");
  impl_->requireFormat(formatOf(descriptors, where), where);
  requireFinite(descriptors, where);
  std::vector<WordId> result(ids.size());
  std::vector<WordId> restored_ids;
  std::vector<int> restored_rows;
  // All matched against the index before any returning word joins it, so the result does
  // not depend on the order of `ids`.
  for (std::size_t i = 0; i < ids.size(); ++i) {
    ENGRAM_CHECK(ids[i] > 0 && !impl_->words.count(ids[i]), where, ": word ", ids[i],
                 " is invalid or already in the dictionary");
    const std::vector<Neighbor> nearest = impl_->index->knn(descriptors.row(static_cast<int>(i)), 2);
    if (nearest.size() == 2 && nearest[0].second <= impl_->options.nndr_ratio * nearest[1].second) {
      result[i] = nearest[0].first;
    } else {
      result[i] = ids[i];
      restored_ids.push_back(ids[i]);
      restored_rows.push_back(static_cast<int>(i));
    }
  }
  impl_->commitNewWords(descriptors, restored_ids, restored_rows);
  reserveIdsUpTo(*std::max_element(ids.begin(), ids.end()));
  return result;
}

void VisualDictionary::reserveIdsUpTo(WordId used) {
  impl_->next_word_id = std::max(impl_->next_word_id, used + 1);
}

WordId VisualDictionary::nextWordId() const { return impl_->next_word_id; }

const WordReferences& VisualDictionary::references(WordId word) const {
  static const WordReferences kNoReferences;
  const auto found = impl_->words.find(word);
  return found == impl_->words.end() ? kNoReferences : found->second.references;
}

std::size_t VisualDictionary::size() const {
  return impl_->words.size();
}

bool VisualDictionary::contains(WordId word) const {
  return impl_->words.count(word) > 0;
}

cv::Mat VisualDictionary::descriptor(WordId word) const {
  const auto found = impl_->words.find(word);
  ENGRAM_CHECK(found != impl_->words.end(), "word ", word, " is not in the dictionary");
  return found->second.descriptor.clone();
}

std::vector<std::pair<WordId, double>> VisualDictionary::nearest(const cv::Mat& descriptor,
                                                                 int k) const {
  ENGRAM_CHECK(k >= 0, "k = ", k);
  if (!impl_->format) return {};  // no quantize() yet: no word to find
  const char* const where = "VisualDictionary::nearest";
  const DescriptorFormat actual = formatOf(descriptor, where);
  if (actual != *impl_->format || descriptor.rows != 1) {
    throw DataError(std::string(where) + ": expected one row of " + impl_->format->describe() +
                    ", got " + std::to_string(descriptor.rows) + " rows of " + actual.describe());
  }
  return impl_->index->knn(descriptor, k);
}

std::size_t VisualDictionary::rebuildCount() const {
  return impl_->index ? impl_->index->rebuildCount() : 0;
}

const DictionaryOptions& VisualDictionary::options() const {
  return impl_->options;
}

}  // namespace engram::dictionary
