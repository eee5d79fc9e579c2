// Figures for reports: line and scatter plots with axes, ticks, a legend and a title, drawn
// once through a Canvas to PNG (OpenCV's drawing) and to SVG. Private to the report module.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace engram::report {

/// What a series draws.
enum class SeriesStyle {
  kLine,      ///< a polyline through the points, in order
  kSegments,  ///< independent segments: points (0, 1), (2, 3), ...
  kMarkers,   ///< one marker per point
};

enum class Marker { kCircle, kSquare, kTriangle, kDiamond, kCross };

struct Series {
  std::string label;  ///< in the legend; empty: not listed
  SeriesStyle style = SeriesStyle::kLine;
  cv::Scalar colour{0, 0, 0};  ///< BGR
  double width = 1.5;          ///< line width or marker size, pixels
  Marker marker = Marker::kCircle;
  std::vector<cv::Point2d> points;  ///< data coordinates
};

/// A series without points yet.
inline Series makeSeries(std::string label, SeriesStyle style, const cv::Scalar& colour,
                         double width, Marker marker = Marker::kCircle) {
  Series series;
  series.label = std::move(label);
  series.style = style;
  series.colour = colour;
  series.width = width;
  series.marker = marker;
  return series;
}

/// A horizontal line across the plot (e.g. a time limit).
struct ReferenceLine {
  double y = 0.0;
  std::string label;
  cv::Scalar colour{0, 0, 200};
  bool dashed = true;
};

struct Figure {
  std::string title;
  std::string x_label;  ///< with units, e.g. "frame"
  std::string y_label;  ///< with units, e.g. "time (ms)"
  std::vector<Series> series;
  std::vector<ReferenceLine> reference_lines;
  bool equal_aspect = false;  ///< one data unit is as long on both axes (maps)
  bool y_from_zero = false;   ///< the y axis starts at 0 (times, counts)
  cv::Size size{1000, 650};   ///< pixels
};

/// Draws `figure` into an 8-bit BGR image.
cv::Mat renderFigure(const Figure& figure);
/// Writes `figure` as PNG (`path` ending in .png) or SVG (.svg). Throws IoError naming the file.
void writeFigure(const Figure& figure, const std::string& path);

/// Distinct colours for categories (sessions), BGR, cycling after 8.
cv::Scalar categoryColour(std::size_t index);
/// Distinct markers for categories, cycling after 5.
Marker categoryMarker(std::size_t index);

}  // namespace engram::report
