// Recognising a place from appearance (algorithm notes sections 4 and 5): the likelihood of
// the WM places, the Bayes filter, the hypothesis and its geometric verification. Shared by
// mapping and localization, which differ only in what they do with a verified place. Private
// to Rtabmap.
#pragma once

#include <map>
#include <vector>

#include "engram/dictionary/visual_dictionary.hpp"
#include "engram/loop/bayes_filter.hpp"
#include "engram/loop/loop_closure_options.hpp"
#include "engram/memory/memory.hpp"
#include "engram/registration/node_registration.hpp"

namespace engram {

/// What the filter remembers between frames: the posterior and the previous hypothesis value
/// (the ratio test's reference). Saved while localizing and when a map is closed.
struct RecognitionState {
  std::map<NodeId, double> posterior;
  double previous_hypothesis_value = 0.0;
};

class PlaceRecognition {
 public:
  PlaceRecognition(const loop::BayesFilterOptions& bayes, const loop::LoopClosureOptions& loop,
                   const registration::RegistrationOptions& registration);

  /// Notes section 4: the adjusted likelihood of the non-bad WM nodes for a signature of
  /// `words`; empty when the signature is bad or WM has no candidate. `total_nodes` is N, the
  /// signature's own node included.
  std::map<NodeId, double> likelihood(const memory::Memory& memory,
                                      const std::map<dictionary::WordId, int>& words, bool bad,
                                      std::size_t total_nodes) const;

  /// One Bayes filter step over WM with `likelihood`; the prediction columns that the nodes
  /// changed since the last step reach are rebuilt (Memory::takeChangedNodes). Returns false,
  /// and leaves the posterior and the changed nodes as they were, when the likelihood is
  /// empty: no detection for this frame.
  bool updatePosterior(memory::Memory& memory, const std::map<NodeId, double>& likelihood);

  /// The place with the highest posterior and the hypothesis value 1 - p(virtual place).
  loop::Hypothesis hypothesis() const;
  /// The hypothesis reaches the loop-closure threshold H (notes section 4).
  bool reachesThreshold(const loop::Hypothesis& hypothesis) const;
  /// Mapping's rule: `hypothesis` (of a frame with a detection) is a loop-closure candidate
  /// when it reaches H, passes the optional ratio test against the previous frame's value,
  /// and `eligible` (the caller's own conditions). Remembers its value for the next frame.
  bool acceptAsCandidate(const loop::Hypothesis& hypothesis, bool eligible);

  /// Notes section 5: registers `candidate` (T_query_candidate) from the words seen once in
  /// each signature.
  registration::NodeRegistration verify(
      const registration::NodeGeometry& query, const std::vector<dictionary::WordId>& query_words,
      const registration::NodeGeometry& candidate,
      const std::vector<dictionary::WordId>& candidate_words) const;

  const std::map<NodeId, double>& posterior() const { return filter_.posterior(); }
  RecognitionState state() const;
  void restore(const RecognitionState& state);

 private:
  loop::BayesFilter filter_;
  loop::LoopClosureOptions loop_;
  registration::RegistrationOptions registration_;
  double previous_hypothesis_value_ = 0.0;
};

}  // namespace engram
