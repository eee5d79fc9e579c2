// Relations files of the Freiburg SLAM benchmark (Kümmerle et al. 2009): reference relative
// motions between pairs of timestamps (scored by eval::evaluateRelations).
#pragma once

#include <string>
#include <vector>

#include "engram/core/transform.hpp"
#include "engram/export.hpp"

namespace engram::io {

/// A reference relative motion: the pose at `second_stamp` seen from the pose at
/// `first_stamp`, T_first_second.
struct Relation {
  double first_stamp = 0.0;
  double second_stamp = 0.0;
  Transform motion = Transform::Identity();
};

/// Reads a relations file: one relation per line, "t1 t2 x y z roll pitch yaw" (metres,
/// radians; rotation Rz(yaw) Ry(pitch) Rx(roll)); '#' comments and blank lines are skipped.
/// Throws IoError when the file cannot be read, ParseError naming the file, line and field.
ENGRAM_EXPORT std::vector<Relation> readRelations(const std::string& path);

/// Writes the same format with full double precision. Throws DataError for a non-finite stamp
/// or a non-rigid motion (naming the relation), IoError when the file cannot be written.
ENGRAM_EXPORT void writeRelations(const std::vector<Relation>& relations, const std::string& path);

}  // namespace engram::io
