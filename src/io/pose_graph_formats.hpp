// The g2o and TORO text formats, behind readPoseGraph/writePoseGraph. Private to the io module.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

#include "engram/core/pose_graph.hpp"

namespace engram::io {

class TextFields;

/// Accumulates records while a file is read and checks cross-record rules at the end
/// (duplicate vertices, edges to vertices that do not exist, mixed dimensions).
class PoseGraphBuilder {
 public:
  explicit PoseGraphBuilder(const std::string& path) : path_(path) {}

  void addVertex(const TextFields& fields, GraphDimension dimension, NodeId id,
                 const Transform& pose);
  void addEdge(const TextFields& fields, GraphDimension dimension, Link link);
  void addFixed(NodeId id) { graph_.fixed.push_back(id); }
  /// Checks the whole file and fills missing poses from the odometry chain when the file has
  /// no vertex at all. Throws ParseError.
  PoseGraph finish();

 private:
  void setDimension(const TextFields& fields, GraphDimension dimension);

  const std::string& path_;
  PoseGraph graph_;
  bool has_dimension_ = false;
  std::vector<std::size_t> edge_lines_;  // Line of each edge, for error messages.
};

/// Parses one non-blank, non-comment line of a g2o / TORO file into the builder. Throws
/// ParseError for an unknown tag or a malformed record.
void parseG2oLine(const TextFields& fields, PoseGraphBuilder& builder);
void parseToroLine(const TextFields& fields, PoseGraphBuilder& builder);

/// Writes `graph` in the format to `path`; throws IoError.
void writeG2o(const PoseGraph& graph, const std::string& path);
void writeToro(const PoseGraph& graph, const std::string& path);

/// The records of one text format: a vertex line, an edge line, and the lines after the edges
/// (may be null).
struct RecordWriter {
  void (*vertex)(std::ostream& out, NodeId id, const Transform& pose, bool planar);
  void (*edge)(std::ostream& out, const Link& link, bool planar);
  void (*trailer)(std::ostream& out, const PoseGraph& graph);
};

/// Writes every vertex, then every edge of `graph` through `writer` to `path`, doubles with
/// max_digits10 so that they read back exactly. Throws IoError naming the file.
void writeRecords(const PoseGraph& graph, const std::string& path, const RecordWriter& writer);

/// Maps the 3x3 planar information (x, y, theta) to the 6x6 (indices 0, 1, 5) and back.
Matrix6d planarToInformation6(const Eigen::Matrix3d& planar);
Eigen::Matrix3d information6ToPlanar(const Matrix6d& information);

/// Reads the upper triangle (row-major) of an n x n symmetric matrix from fields[first...].
Eigen::MatrixXd readUpperTriangle(const TextFields& fields, std::size_t first, int size,
                                  const char* what);

/// Checks a quaternion read from a file and builds the transform; ParseError for a zero norm.
Transform transformFromFileQuaternion(const TextFields& fields, std::size_t first,
                                      const char* what);

}  // namespace engram::io
