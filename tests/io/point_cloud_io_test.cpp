#include "engram/io/point_cloud_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>

#include "engram/core/errors.hpp"
#include "mutation.hpp"
#include "test_data.hpp"

namespace engram::io {
namespace {

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

std::string readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

template <typename Value>
void appendLittleEndian(std::string& bytes, Value value) {
  unsigned char raw[sizeof(Value)];
  std::memcpy(raw, &value, sizeof(Value));
  // The test machine is little-endian (x86-64); the reader does not assume it.
  for (unsigned char byte : raw) bytes.push_back(static_cast<char>(byte));
}

PointCloud randomCloud(std::size_t count, bool with_colors, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> coordinate(-50.0F, 50.0F);
  std::uniform_int_distribution<int> channel(0, 255);
  PointCloud cloud;
  for (std::size_t i = 0; i < count; ++i) {
    cloud.points.emplace_back(coordinate(random), coordinate(random), coordinate(random));
    if (with_colors) {
      cloud.colors.push_back({static_cast<std::uint8_t>(channel(random)),
                              static_cast<std::uint8_t>(channel(random)),
                              static_cast<std::uint8_t>(channel(random))});
    }
  }
  // Values whose decimal text is hard to get back exactly.
  using Limits = std::numeric_limits<float>;
  cloud.points.emplace_back(Limits::max(), Limits::lowest(), Limits::min());
  cloud.points.emplace_back(Limits::denorm_min(), -0.0F, 1.0F / 3.0F);
  cloud.points.emplace_back(Limits::infinity(), 1e-30F, 123456789.0F);
  if (with_colors) {
    cloud.colors.push_back({0, 0, 0});
    cloud.colors.push_back({255, 255, 255});
    cloud.colors.push_back({1, 128, 254});
  }
  return cloud;
}

void expectSameCloud(const PointCloud& actual, const PointCloud& expected) {
  ASSERT_EQ(actual.points.size(), expected.points.size());
  ASSERT_EQ(actual.colors.size(), expected.colors.size());
  for (std::size_t i = 0; i < expected.points.size(); ++i) {
    for (int axis = 0; axis < 3; ++axis) {
      // Bitwise: exact, and tells -0 from +0.
      std::uint32_t actual_bits = 0;
      std::uint32_t expected_bits = 0;
      std::memcpy(&actual_bits, &actual.points[i][axis], 4);
      std::memcpy(&expected_bits, &expected.points[i][axis], 4);
      ASSERT_EQ(actual_bits, expected_bits)
          << "point " << i << " axis " << axis << ": " << actual.points[i][axis] << " vs "
          << expected.points[i][axis];
    }
    if (!expected.colors.empty()) {
      ASSERT_EQ(actual.colors[i], expected.colors[i]) << "point " << i;
    }
  }
}

template <typename Exception>
Exception thrownBy(const std::string& path) {
  try {
    readPly(path);
  } catch (const Exception& error) {
    return error;
  } catch (const std::exception& error) {
    ADD_FAILURE() << path << ": unexpected exception " << error.what();
    throw;
  }
  ADD_FAILURE() << path << ": no exception";
  throw std::runtime_error("no exception");
}

// --- round trips -----------------------------------------------------------------------------

TEST(PlyRoundTrip, BothEncodingsWithAndWithoutColoursAreExact) {
  testing::TemporaryDirectory folder;
  for (const PlyEncoding encoding : {PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian}) {
    for (const bool with_colors : {false, true}) {
      const PointCloud cloud = randomCloud(500, with_colors, 42U);
      const std::string path = folder.file("cloud.ply");
      writePly(cloud, path, encoding);
      SCOPED_TRACE(std::string(encoding == PlyEncoding::kAscii ? "ascii" : "binary") +
                   (with_colors ? " with colours" : " without colours"));
      expectSameCloud(readPly(path), cloud);
    }
  }
}

TEST(PlyRoundTrip, EmptyCloud) {
  testing::TemporaryDirectory folder;
  for (const PlyEncoding encoding : {PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian}) {
    writePly(PointCloud{}, folder.file("empty.ply"), encoding);
    const PointCloud cloud = readPly(folder.file("empty.ply"));
    EXPECT_TRUE(cloud.points.empty());
    EXPECT_TRUE(cloud.colors.empty());
  }
}

TEST(PlyRoundTrip, NanCoordinatesSurvive) {
  testing::TemporaryDirectory folder;
  PointCloud cloud;
  cloud.points.emplace_back(std::numeric_limits<float>::quiet_NaN(), 1.0F, 2.0F);
  for (const PlyEncoding encoding : {PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian}) {
    writePly(cloud, folder.file("nan.ply"), encoding);
    const PointCloud read = readPly(folder.file("nan.ply"));
    ASSERT_EQ(read.points.size(), 1U);
    EXPECT_TRUE(std::isnan(read.points[0].x()));
    EXPECT_EQ(read.points[0].z(), 2.0F);
  }
}

TEST(PlyWrite, HeaderAndBodyLayout) {
  testing::TemporaryDirectory folder;
  PointCloud cloud;
  cloud.points.emplace_back(1.5F, -2.0F, 0.25F);
  cloud.colors.push_back({10, 20, 30});
  writePly(cloud, folder.file("a.ply"), PlyEncoding::kAscii);
  const std::string text = readBytes(folder.file("a.ply"));
  EXPECT_EQ(text.rfind("ply\nformat ascii 1.0\n", 0), 0U) << text;
  EXPECT_NE(text.find("element vertex 1\n"), std::string::npos);
  EXPECT_NE(text.find("property float x\nproperty float y\nproperty float z\n"), std::string::npos);
  EXPECT_NE(text.find("property uchar red\nproperty uchar green\nproperty uchar blue\n"),
            std::string::npos);
  EXPECT_NE(text.find("end_header\n1.5 -2 0.25 10 20 30\n"), std::string::npos) << text;

  writePly(cloud, folder.file("b.ply"), PlyEncoding::kBinaryLittleEndian);
  const std::string bytes = readBytes(folder.file("b.ply"));
  EXPECT_NE(bytes.find("format binary_little_endian 1.0\n"), std::string::npos);
  std::string body;
  for (float value : {1.5F, -2.0F, 0.25F}) appendLittleEndian(body, value);
  body += std::string("\x0a\x14\x1e", 3);
  ASSERT_GE(bytes.size(), body.size());
  EXPECT_EQ(bytes.substr(bytes.size() - body.size()), body);
  EXPECT_EQ(bytes.substr(bytes.size() - body.size() - 11, 11), "end_header\n");
}

TEST(PlyWrite, ColourCountMismatchIsADataErrorAndBadPathAnIoError) {
  testing::TemporaryDirectory folder;
  PointCloud cloud = randomCloud(4, true, 1U);
  cloud.colors.pop_back();
  EXPECT_THROW(writePly(cloud, folder.file("bad.ply")), DataError);
  EXPECT_THROW(writePly(randomCloud(2, false, 1U), folder.file("no/such/folder/a.ply")), IoError);
}

// --- files from other writers ----------------------------------------------------------------

TEST(PlyRead, AsciiWithDoublesExtraPropertiesAndFaces) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("other.ply");
  writeBytes(path,
             "ply\r\nformat ascii 1.0\r\ncomment from another tool\r\nobj_info scanner 3\r\n"
             "element vertex 2\r\nproperty double x\r\nproperty float32 nx\r\n"
             "property float64 y\r\nproperty int8 label\r\nproperty float z\r\n"
             "property uint8 red\r\nproperty uchar green\r\nproperty uchar blue\r\n"
             "property ushort intensity\r\n"
             "element face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
             "0.5 9 -1.25 -3 7 1 2 3 65535\r\n1e-3 0 2 4 -8 255 0 128 0\r\n3 0 1 1\r\n");
  const PointCloud cloud = readPly(path);
  ASSERT_EQ(cloud.points.size(), 2U);
  EXPECT_EQ(cloud.points[0], Eigen::Vector3f(0.5F, -1.25F, 7.0F));
  EXPECT_EQ(cloud.points[1], Eigen::Vector3f(1e-3F, 2.0F, -8.0F));
  ASSERT_EQ(cloud.colors.size(), 2U);
  EXPECT_EQ(cloud.colors[0], (std::array<std::uint8_t, 3>{1, 2, 3}));
  EXPECT_EQ(cloud.colors[1], (std::array<std::uint8_t, 3>{255, 0, 128}));
}

TEST(PlyRead, BinaryWithDoublesAndSkippedPropertiesOfEverySize) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("binary.ply");
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2\n"
      "property char a\nproperty double x\nproperty short b\nproperty double y\n"
      "property uint c\nproperty double z\nproperty ushort d\nproperty int e\n"
      "property uchar blue\nproperty uchar green\nproperty uchar red\n"
      "property float f\nproperty int16 g\nproperty uint16 h\nproperty int32 i\nproperty uint32 j\n"
      "end_header\n";
  for (int vertex = 0; vertex < 2; ++vertex) {
    appendLittleEndian<std::int8_t>(bytes, -1);
    appendLittleEndian<double>(bytes, 0.1 + vertex);
    appendLittleEndian<std::int16_t>(bytes, -2);
    appendLittleEndian<double>(bytes, -0.2 - vertex);
    appendLittleEndian<std::uint32_t>(bytes, 3);
    appendLittleEndian<double>(bytes, 1e10 * vertex);
    appendLittleEndian<std::uint16_t>(bytes, 4);
    appendLittleEndian<std::int32_t>(bytes, -5);
    bytes += std::string{static_cast<char>(10 + vertex), 20, 30};
    appendLittleEndian<float>(bytes, 6.0F);
    appendLittleEndian<std::int16_t>(bytes, 7);
    appendLittleEndian<std::uint16_t>(bytes, 8);
    appendLittleEndian<std::int32_t>(bytes, 9);
    appendLittleEndian<std::uint32_t>(bytes, 10);
  }
  writeBytes(path, bytes);
  const PointCloud cloud = readPly(path);
  ASSERT_EQ(cloud.points.size(), 2U);
  EXPECT_EQ(cloud.points[0], Eigen::Vector3f(0.1F, -0.2F, 0.0F));
  EXPECT_EQ(cloud.points[1], Eigen::Vector3f(1.1F, -1.2F, 1e10F));
  ASSERT_EQ(cloud.colors.size(), 2U);
  EXPECT_EQ(cloud.colors[0], (std::array<std::uint8_t, 3>{30, 20, 10}));  // Stored b g r.
  EXPECT_EQ(cloud.colors[1], (std::array<std::uint8_t, 3>{30, 20, 11}));
}

