#include "engram/registration/correlative_scan_matcher.hpp"

#include <cmath>

#include "engram/core/check.hpp"
#include "engram/core/options.hpp"
#include "correlation_grid.hpp"
#include "scan_points.hpp"

namespace engram::registration {

namespace {
constexpr int kMaxCoarseFactor = 64;
constexpr double kMaxCellsPerSide = 4096.0;
constexpr double kMaxTranslationSteps = 200.0;
constexpr double kPi = 3.14159265358979323846;
}  // namespace

std::optional<std::string> CorrelativeOptions::validate() const {
  if (!(resolution > 0.0) || !std::isfinite(resolution))
    return optionViolation("CorrelativeOptions::resolution", resolution, "> 0, finite");
  if (!(linear_window >= 0.0) || !std::isfinite(linear_window))
    return optionViolation("CorrelativeOptions::linear_window", linear_window, ">= 0, finite");
  if (!(angular_window >= 0.0) || !std::isfinite(angular_window))
    return optionViolation("CorrelativeOptions::angular_window", angular_window, ">= 0, finite");
  if (!(max_range > 0.0) || !std::isfinite(max_range))
    return optionViolation("CorrelativeOptions::max_range", max_range, "> 0, finite");
  if (coarse_factor < 1 || coarse_factor > kMaxCoarseFactor) {
    return optionViolation("CorrelativeOptions::coarse_factor", coarse_factor, ">= 1 and <= 64");
  }
  // Bounds on the work and the memory of one search, so that no setting can exhaust them.
  if ((max_range + linear_window) / resolution > kMaxCellsPerSide / 2.0) {
    return optionViolation("CorrelativeOptions::resolution", resolution,
                           "(max_range + linear_window) / resolution <= 2048 (the grid's side)");
  }
  if (linear_window / resolution > kMaxTranslationSteps) {
    return optionViolation("CorrelativeOptions::linear_window", linear_window,
                           "linear_window / resolution <= 200 (translation steps per side)");
  }
  if (angular_window > kPi)
    return optionViolation("CorrelativeOptions::angular_window", angular_window, "<= pi");
  return std::nullopt;
}

std::optional<CorrelativeMatch> matchScansCorrelative(const std::vector<Eigen::Vector2f>& from,
                                                      const std::vector<Eigen::Vector2f>& to,
                                                      const Transform& guess,
                                                      const CorrelativeOptions& options) {
  requireValid(options);
  ENGRAM_CHECK(guess.matrix().allFinite(), "matchScansCorrelative: the guess is not finite");
  const std::vector<Eigen::Vector2d> from_points = usablePoints(from, options.max_range);
  const std::vector<Eigen::Vector2d> to_points = usablePoints(to, options.max_range);
  if (from_points.size() < 3 || to_points.size() < 3) return std::nullopt;
  return searchCorrelationGrid(CorrelationGrid(from_points, options), to_points, guess, options);
}

RegistrationResult registerScansSearched(const LaserScan& from, const LaserScan& to,
                                         const Transform& guess, const CorrelativeOptions& search,
                                         const IcpOptions& icp) {
  requireValid(search);
  requireValid(icp);
  const std::vector<Eigen::Vector2f> from_points = robotFramePoints(from, "from");
  const std::vector<Eigen::Vector2f> to_points = robotFramePoints(to, "to");
  const std::optional<CorrelativeMatch> match =
      matchScansCorrelative(from_points, to_points, guess, search);
  if (!match) {
    RegistrationResult result;
    result.status = RegistrationStatus::kTooFewCorrespondences;
    result.message = "correlative search: a scan has fewer than 3 points within max_range";
    return result;
  }
  return registerScans2d(from_points, to_points, match->transform, icp);
}

}  // namespace engram::registration
