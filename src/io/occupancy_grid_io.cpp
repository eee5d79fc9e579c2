#include "engram/io/occupancy_grid_io.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <system_error>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "internal/line_reader.hpp"
#include "text_fields.hpp"

namespace engram::io {
namespace {

// Pixel values of map_server's trinary mode.
constexpr std::uint8_t kOccupiedPixel = 0;
constexpr std::uint8_t kUnknownPixel = 205;
constexpr std::uint8_t kFreePixel = 254;

void checkGrid(const OccupancyGrid& grid, const std::string& base_path) {
  if (grid.cells.empty()) throw DataError(base_path + ": occupancy grid is empty");
  if (grid.cells.type() != CV_8SC1) {
    throw DataError(base_path + ": occupancy grid cells are " +
                    cv::typeToString(grid.cells.type()) + ", expected CV_8SC1");
  }
  if (!(grid.resolution > 0.0) || !std::isfinite(grid.resolution)) {
    throw DataError(base_path + ": occupancy grid resolution " + std::to_string(grid.resolution) +
                    " is not > 0 and finite");
  }
  if (!std::isfinite(grid.origin_x) || !std::isfinite(grid.origin_y) ||
      !std::isfinite(grid.origin_yaw)) {
    throw DataError(base_path + ": occupancy grid origin is not finite");
  }
  for (int row = 0; row < grid.cells.rows; ++row) {
    const auto* cells = grid.cells.ptr<std::int8_t>(row);
    for (int column = 0; column < grid.cells.cols; ++column) {
      if (cells[column] < -1 || cells[column] > 100) {
        throw DataError(base_path + ": occupancy grid cell (row " + std::to_string(row) +
                        ", column " + std::to_string(column) +
                        ") = " + std::to_string(cells[column]) + ", expected -1 or 0..100");
      }
    }
  }
}

/// The trinary pixel of a cell value (-1 or 0..100).
std::uint8_t trinaryPixel(int value, const OccupancyGridFileOptions& options) {
  const bool known = value >= 0;
  if (known && value >= options.occupied_thresh * 100.0) return kOccupiedPixel;
  if (known && value <= options.free_thresh * 100.0) return kFreePixel;
  return kUnknownPixel;
}

/// The image of the grid; the first image row is the highest y, so the grid's rows are written
/// in reverse.
cv::Mat toPixels(const cv::Mat& cells, const OccupancyGridFileOptions& options) {
  cv::Mat pixels(cells.rows, cells.cols, CV_8UC1);
  for (int row = 0; row < cells.rows; ++row) {
    const auto* source = cells.ptr<std::int8_t>(row);
    auto* target = pixels.ptr<std::uint8_t>(cells.rows - 1 - row);
    for (int column = 0; column < cells.cols; ++column) {
      target[column] = trinaryPixel(static_cast<int>(source[column]), options);
    }
  }
  return pixels;
}

void writePgm(const cv::Mat& pixels, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw IoError(path, "cannot open for writing");
  out << "P5\n" << pixels.cols << ' ' << pixels.rows << "\n255\n";
  for (int row = 0; row < pixels.rows; ++row) {
    out.write(reinterpret_cast<const char*>(pixels.ptr(row)), pixels.cols);
  }
  out.close();
  if (!out) throw IoError(path, "write failed");
}

/// The shortest decimal text that reads back as the same double.
std::string formatNumber(double value) {
  std::array<char, 64> buffer{};
  const std::to_chars_result result =
      std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

void writeYaml(const std::string& path, const std::string& image_name, const OccupancyGrid& grid,
               const OccupancyGridFileOptions& options) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw IoError(path, "cannot open for writing");
  out << "image: " << image_name << "\n"
      << "resolution: " << formatNumber(grid.resolution) << "\n"
      << "origin: [" << formatNumber(grid.origin_x) << ", " << formatNumber(grid.origin_y) << ", "
      << formatNumber(grid.origin_yaw) << "]\n"
      << "negate: 0\n"
      << "occupied_thresh: " << formatNumber(options.occupied_thresh) << "\n"
      << "free_thresh: " << formatNumber(options.free_thresh) << "\n";
  out.close();
  if (!out) throw IoError(path, "write failed");
}

/// The metadata of a map_server YAML.
struct MapMetadata {
  std::string image;
  std::size_t image_line = 0;
  double resolution = 0.0;
  std::array<double, 3> origin = {0.0, 0.0, 0.0};
  bool negate = false;
  double occupied_thresh = 0.0;
  double free_thresh = 0.0;
};

std::string_view trim(std::string_view text) {
  const std::size_t begin = text.find_first_not_of(" \t\r");
  if (begin == std::string_view::npos) return {};
  const std::size_t end = text.find_last_not_of(" \t\r");
  return text.substr(begin, end - begin + 1);
}

/// The line without a YAML comment: '#' at the start or after a blank starts one, a '#'
/// inside a word (a file name "map#2.pgm") does not.
std::string_view stripComment(std::string_view line) {
  for (std::size_t i = 0; i < line.size(); ++i) {
    if (line[i] == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
      return line.substr(0, i);
    }
  }
  return line;
}

std::string_view unquote(std::string_view value) {
  if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'') &&
      value.back() == value.front()) {
    return value.substr(1, value.size() - 2);
  }
  return value;
}

