#include "registration_benchmark.hpp"

#include <engram/registration/visual_registration.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <stdexcept>
#include <utility>

namespace registration_benchmark {
namespace {

using engram::registration::RegistrationResult;
using engram::testing::quantile;
using engram_tools::Json;

constexpr double kCentimetres = 100.0;
constexpr double kDegrees = 180.0 / M_PI;

double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Median ms of registerCorrespondences on `count` synthetic correspondences, 30 % outliers.
double ransacMilliseconds(int count, int runs) {
  std::mt19937 random(42);
  std::uniform_real_distribution<float> coordinate(-3.0F, 3.0F);
  const engram::Transform T_from_to = engram::makeTransform(0.4, -0.2, 0.1, 0.05, -0.02, 0.3);
  std::vector<Eigen::Vector3f> from, to;
  for (int k = 0; k < count; ++k) {
    const Eigen::Vector3f p(coordinate(random), coordinate(random),
                            2.0F + coordinate(random) / 3.0F);
    to.push_back(p);
    const bool outlier = k % 10 < 3;
    from.push_back(outlier
                       ? Eigen::Vector3f(coordinate(random), coordinate(random), coordinate(random))
                       : Eigen::Vector3f((T_from_to * p.cast<double>()).cast<float>()));
  }
  std::vector<double> milliseconds;
  for (int run = 0; run < runs; ++run) {
    const auto start = std::chrono::steady_clock::now();
    const RegistrationResult result = engram::registration::registerCorrespondences(from, to);
    milliseconds.push_back(millisecondsSince(start));
    if (!result.accepted())
      throw std::runtime_error("RANSAC rejected the synthetic correspondences");
  }
  return quantile(milliseconds, 0.5);
}

// Median ms of registerVisual with the default 3D->2D estimation (PnP RANSAC and the
// refinement in both images) on `count` synthetic views of points 2-6 m in front of a camera,
// 30 % of the matches wrong.
double pnpMilliseconds(int count, int runs) {
  std::mt19937 random(43);
  std::uniform_real_distribution<double> forward(2.0, 6.0);
  std::uniform_real_distribution<double> side(-2.0, 2.0);
  engram::CameraModel camera;
  camera.fx = camera.fy = 525.0;
  camera.cx = 319.5;
  camera.cy = 239.5;
  camera.image_size = cv::Size(640, 480);  // optical frame = robot frame here
  const engram::Transform T_from_to = engram::makeTransform(0.3, 0.1, 0.4, 0.02, 0.1, -0.03);
  engram::registration::VisualFrame from, to;
  from.camera = camera;
  to.camera = camera;
  std::vector<std::pair<int, int>> correspondences;
  while (static_cast<int>(correspondences.size()) < count) {
    const Eigen::Vector3d p_from(side(random), side(random) / 2.0, forward(random));
    const Eigen::Vector3d p_to = T_from_to.inverse() * p_from;
    const auto u_from = camera.project(p_from);
    const auto u_to = camera.project(p_to);
    if (!u_from || !u_to) continue;
    const int index = static_cast<int>(from.pixels.size());
    from.pixels.push_back(u_from->cast<float>());
    from.points.push_back(p_from.cast<float>());
    to.pixels.push_back(u_to->cast<float>());
    to.points.push_back(p_to.cast<float>());
    correspondences.emplace_back(index, index);
  }
  for (std::size_t k = 0; k < correspondences.size(); ++k) {  // 30 % wrong matches
    if (k % 10 < 3)
      correspondences[k].second = static_cast<int>((k * 7 + 3) % correspondences.size());
  }
  std::vector<double> milliseconds;
  for (int run = 0; run < runs; ++run) {
    const auto start = std::chrono::steady_clock::now();
    const RegistrationResult result =
        engram::registration::registerVisual(from, to, correspondences);
    milliseconds.push_back(millisecondsSince(start));
    if (!result.accepted())
      throw std::runtime_error("PnP rejected the synthetic views: " + result.message);
  }
  return quantile(milliseconds, 0.5);
}

}  // namespace

void Errors::add(const engram::Transform& estimate, const engram::Transform& reference) {
  const engram::testing::PoseError error = engram::testing::poseError(estimate, reference);
  translation.push_back(error.translation * kCentimetres);
  rotation.push_back(error.rotation * kDegrees);
}

void Errors::append(const Errors& other) {
  translation.insert(translation.end(), other.translation.begin(), other.translation.end());
  rotation.insert(rotation.end(), other.rotation.begin(), other.rotation.end());
}

Json Errors::json() const {
  using engram_tools::roundedToDecimals;
  Json object;
  object["median_cm"] = roundedToDecimals(quantile(translation, 0.5), 3);
  object["p95_cm"] = roundedToDecimals(quantile(translation, 0.95), 3);
  object["median_deg"] = roundedToDecimals(quantile(rotation, 0.5), 3);
  object["p95_deg"] = roundedToDecimals(quantile(rotation, 0.95), 3);
  return object;
}

BuildingRun runBuilding(const engram::testing::LaserBuilding& building,
                        const Arguments& arguments) {
  const engram::testing::LaserPairs log = engram::testing::pairLaserLogs(
      (arguments.data / building.corrected).string(), (arguments.data / building.raw).string());
  BuildingRun run;
  run.name = building.name;
  run.corrected = log.corrected_scans;
  run.raw = log.raw_scans;
  run.matched = log.matched;
  run.pairs = log.pairs.size();
  for (const engram::testing::LaserScanPair& pair : log.pairs) {
    run.beams = std::max(run.beams, pair.from.size());
    const auto start = std::chrono::steady_clock::now();
    const RegistrationResult result =
        engram::registration::registerScans2d(pair.from, pair.to, pair.odometry, arguments.icp);
    run.milliseconds.push_back(millisecondsSince(start));
    run.odometry.add(pair.odometry, pair.reference);
    run.icp_or_odometry.add(result.accepted() ? result.transform : pair.odometry, pair.reference);
    if (!result.accepted()) {
      ++run.rejections[std::string(engram::registration::toString(result.status))];
      continue;
    }
    ++run.accepted;
    run.icp.add(result.transform, pair.reference);
    run.odometry_on_accepted.add(pair.odometry, pair.reference);
  }
  return run;
}

BuildingRun combinedRun(const std::vector<BuildingRun>& runs) {
  BuildingRun all;
  all.name = "all";
  for (const BuildingRun& run : runs) {
    all.corrected += run.corrected;
    all.raw += run.raw;
    all.matched += run.matched;
    all.pairs += run.pairs;
    all.accepted += run.accepted;
    for (const auto& [status, count] : run.rejections) all.rejections[status] += count;
    all.odometry.append(run.odometry);
    all.odometry_on_accepted.append(run.odometry_on_accepted);
    all.icp.append(run.icp);
    all.icp_or_odometry.append(run.icp_or_odometry);
    all.milliseconds.insert(all.milliseconds.end(), run.milliseconds.begin(),
                            run.milliseconds.end());
  }
  return all;
}

VisualSpeeds measureVisualSpeeds(int runs) {
  VisualSpeeds speeds;
  speeds.ransac100 = ransacMilliseconds(100, runs);
  speeds.ransac500 = ransacMilliseconds(500, runs);
  speeds.pnp100 = pnpMilliseconds(100, runs);
  speeds.pnp500 = pnpMilliseconds(500, runs);
  return speeds;
}

}  // namespace registration_benchmark
