#include "place_recognition.hpp"

#include "engram/loop/likelihood.hpp"
#include "engram/registration/visual_registration.hpp"

namespace engram {

PlaceRecognition::PlaceRecognition(const loop::BayesFilterOptions& bayes,
                                   const loop::LoopClosureOptions& loop,
                                   const registration::RegistrationOptions& registration)
    : filter_(bayes), loop_(loop), registration_(registration) {}

std::map<NodeId, double> PlaceRecognition::likelihood(
    const memory::Memory& memory, const std::map<dictionary::WordId, int>& words, bool bad,
    std::size_t total_nodes) const {
  std::vector<NodeId> candidates;
  if (!bad) {
    for (NodeId id : memory.workingMemory()) {
      if (!memory.node(id)->bad) candidates.push_back(id);
    }
  }
  if (candidates.empty()) return {};
  loop::LikelihoodInput input;
  input.query_words = &words;
  input.candidates = &candidates;
  input.references = [&memory](dictionary::WordId word) -> const dictionary::WordReferences& {
    return memory.dictionary().references(word);
  };
  input.word_count = [&memory](NodeId id) { return memory.node(id)->wordCount(); };
  input.total_nodes = total_nodes;
  return loop::adjustLikelihood(loop::computeRawLikelihood(loop_.likelihood, input));
}

bool PlaceRecognition::updatePosterior(memory::Memory& memory,
                                       const std::map<NodeId, double>& likelihood) {
  if (likelihood.empty()) return false;
  const loop::NeighborhoodFunction neighborhood = [&memory](NodeId id, int max_depth,
                                                            int full_depth,
                                                            std::size_t max_nodes) {
    return memory.neighborhood(id, max_depth, full_depth, max_nodes);
  };
  filter_.update(memory.workingMemory(), likelihood, neighborhood, memory.takeChangedNodes());
  return true;
}

loop::Hypothesis PlaceRecognition::hypothesis() const {
  return loop::selectHypothesis(filter_.posterior());
}

bool PlaceRecognition::reachesThreshold(const loop::Hypothesis& hypothesis) const {
  return hypothesis.id != kInvalidNodeId && hypothesis.value >= loop_.loop_threshold;
}

bool PlaceRecognition::acceptAsCandidate(const loop::Hypothesis& hypothesis, bool eligible) {
  const bool passes_ratio = hypothesis.value >= loop_.loop_ratio * previous_hypothesis_value_;
  previous_hypothesis_value_ = hypothesis.value;
  return eligible && reachesThreshold(hypothesis) && passes_ratio;
}

registration::NodeRegistration PlaceRecognition::verify(
    const registration::NodeGeometry& query, const std::vector<dictionary::WordId>& query_words,
    const registration::NodeGeometry& candidate,
    const std::vector<dictionary::WordId>& candidate_words) const {
  return registration::registerNodes(
      query, candidate, registration::uniqueWordCorrespondences(query_words, candidate_words),
      registration_);
}

RecognitionState PlaceRecognition::state() const {
  return RecognitionState{filter_.posterior(), previous_hypothesis_value_};
}

void PlaceRecognition::restore(const RecognitionState& state) {
  filter_.restore(state.posterior);
  previous_hypothesis_value_ = state.previous_hypothesis_value;
}

}  // namespace engram
