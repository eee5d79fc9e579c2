// engram-eval's commands: each reads its two inputs, evaluates and prints the text or JSON
// result.
#pragma once

#include <engram/eval/relations.hpp>
#include <engram/eval/trajectory_evaluation.hpp>

#include <optional>
#include <string>
#include <vector>

namespace eval_tool {

/// The command line, as parsed in main.cpp (each command reads only its own options).
struct Arguments {
  std::string command;
  std::vector<std::string> inputs = {"", ""};
  std::optional<double> max_difference;
  double offset = 0.0;
  bool align = true;
  bool scale = false;
  double delta = 1.0;
  engram::eval::DeltaUnit unit = engram::eval::DeltaUnit::kFrames;
  std::optional<std::string> gt_times, est_times;
  std::optional<std::string> scans;  ///< relations: the raw log REL's scans come from
  /// relations: the clock of REL's stamps in the raw log (auto: the one they match).
  engram::eval::LogClock clock = engram::eval::LogClock::kAuto;
  bool long_range = false;  ///< relations: revisits of REL (a corrected log), not consecutive
  bool json = false;
};

void ate(const Arguments& arguments);
void rpe(const Arguments& arguments);
void kitti(const Arguments& arguments);
void relations(const Arguments& arguments);
void lcd(const Arguments& arguments);
/// The loop closures of a map database of a CARMEN log, against its corrected log.
void loops(const Arguments& arguments);

}  // namespace eval_tool
