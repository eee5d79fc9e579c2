#include "commands.hpp"

#include <engram/core/errors.hpp>
#include <engram/eval/loop_closure_evaluation.hpp>
#include <engram/eval/relations.hpp>
#include <engram/eval/trajectory_evaluation.hpp>
#include <engram/io/carmen.hpp>
#include <engram/io/loop_closure_ground_truth.hpp>
#include <engram/io/relations_io.hpp>
#include <engram/io/trajectory_io.hpp>
#include <engram/registration/icp.hpp>
#include <engram/storage/sqlite_storage.hpp>
#include <engram/storage/stored_graph.hpp>

#include "command_line.hpp"
#include "tool_output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace eval_tool {
namespace {

constexpr double kDegreesPerRadian = 180.0 / M_PI;

using engram_tools::Json;

bool endsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool isCarmenLog(const std::string& path) {
  std::string name = path;
  for (const char* compression : {".gz", ".bz2"}) {
    if (endsWith(name, compression)) name.resize(name.size() - std::string(compression).size());
  }
  return endsWith(name, ".clf") || endsWith(name, ".log");
}

// The number of fields on the first line that is not blank or a comment (0 when none).
std::size_t fieldsOnFirstLine(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw engram::IoError(path, "cannot open for reading");
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string word;
    if (!(words >> word) || word[0] == '#') continue;
    std::size_t count = 1;
    while (words >> word) ++count;
    return count;
  }
  return 0;
}

engram::io::Trajectory laserPoses(const std::string& path) {
  engram::io::CarmenReadOptions options;
  options.skip_unknown_messages = true;
  const engram::io::CarmenLog log = engram::io::readCarmenLog(path, options);
  engram::io::Trajectory trajectory;
  for (const auto& laser : log.lasers) {
    // The front laser (FLASER, ROBOTLASER1): a rear laser has a pose of its own.
    if (laser.source != engram::io::CarmenLaser::Source::kRearLaser)
      trajectory.push_back({laser.logger_stamp, laser.T_world_laser});
  }
  return trajectory;
}

bool isKitti(const std::string& path) {
  return !isCarmenLog(path) && fieldsOnFirstLine(path) == 12;
}

engram::io::Trajectory readTrajectory(const std::string& path,
                                      const std::optional<std::string>& times) {
  if (isCarmenLog(path)) return laserPoses(path);
  if (isKitti(path)) return engram::io::readKittiTrajectory(path, times);
  return engram::io::readTumTrajectory(path);
}

// Ground truth and estimate for ate / rpe. A KITTI file without times is stamped by line
// number: it may only be compared with another such file, or take the other's times file when
// the other is KITTI too (KITTI's times.txt holds for every file of a sequence).
std::pair<engram::io::Trajectory, engram::io::Trajectory> readPair(const Arguments& arguments) {
  const std::string& gt = arguments.inputs[0];
  const std::string& est = arguments.inputs[1];
  std::optional<std::string> gt_times = arguments.gt_times, est_times = arguments.est_times;
  const bool gt_kitti = isKitti(gt), est_kitti = isKitti(est);
  if (gt_kitti && est_kitti) {
    if (!gt_times) gt_times = est_times;
    if (!est_times) est_times = gt_times;
  }
  const bool gt_indexed = gt_kitti && !gt_times, est_indexed = est_kitti && !est_times;
  if (gt_indexed != est_indexed) {
    throw engram::DataError((gt_indexed ? gt : est) +
                            " is a KITTI file stamped by line number and the other has times: "
                            "give it a times file (--gt-times / --est-times)");
  }
  return {readTrajectory(gt, gt_times), readTrajectory(est, est_times)};
}

engram::io::AssociationOptions association(const Arguments& arguments) {
  engram::io::AssociationOptions options;
  if (arguments.max_difference) options.max_difference = *arguments.max_difference;
  options.offset = arguments.offset;
  return options;
}