double parseThreshold(const TextFields& fields, const char* key) {
  fields.requireCount(1, key);
  const double value = fields.finiteDouble(0, key);
  if (value < 0.0 || value > 1.0) fields.fail(std::string(key) + " must be in [0, 1]");
  return value;
}

void parseOrigin(std::string_view value, const std::string& path, std::size_t line,
                 MapMetadata& metadata) {
  if (value.size() < 2 || value.front() != '[' || value.back() != ']') {
    throw ParseError(path, line, "origin: expected [x, y, yaw]");
  }
  std::string numbers(value.substr(1, value.size() - 2));
  for (char& c : numbers) {
    if (c == ',') c = ' ';
  }
  const TextFields fields(numbers, path, line);
  fields.requireCount(3, "origin");
  for (std::size_t i = 0; i < 3; ++i) metadata.origin[i] = fields.finiteDouble(i, "origin");
}

/// Stores the value of `key`; throws ParseError for an unknown key or a bad value.
void parseKey(std::string_view key, std::string_view value, const std::string& path,
              std::size_t line, MapMetadata& metadata) {
  const TextFields fields(value, path, line);
  if (key == "image") {
    metadata.image = std::string(unquote(value));
    metadata.image_line = line;
    if (metadata.image.empty()) fields.fail("image: empty file name");
  } else if (key == "resolution") {
    fields.requireCount(1, "resolution");
    metadata.resolution = fields.finiteDouble(0, "resolution");
    if (!(metadata.resolution > 0.0)) fields.fail("resolution must be > 0");
  } else if (key == "origin") {
    parseOrigin(value, path, line, metadata);
  } else if (key == "negate") {
    fields.requireCount(1, "negate");
    const std::int64_t negate = fields.integer(0, "negate");
    if (negate != 0 && negate != 1) fields.fail("negate must be 0 or 1");
    metadata.negate = negate == 1;
  } else if (key == "occupied_thresh") {
    metadata.occupied_thresh = parseThreshold(fields, "occupied_thresh");
  } else if (key == "free_thresh") {
    metadata.free_thresh = parseThreshold(fields, "free_thresh");
  } else {
    fields.fail("unknown key '" + std::string(key) + "'");
  }
}

MapMetadata readYaml(const std::string& path) {
  constexpr std::array<const char*, 6> kKeys = {"image",  "resolution",      "origin",
                                                "negate", "occupied_thresh", "free_thresh"};
  LineReader reader(path);
  MapMetadata metadata;
  std::map<std::string, std::size_t, std::less<>> key_lines;
  std::string line;
  while (reader.next(line)) {
    const std::string_view content = trim(stripComment(line));
    if (content.empty()) continue;
    const std::size_t colon = content.find(':');
    if (colon == std::string_view::npos) {
      throw ParseError(path, reader.lineNumber(), "expected 'key: value'");
    }
    const std::string_view key = trim(content.substr(0, colon));
    const auto previous = key_lines.find(key);
    if (previous != key_lines.end()) {
      throw ParseError(path, reader.lineNumber(),
                       "duplicate key '" + std::string(key) + "' (first on line " +
                           std::to_string(previous->second) + ")");
    }
    parseKey(key, trim(content.substr(colon + 1)), path, reader.lineNumber(), metadata);
    key_lines.emplace(std::string(key), reader.lineNumber());
  }
  for (const char* key : kKeys) {
    if (key_lines.count(key) == 0)
      throw ParseError(path, 0, std::string("missing key '") + key + "'");
  }
  if (metadata.free_thresh > metadata.occupied_thresh) {
    throw ParseError(path, key_lines["free_thresh"], "free_thresh is above occupied_thresh");
  }
  return metadata;
}

