// The discrete Bayes filter over loop-closure hypotheses: p_t = eta * L (.) (P * p_{t-1}) over
// the working memory plus the virtual place, with cached prediction columns (algorithm notes
// section 4).
#include "engram/loop/bayes_filter.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <unordered_map>
#include <utility>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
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
  if (max_column_size < 0) {
    return optionViolation("BayesFilterOptions::max_column_size", max_column_size,
                           ">= 0 (0: no bound)");
  }
  if (!(virtual_place_prior > 0.0 && virtual_place_prior < 1.0)) {
    return optionViolation("BayesFilterOptions::virtual_place_prior", virtual_place_prior,
                           "in (0, 1)");
  }
  return std::nullopt;
}

namespace {

using Slot = std::uint32_t;

// One transition of a column: its target node and the node's slot in the dense state vectors
// (stable while the node stays in WM, so cached columns stay valid across updates).
struct ColumnEntry {
  NodeId node;
  Slot slot;
  double probability;
};

// The prediction column of one place, without its virtual-place entry (always
// prediction_coefficients[0]), sorted by node, and the nodes its neighbourhood visited
// (sorted): the column depends on their links and memory state only.
struct PredictionColumn {
  std::vector<ColumnEntry> places;
  std::vector<NodeId> visited;
};

bool containsSorted(const std::vector<NodeId>& sorted_nodes, NodeId node) {
  return std::binary_search(sorted_nodes.begin(), sorted_nodes.end(), node);
}

// Both sorted; binary-search the smaller one's elements in the larger one.
bool intersects(const std::vector<NodeId>& a, const std::vector<NodeId>& b) {
  const std::vector<NodeId>& small = a.size() < b.size() ? a : b;
  const std::vector<NodeId>& large = a.size() < b.size() ? b : a;
  return std::any_of(small.begin(), small.end(),
                     [&large](NodeId node) { return containsSorted(large, node); });
}

// Nodes in exactly one of the two sorted WMs (those that entered or left), merged with `changed`.
std::vector<NodeId> invalidatingNodes(const std::vector<NodeId>& old_working_memory,
                                      const std::vector<NodeId>& new_working_memory,
                                      const std::set<NodeId>& changed) {
  std::vector<NodeId> difference;
  std::set_symmetric_difference(old_working_memory.begin(), old_working_memory.end(),
                                new_working_memory.begin(), new_working_memory.end(),
                                std::back_inserter(difference));
  std::vector<NodeId> invalidating;
  invalidating.reserve(difference.size() + changed.size());
  std::set_union(difference.begin(), difference.end(), changed.begin(), changed.end(),
                 std::back_inserter(invalidating));
  return invalidating;
}

// The depth beyond which the coefficients hold under 1 % of a chain's column (the place, then
// two nodes per depth): a bounded walk always goes that deep (4 with the defaults).
int fullDepth(const std::vector<double>& coefficients) {
  const int max_depth = static_cast<int>(coefficients.size()) - 2;
  double total = coefficients[1];
  for (int depth = 1; depth <= max_depth; ++depth)
    total += 2.0 * coefficients[static_cast<std::size_t>(depth) + 1];
  double beyond = total - coefficients[1];
  for (int depth = 1; depth <= max_depth; ++depth) {
    beyond -= 2.0 * coefficients[static_cast<std::size_t>(depth) + 1];
    if (beyond < 0.01 * total) return depth;
  }
  return max_depth;
}

// Notes section 4: P(j | i) = coefficients[d + 1] for the nodes j at graph depth d from i; the
// mass of neighbours outside WM goes to the diagonal; the places are rescaled to sum to
// 1 - coefficients[0]. Sums run in ascending node order, as with the former std::map column.
// With a bound (max_column_size > 0) the neighbourhood is walked every depth up to
// `full_depth`, and further only while it lists fewer than `max_nodes` nodes. Then every depth
// keeps the same fraction of its nodes (rounded up: at least one), the most recent (largest
// ids, as retrieval orders them), and the place itself at depth 0; a kept node carries the
// coefficient of its depth times n_d / kept_d, so each depth's share of the column is exact
// and only its spread over the passes approximated; the depths beyond the walk (under 1 % of
// a chain's column) are left out, the rest renormalised. Measured on the 2520-frame stream (30
// passes): stopping the walk at depth 2 distorted the shares whatever was done with the rest
// (renormalised: 21 false loop closures; dropped: 4; given to depth 2: 38), and walking every
// depth made the rebuilt columns' cost grow with the passes. `visited` keeps every node
// listed: the cut depends on them all.
PredictionColumn buildColumn(NodeId place, const std::unordered_map<NodeId, Slot>& slot_of,
                             const std::vector<double>& coefficients, int full_depth,
                             std::size_t max_nodes, const NeighborhoodFunction& neighborhood) {
  const int max_depth = static_cast<int>(coefficients.size()) - 2;
  Neighborhood depths = neighborhood(place, max_depth, full_depth, max_nodes);
  // The place itself is at depth 0 even if the function omitted it.
  const auto self = std::lower_bound(depths.begin(), depths.end(), std::make_pair(place, 0),
                                     [](const auto& a, const auto& b) { return a.first < b.first; });
  if (self != depths.end() && self->first == place) {
    self->second = 0;
  } else {
    depths.insert(self, {place, 0});
  }
  std::vector<std::size_t> per_depth(static_cast<std::size_t>(max_depth) + 1, 0);
  std::size_t within = 0;
  std::size_t newer_at_zero = 0;  // the place's passes more recent than it
  for (const auto& [node, depth] : depths) {
    ENGRAM_CHECK(depth >= 0, "neighbourhood of ", place, " lists node ", node, " at depth ", depth);
    if (depth > max_depth) continue;
    ++per_depth[static_cast<std::size_t>(depth)];
    ++within;
    newer_at_zero += depth == 0 && node > place;
  }
  // weight[d]: the coefficient mass each kept node of depth d carries; kept[d]: how many.
  std::vector<std::size_t> kept = per_depth;
  std::vector<double> weight(per_depth.size(), 0.0);
  for (std::size_t d = 0; d < per_depth.size(); ++d) weight[d] = coefficients[d + 1];
  if (within > max_nodes) {
    const double fraction = static_cast<double>(max_nodes) / static_cast<double>(within);
    for (std::size_t d = 0; d < per_depth.size(); ++d) {
      if (per_depth[d] == 0) continue;
      kept[d] = static_cast<std::size_t>(std::ceil(fraction * static_cast<double>(per_depth[d])));
      weight[d] *= static_cast<double>(per_depth[d]) / static_cast<double>(kept[d]);
    }
  }
  // Ids ascend, so the last kept[d] nodes of depth d are its most recent; `remaining` counts
  // down the nodes of each depth not yet seen. At depth 0 the place takes one of the kept slots.
  std::vector<std::size_t> remaining = per_depth;
  const bool place_among_recent = newer_at_zero < kept[0];
  const std::size_t kept_at_zero = place_among_recent ? kept[0] : kept[0] - 1;  // besides the place
  PredictionColumn column;
  column.visited.reserve(depths.size());
  column.places.reserve(std::min(depths.size(), max_nodes));
  const Slot place_slot = slot_of.at(place);
  double diagonal = 0.0;  // The place's own mass plus that of its neighbours outside WM.
  double place_sum = 0.0;
  for (const auto& [node, depth] : depths) {
    ENGRAM_CHECK(column.visited.empty() || column.visited.back() < node, "neighbourhood of ", place,
                 " is not sorted by node id at node ", node);
    column.visited.push_back(node);
    if (depth > max_depth) continue;  // Beyond the coefficients: no transition.
    const auto d = static_cast<std::size_t>(depth);
    const std::size_t left = remaining[d]--;  // this node and the newer ones of its depth
    const std::size_t keep = depth == 0 && node != place ? kept_at_zero : kept[d];
    if (node != place && left > keep) continue;  // an older node, left out
    const double probability = weight[d];
    place_sum += probability;
    const auto in_working_memory = slot_of.find(node);
    if (node == place || in_working_memory == slot_of.end()) {
      diagonal += probability;
    } else {
      column.places.push_back({node, in_working_memory->second, probability});
    }
  }
  const double place_mass = 1.0 - coefficients[0];
  if (!(place_sum > 0.0)) {
    // Every place coefficient is 0: keep the place mass on the diagonal (documented choice).
    column.places.clear();
    column.places.push_back({place, place_slot, place_mass});
    return column;
  }
  // The place is at depth 0 (<= max_depth), so it always has its diagonal entry.
  const auto position = std::lower_bound(
      column.places.begin(), column.places.end(), place,
      [](const ColumnEntry& entry, NodeId node) { return entry.node < node; });
  column.places.insert(position, {place, place_slot, diagonal});
  for (ColumnEntry& entry : column.places) entry.probability *= place_mass / place_sum;
  return column;
}

}  // namespace

