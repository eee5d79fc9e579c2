#include "engram/io/pose_graph_io.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "engram/core/errors.hpp"
#include "test_data.hpp"

namespace engram::io {
namespace {

struct PoseGraphFileFacts {
  const char* file;
  std::size_t poses;
  std::size_t edges;
  GraphDimension dimension;
  double chi2_at_file_guess;  // From posegraphs/REFERENCE.md.
};

// Counts from the data README, chi² at the file's guess from REFERENCE.md (edges-only files
// start from the odometry chain).
const std::vector<PoseGraphFileFacts> kPoseGraphFiles = {
    {"intel.g2o", 1728, 2512, GraphDimension::k2D, 551.735731},
    {"input_INTEL_g2o.g2o", 1228, 1483, GraphDimension::k2D, 5149721.044789},
    {"intel_943.g2o", 943, 1837, GraphDimension::k2D, 1331.498898},
    {"MIT.g2o", 808, 827, GraphDimension::k2D, 4414181662.52},
    {"manhattan.g2o", 3500, 5453, GraphDimension::k2D, 23318531317.47},
    {"manhattanOlson3500.g2o", 3500, 5598, GraphDimension::k2D, 69142.942410},
    {"input_M3500_g2o.g2o", 3500, 5453, GraphDimension::k2D, 2566667.659207},
    {"city10000.g2o", 10000, 20687, GraphDimension::k2D, 654162688.49},
    {"kitti_00.g2o", 4541, 4677, GraphDimension::k2D, 75329640.41},
    {"kitti_02.g2o", 4661, 4703, GraphDimension::k2D, 39186006.76},
    {"FR079_P_toro.graph", 989, 1217, GraphDimension::k2D, 8343.867902},
    {"FRH_P_toro.graph", 1316, 2820, GraphDimension::k2D, 0.590285},
    {"w100.graph", 100, 300, GraphDimension::k2D, 76.952731},
    {"sphere2500.g2o", 2500, 4949, GraphDimension::k3D, 2547810.899045},
    {"sphere_bignoise_vertex3.g2o", 2200, 8647, GraphDimension::k3D, 176631219.78},
    {"smallGrid3D.g2o", 125, 297, GraphDimension::k3D, 115957.997949},
    {"tinyGrid3D.g2o", 9, 11, GraphDimension::k3D, 213.064371},
};

// The reference values are printed with 6 decimals or 2 decimals (large values): compare
// relative to the printed precision.
double printedTolerance(double value) { return std::max(0.006, std::abs(value) * 1e-11); }

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

template <typename Exception>
void expectThrowsMentioning(const std::string& path, const std::string& fragment) {
  try {
    readPoseGraph(path);
    ADD_FAILURE() << "no exception for " << path;
  } catch (const Exception& error) {
    EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
  }
}

TEST(PoseGraphIo, EveryBenchmarkFileLoadsWithTheDocumentedCountsAndChi2) {
  ENGRAM_REQUIRE_DATA(folder, "posegraphs");
  for (const PoseGraphFileFacts& facts : kPoseGraphFiles) {
    SCOPED_TRACE(facts.file);
    const PoseGraph graph = readPoseGraph((folder / facts.file).string());
    EXPECT_EQ(graph.poses.size(), facts.poses);
    EXPECT_EQ(graph.links.size(), facts.edges);
    EXPECT_EQ(graph.dimension, facts.dimension);
    EXPECT_NEAR(chi2(graph), facts.chi2_at_file_guess, printedTolerance(facts.chi2_at_file_guess));
  }
}

TEST(PoseGraphIo, ManhattanOlsonChi2AtFileVerticesMatchesThePublishedValue) {
  ENGRAM_REQUIRE_DATA(path, "posegraphs/manhattanOlson3500.g2o");
  EXPECT_NEAR(chi2(readPoseGraph(path.string())), 69142.94, 0.01);
}

TEST(PoseGraphIo, ToroInformationIsRotatedIntoTheG2oFrame) {
  // One edge with a 90-degree measurement and anisotropic TORO information: in the g2o frame
  // the x and y information swap.
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("rotated.graph");
  writeText(path, "VERTEX2 0 0 0 0\nVERTEX2 1 0 0 0\nEDGE2 0 1 0 0 1.5707963267948966 4 0 9 25 0 0\n");
  const PoseGraph graph = readPoseGraph(path);
  ASSERT_EQ(graph.links.size(), 1U);
  const Matrix6d& information = graph.links[0].information;
  EXPECT_NEAR(information(0, 0), 9.0, 1e-12);
  EXPECT_NEAR(information(1, 1), 4.0, 1e-12);
  EXPECT_NEAR(information(5, 5), 25.0, 1e-12);
  EXPECT_NEAR(information(0, 1), 0.0, 1e-12);
}

TEST(PoseGraphIo, EdgesOnlyFileIsInitialisedFromTheOdometryChain) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("chain.g2o");
  // Edge 1 -> 2 written backwards (2 -> 1) must be inverted; 3 is reached only by a loop edge.
  writeText(path,
            "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n"
            "EDGE_SE2 2 1 -1 0 0 1 0 0 1 0 1\n"
            "EDGE_SE2 0 3 0 5 1.5 1 0 0 1 0 1\n");
  const PoseGraph graph = readPoseGraph(path);
  ASSERT_EQ(graph.poses.size(), 4U);
  EXPECT_TRUE(isApprox(graph.poses.at(0), Transform::Identity(), 1e-12, 1e-12));
  EXPECT_TRUE(isApprox(graph.poses.at(1), makePlanarTransform(1, 0, 0), 1e-12, 1e-12));
  EXPECT_TRUE(isApprox(graph.poses.at(2), makePlanarTransform(2, 0, 0), 1e-12, 1e-12));
  EXPECT_TRUE(isApprox(graph.poses.at(3), makePlanarTransform(0, 5, 1.5), 1e-12, 1e-12));
  EXPECT_NEAR(chi2(graph), 0.0, 1e-20);
}

TEST(PoseGraphIo, DisconnectedComponentsOfAnEdgesOnlyFileEachStartAtIdentity) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("two.g2o");
  writeText(path, "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 5 6 2 0 0 1 0 0 1 0 1\n");
  const PoseGraph graph = readPoseGraph(path);
  ASSERT_EQ(graph.poses.size(), 4U);
  EXPECT_TRUE(isApprox(graph.poses.at(5), Transform::Identity()));
  EXPECT_TRUE(isApprox(graph.poses.at(6), makePlanarTransform(2, 0, 0), 1e-12, 1e-12));
}

