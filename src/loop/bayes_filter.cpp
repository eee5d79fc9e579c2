// The discrete Bayes filter over loop-closure hypotheses: p_t = eta * L (.) (P * p_{t-1}) over
// the working memory plus the virtual place, with cached prediction columns (algorithm notes
// section 4).
#include "engram/loop/bayes_filter.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <utility>

#include "engram/core/check.hpp"
#include "engram/core/options.hpp"

namespace engram::loop {

std::optional<std::string> BayesFilterOptions::validate() const {
  if (prediction_coefficients.size() < 2) {
    return optionViolation("BayesFilterOptions::prediction_coefficients.size()",
                           prediction_coefficients.size(), ">= 2");
  }
  for (std::size_t i = 0; i < prediction_coefficients.size(); ++i) {
    const double coefficient = prediction_coefficients[i];
    if (!std::isfinite(coefficient) || coefficient < 0.0) {
      const std::string field =
          "BayesFilterOptions::prediction_coefficients[" + std::to_string(i) + "]";
      return optionViolation(field.c_str(), coefficient, "finite, >= 0");
    }
  }
  // P(vp | place) = 1 would leave no mass for the places.
  if (!(prediction_coefficients[0] < 1.0)) {
    return optionViolation("BayesFilterOptions::prediction_coefficients[0]",
                           prediction_coefficients[0], "< 1");
  }
  if (!(virtual_place_prior > 0.0 && virtual_place_prior < 1.0)) {
    return optionViolation("BayesFilterOptions::virtual_place_prior", virtual_place_prior,
                           "in (0, 1)");
  }
  return std::nullopt;
}

namespace {

// The prediction column of one place, without its virtual-place entry (always
// prediction_coefficients[0]), and the nodes its neighbourhood visited (sorted): the column
// depends on their links and memory state only.
struct PredictionColumn {
  std::map<NodeId, double> places;
  std::vector<NodeId> visited;
};

bool contains(const std::set<NodeId>& set, NodeId node) {
  return set.count(node) > 0;
}

bool intersects(const std::vector<NodeId>& sorted_nodes, const std::set<NodeId>& nodes) {
  if (sorted_nodes.size() < nodes.size()) {
    return std::any_of(sorted_nodes.begin(), sorted_nodes.end(),
                       [&nodes](NodeId node) { return contains(nodes, node); });
  }
  return std::any_of(nodes.begin(), nodes.end(), [&sorted_nodes](NodeId node) {
    return std::binary_search(sorted_nodes.begin(), sorted_nodes.end(), node);
  });
}

// Nodes in exactly one of the two sets: those that entered or left the working memory.
std::set<NodeId> symmetricDifference(const std::set<NodeId>& a, const std::set<NodeId>& b) {
  std::set<NodeId> difference;
  std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(),
                                std::inserter(difference, difference.end()));
  return difference;
}

// Notes section 4: P(j | i) = coefficients[d + 1] for the nodes j at graph depth d from i; the
// mass of neighbours outside WM goes to the diagonal; the places are rescaled to sum to
// 1 - coefficients[0].
PredictionColumn buildColumn(NodeId place, const std::set<NodeId>& working_memory,
                             const std::vector<double>& coefficients,
                             const NeighborhoodFunction& neighborhood) {
  const int max_depth = static_cast<int>(coefficients.size()) - 2;
  std::map<NodeId, int> depths = neighborhood(place, max_depth);
  depths[place] = 0;  // The place itself is at depth 0 even if the function omitted it.
  PredictionColumn column;
  column.visited.reserve(depths.size());
  double place_sum = 0.0;
  for (const auto& [node, depth] : depths) {
    column.visited.push_back(node);  // std::map keys: already sorted.
    ENGRAM_CHECK(depth >= 0, "neighbourhood of ", place, " lists node ", node, " at depth ", depth);
    if (depth > max_depth) continue;  // Beyond the coefficients: no transition.
    const double probability = coefficients[static_cast<std::size_t>(depth) + 1];
    const NodeId target = contains(working_memory, node) ? node : place;
    column.places[target] += probability;
    place_sum += probability;
  }
  const double place_mass = 1.0 - coefficients[0];
  if (place_sum > 0.0) {
    for (auto& entry : column.places) entry.second *= place_mass / place_sum;
  } else {
    // Every place coefficient is 0: keep the place mass on the diagonal (documented choice).
    column.places.clear();
    column.places[place] = place_mass;
  }
  return column;
}

}  // namespace

