#include "engram/io/pose_graph_io.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <set>

#include "engram/core/errors.hpp"
#include "internal/line_reader.hpp"
#include "pose_graph_formats.hpp"
#include "text_fields.hpp"

namespace engram::io {

PoseGraphFormat poseGraphFormatFromPath(const std::string& path) {
  const std::string suffix = ".graph";
  const bool is_toro = path.size() >= suffix.size() &&
                       path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0;
  return is_toro ? PoseGraphFormat::kToro : PoseGraphFormat::kG2o;
}

PoseGraph readPoseGraph(const std::string& path) {
  return readPoseGraph(path, poseGraphFormatFromPath(path));
}

PoseGraph readPoseGraph(const std::string& path, PoseGraphFormat format) {
  LineReader reader(path);
  PoseGraphBuilder builder(path);
  std::string line;
  while (reader.next(line)) {
    if (isBlankOrComment(line)) continue;
    const TextFields fields(line, path, reader.lineNumber());
    if (format == PoseGraphFormat::kG2o) {
      parseG2oLine(fields, builder);
    } else {
      parseToroLine(fields, builder);
    }
  }
  return builder.finish();
}

void writePoseGraph(const PoseGraph& graph, const std::string& path) {
  writePoseGraph(graph, path, poseGraphFormatFromPath(path));
}

void writePoseGraph(const PoseGraph& graph, const std::string& path, PoseGraphFormat format) {
  if (format == PoseGraphFormat::kG2o) {
    writeG2o(graph, path);
  } else {
    writeToro(graph, path);
  }
}

namespace {
struct Neighbor {
  NodeId id;
  Transform T_self_neighbor;
};

std::map<NodeId, std::vector<Neighbor>> adjacencyOf(const PoseGraph& graph) {
  std::map<NodeId, std::vector<Neighbor>> adjacency;
  for (const Link& link : graph.links) {
    adjacency[link.from].push_back({link.to, link.transform});
    adjacency[link.to].push_back({link.from, link.transform.inverse()});
  }
  return adjacency;
}

// Poses along the odometry chain: node n from node n-1 (the previous id) when they share an edge.
void extendAlongChain(const std::map<NodeId, std::vector<Neighbor>>& adjacency,
                      std::map<NodeId, Transform>& poses) {
  const auto* previous = &*adjacency.begin();
  for (const auto& entry : adjacency) {
    if (&entry != previous && !poses.count(entry.first) && poses.count(previous->first)) {
      for (const Neighbor& neighbor : previous->second) {
        if (neighbor.id == entry.first) {
          poses[entry.first] = poses.at(previous->first) * neighbor.T_self_neighbor;
          break;
        }
      }
    }
    previous = &entry;
  }
}

// Breadth-first from every posed node through any edge, for nodes the chain did not reach.
void extendBreadthFirst(const std::map<NodeId, std::vector<Neighbor>>& adjacency,
                        std::map<NodeId, Transform>& poses) {
  std::deque<NodeId> queue;
  for (const auto& entry : poses) queue.push_back(entry.first);
  while (!queue.empty()) {
    const NodeId id = queue.front();
    queue.pop_front();
    const auto found = adjacency.find(id);
    if (found == adjacency.end()) continue;
    for (const Neighbor& neighbor : found->second) {
      if (poses.count(neighbor.id)) continue;
      poses[neighbor.id] = poses.at(id) * neighbor.T_self_neighbor;
      queue.push_back(neighbor.id);
    }
  }
}
}  // namespace

void initializeFromOdometryChain(PoseGraph& graph) {
  const std::map<NodeId, std::vector<Neighbor>> adjacency = adjacencyOf(graph);
  if (adjacency.empty()) return;
  const bool had_no_pose = graph.poses.empty();
  if (had_no_pose) graph.poses[adjacency.begin()->first] = Transform::Identity();
  while (true) {
    extendAlongChain(adjacency, graph.poses);
    extendBreadthFirst(adjacency, graph.poses);
    if (!had_no_pose) return;
    // A file without vertices: anchor each further connected component at its smallest id.
    const auto unposed = std::find_if(adjacency.begin(), adjacency.end(), [&](const auto& entry) {
      return graph.poses.count(entry.first) == 0;
    });
    if (unposed == adjacency.end()) return;
    graph.poses[unposed->first] = Transform::Identity();
  }
}

void PoseGraphBuilder::setDimension(const TextFields& fields, GraphDimension dimension) {
  if (!has_dimension_) {
    graph_.dimension = dimension;
    has_dimension_ = true;
  } else if (graph_.dimension != dimension) {
    fields.fail(std::string(fields[0]) + ": mixes 2D and 3D records in one graph");
  }
}

void PoseGraphBuilder::addVertex(const TextFields& fields, GraphDimension dimension, NodeId id,
                                 const Transform& pose) {
  setDimension(fields, dimension);
  if (id < 0) fields.fail(std::string(fields[0]) + ": negative vertex id " + std::to_string(id));
  if (!graph_.poses.emplace(id, pose).second) {
    fields.fail(std::string(fields[0]) + ": duplicate vertex id " + std::to_string(id));
  }
}

void PoseGraphBuilder::addEdge(const TextFields& fields, GraphDimension dimension, Link link) {
  setDimension(fields, dimension);
  if (link.from < 0 || link.to < 0) fields.fail(std::string(fields[0]) + ": negative vertex id");
  if (link.from == link.to) {
    fields.fail(std::string(fields[0]) + ": edge from vertex " + std::to_string(link.from) +
                " to itself");
  }
  graph_.links.push_back(std::move(link));
  edge_lines_.push_back(fields.lineNumber());
}

PoseGraph PoseGraphBuilder::finish() {
  if (graph_.poses.empty() && graph_.links.empty()) {
    throw ParseError(path_, 0, "no vertex or edge records: not a pose-graph file");
  }
  if (graph_.poses.empty()) {
    initializeFromOdometryChain(graph_);
  } else {
    for (std::size_t i = 0; i < graph_.links.size(); ++i) {
      const Link& link = graph_.links[i];
      for (NodeId id : {link.from, link.to}) {
        if (!graph_.poses.count(id)) {
          throw ParseError(path_, edge_lines_[i],
                           "edge " + std::to_string(link.from) + " -> " + std::to_string(link.to) +
                               " refers to vertex " + std::to_string(id) +
                               ", which the file does not define");
        }
      }
    }
  }
  for (NodeId id : graph_.fixed) {
    if (!graph_.poses.count(id)) {
      throw ParseError(path_, 0,
                       "FIX of vertex " + std::to_string(id) + ", which the file does not define");
    }
  }
  return std::move(graph_);
}

void writeRecords(const PoseGraph& graph, const std::string& path, const RecordWriter& writer) {
  std::ofstream out(path);
  if (!out) throw IoError(path, "cannot open for writing");
  out << std::setprecision(std::numeric_limits<double>::max_digits10);
  const bool planar = graph.dimension == GraphDimension::k2D;
  for (const auto& [id, pose] : graph.poses) writer.vertex(out, id, pose, planar);
  for (const Link& link : graph.links) writer.edge(out, link, planar);
  if (writer.trailer != nullptr) writer.trailer(out, graph);
  out.flush();
  if (!out) throw IoError(path, "write failed");
}

Matrix6d planarToInformation6(const Eigen::Matrix3d& planar) {
  constexpr int kIndex[3] = {0, 1, 5};
  Matrix6d information = Matrix6d::Zero();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) information(kIndex[r], kIndex[c]) = planar(r, c);
  }
  return information;
}

