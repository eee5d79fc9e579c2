// The relations metric of the Freiburg SLAM benchmark (Kümmerle et al., "On measuring the
// accuracy of SLAM algorithms", Autonomous Robots 2009): an estimated trajectory is scored by
// how well it reproduces reference relative motions between pairs of timestamps.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "engram/core/transform.hpp"
#include "engram/eval/trajectory_evaluation.hpp"
#include "engram/export.hpp"
#include "engram/io/relations_io.hpp"
#include "engram/io/trajectory_io.hpp"

namespace engram::eval {

using io::Relation;

/// The relations between consecutive poses of a reference trajectory (e.g. a corrected log),
/// the simplest set the benchmark's authors use for a trajectory without manual relations.
ENGRAM_EXPORT std::vector<Relation> consecutiveRelations(const io::Trajectory& reference);

struct ENGRAM_EXPORT RelationsOptions {
  /// Largest difference between a relation's stamp and the estimate's nearest pose used for
  /// it, seconds (> 0). Relations and estimate come from the same log, but the corrected logs
  /// of the benchmark print stamps with 6 significant digits (0.01 s resolution from 1000 s to
  /// 10000 s). Their laser scans are 0.2 s apart on average (intel) or more than 0.04 s
  /// (fr079), but the Intel log's clock repeats (several scans share a stamp): there the
  /// nearest pose can be another scan's, and the scans must be matched otherwise (engram-eval
  /// relations --scans matches them by their readings).
  double max_difference = 0.05;

  std::optional<std::string> validate() const;
};

struct RelationsResult {
  std::size_t relations = 0;  ///< In the input.
  std::size_t evaluated = 0;  ///< Both stamps found in the estimate.
  /// |trans(e)| and |rot(e)| of e = motion^-1 (P_1^-1 P_2) per evaluated relation: metres and
  /// radians (the paper's tables give mean and standard deviation of both).
  ErrorStatistics translation;
  ErrorStatistics rotation;
  /// The squared errors (m², rad²) whose mean, summed, is the paper's ε(δ).
  ErrorStatistics translation_squared;
  ErrorStatistics rotation_squared;
};

/// Scores `estimate` with `relations`: for each relation the estimate's poses nearest to its two
/// stamps (within max_difference, else the relation is not evaluated), their relative motion
/// and its difference from the reference. Throws InvalidOptionsError for invalid options and
/// DataError when no relation can be evaluated.
ENGRAM_EXPORT RelationsResult evaluateRelations(const std::vector<Relation>& relations,
                                                const io::Trajectory& estimate,
                                                const RelationsOptions& options = {});

}  // namespace engram::eval