struct BayesFilter::Impl {
  BayesFilterOptions options;
  std::map<NodeId, double> posterior{{kVirtualPlaceId, 1.0}};
  std::set<NodeId> working_memory;
  std::map<NodeId, PredictionColumn> columns;
  std::size_t columns_rebuilt_last_update = 0;

  void refreshColumns(const std::set<NodeId>& new_working_memory,
                      const NeighborhoodFunction& neighborhood, const std::set<NodeId>& changed);
  std::map<NodeId, double> priorOverWorkingMemory() const;
  std::map<NodeId, double> predict(const std::map<NodeId, double>& prior) const;
  void correct(const std::map<NodeId, double>& predicted,
               const std::map<NodeId, double>& likelihood);
};

// Column cache, notes section 4 ("rebuild only the columns whose neighbourhood changed").
// A node entering or leaving WM changes where its mass goes (its own entry or the diagonal), so
// the membership changes are added to `changed` here even if the caller did not list them.
void BayesFilter::Impl::refreshColumns(const std::set<NodeId>& new_working_memory,
                                       const NeighborhoodFunction& neighborhood,
                                       const std::set<NodeId>& changed) {
  std::set<NodeId> invalidating = symmetricDifference(working_memory, new_working_memory);
  invalidating.insert(changed.begin(), changed.end());
  working_memory = new_working_memory;
  columns_rebuilt_last_update = 0;
  for (auto it = columns.begin(); it != columns.end();) {
    it = contains(working_memory, it->first) ? std::next(it) : columns.erase(it);
  }
  const std::vector<double>& coefficients = options.prediction_coefficients;
  for (NodeId place : working_memory) {
    auto cached = columns.find(place);
    const bool stale = cached == columns.end() || contains(invalidating, place) ||
                       intersects(cached->second.visited, invalidating);
    if (!stale) continue;
    ENGRAM_CHECK(static_cast<bool>(neighborhood), "BayesFilter::update: empty neighborhood");
    columns[place] = buildColumn(place, working_memory, coefficients, neighborhood);
    ++columns_rebuilt_last_update;
  }
}

// The previous posterior over the current WM: new places start at 0; the mass of dropped
// places is removed and the rest renormalised so that the state stays a distribution.
std::map<NodeId, double> BayesFilter::Impl::priorOverWorkingMemory() const {
  std::map<NodeId, double> prior;
  double total = 0.0;
  for (NodeId place : working_memory) {
    auto found = posterior.find(place);
    const double probability = found == posterior.end() ? 0.0 : found->second;
    prior.emplace(place, probability);
    total += probability;
  }
  auto virtual_place = posterior.find(kVirtualPlaceId);
  const double virtual_probability = virtual_place == posterior.end() ? 0.0 : virtual_place->second;
  prior.emplace(kVirtualPlaceId, virtual_probability);
  total += virtual_probability;
  if (!(total > 0.0)) {
    // All the mass was on dropped places: start again from "a new place".
    for (auto& entry : prior) entry.second = 0.0;
    prior[kVirtualPlaceId] = 1.0;
    return prior;
  }
  for (auto& entry : prior) entry.second /= total;
  return prior;
}

// predicted(j) = sum_i P(j|i) p(i) + P(j|vp) p(vp); predicted(vp) = sum_i P(vp|i) p(i) +
// P(vp|vp) p(vp). The column of vp depends on |WM| only and is applied on the fly.
std::map<NodeId, double> BayesFilter::Impl::predict(const std::map<NodeId, double>& prior) const {
  const double virtual_prior = options.virtual_place_prior;
  const double virtual_probability = prior.at(kVirtualPlaceId);
  const double spread = (1.0 - virtual_prior) / static_cast<double>(working_memory.size());
  std::map<NodeId, double> predicted;
  for (NodeId place : working_memory) predicted.emplace(place, spread * virtual_probability);
  double to_virtual = virtual_prior * virtual_probability;
  for (const auto& [source, probability] : prior) {
    if (source == kVirtualPlaceId || probability == 0.0) continue;
    to_virtual += options.prediction_coefficients[0] * probability;
    for (const auto& [target, transition] : columns.at(source).places) {
      auto found = predicted.find(target);
      ENGRAM_CHECK(found != predicted.end(), "column of ", source, " reaches ", target,
                   " which is not in WM");
      found->second += transition * probability;
    }
  }
  predicted.emplace(kVirtualPlaceId, to_virtual);
  return predicted;
}