void printStatistics(const char* name, const engram::eval::ErrorStatistics& s, double factor,
                     const char* unit) {
  std::printf("%s: rmse %.6f %s, mean %.6f, median %.6f, std %.6f, min %.6f, max %.6f (%zu)\n",
              name, s.rmse * factor, unit, s.mean * factor, s.median * factor, s.std * factor,
              s.min * factor, s.max * factor, s.count);
}

// Numbers with the 9 significant digits the tool has always printed.
double significant(double value) { return engram_tools::roundedToSignificantDigits(value, 9); }

Json jsonStatistics(const engram::eval::ErrorStatistics& s) {
  Json json;
  json["count"] = s.count;
  json["rmse"] = significant(s.rmse);
  json["mean"] = significant(s.mean);
  json["median"] = significant(s.median);
  json["std"] = significant(s.std);
  json["min"] = significant(s.min);
  json["max"] = significant(s.max);
  return json;
}

void printJson(const Json& json) {
  std::printf("%s\n", engram_tools::formatJsonLine(json).c_str());
}

// The front laser lines of a log (a rear laser has a pose of its own).
std::vector<engram::io::CarmenLaser> frontLasers(const std::string& path) {
  engram::io::CarmenReadOptions options;
  options.skip_unknown_messages = true;
  std::vector<engram::io::CarmenLaser> lasers;
  for (engram::io::CarmenLaser& laser : engram::io::readCarmenLog(path, options).lasers) {
    if (laser.source != engram::io::CarmenLaser::Source::kRearLaser)
      lasers.push_back(std::move(laser));
  }
  return lasers;
}

// The corrected log's scans are those of the raw log (the same readings): each corrected laser
// line's index in the raw log's front laser lines, by its readings (the nearest in time among
// identical ones). The Intel log needs it: its clock repeats, 599 of the 910 corrected stamps
// have several raw scans within 0.05 s, so matching by stamp pairs a relation with the wrong
// scans.
std::vector<std::size_t> rawIndicesByReadings(const std::vector<engram::io::CarmenLaser>& corrected,
                                              const std::string& reference,
                                              const std::vector<engram::io::CarmenLaser>& raw,
                                              const std::string& raw_log) {
  std::map<std::vector<float>, std::vector<std::size_t>> by_readings;
  for (std::size_t k = 0; k < raw.size(); ++k) by_readings[raw[k].scan.ranges].push_back(k);
  std::vector<std::size_t> indices;
  for (std::size_t c = 0; c < corrected.size(); ++c) {
    const auto found = by_readings.find(corrected[c].scan.ranges);
    if (found == by_readings.end()) {
      throw engram::DataError(reference + ": laser line " + std::to_string(c + 1) + " (stamp " +
                              std::to_string(corrected[c].logger_stamp) +
                              "): its readings are not a scan of " + raw_log);
    }
    const double stamp = corrected[c].logger_stamp;
    indices.push_back(*std::min_element(
        found->second.begin(), found->second.end(), [&](std::size_t a, std::size_t b) {
          return std::abs(raw[a].logger_stamp - stamp) < std::abs(raw[b].logger_stamp - stamp);
        }));
  }
  return indices;
}

// EST holds one pose per laser line of the raw log: its poses are then stamped with the line's
// index, as the relations found in that log are.
void stampByLine(engram::io::Trajectory& estimate, const std::string& estimate_path,
                 std::size_t lines, const std::string& raw_log) {
  if (estimate.size() != lines) {
    throw engram::DataError(estimate_path + ": " + std::to_string(estimate.size()) +
                            " poses, violated: one per laser line of " + raw_log + " (" +
                            std::to_string(lines) + ")");
  }
  for (std::size_t k = 0; k < estimate.size(); ++k) estimate[k].stamp = static_cast<double>(k);
}

const char* clockName(engram::eval::LogClock clock) {
  switch (clock) {
    case engram::eval::LogClock::kIpc: return "ipc";
    case engram::eval::LogClock::kLogger: return "logger";
    case engram::eval::LogClock::kAuto: break;
  }
  return "auto";
}

// The relations of REL, stamped as the estimate is. `clock` is the clock they were matched on
// (the estimate's own when neither is a log with both).
struct ReferenceRelations {
  std::vector<engram::eval::Relation> relations;
  std::size_t total = 0;  // before those whose scans were not found
  std::string clock = "logger";
  double max_difference = 0.05;
  bool by_line = false;  // stamps are line numbers of a raw log
};