Eigen::Matrix3d information6ToPlanar(const Matrix6d& information) {
  constexpr int kIndex[3] = {0, 1, 5};
  Eigen::Matrix3d planar;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) planar(r, c) = information(kIndex[r], kIndex[c]);
  }
  return planar;
}

Eigen::MatrixXd readUpperTriangle(const TextFields& fields, std::size_t first, int size,
                                  const char* what) {
  Eigen::MatrixXd matrix(size, size);
  std::size_t index = first;
  for (int r = 0; r < size; ++r) {
    for (int c = r; c < size; ++c) {
      matrix(r, c) = matrix(c, r) = fields.finiteDouble(index++, what);
    }
  }
  return matrix;
}

Transform transformFromFileQuaternion(const TextFields& fields, std::size_t first,
                                      const char* what) {
  double values[7];
  for (std::size_t i = 0; i < 7; ++i) values[i] = fields.finiteDouble(first + i, what);
  const double norm = std::sqrt(values[3] * values[3] + values[4] * values[4] +
                                values[5] * values[5] + values[6] * values[6]);
  if (!(norm > 1e-12)) fields.fail(std::string(what) + ": quaternion of zero norm");
  return makeTransformFromQuaternion(values[0], values[1], values[2], values[3], values[4],
                                     values[5], values[6]);
}

}  // namespace engram::io
