#include "engram/eval/trajectory_evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/SVD>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"

namespace engram::eval {

ErrorStatistics errorStatistics(std::vector<double> errors) {
  ErrorStatistics statistics;
  statistics.count = errors.size();
  if (errors.empty()) return statistics;
  const auto n = static_cast<double>(errors.size());
  double sum = 0.0, squares = 0.0;
  for (const double e : errors) {
    sum += e;
    squares += e * e;
  }
  statistics.mean = sum / n;
  statistics.rmse = std::sqrt(squares / n);
  double deviations = 0.0;  // two passes: exact even when the mean dominates
  for (const double e : errors) deviations += (e - statistics.mean) * (e - statistics.mean);
  statistics.std = std::sqrt(deviations / n);
  std::sort(errors.begin(), errors.end());
  const std::size_t middle = errors.size() / 2;
  statistics.median =
      errors.size() % 2 == 1 ? errors[middle] : 0.5 * (errors[middle - 1] + errors[middle]);
  statistics.min = errors.front();
  statistics.max = errors.back();
  return statistics;
}

Similarity alignPoints(const std::vector<Eigen::Vector3d>& source,
                       const std::vector<Eigen::Vector3d>& target, bool with_scale) {
  if (source.size() != target.size()) {
    throw DataError("alignPoints: " + std::to_string(source.size()) + " source points but " +
                    std::to_string(target.size()) + " target points");
  }
  if (source.size() < 3) {
    throw DataError("alignPoints: " + std::to_string(source.size()) +
                    " point pairs, at least 3 are needed");
  }
  const auto n = static_cast<double>(source.size());
  Eigen::Vector3d mean_source = Eigen::Vector3d::Zero(), mean_target = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < source.size(); ++k) {
    mean_source += source[k];
    mean_target += target[k];
  }
  mean_source /= n;
  mean_target /= n;
  // Umeyama's Sigma_xy (target x source cross-covariance) and sigma_x^2 of the source.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double source_variance = 0.0;
  for (std::size_t k = 0; k < source.size(); ++k) {
    const Eigen::Vector3d x = source[k] - mean_source;
    covariance += (target[k] - mean_target) * x.transpose();
    source_variance += x.squaredNorm();
  }
  covariance /= n;
  source_variance /= n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d singular = svd.singularValues();
  // Collinear (or coincident) points leave the rotation about their line free.
  if (!(singular(1) > 1e-12 * std::max(singular(0), 1e-300))) {
    throw DataError("alignPoints: the points lie on a line (or coincide); no unique rotation");
  }
  Eigen::Vector3d signs(1.0, 1.0, 1.0);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) signs(2) = -1.0;
  Similarity similarity;
  similarity.rotation = svd.matrixU() * signs.asDiagonal() * svd.matrixV().transpose();
  similarity.scale = with_scale ? singular.dot(signs) / source_variance : 1.0;
  similarity.translation = mean_target - similarity.scale * similarity.rotation * mean_source;
  return similarity;
}

std::optional<std::string> AteOptions::validate() const {
  if (auto violation = association.validate()) return violation;
  if (with_scale && !align) {
    return std::string("AteOptions::with_scale = true needs AteOptions::align = true");
  }
  return std::nullopt;
}

AteResult absoluteTrajectoryError(const io::Trajectory& ground_truth,
                                  const io::Trajectory& estimate, const AteOptions& options) {
  requireValid(options);
  AteResult result;
  result.pairs =
      io::associateByStamp(io::stampsOf(ground_truth), io::stampsOf(estimate), options.association);
  if (result.pairs.size() < 3) {
    throw DataError("absolute trajectory error: " + std::to_string(result.pairs.size()) +
                    " poses associate by stamp (max difference " +
                    std::to_string(options.association.max_difference) +
                    " s), at least 3 are needed");
  }
  std::vector<Eigen::Vector3d> truth, estimated;
  truth.reserve(result.pairs.size());
  estimated.reserve(result.pairs.size());
  for (const auto& [g, e] : result.pairs) {
    truth.push_back(ground_truth[g].pose.translation());
    estimated.push_back(estimate[e].pose.translation());
  }
  if (options.align) result.alignment = alignPoints(estimated, truth, options.with_scale);
  result.errors.reserve(truth.size());
  for (std::size_t k = 0; k < truth.size(); ++k)
    result.errors.push_back((result.alignment(estimated[k]) - truth[k]).norm());
  result.translation = errorStatistics(result.errors);
  return result;
}