ReferenceRelations referenceRelations(const Arguments& arguments,
                                      engram::io::Trajectory& estimate) {
  const std::string& reference = arguments.inputs[0];
  const std::string& estimate_path = arguments.inputs[1];
  ReferenceRelations result;
  if (arguments.max_difference) result.max_difference = *arguments.max_difference;
  const auto relationsOf = [&](const engram::io::Trajectory& poses,
                               const engram::io::Trajectory& stamped) {
    if (!arguments.long_range) return engram::eval::consecutiveRelations(stamped);
    return engram::eval::relationsOfPairs(stamped, engram::eval::longRangePairs(poses));
  };
  if (isCarmenLog(reference)) {
    // A corrected log: its laser poses, on the logger clock in both of its stamps.
    if (arguments.clock != engram::eval::LogClock::kAuto &&
        arguments.clock != engram::eval::LogClock::kLogger) {
      throw engram_tools::UsageError("--clock: " + reference +
                                     " is a CARMEN log, whose relations are on the logger clock");
    }
    const std::vector<engram::io::CarmenLaser> corrected = frontLasers(reference);
    engram::io::Trajectory poses;
    for (const auto& laser : corrected) poses.push_back({laser.logger_stamp, laser.T_world_laser});
    if (!arguments.scans) {
      result.relations = relationsOf(poses, poses);
    } else {
      const std::vector<engram::io::CarmenLaser> raw = frontLasers(*arguments.scans);
      stampByLine(estimate, estimate_path, raw.size(), *arguments.scans);
      const std::vector<std::size_t> lines =
          rawIndicesByReadings(corrected, reference, raw, *arguments.scans);
      engram::io::Trajectory by_line = poses;
      for (std::size_t c = 0; c < lines.size(); ++c) by_line[c].stamp = double(lines[c]);
      result.relations = relationsOf(poses, by_line);
      result.max_difference = 0.5;  // the stamps are line numbers
      result.by_line = true;
    }
    result.total = result.relations.size();
    return result;
  }
  if (arguments.long_range) {
    throw engram_tools::UsageError("--long-range builds relations from a corrected log: " +
                                   reference + " is a relations file");
  }
  const std::vector<engram::eval::Relation> relations = engram::io::readRelations(reference);
  result.total = relations.size();
  // The log whose lines have both clocks: --scans, or EST itself.
  const std::optional<std::string> log =
      arguments.scans ? arguments.scans
                      : (isCarmenLog(estimate_path) ? std::optional<std::string>(estimate_path)
                                                    : std::nullopt);
  if (!log) {
    if (arguments.clock != engram::eval::LogClock::kAuto) {
      throw engram_tools::UsageError("--clock needs --scans RAW_LOG (or EST a CARMEN log): " +
                                     estimate_path + " has one clock, its own");
    }
    result.relations = relations;
    result.clock = "the estimate's";
    return result;
  }
  const std::vector<engram::io::CarmenLaser> raw = frontLasers(*log);
  std::vector<double> ipc, logger;
  for (const auto& laser : raw) {
    ipc.push_back(laser.stamp);
    logger.push_back(laser.logger_stamp);
  }
  const engram::eval::IndexedRelations indexed = engram::eval::indexRelationsByStamp(
      relations, ipc, logger, arguments.clock, result.max_difference);
  if (arguments.scans) {
    stampByLine(estimate, estimate_path, raw.size(), *log);
  } else {
    estimate.clear();  // EST is the log: its laser poses, one per line
    for (std::size_t k = 0; k < raw.size(); ++k)
      estimate.push_back({double(k), raw[k].T_world_laser});
  }
  result.relations = indexed.relations;
  result.clock = clockName(indexed.clock);
  result.max_difference = 0.5;  // the stamps are line numbers
  result.by_line = true;
  return result;
}

}  // namespace