void expectSameGraph(const PoseGraph& a, const PoseGraph& b, double rotation_tolerance) {
  ASSERT_EQ(a.poses.size(), b.poses.size());
  ASSERT_EQ(a.links.size(), b.links.size());
  EXPECT_EQ(a.dimension, b.dimension);
  EXPECT_EQ(a.fixed, b.fixed);
  for (const auto& [id, pose] : a.poses) {
    ASSERT_TRUE(b.poses.count(id)) << id;
    EXPECT_EQ(pose.translation(), b.poses.at(id).translation()) << id;
    EXPECT_TRUE(pose.linear().isApprox(b.poses.at(id).linear(), rotation_tolerance)) << id;
  }
  for (std::size_t i = 0; i < a.links.size(); ++i) {
    EXPECT_EQ(a.links[i].from, b.links[i].from);
    EXPECT_EQ(a.links[i].to, b.links[i].to);
    EXPECT_EQ(a.links[i].transform.translation(), b.links[i].transform.translation()) << i;
    EXPECT_TRUE(a.links[i].transform.linear().isApprox(b.links[i].transform.linear(), rotation_tolerance));
  }
}

TEST(PoseGraphIo, G2oRoundTripKeepsIdsTranslationsAndInformationExactly) {
  ENGRAM_REQUIRE_DATA(folder, "posegraphs");
  testing::TemporaryDirectory output;
  for (const char* file : {"intel.g2o", "sphere2500.g2o", "tinyGrid3D.g2o"}) {
    SCOPED_TRACE(file);
    const PoseGraph original = readPoseGraph((folder / file).string());
    const std::string path = output.file(std::string("copy_") + file);
    writePoseGraph(original, path);
    const PoseGraph copy = readPoseGraph(path);
    expectSameGraph(original, copy, 1e-14);
    for (std::size_t i = 0; i < original.links.size(); ++i) {
      EXPECT_EQ(original.links[i].information, copy.links[i].information) << i;
    }
    EXPECT_NEAR(chi2(copy), chi2(original), 1e-9 * chi2(original));
  }
}

TEST(PoseGraphIo, ToroRoundTripKeepsTheGraph) {
  ENGRAM_REQUIRE_DATA(path, "posegraphs/FR079_P_toro.graph");
  testing::TemporaryDirectory output;
  const PoseGraph original = readPoseGraph(path.string());
  const std::string copy_path = output.file("copy.graph");
  writePoseGraph(original, copy_path);
  const PoseGraph copy = readPoseGraph(copy_path);
  expectSameGraph(original, copy, 1e-14);
  for (std::size_t i = 0; i < original.links.size(); ++i) {
    EXPECT_TRUE(original.links[i].information.isApprox(copy.links[i].information, 1e-13)) << i;
  }
  EXPECT_NEAR(chi2(copy), 8343.867902, 1e-6);
}

