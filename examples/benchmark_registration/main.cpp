// engram-benchmark-registration: 2D ICP accuracy on real laser logs against SLAM-corrected
// poses, ICP time per scan pair, and RANSAC time per call (see README.md).
#include <engram/core/errors.hpp>
#include <engram/registration/icp.hpp>
#include <engram/registration/visual_registration.hpp>

#include "command_line.hpp"
#include "laser_scan_pairs.hpp"
#include "tool_output.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using engram::registration::IcpErrorMetric;
using engram::registration::IcpOptions;
using engram::registration::RegistrationResult;
using engram::testing::quantile;
using engram_tools::Json;

constexpr double kCentimetres = 100.0;
constexpr double kDegrees = 180.0 / M_PI;

struct Arguments {
  std::filesystem::path data = "../shared/data";
  bool json = false;
  IcpOptions icp;
};

Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  if (const char* environment = std::getenv("ENGRAM_DATA_DIR")) arguments.data = environment;
  CLI::App app("2D ICP accuracy on real laser logs against SLAM-corrected poses, ICP time per scan "
               "pair, and RANSAC time per call.",
               "engram-benchmark-registration");
  engram_tools::configureApp(app);
  std::string data, metric;
  app.add_option("--data", data,
                 "the shared data folder (default $ENGRAM_DATA_DIR, else ../shared/data)")
      ->type_name("DIR");
  app.add_flag("--json", arguments.json, "print the figures as one JSON object instead of tables");
  app.add_option("--metric", metric, "ICP error metric (default point_to_line, the library's)")
      ->type_name("point_to_line|point_to_point")
      ->check(CLI::IsMember(std::vector<std::string>{"point_to_line", "point_to_point"}));
  engram_tools::parseOrExit(app, argc, argv);
  if (!data.empty()) arguments.data = data;
  if (app.count("--metric") > 0) {
    arguments.icp.metric =
        metric == "point_to_line" ? IcpErrorMetric::kPointToLine : IcpErrorMetric::kPointToPoint;
  }
  return arguments;
}

double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Errors of one estimator over pairs: translation (cm) and rotation (deg).
struct Errors {
  std::vector<double> translation, rotation;
  void add(const engram::Transform& estimate, const engram::Transform& reference) {
    const engram::testing::PoseError error = engram::testing::poseError(estimate, reference);
    translation.push_back(error.translation * kCentimetres);
    rotation.push_back(error.rotation * kDegrees);
  }
  void append(const Errors& other) {
    translation.insert(translation.end(), other.translation.begin(), other.translation.end());
    rotation.insert(rotation.end(), other.rotation.begin(), other.rotation.end());
  }
  // Quantiles with the 3 decimals the tables show.
  Json json() const {
    using engram_tools::roundedToDecimals;
    Json object;
    object["median_cm"] = roundedToDecimals(quantile(translation, 0.5), 3);
    object["p95_cm"] = roundedToDecimals(quantile(translation, 0.95), 3);
    object["median_deg"] = roundedToDecimals(quantile(rotation, 0.5), 3);
    object["p95_deg"] = roundedToDecimals(quantile(rotation, 0.95), 3);
    return object;
  }
};

struct BuildingRun {
  std::string name;
  std::size_t corrected = 0, raw = 0, matched = 0, pairs = 0, accepted = 0, beams = 0;
  Errors odometry, odometry_on_accepted, icp, icp_or_odometry;
  std::map<std::string, int> rejections;
  std::vector<double> milliseconds;
};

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

struct VisualSpeeds {
  double ransac100 = 0.0, ransac500 = 0.0;  // 3D->3D registerCorrespondences
  double pnp100 = 0.0, pnp500 = 0.0;        // 3D->2D registerVisual (the default)
};