void ate(const Arguments& arguments) {
  engram::eval::AteOptions options;
  options.association = association(arguments);
  options.align = arguments.align;
  options.with_scale = arguments.scale;
  const auto [truth, estimate] = readPair(arguments);
  const engram::eval::AteResult result =
      engram::eval::absoluteTrajectoryError(truth, estimate, options);
  if (arguments.json) {
    Json json;
    json["pairs"] = result.pairs.size();
    json["scale"] = significant(result.alignment.scale);
    json["translation_m"] = jsonStatistics(result.translation);
    return printJson(json);
  }
  std::printf("%zu of %zu ground-truth and %zu estimated poses associated\n", result.pairs.size(),
              truth.size(), estimate.size());
  if (arguments.scale) std::printf("scale %.6f\n", result.alignment.scale);
  printStatistics("absolute trajectory error", result.translation, 1.0, "m");
}

void rpe(const Arguments& arguments) {
  engram::eval::RpeOptions options;
  options.association = association(arguments);
  options.delta = arguments.delta;
  options.unit = arguments.unit;
  const auto [truth, estimate] = readPair(arguments);
  const engram::eval::RpeResult result = engram::eval::relativePoseError(truth, estimate, options);
  if (arguments.json) {
    Json json;
    json["pairs"] = result.pairs;
    json["translation_m"] = jsonStatistics(result.translation);
    json["rotation_rad"] = jsonStatistics(result.rotation);
    return printJson(json);
  }
  std::printf("%zu estimated poses with ground truth, %zu pairs %g %s apart\n", result.pairs,
              result.translation.count, arguments.delta,
              arguments.unit == engram::eval::DeltaUnit::kFrames    ? "frames"
              : arguments.unit == engram::eval::DeltaUnit::kSeconds ? "s"
                                                                    : "m");
  printStatistics("translation", result.translation, 1.0, "m");
  printStatistics("rotation", result.rotation, kDegreesPerRadian, "deg");
}

void kitti(const Arguments& arguments) {
  const engram::eval::KittiOdometryError result =
      engram::eval::kittiOdometryError(engram::io::readKittiTrajectory(arguments.inputs[0]),
                                       engram::io::readKittiTrajectory(arguments.inputs[1]));
  if (arguments.json) {
    Json json;
    json["segments"] = result.segments;
    json["translation_percent"] = significant(result.translation_percent);
    json["rotation_deg_per_m"] = significant(result.rotation_deg_per_m);
    return printJson(json);
  }
  std::printf("%zu segments of 100 to 800 m\n", result.segments);
  std::printf("translation error %.4f %%, rotation error %.6f deg/m\n", result.translation_percent,
              result.rotation_deg_per_m);
}

