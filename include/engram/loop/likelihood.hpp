// Likelihood of loop-closure hypotheses: raw scores of places against the new node, and the
// mean/standard-deviation adjustment with the virtual place (algorithm notes section 4).
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engram/core/ids.hpp"
#include "engram/dictionary/visual_dictionary.hpp"
#include "engram/export.hpp"

namespace engram::loop {

/// The id under which the virtual place ("a new place") appears in likelihoods and posteriors.
inline constexpr NodeId kVirtualPlaceId = -1;

enum class LikelihoodType {
  /// s_j = sum over unique words w of z of (n_wj / n_j) * log10(N / n_w).
  kTfIdf,
  /// s_j = sum over words w of min(c_z(w), c_j(w)) / max(|z|, |j|) (the rehearsal similarity).
  kSimilarity,
};

/// "tf_idf", "similarity".
ENGRAM_EXPORT std::string_view toString(LikelihoodType type);
ENGRAM_EXPORT std::optional<LikelihoodType> likelihoodTypeFromString(std::string_view name);

/// What the raw likelihood reads of the map.
struct LikelihoodInput {
  /// Words of the new node z: word -> occurrences (valid words only).
  const std::map<dictionary::WordId, int>* query_words = nullptr;
  /// Places to score (the working memory). Nodes not listed get no score.
  const std::vector<NodeId>* candidates = nullptr;
  /// Inverted index: node -> occurrences of a word, over every node in RAM (WM and STM).
  std::function<const dictionary::WordReferences&(dictionary::WordId)> references;
  /// Number of valid words of a node (n_j, |j|).
  std::function<int(NodeId)> word_count;
  /// N: nodes in WM and STM (the new node included).
  std::size_t total_nodes = 0;
};

/// Raw score of every candidate, computed through the inverted index in
/// O(sum over the query's words of their references). Candidates sharing no word get 0.
ENGRAM_EXPORT std::map<NodeId, double> computeRawLikelihood(LikelihoodType type,
                                                            const LikelihoodInput& input);

/// The adjusted likelihood: with mu and sigma the mean and standard deviation of the non-zero
/// scores, L_j = (s_j - sigma) / mu when s_j >= mu + sigma, else 1; and for the virtual place
/// L_vp = mu / sigma + 1 (2 when sigma is ~0, or when no score is non-zero). The result holds
/// every node of `raw` plus kVirtualPlaceId.
ENGRAM_EXPORT std::map<NodeId, double> adjustLikelihood(const std::map<NodeId, double>& raw);

}  // namespace engram::loop
