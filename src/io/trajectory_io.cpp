// Trajectory files in the TUM and KITTI formats, and the TUM benchmark's timestamp association.
#include "engram/io/trajectory_io.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <locale>
#include <tuple>

#include <Eigen/SVD>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "internal/line_reader.hpp"
#include "text_fields.hpp"

namespace engram::io {
namespace {

// 17 significant digits make every double survive a write/read cycle bit for bit.
constexpr int kFullPrecision = std::numeric_limits<double>::max_digits10;

// A KITTI rotation is accepted when |R^T R - I| stays below this (files hold 6 to 9 digits, so
// honest rounding is far smaller); anything further off is not a rotation but corrupt data.
constexpr double kRotationTolerance = 1e-3;
// Below this |R^T R - I| a KITTI rotation is orthonormal to working precision (about 45 ulp);
// text with fewer than ~14 significant digits never gets this close by chance.
constexpr double kOrthonormalAsIs = 1e-14;

std::ofstream openForWriting(const std::string& path) {
  std::ofstream out(path, std::ios::out | std::ios::trunc);
  if (!out) throw IoError(path, "cannot open for writing");
  // The classic locale keeps '.' as the decimal point whatever the global locale is.
  out.imbue(std::locale::classic());
  out << std::setprecision(kFullPrecision);
  return out;
}

void finishWriting(std::ofstream& out, const std::string& path) {
  out.close();
  if (!out) throw IoError(path, "write failed (disk full or file system error?)");
}

// Text formats cannot hold NaN poses or non-rigid matrices in a way the readers accept, so
// refuse them at write time rather than producing a file that cannot be read back.
void requireWritable(const StampedPose& pose, std::size_t index, const std::string& path) {
  if (!std::isfinite(pose.stamp) || !isValidRigid(pose.pose)) {
    throw DataError("writing " + path + ": pose " + std::to_string(index) +
                    " has a non-finite stamp or is not a rigid transform");
  }
}

StampedPose parseTumPose(const TextFields& fields) {
  constexpr std::string_view kWhat = "TUM pose";
  fields.requireCount(8, kWhat);
  double values[8];
  for (std::size_t i = 0; i < 8; ++i) values[i] = fields.finiteDouble(i, kWhat);
  // Checked here because makeTransformFromQuaternion treats a zero norm as a programming
  // error (LogicError), while in a file it is malformed data.
  const double norm = Eigen::Quaterniond(values[7], values[4], values[5], values[6]).norm();
  if (!std::isfinite(norm) || !(norm > 0.0)) {
    fields.fail("TUM pose: quaternion (qx qy qz qw) has norm " + std::to_string(norm) +
                ", expected finite and > 0");
  }
  StampedPose pose;
  pose.stamp = values[0];
  pose.pose = makeTransformFromQuaternion(values[1], values[2], values[3], values[4], values[5],
                                          values[6], values[7]);
  return pose;
}

// The closest rotation (in the Frobenius norm) to a nearly orthonormal matrix. A matrix that is
// already orthonormal to working precision (as written by writeKittiTrajectory) is kept as is,
// so that a write/read cycle returns the same bits instead of a re-rounded SVD result.
Eigen::Matrix3d orthonormalized(const Eigen::Matrix3d& matrix, const TextFields& fields) {
  const double deviation =
      (matrix.transpose() * matrix - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(deviation <= kRotationTolerance) || !(matrix.determinant() > 0.0)) {
    fields.fail("KITTI pose: the 3x3 part is not a rotation (max |R^T R - I| = " +
                std::to_string(deviation) + ", det = " + std::to_string(matrix.determinant()) +
                ")");
  }
  if (deviation <= kOrthonormalAsIs) return matrix;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(matrix, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

Transform parseKittiPose(const TextFields& fields) {
  constexpr std::string_view kWhat = "KITTI pose";
  fields.requireCount(12, kWhat);
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  for (std::size_t row = 0; row < 3; ++row) {
    for (std::size_t column = 0; column < 3; ++column) {
      rotation(static_cast<Eigen::Index>(row), static_cast<Eigen::Index>(column)) =
          fields.finiteDouble(row * 4 + column, kWhat);
    }
    translation(static_cast<Eigen::Index>(row)) = fields.finiteDouble(row * 4 + 3, kWhat);
  }
  Transform pose = Transform::Identity();
  pose.linear() = orthonormalized(rotation, fields);
  pose.translation() = translation;
  return pose;
}

// A time of a KITTI times file with the line it came from, to locate count mismatches.
struct LocatedStamp {
  double stamp = 0.0;
  std::size_t line = 0;
};

std::vector<LocatedStamp> readKittiTimes(const std::string& path) {
  LineReader reader(path);
  std::vector<LocatedStamp> times;
  std::string line;
  while (reader.next(line)) {
    if (isBlankOrComment(line)) continue;
    const TextFields fields(line, path, reader.lineNumber());
    fields.requireCount(1, "KITTI time");
    times.push_back({fields.finiteDouble(0, "KITTI time"), reader.lineNumber()});
  }
  return times;
}

// Second-sequence stamp shifted by the offset, with its index in the caller's vector.
struct ShiftedStamp {
  double value = 0.0;
  std::size_t index = 0;
};

struct Candidate {
  double difference = 0.0;
  std::size_t first = 0;
  std::size_t second = 0;
};

std::vector<ShiftedStamp> sortedShiftedStamps(const std::vector<double>& stamps, double offset) {
  std::vector<ShiftedStamp> shifted;
  shifted.reserve(stamps.size());
  for (std::size_t j = 0; j < stamps.size(); ++j) {
    const double value = stamps[j] + offset;
    // A non-finite stamp can never be within max_difference, and would break the sort order.
    if (std::isfinite(value)) shifted.push_back({value, j});
  }
  std::sort(shifted.begin(), shifted.end(), [](const ShiftedStamp& a, const ShiftedStamp& b) {
    return std::tie(a.value, a.index) < std::tie(b.value, b.index);
  });
  return shifted;
}

std::vector<Candidate> candidatePairs(const std::vector<double>& first,
                                      const std::vector<ShiftedStamp>& shifted,
                                      double max_difference) {
  std::vector<Candidate> candidates;
  for (std::size_t i = 0; i < first.size(); ++i) {
    const double stamp = first[i];
    if (!std::isfinite(stamp)) continue;
    // The search window is wider than max_difference so that rounding in stamp +- margin
    // never hides a pair; the exact associate.py test below decides.
    const double margin = 2.0 * max_difference + std::abs(stamp) * 1e-15;
    auto it = std::lower_bound(shifted.begin(), shifted.end(), stamp - margin,
                               [](const ShiftedStamp& s, double value) { return s.value < value; });
    for (; it != shifted.end() && it->value <= stamp + margin; ++it) {
      const double difference = std::abs(stamp - it->value);
      if (difference < max_difference) candidates.push_back({difference, i, it->index});
    }
  }
  return candidates;
}

}  // namespace

Trajectory readTumTrajectory(const std::string& path) {
  LineReader reader(path);
  Trajectory trajectory;
  std::string line;
  while (reader.next(line)) {
    if (isBlankOrComment(line)) continue;
    trajectory.push_back(parseTumPose(TextFields(line, path, reader.lineNumber())));
  }
  return trajectory;
}

void writeTumTrajectory(const Trajectory& trajectory, const std::string& path) {
  std::ofstream out = openForWriting(path);
  out << "# timestamp tx ty tz qx qy qz qw\n";
  for (std::size_t index = 0; index < trajectory.size(); ++index) {
    const StampedPose& stamped = trajectory[index];
    requireWritable(stamped, index, path);
    const Eigen::Quaterniond rotation(stamped.pose.linear());
    const Eigen::Vector3d& t = stamped.pose.translation();
    out << stamped.stamp << ' ' << t.x() << ' ' << t.y() << ' ' << t.z() << ' ' << rotation.x()
        << ' ' << rotation.y() << ' ' << rotation.z() << ' ' << rotation.w() << '\n';
  }
  finishWriting(out, path);
}

Trajectory readKittiTrajectory(const std::string& path,
                               const std::optional<std::string>& times_path) {
  const std::vector<LocatedStamp> times =
      times_path ? readKittiTimes(*times_path) : std::vector<LocatedStamp>();
  LineReader reader(path);
  Trajectory trajectory;
  std::string line;
  while (reader.next(line)) {
    if (isBlankOrComment(line)) continue;
    const TextFields fields(line, path, reader.lineNumber());
    const std::size_t index = trajectory.size();
    if (times_path && index >= times.size()) {
      fields.fail("KITTI pose " + std::to_string(index + 1) + " has no time: " + *times_path +
                  " holds only " + std::to_string(times.size()) + " times");
    }
    StampedPose stamped;
    stamped.pose = parseKittiPose(fields);
    stamped.stamp = times_path ? times[index].stamp : static_cast<double>(index);
    trajectory.push_back(stamped);
  }
  if (times_path && times.size() > trajectory.size()) {
    throw ParseError(*times_path, times[trajectory.size()].line,
                     "KITTI time " + std::to_string(trajectory.size() + 1) + " has no pose: " +
                         path + " holds only " + std::to_string(trajectory.size()) + " poses");
  }
  return trajectory;
}

void writeKittiTrajectory(const Trajectory& trajectory, const std::string& path) {
  std::ofstream out = openForWriting(path);
  for (std::size_t index = 0; index < trajectory.size(); ++index) {
    requireWritable(trajectory[index], index, path);
    const Eigen::Matrix<double, 3, 4> matrix = trajectory[index].pose.matrix().topRows<3>();
    for (Eigen::Index row = 0; row < 3; ++row) {
      for (Eigen::Index column = 0; column < 4; ++column) {
        out << matrix(row, column) << (row == 2 && column == 3 ? '\n' : ' ');
      }
    }
  }
  finishWriting(out, path);
}

std::optional<std::string> AssociationOptions::validate() const {
  if (!(max_difference > 0.0) || !std::isfinite(max_difference)) {
    return optionViolation("AssociationOptions::max_difference", max_difference, "> 0, finite");
  }
  if (!std::isfinite(offset))
    return optionViolation("AssociationOptions::offset", offset, "finite");
  return std::nullopt;
}

std::vector<std::pair<std::size_t, std::size_t>> associateByStamp(
    const std::vector<double>& first, const std::vector<double>& second,
    const AssociationOptions& options) {
  requireValid(options);
  std::vector<Candidate> candidates =
      candidatePairs(first, sortedShiftedStamps(second, options.offset), options.max_difference);
  // associate.py sorts (difference, first stamp, second stamp) tuples; the indices only break
  // ties between equal stamps so that the result never depends on the sort algorithm.
  std::sort(candidates.begin(), candidates.end(), [&](const Candidate& a, const Candidate& b) {
    return std::tie(a.difference, first[a.first], second[a.second], a.first, a.second) <
           std::tie(b.difference, first[b.first], second[b.second], b.first, b.second);
  });
  std::vector<bool> first_used(first.size(), false);
  std::vector<bool> second_used(second.size(), false);
  std::vector<std::pair<std::size_t, std::size_t>> matches;
  for (const Candidate& candidate : candidates) {
    if (first_used[candidate.first] || second_used[candidate.second]) continue;
    first_used[candidate.first] = true;
    second_used[candidate.second] = true;
    matches.emplace_back(candidate.first, candidate.second);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

std::vector<double> stampsOf(const Trajectory& trajectory) {
  std::vector<double> stamps;
  stamps.reserve(trajectory.size());
  for (const StampedPose& stamped : trajectory) stamps.push_back(stamped.stamp);
  return stamps;
}

}  // namespace engram::io