// --- bad input -------------------------------------------------------------------------------

struct BadHeaderCase {
  const char* name;
  const char* header;
  std::size_t line;  ///< Expected ParseError line.
};

TEST(PlyRead, BadHeadersAreParseErrorsNamingFileAndLine) {
  const BadHeaderCase cases[] = {
      {"magic", "plx\nformat ascii 1.0\nend_header\n", 1},
      {"empty", "", 1},
      {"no_end_header", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n", 4},
      {"big_endian", "ply\nformat binary_big_endian 1.0\nend_header\n", 2},
      {"format_fields", "ply\nformat ascii\nend_header\n", 2},
      {"format_version", "ply\nformat ascii 2.0\nend_header\n", 2},
      {"no_format",
       "ply\nelement vertex 0\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n",
       6},
      {"unknown_keyword", "ply\nformat ascii 1.0\nvertices 3\nend_header\n", 3},
      {"negative_count", "ply\nformat ascii 1.0\nelement vertex -4\nend_header\n", 3},
      {"count_not_integer", "ply\nformat ascii 1.0\nelement vertex 4.5\nend_header\n", 3},
      {"unknown_type", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n",
       4},
      {"vertex_list",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar int x\nend_header\n", 4},
      {"integer_x", "ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nend_header\n", 4},
      {"float_red", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float red\nend_header\n", 4},
      {"duplicate",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\n"
       "end_header\n",
       5},
      {"missing_z",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "end_header\n0 0\n",
       6},
      {"partial_colour",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
       "property float y\nproperty float z\nproperty uchar red\nend_header\n",
       8},
      {"face_first", "ply\nformat ascii 1.0\nelement face 0\nelement vertex 0\nend_header\n", 3},
      {"no_vertex", "ply\nformat ascii 1.0\nend_header\n", 3},
      {"property_first", "ply\nformat ascii 1.0\nproperty float x\nend_header\n", 3},
  };
  testing::TemporaryDirectory folder;
  for (const BadHeaderCase& bad : cases) {
    const std::string path = folder.file(std::string(bad.name) + ".ply");
    writeBytes(path, bad.header);
    const ParseError error = thrownBy<ParseError>(path);
    EXPECT_EQ(error.path(), path) << bad.name;
    EXPECT_EQ(error.line(), bad.line) << bad.name << ": " << error.what();
  }
}

constexpr const char* kAsciiHeader =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";

TEST(PlyRead, BadAsciiBodyValuesAreParseErrorsOnTheirLine) {
  const std::pair<const char*, const char*> bodies[] = {
      {"text", "0 0 0 1 2 3\n1 abc 0 1 2 3\n2 2 2 1 2 3\n"},
      {"fields", "0 0 0 1 2 3\n1 1 1 1 2\n2 2 2 1 2 3\n"},
      {"colour", "0 0 0 1 2 3\n1 1 1 1 256 3\n2 2 2 1 2 3\n"},
      {"float_range", "0 0 0 1 2 3\n1 1e39 1 1 2 3\n2 2 2 1 2 3\n"},
  };
  testing::TemporaryDirectory folder;
  for (const auto& [name, body] : bodies) {
    const std::string path = folder.file(std::string(name) + ".ply");
    writeBytes(path, std::string(kAsciiHeader) + body);
    const ParseError error = thrownBy<ParseError>(path);
    EXPECT_EQ(error.line(), 12U) << name << ": " << error.what();  // The 2nd vertex line.
  }
}

TEST(PlyRead, TruncatedBodiesAreIoErrors) {
  testing::TemporaryDirectory folder;
  const std::string ascii = folder.file("ascii.ply");
  writeBytes(ascii, std::string(kAsciiHeader) + "0 0 0 1 2 3\n1 1 1 1 2 3\n");
  EXPECT_EQ(thrownBy<IoError>(ascii).path(), ascii);

  writePly(randomCloud(10, true, 3U), folder.file("full.ply"), PlyEncoding::kBinaryLittleEndian);
  const std::string bytes = readBytes(folder.file("full.ply"));
  const std::string binary = folder.file("binary.ply");
  writeBytes(binary, bytes.substr(0, bytes.size() - 7));
  const IoError error = thrownBy<IoError>(binary);
  EXPECT_EQ(error.path(), binary);
  EXPECT_NE(std::string(error.what()).find("truncated"), std::string::npos) << error.what();
}

TEST(PlyRead, HugeVertexCountsFailWithoutAllocatingThem) {
  testing::TemporaryDirectory folder;
  for (const char* format : {"ascii", "binary_little_endian"}) {
    const std::string path = folder.file(std::string(format) + ".ply");
    writeBytes(path, std::string("ply\nformat ") + format +
                         " 1.0\nelement vertex 9000000000000000000\nproperty float x\n"
                         "property float y\nproperty float z\nend_header\n0 0 0\n");
    EXPECT_EQ(thrownBy<IoError>(path).path(), path) << format;
  }
}

TEST(PlyRead, MissingFileOrFolderIsAnIoError) {
  testing::TemporaryDirectory folder;
  EXPECT_EQ(thrownBy<IoError>(folder.file("missing.ply")).path(), folder.file("missing.ply"));
  EXPECT_THROW(readPly(folder.path().string()), IoError);
}

// --- robustness ------------------------------------------------------------------------------

void expectReadOrEngramError(const std::filesystem::path& path) {
  try {
    const PointCloud cloud = readPly(path.string());
    EXPECT_TRUE(cloud.colors.empty() || cloud.colors.size() == cloud.points.size()) << path;
  } catch (const Error&) {
    // Allowed: a typed error naming the file.
  } catch (const std::exception& error) {
    ADD_FAILURE() << path << ": non-engram exception: " << error.what();
  } catch (...) {
    ADD_FAILURE() << path << ": unknown exception";
  }
}

TEST(PlyRead, MutatedCopiesEitherReadOrThrowEngramErrors) {
  testing::TemporaryDirectory folder;
  const PointCloud cloud = randomCloud(60, true, 9U);
  for (const PlyEncoding encoding : {PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian}) {
    const bool ascii = encoding == PlyEncoding::kAscii;
    const std::filesystem::path source = folder.path() / (ascii ? "ascii.ply" : "binary.ply");
    writePly(cloud, source.string(), encoding);
    const std::filesystem::path mutations = folder.path() / (ascii ? "ascii" : "binary");
    std::filesystem::create_directory(mutations);
    auto copies = testing::writeMutatedCopies(source, mutations, 20, 6, ascii ? 5U : 6U);
    ASSERT_EQ(copies.size(), 40U);
    if (ascii) {
      for (std::size_t line : {0U, 5U, 30U}) {
        const std::filesystem::path lines = mutations / ("lines_" + std::to_string(line));
        std::filesystem::create_directory(lines);
        for (const auto& copy : testing::writeTextLineMutations(source, lines, line)) {
          copies.push_back(copy);
        }
      }
    }
    for (const auto& copy : copies) expectReadOrEngramError(copy);
  }
}

}  // namespace
}  // namespace engram::io
