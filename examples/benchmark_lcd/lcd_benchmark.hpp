// engram-benchmark-lcd's run: the images of the folder, transformed per pass, through one
// Rtabmap, and the times of process() and of its stages tabulated by working-memory size.
#pragma once

#include <engram/rtabmap.hpp>

#include <opencv2/core.hpp>

#include <cstddef>
#include <optional>
#include <string>

namespace lcd_benchmark {

/// The command line, as parsed in main.cpp.
struct Arguments {
  std::string path;
  int passes = 10;
  std::size_t bucket = 100;
  std::optional<std::string> csv_path;
  bool print_options = false;
  engram::RtabmapOptions options;
};

/// Pass k: bit 0 of k mirrors the image horizontally, bit 1 inverts its intensities
/// (255 - value), and (k / 4) % 3 picks a horizontal shear about the centre row of 0, +0.6 or
/// -0.6 (reflected borders): 12 distinct variants, pass 0 the image unchanged. ORB features are
/// rotation- and scale-invariant, so rotations and zooms would still match pass 0; these do not.
cv::Mat transformForPass(const cv::Mat& image, int pass);

/// Processes the folder's images `arguments.passes` times (with --csv, one row per frame), then
/// prints the summary line and the table. Throws engram_tools::UsageError when the folder holds
/// no image, engram::IoError when the CSV file cannot be written.
void run(const Arguments& arguments);

}  // namespace lcd_benchmark
