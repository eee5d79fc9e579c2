// Raw likelihood (TF-IDF or similarity) of the working-memory places against the new node, and
// its adjustment with the virtual place (algorithm notes section 4).
#include "engram/loop/likelihood.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "engram/core/check.hpp"
#include "engram/core/options.hpp"
#include "engram/loop/loop_closure_options.hpp"

namespace engram::loop {
namespace {

// The running score of one candidate. The word count is fetched once per candidate reached
// through the inverted index (word_count may be a costly look-up in the caller's memory).
struct CandidateScore {
  double score = 0.0;
  int word_count = 0;
  bool word_count_known = false;
};

using ScoreTable = std::unordered_map<NodeId, CandidateScore>;

void checkInput(const LikelihoodInput& input) {
  ENGRAM_CHECK(input.query_words != nullptr, "LikelihoodInput::query_words is null");
  ENGRAM_CHECK(input.candidates != nullptr, "LikelihoodInput::candidates is null");
  ENGRAM_CHECK(static_cast<bool>(input.references), "LikelihoodInput::references is empty");
  ENGRAM_CHECK(static_cast<bool>(input.word_count), "LikelihoodInput::word_count is empty");
}

// Every candidate starts at 0 so that candidates sharing no word with z still get a score.
ScoreTable makeScoreTable(const std::vector<NodeId>& candidates) {
  ScoreTable table;
  table.reserve(candidates.size());
  for (NodeId candidate : candidates) table.emplace(candidate, CandidateScore{});
  return table;
}

int wordCountOf(CandidateScore& entry, NodeId node, const LikelihoodInput& input) {
  if (!entry.word_count_known) {
    entry.word_count = input.word_count(node);
    entry.word_count_known = true;
  }
  return entry.word_count;
}

// TF-IDF, notes section 4: s_j = sum over unique words w of z of (n_wj / n_j) * log10(N / n_w).
// Walking the references of z's words visits only the nodes that share a word with z.
void accumulateTfIdf(const LikelihoodInput& input, ScoreTable& table) {
  const double total_nodes = static_cast<double>(input.total_nodes);
  for (const auto& [word, query_occurrences] : *input.query_words) {
    if (query_occurrences <= 0) continue;  // Not a word of z: it does not occur in it.
    const dictionary::WordReferences& references = input.references(word);
    if (references.empty()) continue;
    // n_w counts nodes in RAM, N too: n_w <= N unless the caller mixed two populations.
    ENGRAM_CHECK(references.size() <= input.total_nodes, "word ", word, " is referenced by ",
                 references.size(),
                 " nodes but LikelihoodInput::total_nodes = ", input.total_nodes);
    const double inverse_document_frequency =
        std::log10(total_nodes / static_cast<double>(references.size()));
    for (const auto& [node, occurrences] : references) {
      auto found = table.find(node);
      if (found == table.end()) continue;
      const int node_word_count = wordCountOf(found->second, node, input);
      if (node_word_count <= 0) continue;
      found->second.score += static_cast<double>(occurrences) /
                             static_cast<double>(node_word_count) * inverse_document_frequency;
    }
  }
}

// Similarity (the rehearsal measure, notes sections 2 and 4):
// s_j = sum over w of min(c_z(w), n_wj) / max(|z|, n_j).
void accumulateSimilarity(const LikelihoodInput& input, ScoreTable& table) {
  int query_size = 0;
  for (const auto& [word, query_occurrences] : *input.query_words) {
    if (query_occurrences <= 0) continue;
    query_size += query_occurrences;
    for (const auto& [node, occurrences] : input.references(word)) {
      auto found = table.find(node);
      if (found == table.end()) continue;
      found->second.score += static_cast<double>(std::min(query_occurrences, occurrences));
    }
  }
  // Divide once per candidate at the end: the shared-occurrence sums are integers until here.
  for (auto& [node, entry] : table) {
    if (entry.score == 0.0) continue;
    const int denominator = std::max(query_size, wordCountOf(entry, node, input));
    entry.score = denominator > 0 ? entry.score / static_cast<double>(denominator) : 0.0;
  }
}

}  // namespace

std::string_view toString(LikelihoodType type) {
  switch (type) {
    case LikelihoodType::kTfIdf: return "tf_idf";
    case LikelihoodType::kSimilarity: return "similarity";
  }
  return "unknown";
}

std::optional<LikelihoodType> likelihoodTypeFromString(std::string_view name) {
  if (name == "tf_idf") return LikelihoodType::kTfIdf;
  if (name == "similarity") return LikelihoodType::kSimilarity;
  return std::nullopt;
}

std::map<NodeId, double> computeRawLikelihood(LikelihoodType type, const LikelihoodInput& input) {
  checkInput(input);
  ScoreTable table = makeScoreTable(*input.candidates);
  switch (type) {
    case LikelihoodType::kTfIdf: accumulateTfIdf(input, table); break;
    case LikelihoodType::kSimilarity: accumulateSimilarity(input, table); break;
    default: ENGRAM_CHECK(false, "unknown LikelihoodType ", static_cast<int>(type));
  }
  std::map<NodeId, double> scores;
  for (const auto& [node, entry] : table) scores.emplace(node, entry.score);
  return scores;
}

std::map<NodeId, double> adjustLikelihood(const std::map<NodeId, double>& raw) {
  // mu and sigma (population standard deviation) of the non-zero scores, notes section 4.
  double sum = 0.0;
  std::size_t non_zero_count = 0;
  for (const auto& [node, score] : raw) {
    ENGRAM_CHECK(std::isfinite(score), "raw likelihood of node ", node, " = ", score);
    if (score == 0.0) continue;
    sum += score;
    ++non_zero_count;
  }
  std::map<NodeId, double> adjusted;
  // Scores are >= 0 by construction; a non-positive mean means "no evidence" (all 1, vp 2).
  const double mean = non_zero_count > 0 ? sum / static_cast<double>(non_zero_count) : 0.0;
  if (!(mean > 0.0)) {
    for (const auto& entry : raw) adjusted.emplace(entry.first, 1.0);
    adjusted[kVirtualPlaceId] = 2.0;
    return adjusted;
  }
  double squared_deviations = 0.0;
  for (const auto& entry : raw) {
    if (entry.second != 0.0) squared_deviations += (entry.second - mean) * (entry.second - mean);
  }
  double deviation = std::sqrt(squared_deviations / static_cast<double>(non_zero_count));
  // "sigma ~0": relative to mu, so that equal scores with rounding noise count as equal. It is
  // then taken as exactly 0 everywhere, which makes L_vp = 2 and L_j = s_j / mu for s_j >= mu.
  constexpr double kRelativeDeviationEpsilon = 1e-12;
  const bool deviation_is_zero = deviation <= kRelativeDeviationEpsilon * mean;
  if (deviation_is_zero) deviation = 0.0;
  for (const auto& [node, score] : raw) {
    adjusted.emplace(node, score >= mean + deviation ? (score - deviation) / mean : 1.0);
  }
  adjusted[kVirtualPlaceId] = deviation_is_zero ? 2.0 : mean / deviation + 1.0;
  return adjusted;
}

std::optional<std::string> LoopClosureOptions::validate() const {
  if (likelihood != LikelihoodType::kTfIdf && likelihood != LikelihoodType::kSimilarity) {
    return optionViolation("LoopClosureOptions::likelihood", static_cast<int>(likelihood),
                           "tf_idf or similarity");
  }
  if (!(loop_threshold >= 0.0 && loop_threshold <= 1.0)) {
    return optionViolation("LoopClosureOptions::loop_threshold", loop_threshold, "in [0, 1]");
  }
  if (!(loop_ratio >= 0.0 && loop_ratio <= 1.0)) {
    return optionViolation("LoopClosureOptions::loop_ratio", loop_ratio, "in [0, 1]");
  }
  return std::nullopt;
}

}  // namespace engram::loop
