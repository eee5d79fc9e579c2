#include "engram/io/image_sequence.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <string_view>
#include <system_error>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"

namespace engram::io {
namespace {

bool isDigit(char c) {
  return c >= '0' && c <= '9';
}

std::size_t digitRunEnd(const std::string& text, std::size_t begin) {
  std::size_t end = begin;
  while (end < text.size() && isDigit(text[end])) ++end;
  return end;
}

/// Compares the digit runs a[a_begin, a_end) and b[b_begin, b_end) by numeric value without
/// converting them to integers, so runs longer than any integer type still compare correctly:
/// after stripping leading zeros, the longer run is larger, and runs of equal length compare
/// lexicographically. Returns <0, 0, >0.
int compareDigitRuns(const std::string& a, std::size_t a_begin, std::size_t a_end,
                     const std::string& b, std::size_t b_begin, std::size_t b_end) {
  while (a_begin < a_end && a[a_begin] == '0') ++a_begin;
  while (b_begin < b_end && b[b_begin] == '0') ++b_begin;
  const std::size_t a_length = a_end - a_begin;
  const std::size_t b_length = b_end - b_begin;
  if (a_length != b_length) return a_length < b_length ? -1 : 1;
  return a.compare(a_begin, a_length, b, b_begin, b_length);
}

/// Extensions (lower case, with the dot) of the image files listImagesInNaturalOrder keeps.
constexpr std::array<std::string_view, 8> kImageExtensions = {".jpg", ".jpeg", ".png", ".bmp",
                                                              ".pgm", ".ppm",  ".tif", ".tiff"};

bool hasImageExtension(const std::filesystem::path& file) {
  std::string extension = file.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return std::find(kImageExtensions.begin(), kImageExtensions.end(), extension) !=
         kImageExtensions.end();
}

/// Converts a decoded frame to the layout SensorData expects (CV_8UC3 BGR or CV_8UC1 grey);
/// video backends may deliver grey or BGRA frames whatever was asked for.
cv::Mat toFrameLayout(const cv::Mat& frame, bool grayscale, const std::string& path) {
  if (frame.depth() != CV_8U) {
    throw IoError(path,
                  "unsupported frame type " + cv::typeToString(frame.type()) + " (expected 8-bit)");
  }
  const int channels = frame.channels();
  cv::Mat converted;
  if (grayscale) {
    if (channels == 1) return frame;
    cv::cvtColor(frame, converted, channels == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  } else {
    if (channels == 3) return frame;
    cv::cvtColor(frame, converted, channels == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  }
  return converted;
}

/// Opens `path` with the first file-decoding backend that accepts it. CAP_ANY would also probe
/// camera backends (V4L2, GPhoto2, ...) with a file name, which for an undecodable file takes
/// over a second of USB scanning and leaks memory inside libgphoto2. Builds with none of these
/// backends fall back to CAP_ANY.
bool openWithFileBackend(cv::VideoCapture& capture, const std::string& path) {
  bool any_backend = false;
  for (const cv::VideoCaptureAPIs api : {cv::CAP_FFMPEG, cv::CAP_GSTREAMER, cv::CAP_OPENCV_MJPEG}) {
    if (!cv::videoio_registry::hasBackend(api)) continue;
    any_backend = true;
    if (capture.open(path, api)) return true;
  }
  return !any_backend && capture.open(path);
}

SensorData makeFrame(cv::Mat image, std::size_t index, double rate_hz) {
  SensorData data;
  data.id = static_cast<std::int64_t>(index) + 1;
  data.stamp = static_cast<double>(index) / rate_hz;
  data.image = std::move(image);
  return data;
}

class ImageFolderSource final : public ImageSource {
 public:
  ImageFolderSource(std::filesystem::path folder, std::vector<std::string> names,
                    const ImageSourceOptions& options)
      : folder_(std::move(folder)), names_(std::move(names)), options_(options) {}

  // The index advances before decoding, so a caller that catches the IoError of a corrupted
  // file can call next() again and continue with the following file.
  std::optional<SensorData> next() override {
    if (next_index_ >= names_.size()) return std::nullopt;
    const std::size_t index = next_index_++;
    const std::string path = (folder_ / names_[index]).string();
    const int flags = options_.grayscale ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR;
    cv::Mat image;
    try {
      image = cv::imread(path, flags);
    } catch (const cv::Exception& error) {
      throw IoError(path, std::string("cannot decode image: ") + error.what());
    }
    if (image.empty()) throw IoError(path, "cannot read or decode image");
    return makeFrame(toFrameLayout(image, options_.grayscale, path), index, options_.rate_hz);
  }

  std::optional<std::size_t> size() const override { return names_.size(); }

 private:
  std::filesystem::path folder_;
  std::vector<std::string> names_;
  ImageSourceOptions options_;
  std::size_t next_index_ = 0;
};

class VideoSource final : public ImageSource {
 public:
  VideoSource(const std::string& path, const ImageSourceOptions& options)
      : path_(path), options_(options) {
    // A clearer message than the backend's for the common wrong path; URLs ("rtsp://...")
    // are left to the backend.
    std::error_code lookup_error;
    if (path.find("://") == std::string::npos && !std::filesystem::exists(path, lookup_error)) {
      throw IoError(path, "no such video file");
    }
    try {
      if (!openWithFileBackend(capture_, path)) throw IoError(path, "cannot open video");
      const double count = capture_.get(cv::CAP_PROP_FRAME_COUNT);
      // Some backends report 0, a negative value or garbage for streams of unknown length.
      if (std::isfinite(count) && count > 0.0 && count < 1e15) {
        frame_count_ = static_cast<std::size_t>(count);
      }
    } catch (const cv::Exception& error) {
      throw IoError(path, std::string("cannot open video: ") + error.what());
    }
  }

  std::optional<SensorData> next() override {
    cv::Mat frame;
    try {
      if (!capture_.read(frame) || frame.empty()) return std::nullopt;
    } catch (const cv::Exception& error) {
      throw IoError(path_,
                    "cannot decode frame " + std::to_string(next_index_ + 1) + ": " + error.what());
    }
    const std::size_t index = next_index_++;
    return makeFrame(toFrameLayout(frame, options_.grayscale, path_), index, options_.rate_hz);
  }

  std::optional<std::size_t> size() const override { return frame_count_; }

 private:
  std::string path_;
  ImageSourceOptions options_;
  cv::VideoCapture capture_;
  std::optional<std::size_t> frame_count_;
  std::size_t next_index_ = 0;
};

}  // namespace

std::optional<std::string> ImageSourceOptions::validate() const {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) {
    return optionViolation("ImageSourceOptions::rate_hz", rate_hz, "> 0, finite");
  }
  return std::nullopt;
}

// Natural order: both names are cut into tokens, a maximal run of ASCII digits or a single
// other character. Two digit runs compare by numeric value; any other pair of tokens compares
// by the unsigned value of its first character, which is case-sensitive ('B' < 'a') and puts
// all numbers between the characters below '0' and those above '9'. A name that is a prefix
// (in tokens) of another comes first. Names equal in tokens but different in spelling
// ("01" and "1") fall back to plain string comparison, so the order is strict and total.
bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0;
  std::size_t j = 0;
  while (i < a.size() && j < b.size()) {
    if (isDigit(a[i]) && isDigit(b[j])) {
      const std::size_t a_end = digitRunEnd(a, i);
      const std::size_t b_end = digitRunEnd(b, j);
      const int order = compareDigitRuns(a, i, a_end, b, j, b_end);
      if (order != 0) return order < 0;
      i = a_end;
      j = b_end;
      continue;
    }
    const auto a_char = static_cast<unsigned char>(a[i]);
    const auto b_char = static_cast<unsigned char>(b[j]);
    if (a_char != b_char) return a_char < b_char;
    ++i;
    ++j;
  }
  const bool a_ended = i >= a.size();
  const bool b_ended = j >= b.size();
  if (a_ended != b_ended) return a_ended;
  return a < b;
}

std::vector<std::string> listImagesInNaturalOrder(const std::string& folder) {
  std::error_code error;
  if (!std::filesystem::exists(folder, error)) throw IoError(folder, "folder does not exist");
  if (!std::filesystem::is_directory(folder, error)) throw IoError(folder, "not a folder");
  std::vector<std::string> names;
  std::filesystem::directory_iterator entry(folder, error);
  if (error) throw IoError(folder, "cannot list folder: " + error.message());
  for (; entry != std::filesystem::directory_iterator(); entry.increment(error)) {
    if (error) break;
    std::error_code type_error;
    if (!entry->is_regular_file(type_error) || !hasImageExtension(entry->path())) continue;
    names.push_back(entry->path().filename().string());
  }
  if (error) throw IoError(folder, "cannot list folder: " + error.message());
  std::sort(names.begin(), names.end(), naturalLess);
  return names;
}

std::unique_ptr<ImageSource> openImageFolder(const std::string& folder,
                                             const ImageSourceOptions& options) {
  requireValid(options);
  std::vector<std::string> names = listImagesInNaturalOrder(folder);
  return std::make_unique<ImageFolderSource>(folder, std::move(names), options);
}

std::unique_ptr<ImageSource> openVideo(const std::string& path, const ImageSourceOptions& options) {
  requireValid(options);
  return std::make_unique<VideoSource>(path, options);
}

std::unique_ptr<ImageSource> openImageSource(const std::string& path,
                                             const ImageSourceOptions& options) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) return openImageFolder(path, options);
  return openVideo(path, options);
}

}  // namespace engram::io
