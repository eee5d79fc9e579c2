// Correlative scan matching (Olson, "Real-time correlative scan matching", ICRA 2009): the
// exhaustive search of the best 2D pose of a scan against another within a window around a
// guess. ICP converges to the local optimum nearest its guess, and keeps part of the guess's
// error (on the Intel Research Lab log, about 8 % of a 2 degree rotation error of the
// odometry, which accumulates into curved corridors); the search does not depend on where in
// the window the guess lies, so it gives ICP a start it can refine without that bias, and it
// finds loop closures whose drift is beyond ICP's basin.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engram/core/sensor_data.hpp"
#include "engram/core/transform.hpp"
#include "engram/export.hpp"
#include "engram/registration/icp.hpp"
#include "engram/registration/registration_result.hpp"

namespace engram::registration {

struct ENGRAM_EXPORT CorrelativeOptions {
  /// Cell size of the search grid and translation step, metres (> 0, and (max_range +
  /// linear_window) / resolution <= 2048, which bounds the grid; default 0.05, Cartographer's
  /// 2D grid resolution). ICP then refines below it.
  double resolution = 0.05;
  /// Translations searched: within +- this of the guess on x and y, metres (>= 0, at most 200
  /// resolutions; default 0.5: an odometry increment of 0.5 m errs by centimetres, and the drift a
  /// proximity loop closure corrects is of the order of decimetres).
  double linear_window = 0.5;
  /// Rotations searched: within +- this of the guess, radians ([0, pi]; default 0.35 = 20
  /// degrees, Cartographer's real-time correlative matcher's angular_search_window). The step
  /// moves the farthest point by one cell: acos(1 - r^2 / (2 d^2)) (Olson 2009).
  double angular_window = 0.35;
  /// Points farther than this from the robot (the frame the points are given in) are left out
  /// of the search (ICP still uses them), metres (> 0; default 30: it bounds the grid, and the
  /// angular step).
  double max_range = 30.0;
  /// Low-resolution cells cover this many cells per side: the branch-and-bound of Olson's
  /// multi-resolution search, exact since a low-resolution cell holds the maximum of the
  /// cells it covers ([1, 64]; default 8).
  int coarse_factor = 8;

  /// std::nullopt when usable, else "CorrelativeOptions::field = value, violated: constraint".
  std::optional<std::string> validate() const;
};

/// The best pose of the search.
struct CorrelativeMatch {
  Transform transform = Transform::Identity();  ///< T_from_to, planar.
  /// Mean over the `to` points of exp(-d^2 / (2 resolution^2)), d the distance to the nearest
  /// `from` point (0 beyond 3 resolutions), at the best pose on the grid: 1 when every point
  /// falls on one of `from`.
  double score = 0.0;
  std::size_t points = 0;  ///< `to` points used (finite, within max_range).
};

/// Searches T_from_to (from_points ~= T_from_to * to_points) over the window around `guess`:
/// every rotation step, every translation step, scored by the correlation of the `to` points
/// with a grid that holds, for each cell, the kernel value of its distance to the nearest
/// `from` point. A pose of highest score is returned (any of them on ties). std::nullopt
/// when a scan has fewer than 3 usable points. Both point sets are 2D in their own frame; the
/// guess is projected onto the plane. Throws InvalidOptionsError for invalid options.
/// Complexity: O(|from| + cells) for the grid, then O(rotations * (blocks + 64 * visited) *
/// |to|), where the bound of the low-resolution blocks prunes most. Thread-safe.
ENGRAM_EXPORT std::optional<CorrelativeMatch> matchScansCorrelative(
    const std::vector<Eigen::Vector2f>& from, const std::vector<Eigen::Vector2f>& to,
    const Transform& guess, const CorrelativeOptions& options = {});

/// The search, then ICP (registerScans2d) from its best pose: the registration of two laser
/// scans whose guess may be off by up to the window. Scans are mapped into their robot frames
/// as registerScans2d does; `guess` and the result are robot to robot. ICP's correction limits
/// apply to its change of the searched pose. A scan with fewer than 3 usable points is
/// rejected as kTooFewCorrespondences.
ENGRAM_EXPORT RegistrationResult registerScansSearched(const LaserScan& from, const LaserScan& to,
                                                       const Transform& guess,
                                                       const CorrelativeOptions& search,
                                                       const IcpOptions& icp);

}  // namespace engram::registration