struct BayesFilter::Impl {
  BayesFilterOptions options;
  std::map<NodeId, double> posterior{{kVirtualPlaceId, 1.0}};
  std::vector<NodeId> working_memory;             // sorted, unique
  std::unordered_map<NodeId, Slot> slot_of;       // WM node -> slot in the state vectors
  std::vector<NodeId> slot_owner;                 // slot -> WM node (kInvalidNodeId if free)
  std::vector<Slot> free_slots;
  std::unordered_map<NodeId, PredictionColumn> columns;
  std::size_t columns_rebuilt_last_update = 0;
  // The depth a bounded neighbourhood is always walked to (every depth without a bound).
  int full_depth = std::numeric_limits<int>::max();

  void assignSlots(const std::vector<NodeId>& new_working_memory);
  void refreshColumns(const std::vector<NodeId>& new_working_memory,
                      const NeighborhoodFunction& neighborhood, const std::set<NodeId>& changed);
  std::vector<double> priorOverWorkingMemory(double& virtual_probability) const;
  std::map<NodeId, double> predict(const std::vector<double>& prior,
                                   double virtual_probability) const;
  void correct(const std::map<NodeId, double>& predicted,
               const std::map<NodeId, double>& likelihood);
};

// Frees the slots of the nodes that left WM and gives one to each node that entered it.
void BayesFilter::Impl::assignSlots(const std::vector<NodeId>& new_working_memory) {
  for (auto it = slot_of.begin(); it != slot_of.end();) {
    if (containsSorted(new_working_memory, it->first)) {
      ++it;
      continue;
    }
    slot_owner[it->second] = kInvalidNodeId;
    free_slots.push_back(it->second);
    it = slot_of.erase(it);
  }
  for (NodeId node : new_working_memory) {
    if (slot_of.count(node)) continue;
    Slot slot = static_cast<Slot>(slot_owner.size());
    if (free_slots.empty()) {
      slot_owner.push_back(node);
    } else {
      slot = free_slots.back();
      free_slots.pop_back();
      slot_owner[slot] = node;
    }
    slot_of.emplace(node, slot);
  }
}

