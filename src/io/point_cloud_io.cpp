#include "engram/io/point_cloud_io.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <locale>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "engram/core/errors.hpp"
#include "text_fields.hpp"

namespace engram::io {
namespace {

enum class ScalarType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

/// The scalar property types of the PLY specification, under both their classic names and the
/// sized aliases some writers (e.g. Open3D, PCL) use.
std::optional<ScalarType> scalarTypeFromName(std::string_view name) {
  if (name == "char" || name == "int8") return ScalarType::kInt8;
  if (name == "uchar" || name == "uint8") return ScalarType::kUint8;
  if (name == "short" || name == "int16") return ScalarType::kInt16;
  if (name == "ushort" || name == "uint16") return ScalarType::kUint16;
  if (name == "int" || name == "int32") return ScalarType::kInt32;
  if (name == "uint" || name == "uint32") return ScalarType::kUint32;
  if (name == "float" || name == "float32") return ScalarType::kFloat32;
  if (name == "double" || name == "float64") return ScalarType::kFloat64;
  return std::nullopt;
}

std::size_t scalarSize(ScalarType type) {
  switch (type) {
    case ScalarType::kInt8:
    case ScalarType::kUint8: return 1;
    case ScalarType::kInt16:
    case ScalarType::kUint16: return 2;
    case ScalarType::kInt32:
    case ScalarType::kUint32:
    case ScalarType::kFloat32: return 4;
    case ScalarType::kFloat64: return 8;
  }
  return 0;
}

struct VertexProperty {
  std::string name;
  ScalarType type;
  std::size_t offset;  ///< Byte offset inside a binary vertex record.
};

// Indices into PlyHeader::properties of the fields the reader keeps.
constexpr std::array<const char*, 3> kCoordinateNames = {"x", "y", "z"};
constexpr std::array<const char*, 3> kColorNames = {"red", "green", "blue"};

struct PlyHeader {
  bool ascii = false;
  bool has_format = false;
  bool has_vertex = false;
  std::size_t vertex_count = 0;
  std::vector<VertexProperty> properties;
  std::size_t vertex_size = 0;
  std::array<int, 3> coordinate_index = {-1, -1, -1};
  std::array<int, 3> color_index = {-1, -1, -1};
  std::size_t line_count = 0;  ///< Header lines, so ASCII body errors can name their line.
};

enum class Section { kNone, kVertex, kOther };

bool readLine(std::istream& in, std::string& line) {
  if (!std::getline(in, line)) return false;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

void parseFormatLine(const TextFields& fields, PlyHeader& header) {
  fields.requireCount(3, "format");
  if (fields[1] == "ascii") {
    header.ascii = true;
  } else if (fields[1] == "binary_little_endian") {
    header.ascii = false;
  } else {
    fields.fail("unsupported PLY format '" + std::string(fields[1]) +
                "' (expected ascii or binary_little_endian)");
  }
  if (fields[2] != "1.0") fields.fail("unsupported PLY version '" + std::string(fields[2]) + "'");
  header.has_format = true;
}

Section parseElementLine(const TextFields& fields, PlyHeader& header) {
  fields.requireCount(3, "element");
  const std::int64_t count = fields.integer(2, "element count");
  if (count < 0) fields.fail("negative element count " + std::to_string(count));
  if (fields[1] != "vertex") {
    // Faces and other elements follow the vertices and are never read.
    if (!header.has_vertex) fields.fail("element '" + std::string(fields[1]) + "' before vertex");
    return Section::kOther;
  }
  if (header.has_vertex) fields.fail("second vertex element");
  header.has_vertex = true;
  header.vertex_count = static_cast<std::size_t>(count);
  return Section::kVertex;
}

void recordKeptProperty(const TextFields& fields, PlyHeader& header, int index) {
  const VertexProperty& property = header.properties[static_cast<std::size_t>(index)];
  for (std::size_t axis = 0; axis < 3; ++axis) {
    if (property.name == kCoordinateNames[axis]) {
      if (property.type != ScalarType::kFloat32 && property.type != ScalarType::kFloat64) {
        fields.fail("vertex property " + property.name + " must be float or double");
      }
      header.coordinate_index[axis] = index;
    }
    if (property.name == kColorNames[axis]) {
      if (property.type != ScalarType::kUint8) {
        fields.fail("vertex property " + property.name + " must be uchar");
      }
      header.color_index[axis] = index;
    }
  }
}

void parseVertexProperty(const TextFields& fields, PlyHeader& header) {
  fields.requireAtLeast(2, "property");
  if (fields[1] == "list") fields.fail("list properties in the vertex element are not supported");
  fields.requireCount(3, "property");
  const std::optional<ScalarType> type = scalarTypeFromName(fields[1]);
  if (!type) fields.fail("unknown property type '" + std::string(fields[1]) + "'");
  const std::string name(fields[2]);
  for (const VertexProperty& existing : header.properties) {
    if (existing.name == name) fields.fail("duplicate vertex property '" + name + "'");
  }
  header.properties.push_back({name, *type, header.vertex_size});
  header.vertex_size += scalarSize(*type);
  recordKeptProperty(fields, header, static_cast<int>(header.properties.size()) - 1);
}

void checkCompleteHeader(const PlyHeader& header, const std::string& path) {
  const std::size_t line = header.line_count;
  if (!header.has_format) throw ParseError(path, line, "PLY header has no format line");
  if (!header.has_vertex) throw ParseError(path, line, "PLY header has no vertex element");
  for (std::size_t axis = 0; axis < 3; ++axis) {
    if (header.coordinate_index[axis] < 0) {
      throw ParseError(path, line,
                       std::string("vertex element has no property ") + kCoordinateNames[axis]);
    }
  }
  const int colors =
      (header.color_index[0] >= 0) + (header.color_index[1] >= 0) + (header.color_index[2] >= 0);
  if (colors != 0 && colors != 3) {
    throw ParseError(path, line, "vertex colours need all of red, green and blue");
  }
}

PlyHeader readHeader(std::istream& in, const std::string& path) {
  PlyHeader header;
  std::string line;
  if (!readLine(in, line) || line != "ply") throw ParseError(path, 1, "not a PLY file (no 'ply')");
  header.line_count = 1;
  Section section = Section::kNone;
  while (true) {
    if (!readLine(in, line)) {
      throw ParseError(path, header.line_count, "PLY header has no end_header");
    }
    ++header.line_count;
    const TextFields fields(line, path, header.line_count);
    if (fields.empty()) fields.fail("empty header line");
    const std::string_view keyword = fields[0];
    if (keyword == "end_header") break;
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "format") {
      parseFormatLine(fields, header);
    } else if (keyword == "element") {
      section = parseElementLine(fields, header);
    } else if (keyword == "property") {
      if (section == Section::kNone) fields.fail("property before any element");
      if (section == Section::kVertex) parseVertexProperty(fields, header);
    } else {
      fields.fail("unknown PLY header keyword '" + std::string(keyword) + "'");
    }
  }
  checkCompleteHeader(header, path);
  return header;
}

/// A coordinate as float; infinities and NaN are kept. A finite double that would not round to
/// a finite float is rejected: the conversion is undefined behaviour in C++. The limit is the
/// largest float plus half the spacing there (2^103), so the 9-digit text "3.40282347e+38" of the
/// largest float, a little above it, still reads back.
float toCoordinate(double value, const std::string& path, std::size_t line, std::size_t vertex) {
  constexpr double kLimit = static_cast<double>(std::numeric_limits<float>::max()) + 0x1p103;
  if (std::isfinite(value) && !(std::fabs(value) < kLimit)) {
    throw ParseError(path, line,
                     "vertex " + std::to_string(vertex) + ": coordinate out of float range");
  }
  return static_cast<float>(value);
}

std::uint64_t readLittleEndian(const unsigned char* bytes, std::size_t size) {
  std::uint64_t value = 0;
  for (std::size_t i = 0; i < size; ++i) value |= static_cast<std::uint64_t>(bytes[i]) << (8 * i);
  return value;
}

/// A float or double coordinate of a binary record.
double readBinaryCoordinate(const unsigned char* bytes, ScalarType type) {
  if (type == ScalarType::kFloat32) {
    const auto bits = static_cast<std::uint32_t>(readLittleEndian(bytes, 4));
    float value = 0.0F;
    std::memcpy(&value, &bits, sizeof(value));
    return value;
  }
  const std::uint64_t bits = readLittleEndian(bytes, 8);
  double value = 0.0;
  std::memcpy(&value, &bits, sizeof(value));
  return value;
}

void readAsciiBody(std::istream& in, const PlyHeader& header, const std::string& path,
                   std::size_t remaining_bytes, PointCloud& cloud) {
  // Each property of a vertex takes at least two bytes ("0 "), which bounds the reservation by
  // the file size whatever count the header claims.
  const std::size_t minimal_bytes = 2 * header.properties.size();
  cloud.points.reserve(std::min(header.vertex_count, remaining_bytes / minimal_bytes));
  std::string line;
  for (std::size_t vertex = 0; vertex < header.vertex_count; ++vertex) {
    if (!readLine(in, line)) {
      throw IoError(path, "truncated: header declares " + std::to_string(header.vertex_count) +
                              " vertices, found " + std::to_string(vertex));
    }
    const std::size_t line_number = header.line_count + vertex + 1;
    const TextFields fields(line, path, line_number);
    fields.requireCount(header.properties.size(), "vertex");
    Eigen::Vector3f point;
    for (std::size_t axis = 0; axis < 3; ++axis) {
      const auto index = static_cast<std::size_t>(header.coordinate_index[axis]);
      point[static_cast<Eigen::Index>(axis)] =
          toCoordinate(fields.anyDouble(index, kCoordinateNames[axis]), path, line_number, vertex);
    }
    cloud.points.push_back(point);
    if (header.color_index[0] < 0) continue;
    std::array<std::uint8_t, 3> color{};
    for (std::size_t channel = 0; channel < 3; ++channel) {
      const auto index = static_cast<std::size_t>(header.color_index[channel]);
      const std::int64_t value = fields.integer(index, kColorNames[channel]);
      if (value < 0 || value > 255)
        fields.fail(std::string(kColorNames[channel]) + " out of 0..255");
      color[channel] = static_cast<std::uint8_t>(value);
    }
    cloud.colors.push_back(color);
  }
}

void readBinaryBody(std::istream& in, const PlyHeader& header, const std::string& path,
                    std::size_t remaining_bytes, PointCloud& cloud) {
  // Checked before any allocation: a corrupted count must not reserve beyond the file size.
  if (header.vertex_count > remaining_bytes / header.vertex_size) {
    throw IoError(path, "truncated: header declares " + std::to_string(header.vertex_count) +
                            " vertices of " + std::to_string(header.vertex_size) + " bytes, only " +
                            std::to_string(remaining_bytes) + " bytes follow");
  }
  std::vector<unsigned char> body(header.vertex_count * header.vertex_size);
  if (!in.read(reinterpret_cast<char*>(body.data()), static_cast<std::streamsize>(body.size()))) {
    throw IoError(path, "truncated or unreadable vertex data");
  }
  const bool has_colors = header.color_index[0] >= 0;
  cloud.points.reserve(header.vertex_count);
  if (has_colors) cloud.colors.reserve(header.vertex_count);
  for (std::size_t vertex = 0; vertex < header.vertex_count; ++vertex) {
    const unsigned char* record = body.data() + vertex * header.vertex_size;
    Eigen::Vector3f point;
    for (std::size_t axis = 0; axis < 3; ++axis) {
      const VertexProperty& property =
          header.properties[static_cast<std::size_t>(header.coordinate_index[axis])];
      const double value = readBinaryCoordinate(record + property.offset, property.type);
      point[static_cast<Eigen::Index>(axis)] = toCoordinate(value, path, 0, vertex);
    }
    cloud.points.push_back(point);
    if (!has_colors) continue;
    std::array<std::uint8_t, 3> color{};
    for (std::size_t channel = 0; channel < 3; ++channel) {
      const auto index = static_cast<std::size_t>(header.color_index[channel]);
      color[channel] = record[header.properties[index].offset];
    }
    cloud.colors.push_back(color);
  }
}

void appendLittleEndian(std::string& bytes, float value) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &value, sizeof(bits));
  for (int i = 0; i < 4; ++i) bytes.push_back(static_cast<char>((bits >> (8 * i)) & 0xFFU));
}

