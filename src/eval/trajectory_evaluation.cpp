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

RpeResult relativePoseError(const io::Trajectory& ground_truth, const io::Trajectory& estimate,
                            const RpeOptions& options) {
  requireValid(options);
  // The associated poses in the estimate's stamp order.
  std::vector<std::pair<std::size_t, std::size_t>> pairs =
      io::associateByStamp(io::stampsOf(ground_truth), io::stampsOf(estimate), options.association);
  std::sort(pairs.begin(), pairs.end(), [&](const auto& a, const auto& b) {
    return estimate[a.second].stamp < estimate[b.second].stamp;
  });
  const std::size_t n = pairs.size();
  // The coordinate each delta is measured in, non-decreasing along the pairs.
  std::vector<double> position(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    switch (options.unit) {
      case DeltaUnit::kFrames: position[k] = static_cast<double>(k); break;
      case DeltaUnit::kSeconds: position[k] = estimate[pairs[k].second].stamp; break;
      case DeltaUnit::kMetres:
        position[k] = k == 0
                          ? 0.0
                          : position[k - 1] + (ground_truth[pairs[k].first].pose.translation() -
                                               ground_truth[pairs[k - 1].first].pose.translation())
                                                  .norm();
        break;
    }
  }
  std::vector<double> translation, rotation;
  std::size_t l = 0;
  for (std::size_t k = 0; k < n; ++k) {
    l = std::max(l, k + 1);
    // A tolerance on the delta so that e.g. 0.1 s between 10 Hz stamps is reached despite
    // rounding: relative to the delta, plus a few ulp of the coordinate (Unix stamps ~1e9 s).
    const double tolerance = 1e-9 * options.delta +
                             8.0 * std::numeric_limits<double>::epsilon() * std::abs(position[k]);
    while (l < n && position[l] - position[k] < options.delta - tolerance) ++l;
    if (l >= n) break;
    const Transform truth_motion =
        ground_truth[pairs[k].first].pose.inverse() * ground_truth[pairs[l].first].pose;
    const Transform estimated_motion =
        estimate[pairs[k].second].pose.inverse() * estimate[pairs[l].second].pose;
    const Transform error = truth_motion.inverse() * estimated_motion;
    translation.push_back(error.translation().norm());
    rotation.push_back(rotationAngle(error));
  }
  if (translation.empty()) {
    throw DataError("relative pose error: no two of the " + std::to_string(n) +
                    " associated poses are " + std::to_string(options.delta) +
                    (options.unit == DeltaUnit::kFrames    ? " frames"
                     : options.unit == DeltaUnit::kSeconds ? " s"
                                                           : " m") +
                    " apart");
  }
  RpeResult result;
  result.pairs = n;
  result.translation = errorStatistics(std::move(translation));
  result.rotation = errorStatistics(std::move(rotation));
  return result;
}

}  // namespace engram::eval