// Column cache, notes section 4 ("rebuild only the columns whose neighbourhood changed").
// A node entering or leaving WM changes where its mass goes (its own entry or the diagonal), so
// the membership changes are added to `changed` here even if the caller did not list them.
// A departed node is thus invalidating, so no kept column refers to a freed slot.
void BayesFilter::Impl::refreshColumns(const std::vector<NodeId>& new_working_memory,
                                       const NeighborhoodFunction& neighborhood,
                                       const std::set<NodeId>& changed) {
  const std::vector<NodeId> invalidating =
      invalidatingNodes(working_memory, new_working_memory, changed);
  working_memory = new_working_memory;
  assignSlots(working_memory);
  columns_rebuilt_last_update = 0;
  for (auto it = columns.begin(); it != columns.end();) {
    it = slot_of.count(it->first) ? std::next(it) : columns.erase(it);
  }
  const std::vector<double>& coefficients = options.prediction_coefficients;
  const std::size_t max_column_nodes =
      options.max_column_size > 0 ? static_cast<std::size_t>(options.max_column_size)
                                  : std::numeric_limits<std::size_t>::max();
  for (NodeId place : working_memory) {
    auto cached = columns.find(place);
    const bool stale = cached == columns.end() || containsSorted(invalidating, place) ||
                       intersects(cached->second.visited, invalidating);
    if (!stale) continue;
    ENGRAM_CHECK(static_cast<bool>(neighborhood), "BayesFilter::update: empty neighborhood");
    columns[place] =
        buildColumn(place, slot_of, coefficients, full_depth, max_column_nodes, neighborhood);
    ++columns_rebuilt_last_update;
  }
}