// p_t = eta * L (.) predicted; a place missing from `likelihood` has likelihood 1.
void BayesFilter::Impl::correct(const std::map<NodeId, double>& predicted,
                                const std::map<NodeId, double>& likelihood) {
  std::map<NodeId, double> corrected = predicted;
  double total = 0.0;
  for (auto& [node, probability] : corrected) {
    auto found = likelihood.find(node);
    if (found != likelihood.end()) {
      ENGRAM_CHECK(std::isfinite(found->second) && found->second >= 0.0, "likelihood of node ",
                   node, " = ", found->second);
      probability *= found->second;
    }
    total += probability;
  }
  if (total > 0.0) {
    for (auto& entry : corrected) entry.second /= total;
    posterior = std::move(corrected);
  } else {
    // A likelihood of 0 wherever the prediction has mass carries no usable information: keep
    // the prediction (already a distribution since every column sums to 1).
    posterior = predicted;
  }
}

BayesFilter::BayesFilter(const BayesFilterOptions& options) : impl_(std::make_unique<Impl>()) {
  requireValid(options);
  impl_->options = options;
}

BayesFilter::~BayesFilter() = default;

const std::map<NodeId, double>& BayesFilter::update(const std::vector<NodeId>& working_memory,
                                                    const std::map<NodeId, double>& likelihood,
                                                    const NeighborhoodFunction& neighborhood,
                                                    const std::set<NodeId>& changed) {
  const std::set<NodeId> new_working_memory(working_memory.begin(), working_memory.end());
  ENGRAM_CHECK(!contains(new_working_memory, kVirtualPlaceId),
               "the working memory lists the virtual place id ", kVirtualPlaceId);
  impl_->refreshColumns(new_working_memory, neighborhood, changed);
  if (impl_->working_memory.empty()) {
    impl_->posterior = {{kVirtualPlaceId, 1.0}};
    return impl_->posterior;
  }
  impl_->correct(impl_->predict(impl_->priorOverWorkingMemory()), likelihood);
  return impl_->posterior;
}

const std::map<NodeId, double>& BayesFilter::posterior() const {
  return impl_->posterior;
}

std::map<NodeId, double> BayesFilter::predictionColumn(NodeId place) const {
  std::map<NodeId, double> column;
  if (place == kVirtualPlaceId) {
    // Computed on the fly over the working memory of the last update (empty if it was empty).
    if (impl_->working_memory.empty()) return column;
    const double prior = impl_->options.virtual_place_prior;
    const double spread = (1.0 - prior) / static_cast<double>(impl_->working_memory.size());
    for (NodeId node : impl_->working_memory) column.emplace(node, spread);
    column.emplace(kVirtualPlaceId, prior);
    return column;
  }
  auto cached = impl_->columns.find(place);
  if (cached == impl_->columns.end()) return column;
  column = cached->second.places;
  column.emplace(kVirtualPlaceId, impl_->options.prediction_coefficients[0]);
  return column;
}

std::size_t BayesFilter::columnsRebuiltLastUpdate() const {
  return impl_->columns_rebuilt_last_update;
}

void BayesFilter::reset() {
  impl_->posterior = {{kVirtualPlaceId, 1.0}};
  impl_->working_memory.clear();
  impl_->columns.clear();
  impl_->columns_rebuilt_last_update = 0;
}

// Notes section 4: hypothesis id = argmax over places, value = 1 - p(vp).
Hypothesis selectHypothesis(const std::map<NodeId, double>& posterior) {
  Hypothesis hypothesis;
  bool has_place = false;
  for (const auto& [node, probability] : posterior) {
    if (node == kVirtualPlaceId) continue;
    // Ascending ids and a strict comparison: the smallest id wins a tie.
    if (!has_place || probability > hypothesis.posterior) {
      hypothesis.id = node;
      hypothesis.posterior = probability;
    }
    has_place = true;
  }
  auto virtual_place = posterior.find(kVirtualPlaceId);
  if (virtual_place != posterior.end()) {
    hypothesis.value = 1.0 - virtual_place->second;
  } else {
    // Without a virtual place every mass is on the places (0 when there are none either).
    hypothesis.value = has_place ? 1.0 : 0.0;
  }
  return hypothesis;
}

}  // namespace engram::loop
