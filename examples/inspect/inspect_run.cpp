#include "inspect_run.hpp"

#include <engram/core/errors.hpp>
#include <engram/core/pose_graph.hpp>
#include <engram/io/carmen.hpp>
#include <engram/io/image_sequence.hpp>
#include <engram/io/loop_closure_ground_truth.hpp>
#include <engram/io/pose_graph_io.hpp>
#include <engram/io/trajectory_io.hpp>
#include <engram/io/tum_rgbd.hpp>
#include <engram/rtabmap.hpp>
#include <engram/storage/sqlite_storage.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace inspect_tool {

namespace fs = std::filesystem;

namespace {

double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

bool endsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Number of fields of the first data line: 8 = TUM, 12 = KITTI, anything else = not a trajectory.
std::size_t firstLineFieldCount(const fs::path& path) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::size_t count = 0;
    for (std::string field; fields >> field;) ++count;
    return count;
  }
  return 0;
}

void inspectPoseGraph(const fs::path& path) {
  const auto start = std::chrono::steady_clock::now();
  const engram::PoseGraph graph = engram::io::readPoseGraph(path.string());
  std::printf("pose graph  %-48s %s %6zu poses %6zu edges  chi2 %.6f  (%.0f ms)\n", path.c_str(),
              graph.dimension == engram::GraphDimension::k2D ? "2D" : "3D", graph.poses.size(),
              graph.links.size(), engram::chi2(graph), millisecondsSince(start));
}

void inspectCarmen(const fs::path& path) {
  const auto start = std::chrono::steady_clock::now();
  const engram::io::CarmenLog log = engram::io::readCarmenLog(path.string());
  const std::size_t beams = log.lasers.empty() ? 0 : log.lasers.front().scan.ranges.size();
  std::printf("laser log   %-48s %6zu scans x %zu beams, %zu odometry, %zu params  (%.0f ms)\n",
              path.c_str(), log.lasers.size(), beams, log.odometry.size(), log.params.size(),
              millisecondsSince(start));
}

void inspectTrajectory(const fs::path& path, std::size_t fields) {
  const bool kitti = fields == 12;
  const engram::io::Trajectory trajectory = kitti ? engram::io::readKittiTrajectory(path.string())
                                                  : engram::io::readTumTrajectory(path.string());
  double length = 0.0;
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    length += (trajectory[i].pose.translation() - trajectory[i - 1].pose.translation()).norm();
  }
  const double duration =
      trajectory.empty() ? 0.0 : trajectory.back().stamp - trajectory.front().stamp;
  std::printf("trajectory  %-48s %s %6zu poses, %.1f %s, length %.1f m\n", path.c_str(),
              kitti ? "KITTI" : "TUM", trajectory.size(), duration, kitti ? "frames" : "s", length);
}

void inspectGroundTruth(const fs::path& path) {
  const engram::io::LoopClosureGroundTruth truth =
      engram::io::readLoopClosureGroundTruth(path.string());
  std::printf("lcd truth   %-48s %zux%zu, %zu frames close a loop\n", path.c_str(),
              truth.frameCount(), truth.frameCount(), truth.framesWithLoopClosure());
}

void inspectImages(const fs::path& folder, const Settings& settings) {
  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<engram::io::ImageSource> source = engram::io::openImageFolder(folder.string());
  engram::Rtabmap rtabmap;
  std::size_t frames = 0;
  cv::Size size;
  while (std::optional<engram::SensorData> frame = source->next()) {
    ++frames;
    size = frame->image.size();
    if (settings.process) rtabmap.process(*frame);
  }
  std::printf("images      %-48s %6zu frames %dx%d", folder.c_str(), frames, size.width,
              size.height);
  if (settings.process) std::printf(" -> Rtabmap::process: %zu frames", rtabmap.framesProcessed());
  std::printf("  (%.0f ms)\n", millisecondsSince(start));
}