void relations(const Arguments& arguments) {
  const std::string& reference = arguments.inputs[0];
  engram::io::Trajectory estimate = readTrajectory(arguments.inputs[1], std::nullopt);
  const ReferenceRelations reference_relations = referenceRelations(arguments, estimate);
  engram::eval::RelationsOptions options;
  options.max_difference = reference_relations.max_difference;
  options.min_coverage = 0.0;  // checked below against all of REL's relations, naming the files
  engram::eval::RelationsResult result;
  const std::size_t total = reference_relations.total;
  const auto refuse = [&](std::size_t evaluated) {
    char coverage[64];
    std::snprintf(coverage, sizeof coverage, "%.1f %%",
                  total > 0 ? 100.0 * double(evaluated) / double(total) : 0.0);
    std::string where = reference + ": " + std::to_string(evaluated) + " of " +
                        std::to_string(total) + " relations (" + coverage + ") find both poses in " +
                        arguments.inputs[1] + " (" + reference_relations.clock + " clock";
    if (!reference_relations.by_line) {
      char ranges[256] = "";
      if (!reference_relations.relations.empty() && !estimate.empty()) {
        std::snprintf(ranges, sizeof ranges, "; relations at %.6f to %.6f, estimate at %.6f to %.6f",
                      reference_relations.relations.front().first_stamp,
                      reference_relations.relations.back().second_stamp, estimate.front().stamp,
                      estimate.back().stamp);
      }
      where += ranges;
    }
    throw engram::DataError(where +
                            "), violated: at least 95 %. The Freiburg benchmark's relations "
                            "files are on the ipc clock: give --scans RAW_LOG with EST one pose "
                            "per laser line of RAW_LOG (engram-map's laser_trajectory.txt)");
  };
  if (reference_relations.relations.empty()) refuse(0);
  try {
    result = engram::eval::evaluateRelations(reference_relations.relations, estimate, options);
  } catch (const engram::DataError&) {
    refuse(0);
  }
  if (double(result.evaluated) < 0.95 * double(total)) refuse(result.evaluated);
  result.relations = total;
  if (arguments.json) {
    Json json;
    json["relations"] = result.relations;
    json["evaluated"] = result.evaluated;
    json["clock"] = reference_relations.clock;
    json["translation_m"] = jsonStatistics(result.translation);
    json["rotation_rad"] = jsonStatistics(result.rotation);
    json["translation_squared_m2"] = jsonStatistics(result.translation_squared);
    json["rotation_squared_rad2"] = jsonStatistics(result.rotation_squared);
    return printJson(json);
  }
  std::printf("%zu of %zu %srelations evaluated (%s clock)\n", result.evaluated, result.relations,
              arguments.long_range ? "long-range " : "", reference_relations.clock.c_str());
  std::printf("translational error: %.6f +- %.6f m (max %.6f); squared %.6f +- %.6f m^2\n",
              result.translation.mean, result.translation.std, result.translation.max,
              result.translation_squared.mean, result.translation_squared.std);
  const double d = kDegreesPerRadian;
  std::printf("rotational error: %.6f +- %.6f deg (max %.6f); squared %.6f +- %.6f deg^2\n",
              result.rotation.mean * d, result.rotation.std * d, result.rotation.max * d,
              result.rotation_squared.mean * d * d, result.rotation_squared.std * d * d);
}

// A loop closure is false when it is off by more than these from the corrected poses (issue 19).
constexpr double kFalseTranslation = 0.3;
constexpr double kFalseRotation = 3.0 / kDegreesPerRadian;
// A node is placed from a corrected line at most this many laser lines away, by the wheels'
// motion between them (the Intel log's wheels err by 3.6 degrees per 0.7 m: beyond a few
// lines they would decide the verdict). Farther loop closures are counted, not judged.
constexpr std::size_t kMaxLinesFromCorrected = 2;

// The raw laser line of a map node: engram-map numbers a log's laser lines from 1 (frame_id).
std::size_t nodeLine(const engram::storage::SqliteStorage& storage, engram::NodeId node,
                     std::size_t lines, const std::string& database, const std::string& log) {
  const std::optional<engram::storage::NodeRecord> record = storage.loadNode(node);
  if (!record || record->frame_id < 1 || static_cast<std::size_t>(record->frame_id) > lines) {
    throw engram::DataError(database + ": node " + std::to_string(node) +
                            " is not a laser line of " + log);
  }
  return static_cast<std::size_t>(record->frame_id) - 1;
}