cv::Mat readMapImage(const MapMetadata& metadata, const std::string& yaml_path) {
  std::filesystem::path image_path(metadata.image);
  if (image_path.is_relative())
    image_path = std::filesystem::path(yaml_path).parent_path() / image_path;
  const std::string image_file = image_path.string();
  const std::string context =
      " (image of " + yaml_path + ":" + std::to_string(metadata.image_line) + ")";
  std::error_code lookup_error;
  if (!std::filesystem::is_regular_file(image_path, lookup_error)) {
    throw IoError(image_file, "map image not found" + context);
  }
  cv::Mat pixels;
  try {
    // Grey whatever the file holds: map_server also reduces colour maps to one channel.
    pixels = cv::imread(image_file, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& error) {
    throw IoError(image_file,
                  std::string("cannot decode map image") + context + ": " + error.what());
  }
  if (pixels.empty()) throw IoError(image_file, "cannot read or decode map image" + context);
  return pixels;
}

/// Cells from pixels by map_server's trinary rule, flipping rows back to row 0 = lowest y.
cv::Mat toCells(const cv::Mat& pixels, const MapMetadata& metadata) {
  cv::Mat cells(pixels.rows, pixels.cols, CV_8SC1);
  for (int row = 0; row < pixels.rows; ++row) {
    const auto* source = pixels.ptr<std::uint8_t>(row);
    auto* target = cells.ptr<std::int8_t>(pixels.rows - 1 - row);
    for (int column = 0; column < pixels.cols; ++column) {
      const double pixel = source[column];
      const double occupancy = metadata.negate ? pixel / 255.0 : (255.0 - pixel) / 255.0;
      if (occupancy > metadata.occupied_thresh) {
        target[column] = 100;
      } else if (occupancy < metadata.free_thresh) {
        target[column] = 0;
      } else {
        target[column] = -1;
      }
    }
  }
  return cells;
}

}  // namespace

std::optional<std::string> OccupancyGridFileOptions::validate() const {
  if (!(occupied_thresh > 0.0 && occupied_thresh < 1.0)) {
    return optionViolation("OccupancyGridFileOptions::occupied_thresh", occupied_thresh,
                           "in (0, 1)");
  }
  if (!(free_thresh > 0.0 && free_thresh < occupied_thresh)) {
    return optionViolation("OccupancyGridFileOptions::free_thresh", free_thresh,
                           "in (0, occupied_thresh)");
  }
  return std::nullopt;
}

void writeOccupancyGrid(const OccupancyGrid& grid, const std::string& base_path,
                        const OccupancyGridFileOptions& options) {
  requireValid(options);
  checkGrid(grid, base_path);
  const std::string name = std::filesystem::path(base_path).filename().string();
  if (name.empty()) throw IoError(base_path, "base path has no file name");
  writePgm(toPixels(grid.cells, options), base_path + ".pgm");
  // The image is named relative to the YAML, so the pair can be moved together.
  writeYaml(base_path + ".yaml", name + ".pgm", grid, options);
}

OccupancyGrid readOccupancyGrid(const std::string& yaml_path) {
  const MapMetadata metadata = readYaml(yaml_path);
  OccupancyGrid grid;
  grid.cells = toCells(readMapImage(metadata, yaml_path), metadata);
  grid.resolution = metadata.resolution;
  grid.origin_x = metadata.origin[0];
  grid.origin_y = metadata.origin[1];
  grid.origin_yaw = metadata.origin[2];
  return grid;
}

}  // namespace engram::io
