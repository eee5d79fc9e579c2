// Online SLAM through Rtabmap::process on simulated sessions: bad frames are refused with the
// database unchanged, an odometry reset or a reopened database starts the next map, and a loop
// closure injected through the API is checked by the local map's graph.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <string>

#include "engram/core/errors.hpp"
#include "engram/io/tum_rgbd.hpp"
#include "engram/rtabmap.hpp"
#include "engram/sim/world.hpp"
#include "engram/storage/sqlite_storage.hpp"
#include "test_data.hpp"

namespace engram {
namespace {

// Two short sessions of the built-in building at 320x240 (enough corners for good
// signatures), written once for the suite.
class SimulatedSlam : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = new testing::TemporaryDirectory();
    sim::WorldOptions options;
    options.sessions = 2;
    options.max_frames = 40;
    options.camera = sim::cameraOfSize(sim::defaultCamera(), cv::Size(320, 240));
    sim::writeWorld(sim::defaultFloorPlan(), options, world_->path().string());
  }
  static void TearDownTestSuite() {
    delete world_;
    world_ = nullptr;
  }

  static io::TumRgbdDataset session(int number) {
    return io::TumRgbdDataset((world_->path() / ("session_" + std::to_string(number))).string());
  }
  static RtabmapOptions optionsFor(const std::string& database) {
    RtabmapOptions options;
    options.registration.planar = true;
    options.storage.database_path = database;
    return options;
  }

  static testing::TemporaryDirectory* world_;
  testing::TemporaryDirectory folder_;
};

testing::TemporaryDirectory* SimulatedSlam::world_ = nullptr;

// Expects process() to refuse `frame` with a DataError naming the frame and `field`.
void expectRefused(Rtabmap& rtabmap, const SensorData& frame, const std::string& field) {
  try {
    rtabmap.process(frame);
    ADD_FAILURE() << "frame " << frame.id << " was accepted";
  } catch (const DataError& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find("frame " + std::to_string(frame.id)), std::string::npos) << what;
    EXPECT_NE(what.find(field), std::string::npos) << what;
  }
}

TEST_F(SimulatedSlam, BadFramesAreRefusedAndTheDatabaseIsUnchanged) {
  const std::string database = folder_.file("map.db");
  const io::TumRgbdDataset frames = session(1);
  {
    Rtabmap rtabmap(optionsFor(database));
    for (std::size_t k = 0; k < 5; ++k) rtabmap.process(frames.frame(k));

    // An empty image: with depth (registered to no image), or without the laser scan that
    // would make the frame laser-only.
    SensorData no_image = frames.frame(5);
    no_image.image.release();
    expectRefused(rtabmap, no_image, "image");
    no_image.depth.release();
    no_image.scan = LaserScan();
    expectRefused(rtabmap, no_image, "image");

    SensorData small_depth = frames.frame(5);
    small_depth.depth = small_depth.depth(cv::Rect(0, 0, 160, 120)).clone();
    expectRefused(rtabmap, small_depth, "depth size");

    SensorData nan_odometry = frames.frame(5);
    ASSERT_TRUE(nan_odometry.odometry.has_value());
    nan_odometry.odometry->T_odom_robot.translation().x() =
        std::numeric_limits<double>::quiet_NaN();
    expectRefused(rtabmap, nan_odometry, "odometry");

    EXPECT_EQ(rtabmap.framesProcessed(), 5u);
    EXPECT_EQ(rtabmap.storage().statistics().size(), 5u);
    // The map goes on as if the bad frames had never come.
    EXPECT_EQ(rtabmap.process(frames.frame(5)).frames_processed, 6u);
  }
  storage::SqliteStorageOptions read_only;
  read_only.read_only = true;
  const storage::SqliteStorage stored(database, read_only);
  EXPECT_EQ(stored.statistics().size(), 6u) << "one row per good frame, none for the bad ones";
  for (const storage::FrameStatistics& row : stored.statistics())
    EXPECT_LT(row.frame_id, 6 + frames.frame(0).id) << "only good frames";
}

TEST_F(SimulatedSlam, AnOdometryResetStartsTheNextMap) {
  Rtabmap rtabmap(optionsFor(""));
  const io::TumRgbdDataset first = session(1);
  const io::TumRgbdDataset second = session(2);
  MapId map = 0;
  for (std::size_t k = 0; k < 10; ++k) map = rtabmap.process(first.frame(k)).map_id;
  // Session 2's odometry starts again at the identity; nobody calls startNewSession().
  const ProcessResult reset = rtabmap.process(second.frame(0));
  EXPECT_EQ(reset.map_id, map + 1);
  const memory::Node& node = *rtabmap.memory().node(reset.node_id);
  for (const auto& [other, link] : node.links)
    EXPECT_NE(link.kind, LinkKind::kNeighbor) << "no odometry link across the reset";
  EXPECT_EQ(rtabmap.process(second.frame(1)).map_id, map + 1);
}