void loops(const Arguments& arguments) {
  engram::storage::SqliteStorageOptions storage_options;
  storage_options.read_only = true;
  const engram::storage::SqliteStorage storage(arguments.inputs[0], storage_options);
  const std::string& reference = arguments.inputs[1];
  const std::string raw_log = arguments.scans.value_or(reference);
  const std::vector<engram::io::CarmenLaser> raw = frontLasers(raw_log);
  const std::vector<engram::io::CarmenLaser> corrected = frontLasers(reference);
  const std::vector<std::size_t> lines = rawIndicesByReadings(corrected, reference, raw, raw_log);
  // The corrected robot pose of each raw line that the corrected log holds, by raw index, with
  // the raw line's laser mounting (the map's robot frame; some corrected logs write the laser
  // pose in both of their pose fields).
  std::map<std::size_t, engram::Transform> truth;
  for (std::size_t c = 0; c < lines.size(); ++c) {
    truth[lines[c]] = corrected[c].T_world_laser * raw[lines[c]].scan.T_robot_laser.inverse();
  }
  // A node's pose: between corrected lines, the nearest one's pose and the wheels' motion since
  // place it (the wheels err by millimetres over the fraction of a second between two lines).
  const auto lineOf = [&](engram::NodeId node) {
    return nodeLine(storage, node, raw.size(), arguments.inputs[0], raw_log);
  };
  const auto poseOf = [&](engram::NodeId node) -> std::optional<engram::Transform> {
    const std::size_t k = lineOf(node);
    auto after = truth.lower_bound(k);
    auto nearest = after;
    if (after == truth.end() || (after != truth.begin() && k - std::prev(after)->first <
                                                               after->first - k))
      nearest = std::prev(after);
    const std::size_t gap = nearest->first > k ? nearest->first - k : k - nearest->first;
    if (gap > kMaxLinesFromCorrected) return std::nullopt;
    return nearest->second * raw[nearest->first].T_odom_robot.inverse() * raw[k].T_odom_robot;
  };
  // The corrected poses of a building are one SLAM system's estimate, not a survey: where its
  // two visits of a place disagree by a few degrees, the two scans say which is right (on
  // mit-csail the scans align at the loop closure and not at the corrected poses). A second
  // verdict: the corrected relative pose refined by ICP on the two scans, within ICP's
  // default correction limits (0.2 m, 45 deg), so that the reference is corrected only
  // locally; a loop closure is false after refinement when it is off from the refined pose,
  // or when ICP does not converge from the corrected one.
  const auto refine = [&](engram::NodeId from, engram::NodeId to,
                         const engram::Transform& expected) {
    return engram::registration::registerScans2d(raw[lineOf(from)].scan, raw[lineOf(to)].scan,
                                                 expected, engram::registration::IcpOptions());
  };
  const auto isFalse = [](double translation_error, double rotation_error) {
    return translation_error > kFalseTranslation || rotation_error > kFalseRotation;
  };
  const engram::PoseGraph graph = engram::storage::loadStoredGraph(storage);
  struct Count {
    std::size_t all = 0, against_poses = 0, after_refinement = 0;
  };
  std::map<engram::LinkKind, Count> counts;
  std::vector<double> translation, rotation;
  std::vector<Json> false_links;
  std::size_t unjudged = 0;
  for (const engram::Link& link : graph.links) {
    if (link.kind == engram::LinkKind::kNeighbor || link.kind == engram::LinkKind::kMerged)
      continue;
    const std::optional<engram::Transform> from = poseOf(link.from), to = poseOf(link.to);
    if (!from || !to) {
      ++unjudged;
      continue;
    }
    const engram::Transform expected = from->inverse() * *to;
    const engram::Transform error = expected.inverse() * link.transform;
    translation.push_back(error.translation().norm());
    rotation.push_back(engram::rotationAngle(error));
    Count& count = counts[link.kind];
    ++count.all;
    if (!isFalse(translation.back(), rotation.back())) continue;
    ++count.against_poses;
    const engram::registration::RegistrationResult by_scans =
        refine(link.from, link.to, expected);
    const engram::Transform refined_error = by_scans.transform.inverse() * link.transform;
    const bool after_refinement =
        !by_scans.accepted() || isFalse(refined_error.translation().norm(),
                                        engram::rotationAngle(refined_error));
    count.after_refinement += after_refinement;
    Json entry = {{"from", link.from},
                  {"to", link.to},
                  {"kind", std::string(engram::toString(link.kind))},
                  {"translation_error_m", translation.back()},
                  {"rotation_error_rad", rotation.back()},
                  {"false_after_refinement", after_refinement},
                  {"refinement", std::string(engram::registration::toString(by_scans.status))}};
    if (by_scans.accepted()) {
      entry["refined_translation_error_m"] = refined_error.translation().norm();
      entry["refined_rotation_error_rad"] = engram::rotationAngle(refined_error);
    }
    false_links.push_back(std::move(entry));
  }
  Count total;
  for (const auto& [kind, count] : counts) {
    total.all += count.all;
    total.against_poses += count.against_poses;
    total.after_refinement += count.after_refinement;
  }
  if (arguments.json) {
    Json json;
    json["loop_closures"] = total.all;
    json["false"] = total.against_poses;
    json["false_after_refinement"] = total.after_refinement;
    for (const auto& [kind, count] : counts) {
      json[std::string(engram::toString(kind))] = {
          {"all", count.all},
          {"false", count.against_poses},
          {"false_after_refinement", count.after_refinement}};
    }
    json["unjudged"] = unjudged;
    json["false_links"] = false_links;
    return printJson(json);
  }
  std::printf("%zu loop closures judged, %zu false (off by more than %.1f m or %.0f deg from the "
              "corrected poses), %zu false after refinement (from the corrected relative pose "
              "refined by ICP on the two scans); %zu not judged (a node more than %zu laser "
              "lines from a corrected one)\n",
              total.all, total.against_poses, kFalseTranslation,
              kFalseRotation * kDegreesPerRadian, total.after_refinement, unjudged,
              kMaxLinesFromCorrected);
  for (const auto& [kind, count] : counts) {
    std::printf("  %s: %zu, %zu false, %zu after refinement\n",
                std::string(engram::toString(kind)).c_str(), count.all, count.against_poses,
                count.after_refinement);
  }
  if (!translation.empty()) {
    printStatistics("translation error", engram::eval::errorStatistics(translation), 1.0, "m");
    printStatistics("rotation error", engram::eval::errorStatistics(rotation), kDegreesPerRadian,
                    "deg");
  }
}

