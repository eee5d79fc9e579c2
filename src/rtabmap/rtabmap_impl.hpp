// The state and the stages of Rtabmap::process (docs/architecture.md), shared by the files
// that implement them: rtabmap.cpp, scan_matching.cpp. Private to Rtabmap.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include "engram/rtabmap.hpp"
#include "local_map.hpp"

namespace engram {

class Stopwatch {
 public:
  double elapsedMs() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_)
        .count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

struct Rtabmap::Impl {
  Impl(const RtabmapOptions& opts, std::unique_ptr<storage::Storage> ltm);

  void resumeFilter();

  // The stages of process(), in order (docs/architecture.md).
  features::ImageFeatures extractFeatures(const SensorData& data, ProcessResult& result) const;
  memory::UpdateResult updateMemory(const SensorData& data, const features::ImageFeatures& features,
                                    ProcessResult& result);
  std::map<NodeId, double> computeLikelihood(NodeId query, ProcessResult& result) const;
  bool updatePosterior(const std::map<NodeId, double>& likelihood, ProcessResult& result);
  NodeId selectLoopHypothesis(NodeId query, bool detected, ProcessResult& result);
  std::optional<Link> verifyLoopClosure(const SensorData& data, const memory::UpdateResult& update,
                                        NodeId candidate, ProcessResult& result);
  void refineOdometry(const SensorData& data, const memory::UpdateResult& update,
                      ProcessResult& result);
  void optimizeLocalMap(const memory::UpdateResult& update, const std::optional<Link>& loop,
                        NodeId candidate, const SensorData& data, ProcessResult& result);
  void detectProximityLoopClosures(const SensorData& data, const memory::UpdateResult& update,
                                   ProcessResult& result);
  const LaserScan& scanOf(NodeId id);
  bool scanMatching() const;
  std::set<NodeId> localMapNodes(NodeId node) const;
  registration::NodeGeometry geometryOf(NodeId id, const SensorData& data,
                                        const memory::UpdateResult& update) const;
  void retrieveFromLongTermMemory(ProcessResult& result);
  void transferToLongTermMemory(double frame_time_ms, ProcessResult& result);
  void saveFrame(const SensorData& data, double frame_time_ms, ProcessResult& result);
  std::size_t localMapSize(NodeId node) const;
  LocalMapUpdate placeInLocalMap(NodeId node, const std::optional<Link>& loop,
                                 std::vector<Link>& retracted);
  registration::NodeGeometry storedGeometryOf(NodeId id) const;
  ProcessResult localize(const SensorData& data);
  std::map<NodeId, double> likelihoodOverWorkingMemory(
      const std::map<dictionary::WordId, int>& words, bool bad, std::size_t total_nodes) const;
  void finishFrame(double frame_time_ms, ProcessResult& result);

  RtabmapOptions options;
  std::unique_ptr<storage::Storage> storage;  // declared before memory: outlives it
  features::FeatureExtractor extractor;
  memory::Memory memory;
  loop::BayesFilter filter;
  std::unique_ptr<graph::Optimizer> optimizer;
  LocalMap local_map;
  std::size_t frames_processed = 0;
  std::int64_t frame_index = 0;  // over the whole database, for the statistics
  // The last frame's write, stored with the next frame's statistics (StageTimes::storage_ms).
  double previous_storage_ms = 0.0;
  double previous_hypothesis_value = 0.0;
  bool closed = false;
  // Localization mode: the optimised poses of every stored node, and the correction of the
  // odometry found by the last recognised place.
  bool localization = false;
  std::map<NodeId, double> mapping_posterior;  // the map's, while localizing
  double mapping_previous_hypothesis_value = 0.0;
  std::map<NodeId, Transform> map_poses;
  std::optional<Transform> localization_correction;
  // The laser scans of the nodes in RAM, for scan matching (icp_odometry_refinement,
  // proximity_loop_closures): the frame's own, else loaded from the storage once.
  std::map<NodeId, LaserScan> scans;
};

}  // namespace engram
