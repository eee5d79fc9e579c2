// engram-experiments' run: each experiment into its databases, their reports, the table and
// DIR/summary.json.
#pragma once

#include <engram/rtabmap.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace experiments_tool {

/// The command line, as parsed in main.cpp.
struct Arguments {
  std::filesystem::path out;
  std::vector<std::string> sessions;
  double time_limit_ms = 700.0;  // the paper's T
  // T2 of the scaled experiment; 0: the 90th percentile of the frame times without T.
  std::optional<double> scaled_time_limit_ms;
  bool print_options = false;
  engram::RtabmapOptions options;
};

/// Runs every experiment, prints the table and writes DIR/summary.json (its path printed last).
void runExperiments(const Arguments& arguments);

}  // namespace experiments_tool