std::optional<std::string> RpeOptions::validate() const {
  if (auto violation = association.validate()) return violation;
  if (!(delta > 0.0) || !std::isfinite(delta))
    return optionViolation("RpeOptions::delta", delta, "> 0, finite");
  return std::nullopt;
}

namespace {

// The estimate's poses in stamp order, each with the ground-truth pose nearest to its stamp
// (plus the offset) when one is within max_difference: TUM's evaluate_rpe.py lookup, which may
// use a ground-truth pose for several estimated ones.
struct MatchedPose {
  std::size_t estimate = 0;
  std::optional<std::size_t> truth;
};

std::vector<MatchedPose> matchToTruth(const io::Trajectory& ground_truth,
                                      const io::Trajectory& estimate,
                                      const io::AssociationOptions& association) {
  std::vector<std::size_t> truth_order(ground_truth.size());
  for (std::size_t k = 0; k < truth_order.size(); ++k) truth_order[k] = k;
  std::stable_sort(truth_order.begin(), truth_order.end(), [&](std::size_t a, std::size_t b) {
    return ground_truth[a].stamp < ground_truth[b].stamp;
  });
  std::vector<MatchedPose> matched(estimate.size());
  for (std::size_t k = 0; k < matched.size(); ++k) matched[k].estimate = k;
  std::stable_sort(matched.begin(), matched.end(), [&](const MatchedPose& a, const MatchedPose& b) {
    return estimate[a.estimate].stamp < estimate[b.estimate].stamp;
  });
  for (MatchedPose& pose : matched) {
    const double stamp = estimate[pose.estimate].stamp + association.offset;
    const auto it = std::lower_bound(
        truth_order.begin(), truth_order.end(), stamp,
        [&](std::size_t index, double value) { return ground_truth[index].stamp < value; });
    double best = association.max_difference;
    for (const auto candidate : {it, it == truth_order.begin() ? it : std::prev(it)}) {
      if (candidate == truth_order.end()) continue;
      const double difference = std::abs(ground_truth[*candidate].stamp - stamp);
      if (difference < best || (difference == best && !pose.truth)) {
        best = difference;
        pose.truth = *candidate;
      }
    }
    if (pose.truth &&
        std::abs(ground_truth[*pose.truth].stamp - stamp) >= association.max_difference)
      pose.truth.reset();
  }
  return matched;
}

// Distance travelled along the ground truth (in stamp order) up to each of its poses.
std::vector<double> distancesAlong(const io::Trajectory& ground_truth) {
  std::vector<std::size_t> order(ground_truth.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return ground_truth[a].stamp < ground_truth[b].stamp;
  });
  std::vector<double> distance(ground_truth.size(), 0.0);
  for (std::size_t k = 1; k < order.size(); ++k) {
    distance[order[k]] = distance[order[k - 1]] + (ground_truth[order[k]].pose.translation() -
                                                   ground_truth[order[k - 1]].pose.translation())
                                                      .norm();
  }
  return distance;
}

const char* unitName(DeltaUnit unit) {
  return unit == DeltaUnit::kFrames ? " frames" : unit == DeltaUnit::kSeconds ? " s" : " m";
}

}  // namespace

