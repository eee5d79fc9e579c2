// The g2o text format: VERTEX_SE2, EDGE_SE2, VERTEX_SE3:QUAT, EDGE_SE3:QUAT and FIX records.
#include <cstdio>
#include <ostream>

#include "engram/core/errors.hpp"
#include "pose_graph_formats.hpp"
#include "text_fields.hpp"

namespace engram::io {
namespace {
constexpr std::size_t kEdgeSe2Fields = 12;  // tag, 2 ids, 3 measurement, 6 information
constexpr std::size_t kEdgeSe3Fields = 31;  // tag, 2 ids, 7 measurement, 21 information

void parseVertexSe2(const TextFields& fields, PoseGraphBuilder& builder) {
  fields.requireCount(5, "VERTEX_SE2");
  const Transform pose = makePlanarTransform(fields.finiteDouble(2, "VERTEX_SE2"),
                                             fields.finiteDouble(3, "VERTEX_SE2"),
                                             fields.finiteDouble(4, "VERTEX_SE2"));
  builder.addVertex(fields, GraphDimension::k2D, fields.integer(1, "VERTEX_SE2"), pose);
}

void parseEdgeSe2(const TextFields& fields, PoseGraphBuilder& builder) {
  fields.requireCount(kEdgeSe2Fields, "EDGE_SE2");
  Link link;
  link.from = fields.integer(1, "EDGE_SE2");
  link.to = fields.integer(2, "EDGE_SE2");
  link.transform =
      makePlanarTransform(fields.finiteDouble(3, "EDGE_SE2"), fields.finiteDouble(4, "EDGE_SE2"),
                          fields.finiteDouble(5, "EDGE_SE2"));
  const Eigen::Matrix3d planar = readUpperTriangle(fields, 6, 3, "EDGE_SE2");
  link.information = planarToInformation6(planar);
  builder.addEdge(fields, GraphDimension::k2D, std::move(link));
}

void parseVertexSe3(const TextFields& fields, PoseGraphBuilder& builder) {
  fields.requireCount(9, "VERTEX_SE3:QUAT");
  const Transform pose = transformFromFileQuaternion(fields, 2, "VERTEX_SE3:QUAT");
  builder.addVertex(fields, GraphDimension::k3D, fields.integer(1, "VERTEX_SE3:QUAT"), pose);
}

void parseEdgeSe3(const TextFields& fields, PoseGraphBuilder& builder) {
  fields.requireCount(kEdgeSe3Fields, "EDGE_SE3:QUAT");
  Link link;
  link.from = fields.integer(1, "EDGE_SE3:QUAT");
  link.to = fields.integer(2, "EDGE_SE3:QUAT");
  link.transform = transformFromFileQuaternion(fields, 3, "EDGE_SE3:QUAT");
  link.information = readUpperTriangle(fields, 10, 6, "EDGE_SE3:QUAT");
  builder.addEdge(fields, GraphDimension::k3D, std::move(link));
}

void parseFix(const TextFields& fields, PoseGraphBuilder& builder) {
  fields.requireAtLeast(2, "FIX");
  for (std::size_t i = 1; i < fields.size(); ++i) builder.addFixed(fields.integer(i, "FIX"));
}

void writeUpperTriangle(std::ostream& out, const Eigen::MatrixXd& matrix) {
  for (int r = 0; r < matrix.rows(); ++r) {
    for (int c = r; c < matrix.cols(); ++c) out << ' ' << matrix(r, c);
  }
}

void writeG2oVertex(std::ostream& out, NodeId id, const Transform& pose, bool planar) {
  if (planar) {
    const Eigen::Vector3d v = toPlanarVector(pose);
    out << "VERTEX_SE2 " << id << ' ' << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  } else {
    const Eigen::Quaterniond q(pose.linear());
    const Eigen::Vector3d& t = pose.translation();
    out << "VERTEX_SE3:QUAT " << id << ' ' << t.x() << ' ' << t.y() << ' ' << t.z() << ' ' << q.x()
        << ' ' << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
  }
}

void writeG2oEdge(std::ostream& out, const Link& link, bool planar) {
  if (planar) {
    const Eigen::Vector3d v = toPlanarVector(link.transform);
    out << "EDGE_SE2 " << link.from << ' ' << link.to << ' ' << v.x() << ' ' << v.y() << ' '
        << v.z();
    writeUpperTriangle(out, information6ToPlanar(link.information));
  } else {
    const Eigen::Quaterniond q(link.transform.linear());
    const Eigen::Vector3d& t = link.transform.translation();
    out << "EDGE_SE3:QUAT " << link.from << ' ' << link.to << ' ' << t.x() << ' ' << t.y() << ' '
        << t.z() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << q.w();
    writeUpperTriangle(out, link.information);
  }
  out << '\n';
}

void writeG2oFixed(std::ostream& out, const PoseGraph& graph) {
  for (NodeId id : graph.fixed) out << "FIX " << id << '\n';
}
}  // namespace

void parseG2oLine(const TextFields& fields, PoseGraphBuilder& builder) {
  const std::string_view tag = fields[0];
  if (tag == "VERTEX_SE2") {
    parseVertexSe2(fields, builder);
  } else if (tag == "EDGE_SE2") {
    parseEdgeSe2(fields, builder);
  } else if (tag == "VERTEX_SE3:QUAT") {
    parseVertexSe3(fields, builder);
  } else if (tag == "EDGE_SE3:QUAT") {
    parseEdgeSe3(fields, builder);
  } else if (tag == "FIX") {
    parseFix(fields, builder);
  } else {
    fields.fail("unknown tag '" + std::string(tag) +
                "' (g2o records read: VERTEX_SE2, EDGE_SE2, VERTEX_SE3:QUAT, EDGE_SE3:QUAT, FIX)");
  }
}

void writeG2o(const PoseGraph& graph, const std::string& path) {
  writeRecords(graph, path, RecordWriter{writeG2oVertex, writeG2oEdge, writeG2oFixed});
}

}  // namespace engram::io
