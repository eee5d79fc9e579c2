// The relations metric of the Freiburg SLAM benchmark (Kümmerle et al., "On measuring the
// accuracy of SLAM algorithms", Autonomous Robots 2009): an estimated trajectory is scored by
// how well it reproduces reference relative motions between pairs of timestamps.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <utility>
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

/// Which pairs of a reference trajectory make long-range relations: places visited twice.
/// Consecutive relations only test local SLAM; these test global consistency (a map whose
/// loops are not closed places the second visit elsewhere).
struct ENGRAM_EXPORT LongRangeRelationsOptions {
  /// The two reference poses are at most this far apart, metres (> 0; default 2) ...
  double max_distance = 2.0;
  /// ... and turned at most this much from each other, radians (> 0; default 30 degrees) ...
  double max_angle = 0.5235987755982988;
  /// ... and their stamps at least this far apart, seconds (>= 0; default 30): a revisit,
  /// not the same pass.
  double min_separation = 30.0;
  std::optional<std::string> validate() const;
};

/// The index pairs (i, j), i < j, of `reference` that LongRangeRelationsOptions selects, in
/// order of i then j. O(n^2) in the number of poses. Throws InvalidOptionsError.
ENGRAM_EXPORT std::vector<std::pair<std::size_t, std::size_t>> longRangePairs(
    const io::Trajectory& reference, const LongRangeRelationsOptions& options = {});

/// The relations of the index pairs of `reference`: T_i^-1 T_j between the stamps of i and j.
ENGRAM_EXPORT std::vector<Relation> relationsOfPairs(
    const io::Trajectory& reference, const std::vector<std::pair<std::size_t, std::size_t>>& pairs);

/// The clocks of a CARMEN log's laser line: the ipc timestamp (after the pose fields) and the
/// logger's (the last field). The Freiburg benchmark's corrected logs use the logger clock, its
/// official relations files the ipc clock.
enum class LogClock { kAuto, kLogger, kIpc };

/// Relations whose stamps are replaced by the index of the laser line they name.
struct IndexedRelations {
  std::vector<Relation> relations;  ///< Stamps are line indices (0, 1, ...).
  LogClock clock = LogClock::kLogger;  ///< The clock the stamps were read on.
  std::size_t unmatched = 0;  ///< Relations left out: a stamp with no line within the tolerance.
};

/// Finds each relation's two laser lines by stamp: the line nearest in `clock` (its stamps
/// `ipc_stamps` or `logger_stamps`, one per line) within `max_difference` seconds. kAuto takes
/// the clock on which more of the relations' stamps find a line (the logger clock on ties).
/// Throws DataError when the two stamp lists differ in length.
ENGRAM_EXPORT IndexedRelations indexRelationsByStamp(const std::vector<Relation>& relations,
                                                     const std::vector<double>& ipc_stamps,
                                                     const std::vector<double>& logger_stamps,
                                                     LogClock clock, double max_difference);

struct ENGRAM_EXPORT RelationsOptions {
  /// Largest difference between a relation's stamp and the estimate's nearest pose used for
  /// it, seconds (> 0). Relations and estimate come from the same log, but the corrected logs
  /// of the benchmark print stamps with 6 significant digits (0.01 s resolution from 1000 s to
  /// 10000 s). Their laser scans are 0.2 s apart on average (intel) or more than 0.04 s
  /// (fr079), but the Intel log's clock repeats (several scans share a stamp): there the
  /// nearest pose can be another scan's, and the scans must be matched otherwise (engram-eval
  /// relations --scans matches them by their readings).
  double max_difference = 0.05;
  /// The fraction of the relations that must find both their poses in the estimate ([0, 1];
  /// default 0.95). Fewer means the relations and the estimate do not belong together (another
  /// log, another clock, a trajectory with gaps): the figure would be meaningless.
  double min_coverage = 0.95;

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
/// DataError when no relation can be evaluated or fewer than `min_coverage` of them.
ENGRAM_EXPORT RelationsResult evaluateRelations(const std::vector<Relation>& relations,
                                                const io::Trajectory& estimate,
                                                const RelationsOptions& options = {});

}  // namespace engram::eval
