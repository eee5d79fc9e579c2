// Trajectory files (TUM and KITTI formats) and timestamp association.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engram/core/transform.hpp"
#include "engram/export.hpp"

namespace engram::io {

/// A pose at a time: T_world_sensor at `stamp` seconds.
struct StampedPose {
  double stamp = 0.0;
  Transform pose = Transform::Identity();
};

using Trajectory = std::vector<StampedPose>;

/// TUM format: one pose per line, "timestamp tx ty tz qx qy qz qw"; '#' comments and blank
/// lines are skipped; quaternions are normalised. Throws ParseError naming file and line.
ENGRAM_EXPORT Trajectory readTumTrajectory(const std::string& path);
/// Writes the TUM format with full double precision (exact round trip of stamps and
/// translations; rotations, which pass through a quaternion, to within 1e-14).
ENGRAM_EXPORT void writeTumTrajectory(const Trajectory& trajectory, const std::string& path);

/// KITTI format: 12 numbers per line, the row-major 3x4 matrix [R | t]. Stamps are the line
/// index, or read from `times_path` (one time per line, as KITTI's times.txt) when given; the
/// two files must have the same number of lines. The rotation is re-orthonormalised.
ENGRAM_EXPORT Trajectory readKittiTrajectory(const std::string& path,
                                             const std::optional<std::string>& times_path = {});
ENGRAM_EXPORT void writeKittiTrajectory(const Trajectory& trajectory, const std::string& path);

/// Options of associateByStamp.
struct ENGRAM_EXPORT AssociationOptions {
  /// Largest |t_first - (t_second + offset)| of an associated pair, seconds (> 0; default
  /// 0.02, the TUM benchmark tools' default).
  double max_difference = 0.02;
  /// Added to the second sequence's stamps before comparing, seconds (default 0).
  double offset = 0.0;

  std::optional<std::string> validate() const;
};

/// Associates two sorted or unsorted stamp sequences as the TUM benchmark's associate.py does:
/// among all pairs within max_difference, the closest pairs are taken first and each stamp is
/// used at most once. Returns index pairs (first, second) sorted by the first index.
/// O((n + m) log(n + m) + k log k) for k candidate pairs.
ENGRAM_EXPORT std::vector<std::pair<std::size_t, std::size_t>> associateByStamp(
    const std::vector<double>& first, const std::vector<double>& second,
    const AssociationOptions& options = {});

/// The stamps of a trajectory, in order.
ENGRAM_EXPORT std::vector<double> stampsOf(const Trajectory& trajectory);

}  // namespace engram::io
