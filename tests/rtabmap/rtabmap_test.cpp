// Unit tests of the engram::Rtabmap facade (engram/rtabmap.hpp).
#include "engram/rtabmap.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/stage_times.hpp"
#include "engram/storage/async_storage.hpp"
#include "engram/storage/sqlite_storage.hpp"
#include "test_data.hpp"

namespace engram {
namespace {

// A minimal valid frame: a grey image and nothing else.
SensorData makeFrame(std::int64_t id) {
  SensorData data;
  data.id = id;
  data.stamp = 0.1 * static_cast<double>(id);
  data.image = cv::Mat(48, 64, CV_8UC1, cv::Scalar(static_cast<double>(id % 256)));
  return data;
}

// A frame that fails SensorData::validate(): depth not the size of the image.
SensorData makeInconsistentFrame(std::int64_t id) {
  SensorData data = makeFrame(id);
  data.depth = cv::Mat(24, 32, CV_16UC1, cv::Scalar(1000));
  CameraModel camera;
  camera.fx = camera.fy = 50.0;
  camera.cx = 31.5;
  camera.cy = 23.5;
  camera.image_size = cv::Size(64, 48);
  data.camera = camera;
  return data;
}

// Expects process() to throw DataError whose message contains each of `parts`.
void expectRejected(Rtabmap& rtabmap, const SensorData& data, std::initializer_list<const char*> parts) {
  try {
    rtabmap.process(data);
    ADD_FAILURE() << "frame " << data.id << " was accepted";
  } catch (const DataError& error) {
    const std::string what = error.what();
    for (const char* part : parts) {
      EXPECT_NE(what.find(part), std::string::npos) << "missing \"" << part << "\" in: " << what;
    }
  }
}

TEST(RtabmapOptions, DefaultsAreValid) {
  const std::optional<std::string> error = RtabmapOptions{}.validate();
  EXPECT_FALSE(error.has_value()) << *error;
  EXPECT_NO_THROW(Rtabmap{});
  EXPECT_NO_THROW(Rtabmap{RtabmapOptions{}});
}

TEST(Rtabmap, StartsWithNoFrames) {
  const Rtabmap rtabmap;
  EXPECT_EQ(rtabmap.framesProcessed(), 0U);
  EXPECT_FALSE(rtabmap.options().validate().has_value());
}

TEST(Rtabmap, ProcessCountsFrames) {
  Rtabmap rtabmap;
  for (std::int64_t id = 1; id <= 5; ++id) {
    const ProcessResult result = rtabmap.process(makeFrame(id));
    EXPECT_EQ(result.frames_processed, static_cast<std::size_t>(id));
    EXPECT_EQ(result.loop_closure_id, kInvalidNodeId);
    EXPECT_GE(result.times.total_ms, 0.0);
    EXPECT_EQ(rtabmap.framesProcessed(), static_cast<std::size_t>(id));
  }
}

TEST(Rtabmap, AcceptsAConsistentRgbdFrame) {
  Rtabmap rtabmap;
  SensorData data = makeInconsistentFrame(3);
  data.depth = cv::Mat(48, 64, CV_16UC1, cv::Scalar(1000));
  ASSERT_FALSE(data.validate().has_value()) << *data.validate();
  EXPECT_EQ(rtabmap.process(data).frames_processed, 1U);
}

TEST(Rtabmap, RejectsAnInvalidFrameNamingIt) {
  Rtabmap rtabmap;
  rtabmap.process(makeFrame(1));
  expectRejected(rtabmap, makeInconsistentFrame(42), {"frame 42", "depth size"});
  EXPECT_THROW(rtabmap.process(makeInconsistentFrame(43)), DataError);
  EXPECT_THROW(rtabmap.process(makeInconsistentFrame(44)), Error) << "DataError is an engram::Error";
}

TEST(Rtabmap, InvalidFrameDoesNotChangeTheCount) {
  Rtabmap rtabmap;
  rtabmap.process(makeFrame(1));
  rtabmap.process(makeFrame(2));
  EXPECT_THROW(rtabmap.process(makeInconsistentFrame(3)), DataError);
  EXPECT_EQ(rtabmap.framesProcessed(), 2U);
  SensorData negative = makeFrame(4);
  negative.id = -4;
  EXPECT_THROW(rtabmap.process(negative), DataError);
  EXPECT_EQ(rtabmap.framesProcessed(), 2U);
  // Processing continues normally afterwards.
  EXPECT_EQ(rtabmap.process(makeFrame(5)).frames_processed, 3U);
  EXPECT_EQ(rtabmap.framesProcessed(), 3U);
}

TEST(Rtabmap, RejectsAFrameWithoutImage) {
  Rtabmap rtabmap;
  SensorData data = makeFrame(7);
  data.image.release();
  ASSERT_FALSE(data.validate().has_value()) << "consistent, but without an image";
  expectRejected(rtabmap, data, {"frame 7", "image"});
  EXPECT_EQ(rtabmap.framesProcessed(), 0U);

  SensorData laser_only;
  laser_only.id = 8;
  laser_only.scan.points = {Eigen::Vector2f(1.0F, 0.0F)};
  expectRejected(rtabmap, laser_only, {"frame 8", "image"});
  EXPECT_EQ(rtabmap.framesProcessed(), 0U);
}

TEST(Rtabmap, MoveConstructionKeepsTheCount) {
  static_assert(std::is_nothrow_move_constructible_v<Rtabmap>);
  static_assert(std::is_nothrow_move_assignable_v<Rtabmap>);
  static_assert(!std::is_copy_constructible_v<Rtabmap>);
  Rtabmap original;
  original.process(makeFrame(1));
  original.process(makeFrame(2));
  Rtabmap moved(std::move(original));
  EXPECT_EQ(moved.framesProcessed(), 2U);
  EXPECT_EQ(moved.process(makeFrame(3)).frames_processed, 3U);
}

TEST(Rtabmap, MoveAssignmentKeepsTheCount) {
  Rtabmap source;
  source.process(makeFrame(1));
  source.process(makeFrame(2));
  source.process(makeFrame(3));
  Rtabmap target;
  target.process(makeFrame(10));
  target = std::move(source);
  EXPECT_EQ(target.framesProcessed(), 3U);
  EXPECT_EQ(target.process(makeFrame(4)).frames_processed, 4U);
}

TEST(Rtabmap, EveryFrameIsWrittenToTheLongTermMemory) {
  Rtabmap rtabmap;
  for (int i = 1; i <= 3; ++i) rtabmap.process(makeFrame(i));
  const std::vector<storage::FrameStatistics> statistics = rtabmap.storage().statistics();
  ASSERT_EQ(statistics.size(), 3U);
  EXPECT_EQ(statistics[2].frame_index, 3);
  EXPECT_EQ(statistics[2].frame_id, 3);
  EXPECT_GE(statistics[2].total_ms, 0.0);
  EXPECT_EQ(rtabmap.storage().describe(), "memory");
}

// The stored row carries every stage time of the frame's result (engram/core/stage_times.hpp),
// but storage_ms, which is the previous frame's write (a row cannot time its own write).
TEST(Rtabmap, EveryStageTimeIsStoredWithTheFrame) {
  Rtabmap rtabmap;
  std::vector<ProcessResult> results;
  for (int i = 1; i <= 3; ++i) results.push_back(rtabmap.process(makeFrame(i)));
  const std::vector<storage::FrameStatistics> statistics = rtabmap.storage().statistics();
  ASSERT_EQ(statistics.size(), 3U);
  for (std::size_t frame = 0; frame < 3; ++frame) {
    for (const Stage& stage : kStages) {
      const double expected = stage.time == &StageTimes::storage_ms
                                  ? (frame == 0 ? 0.0 : results[frame - 1].times.storage_ms)
                                  : results[frame].times.*stage.time;
      EXPECT_EQ(statistics[frame].*stage.time, expected) << "frame " << frame << " " << stage.name;
    }
    // The row's total stops at the write; the result's includes it.
    EXPECT_LE(statistics[frame].total_ms, results[frame].times.total_ms) << frame;
  }
}

TEST(Rtabmap, ProcessAfterCloseIsALogicErrorAndCloseIsIdempotent) {
  Rtabmap rtabmap;
  rtabmap.process(makeFrame(1));
  rtabmap.close();
  rtabmap.close();
  EXPECT_TRUE(rtabmap.isClosed());
  EXPECT_THROW(rtabmap.process(makeFrame(2)), LogicError);
  EXPECT_THROW(rtabmap.startNewSession(), LogicError);
  EXPECT_EQ(rtabmap.storage().statistics().size(), 1U);  // still readable
}

TEST(Rtabmap, StartNewSessionTakesTheNextMapId) {
  Rtabmap rtabmap;
  EXPECT_EQ(rtabmap.process(makeFrame(1)).map_id, 0);
  rtabmap.startNewSession();
  EXPECT_EQ(rtabmap.process(makeFrame(2)).map_id, 1);
  rtabmap.startNewSession();
  rtabmap.startNewSession();  // An empty session is not started twice.
  EXPECT_EQ(rtabmap.process(makeFrame(3)).map_id, 2);
  EXPECT_EQ(rtabmap.storage().sessions().size(), 3U);
}

TEST(Rtabmap, RefusesANullOrReadOnlyLongTermMemory) {
  EXPECT_THROW(Rtabmap(RtabmapOptions{}, nullptr), LogicError);
  const testing::TemporaryDirectory folder;
  const std::string path = folder.file("map.db");
  { storage::SqliteStorage create(path); }
  storage::SqliteStorageOptions read_only;
  read_only.read_only = true;
  EXPECT_THROW(Rtabmap(RtabmapOptions{}, std::make_unique<storage::SqliteStorage>(path, read_only)),
               LogicError);
}

TEST(Rtabmap, WritesThroughAnAsynchronousStorage) {
  const testing::TemporaryDirectory folder;
  RtabmapOptions options;
  options.storage.database_path = folder.file("map.db");
  options.storage.async_writes = true;
  {
    Rtabmap rtabmap(options);
    for (int i = 1; i <= 4; ++i) rtabmap.process(makeFrame(i));
  }
  const storage::SqliteStorage stored(options.storage.database_path);
  EXPECT_EQ(stored.statistics().size(), 4U);
  EXPECT_TRUE(stored.resumeState().has_value());
}

TEST(Rtabmap, AMissingDatabaseFolderIsAnIoErrorNamingThePath) {
  RtabmapOptions options;
  options.storage.database_path = "/nonexistent-folder-for-engram/map.db";
  try {
    Rtabmap rtabmap(options);
    FAIL() << "no error";
  } catch (const IoError& error) {
    EXPECT_NE(std::string(error.what()).find("/nonexistent-folder-for-engram/map.db"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace engram