// The previous posterior over the current WM (parallel to working_memory; the virtual place
// in `virtual_probability`): new places start at 0; the mass of dropped places is removed and
// the rest renormalised so that the state stays a distribution.
std::vector<double> BayesFilter::Impl::priorOverWorkingMemory(double& virtual_probability) const {
  std::vector<double> prior;
  prior.reserve(working_memory.size());
  double total = 0.0;
  for (NodeId place : working_memory) {
    auto found = posterior.find(place);
    const double probability = found == posterior.end() ? 0.0 : found->second;
    prior.push_back(probability);
    total += probability;
  }
  auto virtual_place = posterior.find(kVirtualPlaceId);
  virtual_probability = virtual_place == posterior.end() ? 0.0 : virtual_place->second;
  total += virtual_probability;
  if (!(total > 0.0)) {
    // All the mass was on dropped places: start again from "a new place".
    std::fill(prior.begin(), prior.end(), 0.0);
    virtual_probability = 1.0;
    return prior;
  }
  for (double& probability : prior) probability /= total;
  virtual_probability /= total;
  return prior;
}

// predicted(j) = sum_i P(j|i) p(i) + P(j|vp) p(vp); predicted(vp) = sum_i P(vp|i) p(i) +
// P(vp|vp) p(vp). The column of vp depends on |WM| only and is applied on the fly. Sources run
// in ascending id order, so every sum has the order of the former std::map version.
std::map<NodeId, double> BayesFilter::Impl::predict(const std::vector<double>& prior,
                                                    double virtual_probability) const {
  const double virtual_prior = options.virtual_place_prior;
  const double spread = (1.0 - virtual_prior) / static_cast<double>(working_memory.size());
  std::vector<double> by_slot(slot_owner.size(), 0.0);
  for (NodeId place : working_memory) by_slot[slot_of.at(place)] = spread * virtual_probability;
  double to_virtual = virtual_prior * virtual_probability;
  for (std::size_t i = 0; i < working_memory.size(); ++i) {
    const double probability = prior[i];
    if (probability == 0.0) continue;
    to_virtual += options.prediction_coefficients[0] * probability;
    for (const ColumnEntry& entry : columns.at(working_memory[i]).places) {
      ENGRAM_CHECK(slot_owner[entry.slot] == entry.node, "column of ", working_memory[i],
                   " reaches ", entry.node, " which is not in WM");
      by_slot[entry.slot] += entry.probability * probability;
    }
  }
  std::map<NodeId, double> predicted;
  predicted.emplace(kVirtualPlaceId, to_virtual);
  for (NodeId place : working_memory) {
    predicted.emplace_hint(predicted.end(), place, by_slot[slot_of.at(place)]);
  }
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
  if (options.max_column_size > 0) impl_->full_depth = fullDepth(options.prediction_coefficients);
}

BayesFilter::~BayesFilter() = default;

const std::map<NodeId, double>& BayesFilter::update(const std::vector<NodeId>& working_memory,
                                                    const std::map<NodeId, double>& likelihood,
                                                    const NeighborhoodFunction& neighborhood,
                                                    const std::set<NodeId>& changed) {
  std::vector<NodeId> new_working_memory = working_memory;
  std::sort(new_working_memory.begin(), new_working_memory.end());
  new_working_memory.erase(std::unique(new_working_memory.begin(), new_working_memory.end()),
                           new_working_memory.end());
  ENGRAM_CHECK(!containsSorted(new_working_memory, kVirtualPlaceId),
               "the working memory lists the virtual place id ", kVirtualPlaceId);
  impl_->refreshColumns(new_working_memory, neighborhood, changed);
  if (impl_->working_memory.empty()) {
    impl_->posterior = {{kVirtualPlaceId, 1.0}};
    return impl_->posterior;
  }
  double virtual_probability = 0.0;
  const std::vector<double> prior = impl_->priorOverWorkingMemory(virtual_probability);
  impl_->correct(impl_->predict(prior, virtual_probability), likelihood);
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
  for (const ColumnEntry& entry : cached->second.places) {
    column.emplace_hint(column.end(), entry.node, entry.probability);
  }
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
  impl_->slot_of.clear();
  impl_->slot_owner.clear();
  impl_->free_slots.clear();
  impl_->columns_rebuilt_last_update = 0;
}

void BayesFilter::restore(const std::map<NodeId, double>& posterior) {
  double total = 0.0;
  for (const auto& [node, probability] : posterior) {
    if (!std::isfinite(probability) || probability < 0.0) {
      throw DataError("BayesFilter::restore: posterior of node " + std::to_string(node) + " = " +
                      std::to_string(probability) + ", violated: finite and >= 0");
    }
    total += probability;
  }
  reset();
  // Kept as saved, bit for bit: the next update normalises its prior anyway, so a reopened
  // map computes exactly what an uninterrupted one does.
  if (total > 0.0) impl_->posterior = posterior;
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
