// The incremental visual dictionary: descriptors quantised into visual words (bag of words
// built online, algorithm notes section 3).
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "engram/core/ids.hpp"
#include "engram/export.hpp"

namespace engram::dictionary {

/// Identifies a visual word; valid ids are > 0 and never reused.
using WordId = std::int64_t;

/// How nearest words are searched.
enum class NearestNeighborStrategy {
  kKdTree,      ///< Randomized kd-trees searched best-bin-first (FLANN's algorithm, seeded so
                ///< results repeat run after run); binary descriptors split on single bits
                ///< and compare by Hamming distance.
  kLsh,         ///< FLANN multi-probe LSH on binary descriptors (Hamming); binary only. Not
                ///< reproducible: FLANN 1.9 draws its hash functions from std::random_device.
  kBruteForce,  ///< Exhaustive search (exact; for tests and small dictionaries).
};

/// "kdtree", "lsh", "brute_force".
ENGRAM_EXPORT std::string_view toString(NearestNeighborStrategy strategy);
ENGRAM_EXPORT std::optional<NearestNeighborStrategy> nearestNeighborStrategyFromString(std::string_view name);

struct ENGRAM_EXPORT DictionaryOptions {
  /// Nearest-neighbour distance ratio: a descriptor joins its nearest word when
  /// d1 <= nndr_ratio * d2 (squared L2 for float descriptors, Hamming for binary), (0, 1]
  /// (default 0.8, notes section 3).
  double nndr_ratio = 0.8;
  /// Search structure (default kKdTree).
  NearestNeighborStrategy strategy = NearestNeighborStrategy::kKdTree;
  /// kd-tree: randomized trees (>= 1; default 4) and descriptors checked per query for float
  /// descriptors (> 0, or 0 for an exhaustive search; default 32, notes section 3).
  int kdtree_trees = 4;
  int kdtree_checks = 32;
  /// kd-tree: descriptors checked per query for binary descriptors (> 0, or 0 for an
  /// exhaustive search; default 128). A tree over single bits bounds Hamming distances weakly
  /// (each split adds less than 1 to a bound, Muja & Lowe 2012), so best-bin-first needs more
  /// checks than on float descriptors to find the true two nearest words the NNDR rule compares.
  int kdtree_checks_binary = 128;
  /// LSH: hash tables (>= 1; default 12), key bits (1..32; default 20), multi-probe level
  /// (>= 0; default 2).
  int lsh_tables = 12;
  int lsh_key_bits = 20;
  int lsh_multi_probe_level = 2;
  /// The index is rebuilt from scratch when it has grown to this factor of its size at the
  /// last build (> 1; default 2: "rebuilt when it has doubled").
  double rebuild_factor = 2.0;

  std::optional<std::string> validate() const;
};

/// Occurrences of one word per node: node id -> number of keypoints of the node on the word.
using WordReferences = std::map<NodeId, int>;

/// The dictionary. Class invariant: every word in the search index has at least one reference
/// or was created by the last quantize() call and not yet referenced; a word whose last
/// reference is removed leaves the index (removeUnreferenced()).
/// Not thread-safe.
class ENGRAM_EXPORT VisualDictionary {
 public:
  /// Throws InvalidOptionsError when `options.validate()` fails.
  explicit VisualDictionary(const DictionaryOptions& options = {});
  ~VisualDictionary();
  VisualDictionary(const VisualDictionary&) = delete;
  VisualDictionary& operator=(const VisualDictionary&) = delete;

  /// Quantises the descriptors of one image (one row each, all of one type: CV_8UC1 binary
  /// or CV_32FC1 float; the first call fixes type and length, a mismatch later throws
  /// DataError). Each descriptor is matched to its two nearest words among the dictionary
  /// and the words created earlier in this same call; it takes the nearest when the NNDR rule
  /// holds (and two candidates exist), else it becomes a new word. Returns one word id per row.
  /// References are not changed: call addReference for the words a node keeps.
  std::vector<WordId> quantize(const cv::Mat& descriptors);

  /// Counts one more occurrence of `word` in `node` / removes all occurrences of `word` in
  /// `node`. Precondition: the word exists (checked).
  void addReference(WordId word, NodeId node, int occurrences = 1);
  void removeReferences(WordId word, NodeId node);

  /// Removes from the index (and the dictionary) every word without reference; returns how
  /// many were removed.
  std::size_t removeUnreferenced();
  /// The same, checking only `candidates` (unknown ids are ignored): O(|candidates|) instead of
  /// O(size()), for the words of one node leaving RAM.
  std::size_t removeUnreferenced(const std::vector<WordId>& candidates);

  /// Puts words kept in long-term memory back into the index as they are, with no reference
  /// yet (reopening a map: the dictionary as it was). One descriptor row per id, in the
  /// dictionary's format (the first call may fix it). Precondition: the ids are > 0 and not
  /// in the dictionary (checked). Later new words get ids above every restored one.
  void restore(const std::vector<WordId>& ids, const cv::Mat& descriptors);

  /// Words coming back from long-term memory with a node (notes section 2, retrieval): each
  /// is first matched against the words active before the call by the NNDR rule; a match
  /// means the place was described again meanwhile, and the returning word merges into the
  /// active one (that id is returned for it); the others are restored with their own id.
  /// Returns one id per row. Same preconditions as restore().
  std::vector<WordId> reactivate(const std::vector<WordId>& ids, const cv::Mat& descriptors);

  /// Makes every later new word's id larger than `used`: ids stored in long-term memory are
  /// never reused.
  void reserveIdsUpTo(WordId used);
  /// The id the next new word will get.
  WordId nextWordId() const;

  /// Node -> occurrences of `word`; empty for an unknown word.
  const WordReferences& references(WordId word) const;

  /// Number of words in the dictionary (in the search index).
  std::size_t size() const;
  bool contains(WordId word) const;
  /// The descriptor of a word (one row). Precondition: contains(word) (checked).
  cv::Mat descriptor(WordId word) const;

  /// The k nearest words of one descriptor row, nearest first, with their distances (squared
  /// L2 or Hamming). For tests and tools.
  std::vector<std::pair<WordId, double>> nearest(const cv::Mat& descriptor, int k) const;

  /// Times the search index was rebuilt from scratch (for tests and statistics).
  std::size_t rebuildCount() const;

  const DictionaryOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::dictionary
