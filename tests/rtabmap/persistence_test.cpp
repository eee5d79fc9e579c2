// A map in an SQLite database, end to end on the real samples (lcd/rtabmap_samples): closing
// and reopening changes nothing but the map id, and a mapping process killed with SIGKILL
// leaves every frame it finished in the database, consistent.
#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "engram/io/image_sequence.hpp"
#include "engram/rtabmap.hpp"
#include "engram/storage/sqlite_storage.hpp"
#include "test_data.hpp"

extern char** environ;

namespace engram {
namespace {

std::vector<SensorData> readFrames(const std::filesystem::path& folder) {
  const std::unique_ptr<io::ImageSource> source = io::openImageFolder(folder.string());
  std::vector<SensorData> frames;
  while (std::optional<SensorData> data = source->next()) frames.push_back(std::move(*data));
  return frames;
}

// Exact nearest words, so that a dictionary restored into a fresh index quantises exactly as
// the one that grew frame by frame (an approximate kd-forest depends on its build history);
// 150 features per image keep the exhaustive search short.
RtabmapOptions exactOptions() {
  RtabmapOptions options;
  options.dictionary.strategy = dictionary::NearestNeighborStrategy::kBruteForce;
  options.features.max_features = 150;
  return options;
}

struct MemorySnapshot {
  std::vector<NodeId> working;
  std::map<NodeId, int> weights;
  std::size_t dictionary_size = 0;
};

MemorySnapshot snapshot(const memory::Memory& memory, bool flush_stm) {
  MemorySnapshot result;
  result.working = memory.workingMemory();
  if (flush_stm) {
    for (NodeId id : memory.shortTermMemory()) result.working.push_back(id);
  }
  for (NodeId id : result.working) result.weights[id] = memory.node(id)->weight;
  result.dictionary_size = memory.dictionary().size();
  return result;
}

// Runs the frames once without interruption (a new session at kSplit) and once closed and
// reopened at kSplit, and compares every frame's decisions.
void expectReopenedRunEqualsUninterruptedRun(const std::vector<SensorData>& frames,
                                             const RtabmapOptions& options) {
  constexpr std::size_t kSplit = 40;

  // Uninterrupted, in RAM, with the new session a reopened database starts.
  std::vector<ProcessResult> uninterrupted;
  MemorySnapshot at_split;
  {
    Rtabmap rtabmap(options);
    for (std::size_t i = 0; i < kSplit; ++i) uninterrupted.push_back(rtabmap.process(frames[i]));
    at_split = snapshot(rtabmap.memory(), true);
    rtabmap.startNewSession();
    for (std::size_t i = kSplit; i < frames.size(); ++i) uninterrupted.push_back(rtabmap.process(frames[i]));
  }

  const testing::TemporaryDirectory folder;
  RtabmapOptions stored = options;
  stored.storage.database_path = folder.file("map.db");
  std::vector<ProcessResult> reopened;
  {
    Rtabmap rtabmap(stored);
    for (std::size_t i = 0; i < kSplit; ++i) reopened.push_back(rtabmap.process(frames[i]));
  }  // The destructor closes the map.
  {
    Rtabmap rtabmap(stored);
    EXPECT_EQ(rtabmap.mapId(), 1);
    EXPECT_TRUE(rtabmap.memory().resumed());
    const MemorySnapshot restored = snapshot(rtabmap.memory(), false);
    EXPECT_EQ(restored.working, at_split.working);
    EXPECT_EQ(restored.weights, at_split.weights);
    EXPECT_EQ(restored.dictionary_size, at_split.dictionary_size);
    for (std::size_t i = kSplit; i < frames.size(); ++i) reopened.push_back(rtabmap.process(frames[i]));
    EXPECT_EQ(rtabmap.storage().sessions().size(), 2U);
  }

  ASSERT_EQ(reopened.size(), uninterrupted.size());
  std::size_t loop_closures = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    SCOPED_TRACE("frame " + std::to_string(i + 1));
    EXPECT_EQ(reopened[i].node_id, uninterrupted[i].node_id);
    EXPECT_EQ(reopened[i].map_id, uninterrupted[i].map_id);
    EXPECT_EQ(reopened[i].hypothesis_id, uninterrupted[i].hypothesis_id);
    EXPECT_EQ(reopened[i].hypothesis_value, uninterrupted[i].hypothesis_value);
    EXPECT_EQ(reopened[i].loop_closure_id, uninterrupted[i].loop_closure_id);
    EXPECT_EQ(reopened[i].working_memory_size, uninterrupted[i].working_memory_size);
    EXPECT_EQ(reopened[i].dictionary_size, uninterrupted[i].dictionary_size);
    loop_closures += i >= kSplit && reopened[i].loop_closure_id != kInvalidNodeId;
  }
  // The comparison means something only if the second half closes loops into the first.
  EXPECT_GT(loop_closures, 10U);
}

TEST(Persistence, AReopenedMapContinuesAsIfTheProcessHadNeverStopped) {
  ENGRAM_REQUIRE_DATA(samples, "lcd/rtabmap_samples/samples");
  const std::vector<SensorData> frames = readFrames(samples);
  ASSERT_EQ(frames.size(), 84U);
  expectReopenedRunEqualsUninterruptedRun(frames, exactOptions());
}

// With a WM budget, nodes go to LTM and come back on both sides of the reopening.
TEST(Persistence, AReopenedMapWithTransfersAndRetrievalsContinuesTheSame) {
  ENGRAM_REQUIRE_DATA(samples, "lcd/rtabmap_samples/samples");
  const std::vector<SensorData> frames = readFrames(samples);
  RtabmapOptions options = exactOptions();
  options.memory.working_memory_budget = 20;
  expectReopenedRunEqualsUninterruptedRun(frames, options);
  // And the storage did hold nodes in LTM and bring some back.
  const testing::TemporaryDirectory folder;
  options.storage.database_path = folder.file("count.db");
  std::size_t retrieved = 0;
  std::size_t transferred = 0;
  Rtabmap rtabmap(options);
  for (const SensorData& frame : frames) {
    const ProcessResult result = rtabmap.process(frame);
    retrieved += result.retrieved.size();
    transferred += result.transferred.size();
  }
  EXPECT_GT(transferred, 30U);
  EXPECT_GT(retrieved, 5U);
}

// Reads "done N" lines of the child until N reaches `frames`; returns the last N read.
std::size_t waitForFrames(std::FILE* child_output, std::size_t frames) {
  char line[128];
  std::size_t done = 0;
  while (done < frames && std::fgets(line, sizeof line, child_output) != nullptr) {
    unsigned long value = 0;
    if (std::sscanf(line, "done %lu", &value) == 1) done = value;
  }
  return done;
}

TEST(Persistence, AMappingProcessKilledMidRunLeavesEveryFinishedFrameConsistent) {
  ENGRAM_REQUIRE_DATA(samples, "lcd/rtabmap_samples/samples");
  const testing::TemporaryDirectory folder;
  const std::string database = folder.file("crash.db");

  int pipe_ends[2];
  ASSERT_EQ(pipe(pipe_ends), 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_ends[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipe_ends[0]);
  std::string program = ENGRAM_CRASH_WRITER;
  std::string samples_path = samples.string();
  char* arguments[] = {program.data(), const_cast<char*>(database.c_str()), samples_path.data(), nullptr};
  pid_t child = 0;
  ASSERT_EQ(posix_spawn(&child, program.c_str(), &actions, nullptr, arguments, environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_ends[1]);
  std::FILE* output = fdopen(pipe_ends[0], "r");
  ASSERT_NE(output, nullptr);
  // 100 frames: past the first pass, with transfers to LTM (WM budget 20) every frame.
  const std::size_t done = waitForFrames(output, 100);
  kill(child, SIGKILL);  // In the middle of frame done + 1.
  int status = 0;
  waitpid(child, &status, 0);
  std::fclose(output);
  ASSERT_EQ(done, 100U) << "the writer stopped early";
  ASSERT_TRUE(WIFSIGNALED(status));

  const storage::SqliteStorage storage(database);  // recovers the WAL
  const std::vector<storage::FrameStatistics> statistics = storage.statistics();
  ASSERT_GE(statistics.size(), done);
  ASSERT_LE(statistics.size(), done + 1);  // The frame in flight: all of it or nothing.
  for (std::size_t i = 0; i < statistics.size(); ++i) {
    EXPECT_EQ(statistics[i].frame_index, static_cast<std::int64_t>(i + 1));
    EXPECT_TRUE(storage.loadNode(statistics[i].node_id)) << "frame " << i + 1;
  }
  // Ids are dense (a merged frame takes none): every node up to the largest is there, whole.
  std::size_t in_memory = 0;
  for (NodeId id = 1; id <= storage.maxNodeId(); ++id) {
    SCOPED_TRACE("node " + std::to_string(id));
    const std::optional<storage::NodeRecord> node = storage.loadNode(id);
    ASSERT_TRUE(node);
    EXPECT_EQ(node->validate(), std::nullopt);
    const std::set<storage::WordId> words(node->words.begin(), node->words.end());
    EXPECT_EQ(storage.loadWords({words.begin(), words.end()}).size(), words.size());
    for (const Link& link : storage.loadLinks(id)) EXPECT_TRUE(storage.loadNode(link.to));
    const std::optional<SensorData> data = storage.loadSensorData(id);
    ASSERT_TRUE(data);
    EXPECT_FALSE(data->image.empty());
    in_memory += node->location != storage::MemoryLocation::kLongTerm;
  }
  EXPECT_EQ(storage.nodeCount(), storage.maxNodeId());
  EXPECT_EQ(storage.nodesIn(storage::MemoryLocation::kLongTerm).size() + in_memory,
            static_cast<std::size_t>(storage.nodeCount()));
  EXPECT_GT(storage.nodesIn(storage::MemoryLocation::kLongTerm).size(), 0U);

  // And the map goes on from there.
  RtabmapOptions options;
  options.storage.database_path = database;
  Rtabmap rtabmap(options);
  EXPECT_EQ(rtabmap.mapId(), 1);
  const std::vector<SensorData> frames = readFrames(samples);
  for (std::size_t i = 0; i < 5; ++i) EXPECT_NO_THROW(rtabmap.process(frames[i]));
}

}  // namespace
}  // namespace engram