void printTables(const std::vector<BuildingRun>& runs, const BuildingRun& all,
                 const VisualSpeeds& speeds) {
  std::printf(
      "ICP accuracy (consecutive corrected scans; guess = raw odometry; errors vs the corrected "
      "poses)\n");
  std::printf("%-8s %6s %6s %6s %8s | %-30s | %-30s | %s\n", "building", "scans", "match", "pairs",
              "accepted", "odometry  med/p95 cm, med/p95 deg", "icp (accepted) med/p95 cm, deg",
              "odometry on accepted");
  std::vector<const BuildingRun*> rows;
  for (const BuildingRun& run : runs) rows.push_back(&run);
  rows.push_back(&all);
  for (const BuildingRun* run : rows) {
    const auto cell = [](const Errors& e) {
      char text[64];
      std::snprintf(text, sizeof(text), "%6.2f %6.2f  %5.2f %5.2f", quantile(e.translation, 0.5),
                    quantile(e.translation, 0.95), quantile(e.rotation, 0.5),
                    quantile(e.rotation, 0.95));
      return std::string(text);
    };
    std::printf("%-8s %6zu %6zu %6zu %8zu | %-30s | %-30s | %s\n", run->name.c_str(),
                run->corrected, run->matched, run->pairs, run->accepted,
                cell(run->odometry).c_str(), cell(run->icp).c_str(),
                cell(run->odometry_on_accepted).c_str());
  }
  std::printf("rejected:");
  for (const auto& [status, count] : all.rejections) std::printf(" %s %d", status.c_str(), count);
  std::printf("\nICP where accepted, else odometry, all pairs: %s\n\n",
              engram_tools::formatJsonLine(all.icp_or_odometry.json()).c_str());
  std::printf("ICP time per pair (registerScans2d on points)\n%-8s %6s %10s %10s\n", "building",
              "beams", "median ms", "p95 ms");
  for (const BuildingRun& run : runs) {
    std::printf("%-8s %6zu %10.3f %10.3f\n", run.name.c_str(), run.beams,
                quantile(run.milliseconds, 0.5), quantile(run.milliseconds, 0.95));
  }
  std::printf("\nVisual RANSAC time per call (defaults, 30%% outliers), median ms\n");
  std::printf("%-20s %14s %14s\n", "correspondences", "3D->3D", "3D->2D (PnP)");
  std::printf("%-20d %14.3f %14.3f\n%-20d %14.3f %14.3f\n", 100, speeds.ransac100, speeds.pnp100,
              500, speeds.ransac500, speeds.pnp500);
}

void printJson(const std::vector<BuildingRun>& runs, const BuildingRun& all,
               const VisualSpeeds& speeds) {
  using engram_tools::roundedToDecimals;
  std::vector<const BuildingRun*> rows;
  for (const BuildingRun& run : runs) rows.push_back(&run);
  rows.push_back(&all);
  Json icp = Json::object();
  for (const BuildingRun* run : rows) {
    Json row;
    row["corrected_scans"] = run->corrected;
    row["raw_scans"] = run->raw;
    row["matched"] = run->matched;
    row["pairs"] = run->pairs;
    row["accepted"] = run->accepted;
    row["odometry"] = run->odometry.json();
    row["icp"] = run->icp.json();
    row["odometry_on_accepted"] = run->odometry_on_accepted.json();
    row["icp_or_odometry"] = run->icp_or_odometry.json();
    row["median_ms"] = roundedToDecimals(quantile(run->milliseconds, 0.5), 4);
    icp[run->name] = row;
  }
  Json json;
  json["icp"] = icp;
  json["ransac_median_ms"] = {{"100", roundedToDecimals(speeds.ransac100, 4)},
                              {"500", roundedToDecimals(speeds.ransac500, 4)}};
  json["pnp_median_ms"] = {{"100", roundedToDecimals(speeds.pnp100, 4)},
                           {"500", roundedToDecimals(speeds.pnp500, 4)}};
  std::printf("%s\n", engram_tools::formatJsonLine(json).c_str());
}

}  // namespace

int main(int argc, char** argv) {
  const Arguments arguments = parseArguments(argc, argv);
  try {
    std::vector<BuildingRun> runs;
    BuildingRun all;
    all.name = "all";
    for (const engram::testing::LaserBuilding& building : engram::testing::laserBuildings()) {
      runs.push_back(runBuilding(building, arguments));
      const BuildingRun& run = runs.back();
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
    VisualSpeeds speeds;
    speeds.ransac100 = ransacMilliseconds(100, 200);
    speeds.ransac500 = ransacMilliseconds(500, 200);
    speeds.pnp100 = pnpMilliseconds(100, 200);
    speeds.pnp500 = pnpMilliseconds(500, 200);
    if (arguments.json) {
      printJson(runs, all, speeds);
    } else {
      printTables(runs, all, speeds);
    }
  } catch (
      const std::exception& error) {  // engram::Error (a log that cannot be read) and the checks
    std::fprintf(stderr, "engram-benchmark-registration: %s\n", error.what());
    return 1;
  }
  return 0;
}
