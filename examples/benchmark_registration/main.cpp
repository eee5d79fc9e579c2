// engram-benchmark-registration: 2D ICP accuracy on real laser logs against SLAM-corrected
// poses, ICP time per scan pair, and RANSAC time per call (see README.md). The measurements are
// in registration_benchmark.cpp; this file is the command line and the printing.
#include <engram/registration/icp.hpp>

#include "command_line.hpp"
#include "laser_scan_pairs.hpp"
#include "registration_benchmark.hpp"
#include "tool_output.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

namespace {

using engram::registration::IcpErrorMetric;
using engram::testing::quantile;
using engram_tools::Json;
using registration_benchmark::Arguments;
using registration_benchmark::BuildingRun;
using registration_benchmark::Errors;
using registration_benchmark::VisualSpeeds;

Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  if (const char* environment = std::getenv("ENGRAM_DATA_DIR")) arguments.data = environment;
  CLI::App app(
      "2D ICP accuracy on real laser logs against SLAM-corrected poses, ICP time per scan "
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
    for (const engram::testing::LaserBuilding& building : engram::testing::laserBuildings()) {
      runs.push_back(registration_benchmark::runBuilding(building, arguments));
    }
    const BuildingRun all = registration_benchmark::combinedRun(runs);
    const VisualSpeeds speeds =
        registration_benchmark::measureVisualSpeeds(200);  // calls per median
    if (arguments.json) {
      printJson(runs, all, speeds);
    } else {
      printTables(runs, all, speeds);
    }
  } catch (const std::exception& error) {  // engram::Error (a log that cannot be read), the checks
    std::fprintf(stderr, "engram-benchmark-registration: %s\n", error.what());
    return 1;
  }
  return 0;
}
