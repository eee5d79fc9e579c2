// engram-benchmark-registration's measurements: ICP from the raw odometry on consecutive scans
// of each building's corrected CARMEN log, scored against the corrected poses, and the time of
// visual RANSAC (3D->3D and 3D->2D) on synthetic correspondences.
#pragma once

#include <engram/core/transform.hpp>
#include <engram/registration/icp.hpp>

#include "laser_scan_pairs.hpp"
#include "tool_output.hpp"

#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace registration_benchmark {

/// The command line, as parsed in main.cpp.
struct Arguments {
  std::filesystem::path data = "../shared/data";
  bool json = false;
  engram::registration::IcpOptions icp;
};

/// Errors of one estimator over pairs: translation (cm) and rotation (deg).
struct Errors {
  std::vector<double> translation, rotation;
  void add(const engram::Transform& estimate, const engram::Transform& reference);
  void append(const Errors& other);
  /// Quantiles with the 3 decimals the tables show.
  engram_tools::Json json() const;
};

/// One building's pairs: the counts of the pairing, the errors of the odometry guess and of
/// ICP, why ICP rejected pairs, and the time of every registerScans2d call.
struct BuildingRun {
  std::string name;
  std::size_t corrected = 0, raw = 0, matched = 0, pairs = 0, accepted = 0, beams = 0;
  Errors odometry, odometry_on_accepted, icp, icp_or_odometry;
  std::map<std::string, int> rejections;  // By RegistrationStatus name.
  std::vector<double> milliseconds;
};

/// Pairs the building's logs under `arguments.data` and registers every pair with
/// `arguments.icp`. Throws engram::Error when a log cannot be read.
BuildingRun runBuilding(const engram::testing::LaserBuilding& building, const Arguments& arguments);

/// The row "all": the counts summed and the errors and times pooled over `runs` (quantiles of
/// the pooled pairs, not averages of the buildings' quantiles).
BuildingRun combinedRun(const std::vector<BuildingRun>& runs);

/// Median ms per call of visual registration with the defaults, 30 % of the matches wrong.
struct VisualSpeeds {
  double ransac100 = 0.0, ransac500 = 0.0;  // 3D->3D registerCorrespondences
  double pnp100 = 0.0, pnp500 = 0.0;        // 3D->2D registerVisual (the default)
};

/// Times 100 and 500 correspondences, `runs` calls each. Throws std::runtime_error when a
/// synthetic case is rejected (the timing would then be of a failure path).
VisualSpeeds measureVisualSpeeds(int runs);

}  // namespace registration_benchmark
