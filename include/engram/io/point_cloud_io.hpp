// PLY point clouds (ASCII and binary little-endian): write, and read back what we write.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engram/export.hpp"

namespace engram::io {

/// Points (metres) with optional per-point colours (r, g, b); `colors` is empty or has one
/// entry per point.
struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<std::array<std::uint8_t, 3>> colors;
};

enum class PlyEncoding { kAscii, kBinaryLittleEndian };

/// Writes "x y z" float properties and, when colours are present, "red green blue" uchar.
/// Throws DataError when colors has the wrong size, IoError when the file cannot be written.
ENGRAM_EXPORT void writePly(const PointCloud& cloud, const std::string& path,
                            PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

/// Reads a PLY file with a vertex element of float/double x y z and optional uchar red green
/// blue (other vertex properties are skipped; other elements must come after the vertices).
/// Throws ParseError naming the file and header line, IoError for a truncated body.
ENGRAM_EXPORT PointCloud readPly(const std::string& path);

}  // namespace engram::io
