// engram-register's two modes and the printing of their result.
#pragma once

#include <engram/registration/registration_result.hpp>

#include <optional>
#include <string>
#include <vector>

namespace register_tool {

using engram::registration::RegistrationResult;

/// The command line, as parsed in main.cpp: positional[0] is the mode, then its files.
struct Arguments {
  std::vector<std::string> positional;
  std::optional<std::vector<double>> camera;
  double depth_scale = 0.001;
  std::string estimation = "3d_to_2d";
  std::string metric = "point_to_line";
  int max_features = 0;  // 0: the library's default
  long from = -1;
  long to = -1;
  bool json = false;
};

/// A registration and what it took.
struct Outcome {
  RegistrationResult result;
  double ms = 0.0;          // registration only
  double prepare_ms = 0.0;  // features and words, or reading the log
  std::size_t correspondences = 0;
  const char* rmse_unit = "m";
};

/// rgbd: features and words of both frames, then registerVisual.
Outcome registerRgbd(const Arguments& arguments);
/// scans: the two laser lines of the log, then registerScans2d from the odometry guess.
Outcome registerScans(const Arguments& arguments);
/// The result as text, or one JSON object.
void print(const Outcome& outcome, const std::string& mode, bool json);

}  // namespace register_tool