TEST_F(SimulatedSlam, AReopenedDatabaseContinuesWithTheNextMapId) {
  const std::string database = folder_.file("map.db");
  const io::TumRgbdDataset frames = session(1);
  MapId map = 0;
  NodeId last = kInvalidNodeId;
  {
    Rtabmap rtabmap(optionsFor(database));
    for (std::size_t k = 0; k < 8; ++k) {
      const ProcessResult result = rtabmap.process(frames.frame(k));
      map = result.map_id;
      last = result.node_id;
    }
  }
  Rtabmap reopened(optionsFor(database));
  const ProcessResult result = reopened.process(frames.frame(8));
  EXPECT_EQ(result.map_id, map + 1);
  EXPECT_GT(result.node_id, last) << "node ids continue";
}

TEST_F(SimulatedSlam, AWrongLoopClosureInjectedThroughTheApiIsRejected) {
  const std::string database = folder_.file("map.db");
  const io::TumRgbdDataset frames = session(1);
  std::map<NodeId, Transform> truth;
  NodeId newest = kInvalidNodeId;
  Rtabmap rtabmap(optionsFor(database));
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const SensorData frame = frames.frame(k);
    newest = rtabmap.process(frame).node_id;
    truth[newest] = *frame.ground_truth;
  }
  const NodeId older = truth.begin()->first;
  ASSERT_NE(rtabmap.memory().node(older), nullptr);
  ASSERT_GT(newest, older + 20) << "far apart along the path";
  Link link;
  link.from = newest;
  link.to = older;
  link.kind = LinkKind::kGlobalLoopClosure;
  link.information = Matrix6d::Identity() * 100.0;  // 10 cm, 0.1 rad
  const Transform true_relative = truth.at(newest).inverse() * truth.at(older);

  link.transform = true_relative * makePlanarTransform(5.0, 0.0, 0.0);  // an aliased place
  const LoopClosureCheck wrong = rtabmap.addLoopClosure(link);
  EXPECT_FALSE(wrong.accepted);
  EXPECT_NE(wrong.reason.find("contradicts"), std::string::npos) << wrong.reason;
  EXPECT_EQ(rtabmap.memory().node(newest)->links.count(older), 0u);

  link.transform = true_relative;
  const LoopClosureCheck right = rtabmap.addLoopClosure(link);
  ASSERT_TRUE(right.accepted) << right.reason;
  EXPECT_EQ(rtabmap.memory().node(newest)->links.count(older), 1u);
  EXPECT_THROW(rtabmap.addLoopClosure(link), DataError) << "already linked";
  rtabmap.close();

  storage::SqliteStorageOptions read_only;
  read_only.read_only = true;
  const storage::SqliteStorage stored(database, read_only);
  bool found = false;
  for (const Link& saved : stored.loadLinks(newest)) found = found || saved.to == older;
  EXPECT_TRUE(found) << "the accepted loop closure is in the database";
}

TEST_F(SimulatedSlam, LocalizationModeRecognisesPlacesAndAddsNothing) {
  const std::string database = folder_.file("map.db");
  const io::TumRgbdDataset frames = session(1);
  std::map<std::size_t, NodeId> node_of_frame;
  {
    Rtabmap rtabmap(optionsFor(database));
    for (std::size_t k = 0; k < frames.size(); ++k)
      node_of_frame[k] = rtabmap.process(frames.frame(k)).node_id;
  }
  Rtabmap rtabmap(optionsFor(database));
  PoseGraph graph;
  const std::map<NodeId, Transform> map_poses = rtabmap.optimizeGlobalMap(&graph).poses;
  const std::size_t nodes = rtabmap.memory().size();
  const std::size_t rows = rtabmap.storage().statistics().size();
  rtabmap.setLocalization(true);
  std::size_t localized = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const ProcessResult result = rtabmap.process(frames.frame(k));
    EXPECT_EQ(result.node_id, kInvalidNodeId);
    if (result.loop_closure_id == kInvalidNodeId) continue;
    ++localized;
    ASSERT_TRUE(result.pose.has_value());
    // The frame was mapped as node_of_frame[k]: the recognised place puts it there.
    const Transform& mapped = map_poses.at(node_of_frame.at(k));
    EXPECT_LT((result.pose->translation() - mapped.translation()).norm(), 0.2) << "frame " << k;
  }
  EXPECT_GT(localized, frames.size() / 2) << "the same frames again are recognised";
  EXPECT_EQ(rtabmap.memory().size(), nodes) << "no node added";
  EXPECT_EQ(rtabmap.storage().statistics().size(), rows) << "no statistics row";
  EXPECT_EQ(rtabmap.storage().loadNode(graph.poses.rbegin()->first + 1), std::nullopt);
  rtabmap.close();
  storage::SqliteStorageOptions read_only;
  read_only.read_only = true;
  const storage::SqliteStorage stored(database, read_only);
  EXPECT_EQ(stored.statistics().size(), rows) << "nothing written at close either";
  EXPECT_EQ(stored.loadNode(graph.poses.rbegin()->first + 1), std::nullopt);
}

