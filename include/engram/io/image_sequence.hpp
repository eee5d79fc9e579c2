// Image sources: a folder of images in natural numeric order, or a video file.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engram/core/sensor_data.hpp"
#include "engram/export.hpp"

namespace engram::io {

/// Options of the image sources.
struct ENGRAM_EXPORT ImageSourceOptions {
  /// Frame rate used to stamp frames, Hz (> 0; default 1, the paper's acquisition rate):
  /// frame k (0-based) gets stamp k / rate_hz.
  double rate_hz = 1.0;
  /// Convert frames to grey (CV_8UC1) instead of BGR (default false).
  bool grayscale = false;

  std::optional<std::string> validate() const;
};

/// A source of camera frames. next() returns frames in order, std::nullopt at the end.
class ENGRAM_EXPORT ImageSource {
 public:
  virtual ~ImageSource() = default;
  ImageSource() = default;
  ImageSource(const ImageSource&) = delete;
  ImageSource& operator=(const ImageSource&) = delete;

  /// The next frame (image, id = 1-based frame number, stamp) or std::nullopt at the end.
  /// Throws IoError naming the file when an image cannot be decoded.
  virtual std::optional<SensorData> next() = 0;
  /// Number of frames when known in advance (folders; videos report their frame count).
  virtual std::optional<std::size_t> size() const = 0;
};

/// Image file names of `folder` (extensions jpg jpeg png bmp pgm ppm tif tiff, any case) in
/// natural order: digit runs compare by value, so "2.jpg" < "10.jpg" < "img10b.jpg".
/// Throws IoError when the folder does not exist or is not a folder.
ENGRAM_EXPORT std::vector<std::string> listImagesInNaturalOrder(const std::string& folder);

/// Natural-order comparison of two file names (see listImagesInNaturalOrder).
ENGRAM_EXPORT bool naturalLess(const std::string& a, const std::string& b);

/// A folder of images read in natural numeric order.
ENGRAM_EXPORT std::unique_ptr<ImageSource> openImageFolder(const std::string& folder,
                                                           const ImageSourceOptions& options = {});

/// A video file decoded by OpenCV's videoio. Throws IoError when it cannot be opened.
ENGRAM_EXPORT std::unique_ptr<ImageSource> openVideo(const std::string& path,
                                                     const ImageSourceOptions& options = {});

/// A folder → openImageFolder, a file → openVideo.
ENGRAM_EXPORT std::unique_ptr<ImageSource> openImageSource(const std::string& path,
                                                           const ImageSourceOptions& options = {});

}  // namespace engram::io
