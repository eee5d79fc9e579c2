// Every reader of the io module fed mutated copies of real files (truncated, bytes flipped,
// lines broken) and files of the other formats: each call must either succeed or throw an
// engram::Error, never crash or throw anything else. Run under ASan/UBSan in CI.
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "engram/core/errors.hpp"
#include "engram/io/carmen.hpp"
#include "engram/io/image_sequence.hpp"
#include "engram/io/loop_closure_ground_truth.hpp"
#include "engram/io/point_cloud_io.hpp"
#include "engram/io/pose_graph_io.hpp"
#include "engram/io/trajectory_io.hpp"
#include "mutation.hpp"
#include "test_data.hpp"

namespace engram::io {
namespace {

struct Reader {
  const char* name;
  std::function<void(const std::string&)> read;
};

const std::vector<Reader>& allReaders() {
  static const std::vector<Reader> readers = {
      {"readPoseGraph(g2o)", [](const std::string& p) { readPoseGraph(p, PoseGraphFormat::kG2o); }},
      {"readPoseGraph(toro)", [](const std::string& p) { readPoseGraph(p, PoseGraphFormat::kToro); }},
      {"readTumTrajectory", [](const std::string& p) { readTumTrajectory(p); }},
      {"readKittiTrajectory", [](const std::string& p) { readKittiTrajectory(p); }},
      {"readCarmenLog", [](const std::string& p) { readCarmenLog(p); }},
      {"readLoopClosureGroundTruth", [](const std::string& p) { readLoopClosureGroundTruth(p); }},
      {"readPly", [](const std::string& p) { readPly(p); }},
  };
  return readers;
}

// Runs `read` on `path`; a failure other than engram::Error is a test failure. Returns true
// when the reader threw an engram::Error.
bool readRejectsOrSucceeds(const Reader& reader, const std::filesystem::path& path) {
  try {
    reader.read(path.string());
    return false;
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find(path.filename().string()), std::string::npos)
        << reader.name << ": the message does not name the file: " << error.what();
    return true;
  } catch (const std::exception& error) {
    ADD_FAILURE() << reader.name << " threw a non-engram exception on " << path << ": " << error.what();
  } catch (...) {
    ADD_FAILURE() << reader.name << " threw a non-exception on " << path;
  }
  return true;
}

TEST(Mutation, PoseGraphReadersRejectBrokenLinesWithParseErrors) {
  ENGRAM_REQUIRE_DATA(folder, "posegraphs");
  testing::TemporaryDirectory output;
  for (const char* file : {"intel.g2o", "sphere2500.g2o", "w100.graph", "FR079_P_toro.graph"}) {
    SCOPED_TRACE(file);
    for (std::size_t line : {0U, 57U, 1000U}) {
      for (const std::filesystem::path& mutated :
           testing::writeTextLineMutations(folder / file, output.path(), line)) {
        const std::string stem = mutated.stem().string();
        try {
          readPoseGraph(mutated.string());
          // Each mutation breaks a fixed field count, a number or the tag: none may be accepted.
          ADD_FAILURE() << "accepted " << stem;
        } catch (const ParseError& error) {
          EXPECT_NE(std::string(error.what()).find(mutated.filename().string() + ":"), std::string::npos)
              << error.what();
        }
      }
    }
  }
}

TEST(Mutation, PoseGraphReaderSurvivesTruncationAndByteFlips) {
  ENGRAM_REQUIRE_DATA(folder, "posegraphs");
  testing::TemporaryDirectory output;
  for (const char* file : {"MIT.g2o", "tinyGrid3D.g2o", "w100.graph"}) {
    for (const std::filesystem::path& mutated :
         testing::writeMutatedCopies(folder / file, output.path(), 8, 6, 1234)) {
      readRejectsOrSucceeds(allReaders()[file[0] == 'w' ? 1 : 0], mutated);
    }
  }
}

TEST(Mutation, EveryReaderSurvivesMutatedCopiesOfEveryKindOfRealFile) {
  ENGRAM_REQUIRE_DATA(data, "posegraphs");
  const std::vector<std::string> sources = {
      "posegraphs/tinyGrid3D.g2o",
      "posegraphs/w100.graph",
      "trajectories/freiburg1_xyz-ORB_kf_mono.txt",
      "laser/corrected/intel-corrected.log.gz",
      "lcd/rtabmap_samples/samples_GT.bmp",
      "lcd/rtabmap_samples/samples/1.jpg",
  };
  testing::TemporaryDirectory output;
  std::uint32_t seed = 7;
  for (const std::string& source : sources) {
    const std::filesystem::path path = testing::dataFile(source);
    if (path.empty()) continue;
    SCOPED_TRACE(source);
    std::vector<std::filesystem::path> inputs = testing::writeMutatedCopies(path, output.path(), 3, 5, seed++);
    inputs.push_back(path);  // The unmodified file, fed to the readers of the other formats.
    for (const std::filesystem::path& input : inputs) {
      for (const Reader& reader : allReaders()) readRejectsOrSucceeds(reader, input);
    }
  }
}

TEST(Mutation, ReadersRejectFilesOfAnotherFormat) {
  ENGRAM_REQUIRE_DATA(ground_truth, "lcd/rtabmap_samples/samples_GT.bmp");
  ENGRAM_REQUIRE_DATA(graph, "posegraphs/tinyGrid3D.g2o");
  // A binary image is no text format, and a pose graph is no image or CARMEN log.
  for (const char* name : {"readPoseGraph(g2o)", "readTumTrajectory", "readKittiTrajectory", "readCarmenLog"}) {
    for (const Reader& reader : allReaders()) {
      if (std::string(reader.name) == name) {
        EXPECT_TRUE(readRejectsOrSucceeds(reader, ground_truth)) << name;
      }
    }
  }
  for (const Reader& reader : allReaders()) {
    const std::string name = reader.name;
    if (name == "readLoopClosureGroundTruth" || name == "readCarmenLog" || name == "readPly" ||
        name == "readTumTrajectory") {
      EXPECT_TRUE(readRejectsOrSucceeds(reader, graph)) << name;
    }
  }
}

}  // namespace
}  // namespace engram::io