void writeHeader(std::ostream& out, const PointCloud& cloud, PlyEncoding encoding) {
  out << "ply\n"
      << "format " << (encoding == PlyEncoding::kAscii ? "ascii" : "binary_little_endian")
      << " 1.0\n"
      << "comment written by engram\n"
      << "element vertex " << cloud.points.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n";
  if (!cloud.colors.empty())
    out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out << "end_header\n";
}

void writeBody(std::ostream& out, const PointCloud& cloud, PlyEncoding encoding) {
  const bool has_colors = !cloud.colors.empty();
  if (encoding == PlyEncoding::kAscii) {
    // max_digits10 of float: the decimal text reads back to the same float.
    out.precision(std::numeric_limits<float>::max_digits10);
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const Eigen::Vector3f& point = cloud.points[i];
      out << point.x() << ' ' << point.y() << ' ' << point.z();
      if (has_colors) {
        for (std::uint8_t channel : cloud.colors[i]) out << ' ' << static_cast<int>(channel);
      }
      out << '\n';
    }
    return;
  }
  std::string record;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    record.clear();
    for (int axis = 0; axis < 3; ++axis) appendLittleEndian(record, cloud.points[i][axis]);
    if (has_colors) {
      for (std::uint8_t channel : cloud.colors[i]) record.push_back(static_cast<char>(channel));
    }
    out.write(record.data(), static_cast<std::streamsize>(record.size()));
  }
}

}  // namespace

