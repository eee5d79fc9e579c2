#include "engram/io/occupancy_grid_io.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engram/core/errors.hpp"
#include "mutation.hpp"
#include "test_data.hpp"

namespace engram::io {
namespace {

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// A rows x cols grid of random trinary cells (-1, 0, 100).
OccupancyGrid trinaryGrid(int rows, int cols, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_int_distribution<int> pick(0, 2);
  OccupancyGrid grid;
  grid.cells.create(rows, cols, CV_8SC1);
  for (int row = 0; row < rows; ++row) {
    for (int column = 0; column < cols; ++column) {
      const int choice = pick(random);
      grid.cells.at<std::int8_t>(row, column) =
          static_cast<std::int8_t>(choice == 0 ? -1 : (choice == 1 ? 0 : 100));
    }
  }
  grid.resolution = 0.05;
  grid.origin_x = -12.5;
  grid.origin_y = 3.25;
  grid.origin_yaw = 0.1;
  return grid;
}

bool sameCells(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

/// A valid map_server YAML naming `image`, followed by the lines of `extra`.
std::string yamlText(const std::string& image, const std::string& extra = "") {
  return "image: " + image +
         "\nresolution: 0.1\norigin: [1.0, 2.0, 0.5]\nnegate: 0\noccupied_thresh: 0.65\n"
         "free_thresh: 0.196\n" +
         extra;
}

ParseError parseErrorOf(const std::string& yaml_path) {
  try {
    readOccupancyGrid(yaml_path);
  } catch (const ParseError& error) {
    return error;
  }
  ADD_FAILURE() << yaml_path << ": expected ParseError";
  throw std::runtime_error("no ParseError");
}

// --- round trip and layout -------------------------------------------------------------------

TEST(OccupancyGridIo, TrinaryGridRoundTripsExactly) {
  testing::TemporaryDirectory folder;
  const OccupancyGrid grid = trinaryGrid(23, 37, 5U);
  writeOccupancyGrid(grid, folder.file("map"));
  const OccupancyGrid read = readOccupancyGrid(folder.file("map.yaml"));
  EXPECT_TRUE(sameCells(read.cells, grid.cells));
  EXPECT_EQ(read.resolution, grid.resolution);
  EXPECT_EQ(read.origin_x, grid.origin_x);
  EXPECT_EQ(read.origin_y, grid.origin_y);
  EXPECT_EQ(read.origin_yaw, grid.origin_yaw);
}

TEST(OccupancyGridIo, MetadataWithManyDigitsRoundTripsExactly) {
  testing::TemporaryDirectory folder;
  OccupancyGrid grid = trinaryGrid(4, 3, 6U);
  grid.resolution = 1.0 / 3.0;
  grid.origin_x = -1234.5678901234567;
  grid.origin_y = 1e-17;
  grid.origin_yaw = -3.141592653589793;
  writeOccupancyGrid(grid, folder.file("precise"));
  const OccupancyGrid read = readOccupancyGrid(folder.file("precise.yaml"));
  EXPECT_EQ(read.resolution, grid.resolution);
  EXPECT_EQ(read.origin_x, grid.origin_x);
  EXPECT_EQ(read.origin_y, grid.origin_y);
  EXPECT_EQ(read.origin_yaw, grid.origin_yaw);
}

TEST(OccupancyGridIo, FilesFollowTheMapServerLayout) {
  testing::TemporaryDirectory folder;
  OccupancyGrid grid;
  grid.cells = cv::Mat(3, 4, CV_8SC1, cv::Scalar(0));
  grid.cells.at<std::int8_t>(0, 0) = 100;  // Lowest y: the last image row.
  grid.cells.at<std::int8_t>(2, 3) = -1;   // Highest y: the first image row.
  writeOccupancyGrid(grid, folder.file("layout"));

  const std::string pgm = readText(folder.file("layout.pgm"));
  EXPECT_EQ(pgm.rfind("P5", 0), 0U);
  const cv::Mat pixels = cv::imread(folder.file("layout.pgm"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(pixels.type(), CV_8UC1);
  ASSERT_EQ(pixels.size(), cv::Size(4, 3));
  EXPECT_EQ(pixels.at<std::uint8_t>(2, 0), 0);    // Occupied.
  EXPECT_EQ(pixels.at<std::uint8_t>(0, 3), 205);  // Unknown.
  EXPECT_EQ(pixels.at<std::uint8_t>(0, 0), 254);  // Free.

  const std::string yaml = readText(folder.file("layout.yaml"));
  EXPECT_NE(yaml.find("image: layout.pgm\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("resolution: 0.05\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("origin: [0, 0, 0]\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("negate: 0\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("occupied_thresh: 0.65\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("free_thresh: 0.196\n"), std::string::npos) << yaml;
}

TEST(OccupancyGridIo, IntermediateProbabilitiesAreWrittenTrinary) {
  testing::TemporaryDirectory folder;
  OccupancyGrid grid;
  const std::int8_t values[] = {-1, 0, 10, 19, 20, 50, 64, 65, 90, 100};
  grid.cells.create(1, 10, CV_8SC1);
  for (int i = 0; i < 10; ++i) grid.cells.at<std::int8_t>(0, i) = values[i];
  writeOccupancyGrid(grid, folder.file("levels"));
  const cv::Mat pixels = cv::imread(folder.file("levels.pgm"), cv::IMREAD_UNCHANGED);
  const int expected_pixels[] = {205, 254, 254, 254, 205, 205, 205, 0, 0, 0};
  const int expected_cells[] = {-1, 0, 0, 0, -1, -1, -1, 100, 100, 100};
  const OccupancyGrid read = readOccupancyGrid(folder.file("levels.yaml"));
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(pixels.at<std::uint8_t>(0, i), expected_pixels[i]) << "value " << int{values[i]};
    EXPECT_EQ(read.cells.at<std::int8_t>(0, i), expected_cells[i]) << "value " << int{values[i]};
  }
}

// --- reading maps from other tools -----------------------------------------------------------

TEST(OccupancyGridIo, ReadsCommentsQuotesNegateAndAnAbsoluteImagePath) {
  testing::TemporaryDirectory folder;
  // A png with negate 1: the occupancy is pixel / 255.
  const cv::Mat pixels = (cv::Mat_<std::uint8_t>(2, 3) << 0, 128, 255, 10, 240, 100);
  const std::string image = folder.file("negated.png");
  ASSERT_TRUE(cv::imwrite(image, pixels));
  const std::string yaml = folder.file("negated.yaml");
  writeText(yaml, "# saved by a map tool\n\nimage: \"" + image +
                      "\"  # absolute\n"
                      "resolution: 0.025\r\norigin: [-3,4.5 , 1e-1]\n  negate: 1\n"
                      "occupied_thresh: 0.9\nfree_thresh: 0.1\n");
  const OccupancyGrid grid = readOccupancyGrid(yaml);
  EXPECT_EQ(grid.resolution, 0.025);
  EXPECT_EQ(grid.origin_x, -3.0);
  EXPECT_EQ(grid.origin_y, 4.5);
  EXPECT_EQ(grid.origin_yaw, 0.1);
  // Image row 1 is grid row 0: pixels 10, 240, 100 -> p 0.04, 0.94, 0.39.
  const cv::Mat expected = (cv::Mat_<std::int8_t>(2, 3) << 0, 100, -1, 0, -1, 100);
  EXPECT_TRUE(sameCells(grid.cells, expected)) << grid.cells;
}

TEST(OccupancyGridIo, RelativeImagePathIsRelativeToTheYamlFolder) {
  testing::TemporaryDirectory folder;
  std::filesystem::create_directories(folder.path() / "maps" / "images");
  ASSERT_TRUE(
      cv::imwrite(folder.file("maps/images/floor.pgm"), cv::Mat(2, 2, CV_8UC1, cv::Scalar(0))));
  writeText(folder.file("maps/floor.yaml"), yamlText("images/floor.pgm"));
  const OccupancyGrid grid = readOccupancyGrid(folder.file("maps/floor.yaml"));
  EXPECT_TRUE(sameCells(grid.cells, cv::Mat(2, 2, CV_8SC1, cv::Scalar(100))));
}

// --- bad YAML --------------------------------------------------------------------------------

TEST(OccupancyGridIo, BadYamlLinesAreParseErrorsNamingFileLineAndKey) {
  testing::TemporaryDirectory folder;
  ASSERT_TRUE(cv::imwrite(folder.file("map.pgm"), cv::Mat(2, 2, CV_8UC1, cv::Scalar(254))));
  const struct {
    const char* name;
    std::string text;
    std::size_t line;
    const char* mentions;
  } cases[] = {
      {"unknown_key", yamlText("map.pgm", "mode: trinary\n"), 7, "mode"},
      {"duplicate", yamlText("map.pgm", "negate: 0\n"), 7, "negate"},
      {"no_colon", yamlText("map.pgm", "just words\n"), 7, "key: value"},
      {"resolution_text", "image: map.pgm\nresolution: fine\n", 2, "resolution"},
      {"resolution_zero", "image: map.pgm\nresolution: 0\n", 2, "resolution"},
      {"resolution_nan", "image: map.pgm\nresolution: nan\n", 2, "resolution"},
      {"origin_brackets", "image: map.pgm\norigin: 1, 2, 3\n", 2, "origin"},
      {"origin_count", "image: map.pgm\norigin: [1, 2]\n", 2, "origin"},
      {"origin_text", "image: map.pgm\norigin: [1, x, 2]\n", 2, "origin"},
      {"negate_two", "negate: 2\n", 1, "negate"},
      {"threshold_range", "occupied_thresh: 1.5\n", 1, "occupied_thresh"},
      {"empty_image", "image:\n", 1, "image"},
  };
  for (const auto& bad : cases) {
    const std::string path = folder.file(std::string(bad.name) + ".yaml");
    writeText(path, bad.text);
    const ParseError error = parseErrorOf(path);
    EXPECT_EQ(error.path(), path) << bad.name;
    EXPECT_EQ(error.line(), bad.line) << bad.name << ": " << error.what();
    EXPECT_NE(std::string(error.what()).find(bad.mentions), std::string::npos)
        << bad.name << ": " << error.what();
  }
}

TEST(OccupancyGridIo, MissingKeysAndInconsistentThresholdsAreParseErrors) {
  testing::TemporaryDirectory folder;
  const char* keys[] = {"image",  "resolution",      "origin",
                        "negate", "occupied_thresh", "free_thresh"};
  for (const char* key : keys) {
    std::string text;
    for (const std::string& line :
         {std::string("image: map.pgm"), std::string("resolution: 0.1"),
          std::string("origin: [0, 0, 0]"), std::string("negate: 0"),
          std::string("occupied_thresh: 0.65"), std::string("free_thresh: 0.196")}) {
      if (line.rfind(key + std::string(":"), 0) != 0) text += line + "\n";
    }
    const std::string path = folder.file(std::string("no_") + key + ".yaml");
    writeText(path, text);
    const ParseError error = parseErrorOf(path);
    EXPECT_NE(std::string(error.what()).find(std::string("missing key '") + key + "'"),
              std::string::npos)
        << error.what();
  }
  const std::string swapped = folder.file("swapped.yaml");
  writeText(swapped,
            "image: map.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
            "occupied_thresh: 0.2\nfree_thresh: 0.7\n");
  EXPECT_EQ(parseErrorOf(swapped).line(), 6U);
}

TEST(OccupancyGridIo, MissingYamlOrImageIsAnIoErrorNamingTheFile) {
  testing::TemporaryDirectory folder;
  EXPECT_THROW(readOccupancyGrid(folder.file("missing.yaml")), IoError);
  writeText(folder.file("orphan.yaml"), yamlText("nowhere.pgm"));
  try {
    readOccupancyGrid(folder.file("orphan.yaml"));
    FAIL() << "expected IoError";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), folder.file("nowhere.pgm"));
    EXPECT_NE(std::string(error.what()).find("orphan.yaml:1"), std::string::npos) << error.what();
  }
}

// --- writer errors ---------------------------------------------------------------------------

TEST(OccupancyGridIo, WriterRejectsBadGridsOptionsAndPaths) {
  testing::TemporaryDirectory folder;
  OccupancyGrid grid = trinaryGrid(3, 3, 7U);
  OccupancyGrid wrong_type = grid;
  wrong_type.cells = cv::Mat::zeros(3, 3, CV_8UC1);
  EXPECT_THROW(writeOccupancyGrid(wrong_type, folder.file("a")), DataError);
  OccupancyGrid empty;
  EXPECT_THROW(writeOccupancyGrid(empty, folder.file("b")), DataError);
  OccupancyGrid out_of_range = grid;
  out_of_range.cells = grid.cells.clone();
  out_of_range.cells.at<std::int8_t>(1, 2) = 101;
  EXPECT_THROW(writeOccupancyGrid(out_of_range, folder.file("c")), DataError);
  out_of_range.cells.at<std::int8_t>(1, 2) = -2;
  EXPECT_THROW(writeOccupancyGrid(out_of_range, folder.file("c")), DataError);
  OccupancyGrid bad_resolution = grid;
  bad_resolution.resolution = 0.0;
  EXPECT_THROW(writeOccupancyGrid(bad_resolution, folder.file("d")), DataError);
  OccupancyGrid bad_origin = grid;
  bad_origin.origin_y = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(writeOccupancyGrid(bad_origin, folder.file("e")), DataError);
  EXPECT_THROW(writeOccupancyGrid(grid, folder.file("no/such/folder/map")), IoError);

  OccupancyGridFileOptions options;
  options.free_thresh = 0.7;
  EXPECT_THROW(writeOccupancyGrid(grid, folder.file("f"), options), InvalidOptionsError);
  EXPECT_FALSE(std::filesystem::exists(folder.file("f.pgm")));
}

TEST(OccupancyGridFileOptions, ValidateNamesFieldAndConstraint) {
  EXPECT_FALSE(OccupancyGridFileOptions{}.validate().has_value());
  for (double value : {0.0, 1.0, -0.5, std::numeric_limits<double>::quiet_NaN()}) {
    OccupancyGridFileOptions options;
    options.occupied_thresh = value;
    ASSERT_TRUE(options.validate().has_value()) << value;
    EXPECT_NE(options.validate()->find("OccupancyGridFileOptions::occupied_thresh"),
              std::string::npos);
  }
  for (double value : {0.0, 0.65, 0.9, std::numeric_limits<double>::quiet_NaN()}) {
    OccupancyGridFileOptions options;
    options.free_thresh = value;
    ASSERT_TRUE(options.validate().has_value()) << value;
    EXPECT_NE(options.validate()->find("OccupancyGridFileOptions::free_thresh"), std::string::npos);
  }
}

// --- robustness ------------------------------------------------------------------------------

void expectReadOrEngramError(const std::filesystem::path& yaml) {
  try {
    const OccupancyGrid grid = readOccupancyGrid(yaml.string());
    EXPECT_EQ(grid.cells.type(), CV_8SC1) << yaml;
  } catch (const Error&) {
    // Allowed: a typed error naming the file.
  } catch (const std::exception& error) {
    ADD_FAILURE() << yaml << ": non-engram exception: " << error.what();
  } catch (...) {
    ADD_FAILURE() << yaml << ": unknown exception";
  }
}

TEST(OccupancyGridIo, MutatedYamlAndImageEitherReadOrThrowEngramErrors) {
  testing::TemporaryDirectory folder;
  writeOccupancyGrid(trinaryGrid(30, 40, 8U), folder.file("map"));
  const std::filesystem::path yaml = folder.path() / "map.yaml";
  // Mutated YAMLs next to map.pgm, so the image they name still resolves.
  std::vector<std::filesystem::path> yamls =
      testing::writeTextLineMutations(yaml, folder.path(), 0);
  ASSERT_FALSE(yamls.empty());
  for (const auto& copy : testing::writeMutatedCopies(yaml, folder.path(), 10, 3, 11U)) {
    yamls.push_back(copy);
  }
  // Mutated images, each with a valid YAML naming it.
  const std::filesystem::path images = folder.path() / "images";
  std::filesystem::create_directory(images);
  for (const auto& image :
       testing::writeMutatedCopies(folder.path() / "map.pgm", images, 10, 8, 12U)) {
    const std::string yaml_of_image = (images / (image.stem().string() + ".yaml")).string();
    writeText(yaml_of_image, yamlText(image.filename().string()));
    yamls.emplace_back(yaml_of_image);
  }
  for (const auto& copy : yamls) expectReadOrEngramError(copy);
}

}  // namespace
}  // namespace engram::io
