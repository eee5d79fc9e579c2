// The TORO text format: VERTEX2, EDGE2, VERTEX3, EDGE3 and EQUIV records.
#include <ostream>

#include "engram/core/errors.hpp"
#include "pose_graph_formats.hpp"
#include "text_fields.hpp"

namespace engram::io {
namespace {
// TORO measures the translational error of a 2D constraint in the frame rotated by the
// measurement's angle; the g2o convention measures it in the frame of the measurement's
// target, hence Omega_g2o = R(dtheta)^T Omega_toro R(dtheta) (see shared data README).
Eigen::Matrix3d toroRotation(double dtheta) {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  rotation.topLeftCorner<2, 2>() = Eigen::Rotation2Dd(dtheta).toRotationMatrix();
  return rotation;
}

void parseVertex2(const TextFields& fields, PoseGraphBuilder& builder) {
  fields.requireCount(5, "VERTEX2");
  const Transform pose =
      makePlanarTransform(fields.finiteDouble(2, "VERTEX2"), fields.finiteDouble(3, "VERTEX2"),
                          fields.finiteDouble(4, "VERTEX2"));
  builder.addVertex(fields, GraphDimension::k2D, fields.integer(1, "VERTEX2"), pose);
}

void parseEdge2(const TextFields& fields, PoseGraphBuilder& builder) {
  fields.requireCount(12, "EDGE2");
  Link link;
  link.from = fields.integer(1, "EDGE2");
  link.to = fields.integer(2, "EDGE2");
  const double dtheta = fields.finiteDouble(5, "EDGE2");
  link.transform =
      makePlanarTransform(fields.finiteDouble(3, "EDGE2"), fields.finiteDouble(4, "EDGE2"), dtheta);
  // TORO's order: xx xy yy tt xt yt.
  const double xx = fields.finiteDouble(6, "EDGE2");
  const double xy = fields.finiteDouble(7, "EDGE2");
  const double yy = fields.finiteDouble(8, "EDGE2");
  const double tt = fields.finiteDouble(9, "EDGE2");
  const double xt = fields.finiteDouble(10, "EDGE2");
  const double yt = fields.finiteDouble(11, "EDGE2");
  Eigen::Matrix3d toro;
  toro << xx, xy, xt, xy, yy, yt, xt, yt, tt;
  const Eigen::Matrix3d rotation = toroRotation(dtheta);
  link.information = planarToInformation6(rotation.transpose() * toro * rotation);
  builder.addEdge(fields, GraphDimension::k2D, std::move(link));
}

void parseVertex3(const TextFields& fields, PoseGraphBuilder& builder) {
  fields.requireCount(8, "VERTEX3");
  double v[6];
  for (std::size_t i = 0; i < 6; ++i) v[i] = fields.finiteDouble(2 + i, "VERTEX3");
  builder.addVertex(fields, GraphDimension::k3D, fields.integer(1, "VERTEX3"),
                    makeTransform(v[0], v[1], v[2], v[3], v[4], v[5]));
}

void parseEdge3(const TextFields& fields, PoseGraphBuilder& builder) {
  fields.requireCount(30, "EDGE3");  // tag, 2 ids, 6 measurement, 21 information
  Link link;
  link.from = fields.integer(1, "EDGE3");
  link.to = fields.integer(2, "EDGE3");
  double v[6];
  for (std::size_t i = 0; i < 6; ++i) v[i] = fields.finiteDouble(3 + i, "EDGE3");
  link.transform = makeTransform(v[0], v[1], v[2], v[3], v[4], v[5]);
  link.information = readUpperTriangle(fields, 9, 6, "EDGE3");
  builder.addEdge(fields, GraphDimension::k3D, std::move(link));
}

void writeToroVertex(std::ostream& out, NodeId id, const Transform& pose, bool planar) {
  if (planar) {
    const Eigen::Vector3d v = toPlanarVector(pose);
    out << "VERTEX2 " << id << ' ' << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  } else {
    const XyzRpy v = toXyzRpy(pose);
    out << "VERTEX3 " << id << ' ' << v.x << ' ' << v.y << ' ' << v.z << ' ' << v.roll << ' '
        << v.pitch << ' ' << v.yaw << '\n';
  }
}

void writeToroEdge(std::ostream& out, const Link& link, bool planar) {
  if (planar) {
    const Eigen::Vector3d v = toPlanarVector(link.transform);
    const Eigen::Matrix3d rotation = toroRotation(v.z());
    const Eigen::Matrix3d toro =
        rotation * information6ToPlanar(link.information) * rotation.transpose();
    out << "EDGE2 " << link.from << ' ' << link.to << ' ' << v.x() << ' ' << v.y() << ' ' << v.z()
        << ' ' << toro(0, 0) << ' ' << toro(0, 1) << ' ' << toro(1, 1) << ' ' << toro(2, 2) << ' '
        << toro(0, 2) << ' ' << toro(1, 2) << '\n';
  } else {
    const XyzRpy v = toXyzRpy(link.transform);
    out << "EDGE3 " << link.from << ' ' << link.to << ' ' << v.x << ' ' << v.y << ' ' << v.z << ' '
        << v.roll << ' ' << v.pitch << ' ' << v.yaw;
    for (int r = 0; r < 6; ++r) {
      for (int c = r; c < 6; ++c) out << ' ' << link.information(r, c);
    }
    out << '\n';
  }
}
}  // namespace

void parseToroLine(const TextFields& fields, PoseGraphBuilder& builder) {
  const std::string_view tag = fields[0];
  if (tag == "VERTEX2" || tag == "VERTEX") {
    parseVertex2(fields, builder);
  } else if (tag == "EDGE2" || tag == "EDGE") {
    parseEdge2(fields, builder);
  } else if (tag == "VERTEX3") {
    parseVertex3(fields, builder);
  } else if (tag == "EDGE3") {
    parseEdge3(fields, builder);
  } else if (tag == "EQUIV") {
    // Vertex equivalences are ignored, as the reference solvers do; still check the record.
    fields.requireCount(3, "EQUIV");
    fields.integer(1, "EQUIV");
    fields.integer(2, "EQUIV");
  } else {
    fields.fail("unknown tag '" + std::string(tag) +
                "' (TORO records read: VERTEX2, EDGE2, VERTEX3, EDGE3, EQUIV)");
  }
}

void writeToro(const PoseGraph& graph, const std::string& path) {
  writeRecords(graph, path, RecordWriter{writeToroVertex, writeToroEdge, nullptr});
}

}  // namespace engram::io
