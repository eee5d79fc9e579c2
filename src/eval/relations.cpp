#include "engram/eval/relations.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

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

std::optional<std::string> LongRangeRelationsOptions::validate() const {
  if (!(max_distance > 0.0) || !std::isfinite(max_distance)) {
    return optionViolation("LongRangeRelationsOptions::max_distance", max_distance,
                           "> 0, finite");
  }
  if (!(max_angle > 0.0) || !std::isfinite(max_angle))
    return optionViolation("LongRangeRelationsOptions::max_angle", max_angle, "> 0, finite");
  if (!(min_separation >= 0.0) || !std::isfinite(min_separation)) {
    return optionViolation("LongRangeRelationsOptions::min_separation", min_separation,
                           ">= 0, finite");
  }
  return std::nullopt;
}

std::vector<std::pair<std::size_t, std::size_t>> longRangePairs(
    const io::Trajectory& reference, const LongRangeRelationsOptions& options) {
  requireValid(options);
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  const double max_distance2 = options.max_distance * options.max_distance;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    for (std::size_t j = i + 1; j < reference.size(); ++j) {
      if (std::abs(reference[j].stamp - reference[i].stamp) < options.min_separation) continue;
      const Transform motion = reference[i].pose.inverse() * reference[j].pose;
      if (motion.translation().squaredNorm() > max_distance2) continue;
      if (rotationAngle(motion) > options.max_angle) continue;
      pairs.emplace_back(i, j);
    }
  }
  return pairs;
}

std::vector<Relation> relationsOfPairs(
    const io::Trajectory& reference, const std::vector<std::pair<std::size_t, std::size_t>>& pairs) {
  std::vector<Relation> relations;
  relations.reserve(pairs.size());
  for (const auto& [i, j] : pairs) {
    relations.push_back({reference.at(i).stamp, reference.at(j).stamp,
                         reference.at(i).pose.inverse() * reference.at(j).pose});
  }
  return relations;
}

IndexedRelations indexRelationsByStamp(const std::vector<Relation>& relations,
                                       const std::vector<double>& ipc_stamps,
                                       const std::vector<double>& logger_stamps, LogClock clock,
                                       double max_difference) {
  if (ipc_stamps.size() != logger_stamps.size()) {
    throw DataError("indexRelationsByStamp: " + std::to_string(ipc_stamps.size()) +
                    " ipc stamps and " + std::to_string(logger_stamps.size()) +
                    " logger stamps, violated: one of each per laser line");
  }
  const auto sortedIndex = [](const std::vector<double>& stamps) {
    std::vector<std::size_t> order(stamps.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return stamps[a] < stamps[b]; });
    std::vector<double> sorted;
    sorted.reserve(order.size());
    for (const std::size_t k : order) sorted.push_back(stamps[k]);
    return std::make_pair(std::move(sorted), std::move(order));
  };
  const auto indexOn = [&](const std::vector<double>& stamps, LogClock which) {
    const auto [sorted, order] = sortedIndex(stamps);
    IndexedRelations indexed;
    indexed.clock = which;
    for (const Relation& relation : relations) {
      const auto first = poseAt(sorted, order, relation.first_stamp, max_difference);
      const auto second = poseAt(sorted, order, relation.second_stamp, max_difference);
      if (!first || !second) {
        ++indexed.unmatched;
        continue;
      }
      indexed.relations.push_back(
          {static_cast<double>(*first), static_cast<double>(*second), relation.motion});
    }
    return indexed;
  };
  if (clock == LogClock::kLogger) return indexOn(logger_stamps, LogClock::kLogger);
  if (clock == LogClock::kIpc) return indexOn(ipc_stamps, LogClock::kIpc);
  IndexedRelations logger = indexOn(logger_stamps, LogClock::kLogger);
  IndexedRelations ipc = indexOn(ipc_stamps, LogClock::kIpc);
  return ipc.relations.size() > logger.relations.size() ? ipc : logger;
}

std::optional<std::string> RelationsOptions::validate() const {
  if (!(max_difference > 0.0) || !std::isfinite(max_difference))
    return optionViolation("RelationsOptions::max_difference", max_difference, "> 0, finite");
  if (!(min_coverage >= 0.0 && min_coverage <= 1.0))
    return optionViolation("RelationsOptions::min_coverage", min_coverage, "in [0, 1]");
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
  if (static_cast<double>(translation.size()) <
      options.min_coverage * static_cast<double>(relations.size())) {
    char coverage[64];
    std::snprintf(coverage, sizeof coverage, "%.1f %%",
                  100.0 * static_cast<double>(translation.size()) /
                      static_cast<double>(relations.size()));
    throw DataError("relations metric: " + std::to_string(translation.size()) + " of " +
                    std::to_string(relations.size()) + " relations (" + coverage +
                    ") have both stamps in the estimate (within " +
                    std::to_string(options.max_difference) + " s), violated: at least " +
                    std::to_string(static_cast<int>(std::round(100.0 * options.min_coverage))) +
                    " % (relations of another log or clock, or an estimate with gaps)");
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