// A wrong join undone through the facade: three consistent loop closures that put session 2
// 3 m off join it there; four true ones then outnumber them, the join is retracted from the
// memory and the database, and the sessions join again on the true ones.
TEST_F(SimulatedSlam, AWrongJoinIsUndoneAndRemovedFromTheDatabase) {
  const std::string database = folder_.file("map.db");
  std::map<NodeId, Transform> truth;
  std::vector<NodeId> first, second;
  Rtabmap rtabmap(optionsFor(database));
  for (int number : {1, 2}) {
    const io::TumRgbdDataset frames = session(number);
    for (std::size_t k = 0; k < 20; ++k) {
      const SensorData frame = frames.frame(k);
      const NodeId node = rtabmap.process(frame).node_id;
      if (truth.emplace(node, *frame.ground_truth).second)
        (number == 1 ? first : second).push_back(node);
    }
  }
  ASSERT_GE(first.size(), 8u);
  ASSERT_GE(second.size(), 8u);
  for (const NodeId id : first) ASSERT_EQ(rtabmap.memory().node(id)->links.count(second[0]), 0u);
  // Loop closures from session 2's nodes to session 1's, as registration would measure them
  // with session 1 seen through `shift` (a world offset: an aliased place, consistently).
  const auto loop = [&](std::size_t k, const Transform& shift) {
    Link link;
    link.from = second[second.size() - 1 - k];
    link.to = first[k];
    link.kind = LinkKind::kGlobalLoopClosure;
    link.transform = truth.at(link.from).inverse() * shift * truth.at(link.to);
    link.information = Matrix6d::Identity() * 1e4;  // 1 cm, 0.01 rad
    return link;
  };
  const Transform aliased = makePlanarTransform(3.0, 0.0, 0.0);
  EXPECT_TRUE(rtabmap.addLoopClosure(loop(0, aliased)).pending);
  EXPECT_TRUE(rtabmap.addLoopClosure(loop(1, aliased)).pending);
  const LoopClosureCheck wrong = rtabmap.addLoopClosure(loop(2, aliased));
  ASSERT_TRUE(wrong.accepted) << wrong.reason;
  ASSERT_EQ(wrong.added.size(), 3u) << "joined, wrongly";
  for (std::size_t k = 3; k < 6; ++k) {
    const LoopClosureCheck rival = rtabmap.addLoopClosure(loop(k, Transform::Identity()));
    EXPECT_FALSE(rival.accepted) << k << ": the wrong join contradicts it";
    EXPECT_TRUE(rival.retracted.empty()) << k;
  }
  const LoopClosureCheck undone = rtabmap.addLoopClosure(loop(6, Transform::Identity()));
  EXPECT_EQ(undone.retracted.size(), 3u) << undone.reason;
  ASSERT_TRUE(undone.accepted) << undone.reason;
  EXPECT_EQ(undone.added.size(), 4u) << "joined again on the true ones";
  rtabmap.close();

  storage::SqliteStorageOptions read_only;
  read_only.read_only = true;
  const storage::SqliteStorage stored(database, read_only);
  std::size_t between = 0;
  for (const NodeId id : second) {
    for (const Link& link : stored.loadLinks(id)) {
      if (link.kind != LinkKind::kGlobalLoopClosure) continue;
      ++between;
      const Transform error =
          (truth.at(link.from).inverse() * truth.at(link.to)).inverse() * link.transform;
      EXPECT_LT(error.translation().norm(), 0.01) << link.from << " -> " << link.to;
    }
  }
  EXPECT_EQ(between, 4u) << "the wrong links left the database";
}

TEST_F(SimulatedSlam, AnInvalidInjectedLoopClosureIsADataErrorNamingIt) {
  Rtabmap rtabmap(optionsFor(""));
  const io::TumRgbdDataset frames = session(1);
  for (std::size_t k = 0; k < 3; ++k) rtabmap.process(frames.frame(k));
  Link link;
  link.from = 3;
  link.to = 999;
  link.kind = LinkKind::kGlobalLoopClosure;
  try {
    rtabmap.addLoopClosure(link);
    ADD_FAILURE() << "accepted";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("loop closure 3 -> 999"), std::string::npos)
        << error.what();
  }
  link.to = 1;
  link.kind = LinkKind::kNeighbor;
  EXPECT_THROW(rtabmap.addLoopClosure(link), DataError) << "not a loop closure";
}

}  // namespace
}  // namespace engram