TEST(PoseGraphIo, ThreeDimensionalToroRecordsRoundTrip) {
  PoseGraph graph;
  graph.dimension = GraphDimension::k3D;
  graph.poses[1] = makeTransform(1, 2, 3, 0.1, -0.2, 0.3);
  graph.poses[2] = makeTransform(-1, 0.5, 2, 0.4, 0.2, -2.0);
  Link link;
  link.from = 1;
  link.to = 2;
  link.transform = graph.poses[1].inverse() * graph.poses[2];
  link.information.diagonal() << 1, 2, 3, 4, 5, 6;
  link.information(0, 4) = link.information(4, 0) = 0.5;
  graph.links.push_back(link);
  testing::TemporaryDirectory output;
  const std::string path = output.file("graph3d.graph");
  writePoseGraph(graph, path);
  const PoseGraph copy = readPoseGraph(path);
  ASSERT_EQ(copy.poses.size(), 2U);
  EXPECT_TRUE(isApprox(copy.poses.at(2), graph.poses.at(2), 1e-14, 1e-14));
  EXPECT_EQ(copy.links[0].information, link.information);
  EXPECT_NEAR(chi2(copy), 0.0, 1e-20);
}

TEST(PoseGraphIo, FixRecordsAreKept) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("fixed.g2o");
  writeText(path, "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nFIX 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n");
  EXPECT_EQ(readPoseGraph(path).fixed, std::vector<NodeId>{0});
}

struct BadInput {
  const char* name;
  const char* text;
  const char* expected_fragment;
};

TEST(PoseGraphIo, BadInputNamesTheFileAndTheLine) {
  const std::vector<BadInput> cases = {
      {"truncated.g2o", "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0\n", ":2: VERTEX_SE2: expected 5 fields"},
      {"unknown.g2o", "VERTEX_SE2 0 0 0 0\nVERTEX_XY 1 1 0\n", ":2: unknown tag 'VERTEX_XY'"},
      {"nan.g2o", "VERTEX_SE2 0 0 nan 0\n", ":1: VERTEX_SE2: field 4 'nan' is not finite"},
      {"text.g2o", "VERTEX_SE2 0 0 abc 0\n", ":1: VERTEX_SE2: field 4 'abc' is not a number"},
      {"columns.g2o", "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0\n",
       ":3: EDGE_SE2: expected 12 fields, found 11"},
      {"missing_vertex.g2o", "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 7 1 0 0 1 0 0 1 0 1\n",
       ":2: edge 0 -> 7 refers to vertex 7"},
      {"duplicate.g2o", "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 1 0 0\n", ":2: VERTEX_SE2: duplicate vertex id 0"},
      {"mixed.g2o", "VERTEX_SE2 0 0 0 0\nVERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\n", ":2: VERTEX_SE3:QUAT: mixes 2D and 3D"},
      {"zero_quaternion.g2o", "VERTEX_SE3:QUAT 1 0 0 0 0 0 0 0\n", ":1: VERTEX_SE3:QUAT: quaternion of zero norm"},
      {"self_loop.g2o", "EDGE_SE2 3 3 1 0 0 1 0 0 1 0 1\n", ":1: EDGE_SE2: edge from vertex 3 to itself"},
      {"float_id.g2o", "VERTEX_SE2 0.5 0 0 0\n", ":1: VERTEX_SE2: field 2 '0.5' is not an integer"},
      {"empty.g2o", "# only a comment\n", "no vertex or edge records"},
      {"unknown.graph", "VERTEX2 0 0 0 0\nFOO 1 2\n", ":2: unknown tag 'FOO'"},
      {"edge2.graph", "VERTEX2 0 0 0 0\nVERTEX2 1 0 0 0\nEDGE2 0 1 1 0 0 1 0 1 1 0\n", ":3: EDGE2: expected 12 fields"},
  };
  testing::TemporaryDirectory folder;
  for (const BadInput& bad : cases) {
    SCOPED_TRACE(bad.name);
    const std::string path = folder.file(bad.name);
    writeText(path, bad.text);
    expectThrowsMentioning<ParseError>(path, bad.expected_fragment);
  }
}

TEST(PoseGraphIo, MissingFileIsAnIoError) {
  testing::TemporaryDirectory folder;
  expectThrowsMentioning<IoError>(folder.file("does_not_exist.g2o"), "cannot open");
}

TEST(PoseGraphIo, WritingIntoAMissingFolderIsAnIoError) {
  testing::TemporaryDirectory folder;
  PoseGraph graph;
  graph.poses[0] = Transform::Identity();
  EXPECT_THROW(writePoseGraph(graph, folder.file("no/such/folder/out.g2o")), IoError);
}

}  // namespace
}  // namespace engram::io