RpeResult relativePoseError(const io::Trajectory& ground_truth, const io::Trajectory& estimate,
                            const RpeOptions& options) {
  requireValid(options);
  const std::vector<MatchedPose> matched =
      matchToTruth(ground_truth, estimate, options.association);
  const std::vector<double> travelled = distancesAlong(ground_truth);
  const std::size_t n = matched.size();
  // The coordinate each delta is measured in, non-decreasing along the estimate. Metres are
  // those of the ground truth, so only matched poses have one.
  const auto coordinate = [&](std::size_t k) -> std::optional<double> {
    switch (options.unit) {
      case DeltaUnit::kFrames: return static_cast<double>(k);
      case DeltaUnit::kSeconds: return estimate[matched[k].estimate].stamp;
      case DeltaUnit::kMetres:
        if (!matched[k].truth) return std::nullopt;
        return travelled[*matched[k].truth];
    }
    return std::nullopt;
  };
  RpeResult result;
  std::vector<double> translation, rotation;
  std::size_t l = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!matched[k].truth) continue;
    ++result.pairs;
    const double start = *coordinate(k);
    // A tolerance on the delta so that e.g. 0.1 s between 10 Hz stamps is reached despite
    // rounding: relative to the delta, plus a few ulp of the coordinate (Unix stamps ~1e9 s).
    const double tolerance =
        1e-9 * options.delta + 8.0 * std::numeric_limits<double>::epsilon() * std::abs(start);
    l = std::max(l, k + 1);
    while (l < n) {
      const std::optional<double> end = coordinate(l);
      if (end && *end - start >= options.delta - tolerance) break;
      ++l;
    }
    if (l >= n) continue;
    if (!matched[l].truth) continue;  // no ground truth at the far end: the pair is dropped
    const Transform truth_motion =
        ground_truth[*matched[k].truth].pose.inverse() * ground_truth[*matched[l].truth].pose;
    const Transform estimated_motion =
        estimate[matched[k].estimate].pose.inverse() * estimate[matched[l].estimate].pose;
    const Transform error = truth_motion.inverse() * estimated_motion;
    translation.push_back(error.translation().norm());
    rotation.push_back(rotationAngle(error));
  }
  if (translation.empty()) {
    throw DataError("relative pose error: no two of the " + std::to_string(result.pairs) +
                    " estimated poses with ground truth are " + std::to_string(options.delta) +
                    unitName(options.unit) + " apart");
  }
  result.translation = errorStatistics(std::move(translation));
  result.rotation = errorStatistics(std::move(rotation));
  return result;
}

KittiOdometryError kittiOdometryError(const io::Trajectory& ground_truth,
                                      const io::Trajectory& estimate) {
  if (ground_truth.size() != estimate.size()) {
    throw DataError("KITTI odometry error: " + std::to_string(ground_truth.size()) +
                    " ground-truth poses but " + std::to_string(estimate.size()) +
                    " estimated ones (the devkit pairs them by index)");
  }
  // The devkit's evaluate_odometry.cpp: every 10th frame starts segments of 100, 200, ..., 800 m
  // (lengths along the ground truth); each ends at the first frame farther than the length.
  constexpr std::size_t kStep = 10;
  constexpr double kLengths[] = {100, 200, 300, 400, 500, 600, 700, 800};
  std::vector<double> travelled(ground_truth.size(), 0.0);
  for (std::size_t k = 1; k < ground_truth.size(); ++k) {
    travelled[k] =
        travelled[k - 1] +
        (ground_truth[k].pose.translation() - ground_truth[k - 1].pose.translation()).norm();
  }
  KittiOdometryError result;
  double translation = 0.0, rotation = 0.0;
  for (std::size_t first = 0; first < ground_truth.size(); first += kStep) {
    for (const double length : kLengths) {
      const auto last = std::upper_bound(travelled.begin() + static_cast<std::ptrdiff_t>(first),
                                         travelled.end(), travelled[first] + length);
      if (last == travelled.end()) continue;
      const auto l = static_cast<std::size_t>(last - travelled.begin());
      const Transform truth_motion = ground_truth[first].pose.inverse() * ground_truth[l].pose;
      const Transform estimated_motion = estimate[first].pose.inverse() * estimate[l].pose;
      const Transform error = estimated_motion.inverse() * truth_motion;
      translation += error.translation().norm() / length;
      rotation += rotationAngle(error) / length;
      ++result.segments;
    }
  }
  if (result.segments == 0) {
    throw DataError("KITTI odometry error: the ground truth is " +
                    std::to_string(travelled.empty() ? 0.0 : travelled.back()) +
                    " m long, shorter than the shortest segment (100 m)");
  }
  result.translation_percent = 100.0 * translation / static_cast<double>(result.segments);
  result.rotation_deg_per_m = rotation / static_cast<double>(result.segments) * 180.0 / M_PI;
  return result;
}

}  // namespace engram::eval