void lcd(const Arguments& arguments) {
  engram::io::LoopClosureGroundTruth truth =
      engram::io::readLoopClosureGroundTruth(arguments.inputs[0]);
  engram::storage::SqliteStorageOptions storage_options;
  storage_options.read_only = true;
  const engram::storage::SqliteStorage storage(arguments.inputs[1], storage_options);
  std::size_t unmapped = 0;
  const std::vector<engram::eval::FrameDetection> detections =
      engram::eval::detectionsFromStatistics(storage.statistics(), &unmapped);
  if (detections.size() > truth.frameCount()) {
    throw engram::DataError(arguments.inputs[1] + " holds " + std::to_string(detections.size()) +
                            " frames but the ground truth " + arguments.inputs[0] + " only " +
                            std::to_string(truth.frameCount()));
  }
  // A database of the first N frames of a run is scored on the first N frames of its ground
  // truth (e.g. two of the five simulated sessions).
  const std::size_t ground_truth_frames = truth.frameCount();
  if (detections.size() < ground_truth_frames) {
    const int n = static_cast<int>(detections.size());
    truth = engram::io::LoopClosureGroundTruth(truth.matrix()(cv::Rect(0, 0, n, n)).clone());
  }
  const engram::eval::LoopClosureScore score = engram::eval::scoreDetections(truth, detections);
  const engram::eval::PrecisionSweep sweep =
      engram::eval::bestRecallAtFullPrecision(truth, detections);
  if (arguments.json) {
    using engram_tools::roundedToDecimals;
    Json json;
    json["frames"] = score.frames;
    json["loop_frames"] = score.loop_frames;
    json["tp"] = score.true_positives;
    json["fp"] = score.false_positives;
    json["precision"] = roundedToDecimals(score.precision, 6);
    json["recall"] = roundedToDecimals(score.recall, 6);
    json["recall_at_100_precision"] = roundedToDecimals(sweep.score.recall, 6);
    json["threshold_at_100_precision"] = significant(sweep.threshold);
    json["unmapped"] = unmapped;
    return printJson(json);
  }
  std::printf("%zu frames (of %zu in the ground truth), %zu with a loop closure there\n",
              score.frames, ground_truth_frames, score.loop_frames);
  std::printf("accepted: %zu true, %zu false; precision %.2f %%, recall %.2f %%\n",
              score.true_positives, score.false_positives, 100.0 * score.precision,
              100.0 * score.recall);
  std::printf("recall at 100 %% precision %.2f %% (hypothesis threshold %.4f)\n",
              100.0 * sweep.score.recall, sweep.threshold);
  if (unmapped > 0)
    std::printf("%zu detections name nodes that no recorded frame created\n", unmapped);
}


}  // namespace eval_tool