void inspectRgbd(const fs::path& folder) {
  const engram::io::TumRgbdDataset dataset(folder.string());
  std::size_t with_depth = 0, with_truth = 0;
  for (const auto& entry : dataset.entries()) {
    with_depth += entry.depth_file ? 1 : 0;
    with_truth += entry.ground_truth ? 1 : 0;
  }
  std::printf("rgb-d       %-48s %6zu frames, %zu with depth, %zu with ground truth\n",
              folder.c_str(), dataset.size(), with_depth, with_truth);
}

// An Engram database, opened read-only: what the map holds and what its frames did.
void inspectDatabase(const fs::path& file) {
  engram::storage::SqliteStorageOptions options;
  options.read_only = true;
  const engram::storage::SqliteStorage database(file.string(), options);
  using engram::storage::MemoryLocation;
  const std::vector<engram::storage::FrameStatistics> frames = database.statistics();
  std::size_t loop_closures = 0;
  double total_ms = 0.0;
  double max_ms = 0.0;
  for (const engram::storage::FrameStatistics& frame : frames) {
    loop_closures += frame.loop_closure_id != engram::kInvalidNodeId;
    total_ms += frame.total_ms;
    max_ms = std::max(max_ms, frame.total_ms);
  }
  std::printf(
      "database    %-48s schema %d, %zu sessions, "
      "%lld nodes (WM %zu, STM %zu, LTM %zu), %lld words\n",
      file.string().c_str(), database.schemaVersion(), database.sessions().size(),
      static_cast<long long>(database.nodeCount()),
      database.nodesIn(MemoryLocation::kWorking).size(),
      database.nodesIn(MemoryLocation::kShortTerm).size(),
      database.nodesIn(MemoryLocation::kLongTerm).size(),
      static_cast<long long>(database.wordCount()));
  if (frames.empty()) return;
  std::printf("            %-48s %zu frames, %zu loop closures, %.1f ms mean, %.1f ms max\n", "",
              frames.size(), loop_closures, total_ms / static_cast<double>(frames.size()), max_ms);
}

// A folder: a TUM RGB-D layout, an image sequence, or a container searched recursively.
// A folder with sub-folders is a container even when it holds images too (e.g. a ground-truth
// image next to the folder of frames).
void inspectFolder(const fs::path& folder, Settings& settings) {
  if (fs::exists(folder / "rgb.txt")) return inspectRgbd(folder);
  std::vector<fs::path> children;
  bool has_subfolder = false;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    children.push_back(entry.path());
    has_subfolder = has_subfolder || entry.is_directory();
  }
  if (!has_subfolder && !engram::io::listImagesInNaturalOrder(folder.string()).empty()) {
    return inspectImages(folder, settings);
  }
  std::sort(children.begin(), children.end());
  for (const fs::path& child : children) inspect(child, settings);
}

void inspectFile(const fs::path& file) {
  const std::string name = file.filename().string();
  if (endsWith(name, ".g2o") || endsWith(name, ".graph")) return inspectPoseGraph(file);
  for (const char* suffix : {".clf", ".clf.gz", ".clf.bz2", ".log", ".log.gz", ".log.bz2"}) {
    if (endsWith(name, suffix)) return inspectCarmen(file);
  }
  if (name.find("_GT.") != std::string::npos) return inspectGroundTruth(file);
  if (endsWith(name, ".db")) return inspectDatabase(file);
  if (endsWith(name, ".txt")) {
    const std::size_t fields = firstLineFieldCount(file);
    if (fields == 8 || fields == 12) return inspectTrajectory(file, fields);
  }
}

}  // namespace

void inspect(const fs::path& path, Settings& settings) {
  try {
    if (fs::is_directory(path)) {
      inspectFolder(path, settings);
    } else if (fs::exists(path)) {
      inspectFile(path);
    } else {
      throw engram::IoError(path.string(), "no such file or folder");
    }
  } catch (const engram::Error& error) {
    ++settings.failures;
    std::fprintf(stderr, "error: %s\n", error.what());
  }
}

}  // namespace inspect_tool
