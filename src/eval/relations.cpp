#include "engram/eval/relations.hpp"

#include <algorithm>
#include <cmath>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"

namespace engram::eval {
namespace {

// The index of the estimate's pose nearest to `stamp` (stamps sorted), if within `tolerance`.
std::optional<std::size_t> poseAt(const std::vector<double>& sorted_stamps,
                                  const std::vector<std::size_t>& order, double stamp,
                                  double tolerance) {
  const auto it = std::lower_bound(sorted_stamps.begin(), sorted_stamps.end(), stamp);
  std::optional<std::size_t> best;
  double best_difference = tolerance;
  const auto consider = [&](std::vector<double>::const_iterator candidate) {
    const double difference = std::abs(*candidate - stamp);
    if (difference <= best_difference) {
      best_difference = difference;
      best = order[static_cast<std::size_t>(candidate - sorted_stamps.begin())];
    }
  };
  if (it != sorted_stamps.end()) consider(it);
  if (it != sorted_stamps.begin()) consider(std::prev(it));
  return best;
}

}  // namespace

std::vector<Relation> consecutiveRelations(const io::Trajectory& reference) {
  std::vector<Relation> relations;
  for (std::size_t k = 1; k < reference.size(); ++k) {
    relations.push_back({reference[k - 1].stamp, reference[k].stamp,
                         reference[k - 1].pose.inverse() * reference[k].pose});
  }
  return relations;
}

std::optional<std::string> RelationsOptions::validate() const {
  if (!(max_difference > 0.0) || !std::isfinite(max_difference))
    return optionViolation("RelationsOptions::max_difference", max_difference, "> 0, finite");
  return std::nullopt;
}

RelationsResult evaluateRelations(const std::vector<Relation>& relations,
                                  const io::Trajectory& estimate, const RelationsOptions& options) {
  requireValid(options);
  std::vector<std::size_t> order(estimate.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return estimate[a].stamp < estimate[b].stamp;
  });
  std::vector<double> sorted_stamps;
  sorted_stamps.reserve(order.size());
  for (const std::size_t k : order) sorted_stamps.push_back(estimate[k].stamp);

  std::vector<double> translation, rotation, translation_squared, rotation_squared;
  for (const Relation& relation : relations) {
    const auto first = poseAt(sorted_stamps, order, relation.first_stamp, options.max_difference);
    const auto second = poseAt(sorted_stamps, order, relation.second_stamp, options.max_difference);
    if (!first || !second) continue;
    const Transform estimated = estimate[*first].pose.inverse() * estimate[*second].pose;
    const Transform error = relation.motion.inverse() * estimated;  // δ ⊖ δ*
    const double t = error.translation().norm();
    const double r = rotationAngle(error);
    translation.push_back(t);
    rotation.push_back(r);
    translation_squared.push_back(t * t);
    rotation_squared.push_back(r * r);
  }
  if (translation.empty()) {
    throw DataError("relations metric: none of the " + std::to_string(relations.size()) +
                    " relations has both stamps in the estimate (within " +
                    std::to_string(options.max_difference) + " s)");
  }
  RelationsResult result;
  result.relations = relations.size();
  result.evaluated = translation.size();
  result.translation = errorStatistics(std::move(translation));
  result.rotation = errorStatistics(std::move(rotation));
  result.translation_squared = errorStatistics(std::move(translation_squared));
  result.rotation_squared = errorStatistics(std::move(rotation_squared));
  return result;
}

}  // namespace engram::eval