void writePly(const PointCloud& cloud, const std::string& path, PlyEncoding encoding) {
  if (!cloud.colors.empty() && cloud.colors.size() != cloud.points.size()) {
    throw DataError(path + ": point cloud has " + std::to_string(cloud.points.size()) +
                    " points but " + std::to_string(cloud.colors.size()) + " colours");
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) throw IoError(path, "cannot open for writing");
  out.imbue(std::locale::classic());  // A decimal point whatever the global locale.
  writeHeader(out, cloud, encoding);
  writeBody(out, cloud, encoding);
  out.close();
  if (!out) throw IoError(path, "write failed");
}

PointCloud readPly(const std::string& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) throw IoError(path, "is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "cannot open for reading");
  const PlyHeader header = readHeader(in, path);
  const std::streamoff body_start = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff file_end = in.tellg();
  in.seekg(body_start);
  if (body_start < 0 || file_end < body_start || !in) throw IoError(path, "cannot seek in file");
  const auto remaining_bytes = static_cast<std::size_t>(file_end - body_start);
  PointCloud cloud;
  if (header.ascii) {
    readAsciiBody(in, header, path, remaining_bytes, cloud);
  } else {
    readBinaryBody(in, header, path, remaining_bytes, cloud);
  }
  return cloud;
}

}  // namespace engram::io
