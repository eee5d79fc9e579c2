#include "plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engram/core/errors.hpp"

namespace engram::report {
namespace {

enum class Align { kLeft, kCentre, kRight };

// The drawing primitives a figure needs, in pixel coordinates (y down).
class Canvas {
 public:
  virtual ~Canvas() = default;
  virtual void line(cv::Point2d a, cv::Point2d b, const cv::Scalar& colour, double width,
                    bool dashed) = 0;
  virtual void polyline(const std::vector<cv::Point2d>& points, const cv::Scalar& colour,
                        double width) = 0;
  virtual void marker(cv::Point2d centre, Marker marker, double size, const cv::Scalar& colour) = 0;
  /// `anchor` is the baseline point at the text's left, centre or right; `vertical` turns the
  /// text 90 degrees counter-clockwise around it.
  virtual void text(cv::Point2d anchor, const std::string& text, double height,
                    const cv::Scalar& colour, Align align, bool vertical) = 0;
  virtual void rectangle(const cv::Rect2d& box, const cv::Scalar& fill,
                         const cv::Scalar& stroke) = 0;
};

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

// Text metrics shared by both canvases (SVG viewers use similar sans-serif widths).
double textWidth(const std::string& text, double height) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, 1.0, 1, &baseline);
  return size.width * height / std::max(1, size.height);
}

cv::Point toPixel(cv::Point2d p) {
  return {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))};
}

class ImageCanvas final : public Canvas {
 public:
  explicit ImageCanvas(cv::Size size) : image_(size, CV_8UC3, cv::Scalar(255, 255, 255)) {}
  const cv::Mat& image() const { return image_; }

  void line(cv::Point2d a, cv::Point2d b, const cv::Scalar& colour, double width,
            bool dashed) override {
    const int thickness = std::max(1, static_cast<int>(std::lround(width)));
    if (!dashed) {
      cv::line(image_, toPixel(a), toPixel(b), colour, thickness, cv::LINE_AA);
      return;
    }
    const double length = cv::norm(b - a);
    const cv::Point2d step = length > 0.0 ? (b - a) / length : cv::Point2d(0, 0);
    for (double s = 0.0; s < length; s += 13.0) {
      cv::line(image_, toPixel(a + step * s), toPixel(a + step * std::min(length, s + 8.0)), colour,
               thickness, cv::LINE_AA);
    }
  }

  void polyline(const std::vector<cv::Point2d>& points, const cv::Scalar& colour,
                double width) override {
    std::vector<cv::Point> pixels;
    pixels.reserve(points.size());
    for (const cv::Point2d& p : points) pixels.push_back(toPixel(p));
    cv::polylines(image_, pixels, false, colour, std::max(1, static_cast<int>(std::lround(width))),
                  cv::LINE_AA);
  }

  void marker(cv::Point2d centre, Marker marker, double size, const cv::Scalar& colour) override {
    const int r = std::max(1, static_cast<int>(std::lround(size)));
    const cv::Point c = toPixel(centre);
    switch (marker) {
      case Marker::kCircle: cv::circle(image_, c, r, colour, cv::FILLED, cv::LINE_AA); break;
      case Marker::kSquare:
        cv::rectangle(image_, c - cv::Point(r, r), c + cv::Point(r, r), colour, cv::FILLED);
        break;
      case Marker::kTriangle:
      case Marker::kDiamond: {
        const std::vector<cv::Point> corners =
            marker == Marker::kTriangle
                ? std::vector<cv::Point>{c + cv::Point(0, -r), c + cv::Point(r, r),
                                         c + cv::Point(-r, r)}
                : std::vector<cv::Point>{c + cv::Point(0, -r), c + cv::Point(r, 0),
                                         c + cv::Point(0, r), c + cv::Point(-r, 0)};
        cv::fillConvexPoly(image_, corners, colour, cv::LINE_AA);
        break;
      }
      case Marker::kCross:
        cv::line(image_, c - cv::Point(r, r), c + cv::Point(r, r), colour, 1, cv::LINE_AA);
        cv::line(image_, c + cv::Point(-r, r), c + cv::Point(r, -r), colour, 1, cv::LINE_AA);
        break;
    }
  }

  void text(cv::Point2d anchor, const std::string& text, double height, const cv::Scalar& colour,
            Align align, bool vertical) override {
    int baseline = 0;
    const cv::Size unit = cv::getTextSize(text, kFont, 1.0, 1, &baseline);
    const double scale = height / std::max(1, unit.height);
    const int thickness = height > 15.0 ? 2 : 1;
    const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
    const double shift = align == Align::kLeft     ? 0.0
                         : align == Align::kCentre ? size.width / 2.0
                                                   : static_cast<double>(size.width);
    if (!vertical) {
      cv::putText(image_, text, toPixel(anchor - cv::Point2d(shift, 0)), kFont, scale, colour,
                  thickness, cv::LINE_AA);
      return;
    }
    // Draw horizontally into a patch, turn it, and copy its ink.
    cv::Mat patch(size.height + baseline + 2, size.width + 2, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(patch, text, cv::Point(1, size.height), kFont, scale, colour, thickness,
                cv::LINE_AA);
    cv::rotate(patch, patch, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int x = static_cast<int>(std::lround(anchor.x)) - size.height;
    const int y = static_cast<int>(std::lround(anchor.y - (size.width - shift)));
    const cv::Rect target =
        cv::Rect(x, y, patch.cols, patch.rows) & cv::Rect(cv::Point(), image_.size());
    if (target.empty()) return;
    const cv::Mat source = patch(cv::Rect(target.x - x, target.y - y, target.width, target.height));
    cv::Mat mask;
    cv::inRange(source, cv::Scalar(255, 255, 255), cv::Scalar(255, 255, 255), mask);
    cv::bitwise_not(mask, mask);
    source.copyTo(image_(target), mask);
  }

  void rectangle(const cv::Rect2d& box, const cv::Scalar& fill, const cv::Scalar& stroke) override {
    const cv::Rect pixels(toPixel(box.tl()), toPixel(box.br()));
    cv::rectangle(image_, pixels, fill, cv::FILLED);
    cv::rectangle(image_, pixels, stroke, 1);
  }

 private:
  cv::Mat image_;
};

std::string svgColour(const cv::Scalar& bgr) {
  char text[32];
  std::snprintf(text, sizeof text, "rgb(%d,%d,%d)", static_cast<int>(bgr[2]),
                static_cast<int>(bgr[1]), static_cast<int>(bgr[0]));
  return text;
}

std::string escapeXml(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

class SvgCanvas final : public Canvas {
 public:
  explicit SvgCanvas(cv::Size size) {
    out_.precision(6);
    out_ << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << size.width << "\" height=\""
         << size.height << "\" viewBox=\"0 0 " << size.width << ' ' << size.height << "\">\n"
         << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  }
  std::string finish() { return out_.str() + "</svg>\n"; }

  void line(cv::Point2d a, cv::Point2d b, const cv::Scalar& colour, double width,
            bool dashed) override {
    out_ << "<line x1=\"" << a.x << "\" y1=\"" << a.y << "\" x2=\"" << b.x << "\" y2=\"" << b.y
         << "\" stroke=\"" << svgColour(colour) << "\" stroke-width=\"" << width << '"'
         << (dashed ? " stroke-dasharray=\"8,5\"" : "") << "/>\n";
  }

  void polyline(const std::vector<cv::Point2d>& points, const cv::Scalar& colour,
                double width) override {
    out_ << "<polyline fill=\"none\" stroke=\"" << svgColour(colour) << "\" stroke-width=\""
         << width << "\" points=\"";
    for (const cv::Point2d& p : points) out_ << p.x << ',' << p.y << ' ';
    out_ << "\"/>\n";
  }

  void marker(cv::Point2d c, Marker marker, double r, const cv::Scalar& colour) override {
    const std::string fill = svgColour(colour);
    switch (marker) {
      case Marker::kCircle:
        out_ << "<circle cx=\"" << c.x << "\" cy=\"" << c.y << "\" r=\"" << r << "\" fill=\""
             << fill << "\"/>\n";
        break;
      case Marker::kSquare:
        out_ << "<rect x=\"" << c.x - r << "\" y=\"" << c.y - r << "\" width=\"" << 2 * r
             << "\" height=\"" << 2 * r << "\" fill=\"" << fill << "\"/>\n";
        break;
      case Marker::kTriangle:
        out_ << "<polygon points=\"" << c.x << ',' << c.y - r << ' ' << c.x + r << ',' << c.y + r
             << ' ' << c.x - r << ',' << c.y + r << "\" fill=\"" << fill << "\"/>\n";
        break;
      case Marker::kDiamond:
        out_ << "<polygon points=\"" << c.x << ',' << c.y - r << ' ' << c.x + r << ',' << c.y << ' '
             << c.x << ',' << c.y + r << ' ' << c.x - r << ',' << c.y << "\" fill=\"" << fill
             << "\"/>\n";
        break;
      case Marker::kCross:
        line({c.x - r, c.y - r}, {c.x + r, c.y + r}, colour, 1.0, false);
        line({c.x - r, c.y + r}, {c.x + r, c.y - r}, colour, 1.0, false);
        break;
    }
  }

  void text(cv::Point2d anchor, const std::string& text, double height, const cv::Scalar& colour,
            Align align, bool vertical) override {
    const char* anchor_name = align == Align::kLeft     ? "start"
                              : align == Align::kCentre ? "middle"
                                                        : "end";
    out_ << "<text x=\"" << anchor.x << "\" y=\"" << anchor.y << "\" font-family=\"sans-serif\" "
         << "font-size=\"" << height * 1.35 << "\" fill=\"" << svgColour(colour)
         << "\" text-anchor=\"" << anchor_name << '"';
    if (vertical) out_ << " transform=\"rotate(-90 " << anchor.x << ' ' << anchor.y << ")\"";
    out_ << '>' << escapeXml(text) << "</text>\n";
  }

  void rectangle(const cv::Rect2d& box, const cv::Scalar& fill, const cv::Scalar& stroke) override {
    out_ << "<rect x=\"" << box.x << "\" y=\"" << box.y << "\" width=\"" << box.width
         << "\" height=\"" << box.height << "\" fill=\"" << svgColour(fill) << "\" stroke=\""
         << svgColour(stroke) << "\"/>\n";
  }

 private:
  std::ostringstream out_;
};

// Axis range [low, high] of the data.
struct Range {
  double low = std::numeric_limits<double>::infinity();
  double high = -std::numeric_limits<double>::infinity();
  void extend(double v) {
    if (!std::isfinite(v)) return;
    low = std::min(low, v);
    high = std::max(high, v);
  }
  bool empty() const { return !(low <= high); }
  double span() const { return high - low; }
};

// A step of 1, 2 or 5 times a power of ten giving about `count` ticks over `span`.
double niceStep(double span, int count) {
  const double raw = span / std::max(1, count);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double factor : {1.0, 2.0, 5.0}) {
    if (factor * power >= raw) return factor * power;
  }
  return 10.0 * power;
}

std::string tickLabel(double value, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char text[48];
  std::snprintf(text, sizeof text, "%.*f", decimals, std::abs(value) < step * 1e-6 ? 0.0 : value);
  return text;
}

// Pads an empty or flat range so that it has a width.
void settle(Range& range) {
  if (range.empty()) {
    range.low = 0.0;
    range.high = 1.0;
  } else if (range.span() <= 0.0) {
    const double pad = std::max(1.0, std::abs(range.low) * 0.1);
    range.low -= pad;
    range.high += pad;
  }
}

void drawFigure(const Figure& figure, Canvas& canvas) {
  const cv::Scalar black(0, 0, 0), grey(200, 200, 200), dark(90, 90, 90);
  const double left = 90.0, right = 25.0, top = 50.0, bottom = 65.0;
  const cv::Rect2d area(left, top, figure.size.width - left - right,
                        figure.size.height - top - bottom);

  Range x_range, y_range;
  for (const Series& series : figure.series) {
    for (const cv::Point2d& p : series.points) {
      x_range.extend(p.x);
      y_range.extend(p.y);
    }
  }
  for (const ReferenceLine& reference : figure.reference_lines) y_range.extend(reference.y);
  if (figure.y_from_zero) y_range.extend(0.0);
  settle(x_range);
  settle(y_range);
  // A 3 % margin so that markers at the extremes stay inside.
  const double x_pad = 0.03 * x_range.span(), y_pad = 0.03 * y_range.span();
  x_range.low -= x_pad;
  x_range.high += x_pad;
  if (!(figure.y_from_zero && y_range.low >= 0.0)) y_range.low -= y_pad;
  y_range.high += y_pad;
  if (figure.equal_aspect) {  // the same metres per pixel on both axes
    const double scale = std::max(x_range.span() / area.width, y_range.span() / area.height);
    const double cx = 0.5 * (x_range.low + x_range.high), cy = 0.5 * (y_range.low + y_range.high);
    x_range = {cx - 0.5 * scale * area.width, cx + 0.5 * scale * area.width};
    y_range = {cy - 0.5 * scale * area.height, cy + 0.5 * scale * area.height};
  }
  const auto toCanvas = [&](cv::Point2d p) {
    return cv::Point2d(area.x + (p.x - x_range.low) / x_range.span() * area.width,
                       area.y + area.height - (p.y - y_range.low) / y_range.span() * area.height);
  };

  // Grid, ticks and their labels.
  const double x_step = niceStep(x_range.span(), 8), y_step = niceStep(y_range.span(), 6);
  for (double x = std::ceil(x_range.low / x_step) * x_step; x <= x_range.high; x += x_step) {
    const cv::Point2d a = toCanvas({x, y_range.low}), b = toCanvas({x, y_range.high});
    canvas.line(a, b, grey, 1.0, false);
    canvas.text(a + cv::Point2d(0, 20), tickLabel(x, x_step), 11.0, dark, Align::kCentre, false);
  }
  for (double y = std::ceil(y_range.low / y_step) * y_step; y <= y_range.high; y += y_step) {
    const cv::Point2d a = toCanvas({x_range.low, y}), b = toCanvas({x_range.high, y});
    canvas.line(a, b, grey, 1.0, false);
    canvas.text(a + cv::Point2d(-8, 5), tickLabel(y, y_step), 11.0, dark, Align::kRight, false);
  }

  // The data, then the reference lines over it.
  for (const Series& series : figure.series) {
    std::vector<cv::Point2d> points;
    points.reserve(series.points.size());
    for (const cv::Point2d& p : series.points) points.push_back(toCanvas(p));
    switch (series.style) {
      case SeriesStyle::kLine:
        if (points.size() >= 2) canvas.polyline(points, series.colour, series.width);
        break;
      case SeriesStyle::kSegments:
        for (std::size_t k = 0; k + 1 < points.size(); k += 2)
          canvas.line(points[k], points[k + 1], series.colour, series.width, false);
        break;
      case SeriesStyle::kMarkers:
        for (const cv::Point2d& p : points)
          canvas.marker(p, series.marker, series.width, series.colour);
        break;
    }
  }
  for (const ReferenceLine& reference : figure.reference_lines) {
    const cv::Point2d a = toCanvas({x_range.low, reference.y});
    const cv::Point2d b = toCanvas({x_range.high, reference.y});
    canvas.line(a, b, reference.colour, 2.0, reference.dashed);
  }
  canvas.line(area.tl(), {area.x, area.y + area.height}, black, 1.0, false);
  canvas.line({area.x, area.y + area.height}, area.br(), black, 1.0, false);

  // Title and axis labels.
  canvas.text({figure.size.width / 2.0, 30.0}, figure.title, 16.0, black, Align::kCentre, false);
  canvas.text({area.x + area.width / 2.0, figure.size.height - 18.0}, figure.x_label, 13.0, black,
              Align::kCentre, false);
  canvas.text({28.0, area.y + area.height / 2.0}, figure.y_label, 13.0, black, Align::kCentre,
              true);

  // The legend, top right inside the plot.
  struct Entry {
    std::string label;
    cv::Scalar colour;
    bool line;
    Marker marker;
    bool dashed;
  };
  std::vector<Entry> entries;
  for (const Series& series : figure.series) {
    if (!series.label.empty() && !series.points.empty())
      entries.push_back({series.label, series.colour, series.style != SeriesStyle::kMarkers,
                         series.marker, false});
  }
  for (const ReferenceLine& reference : figure.reference_lines) {
    if (!reference.label.empty())
      entries.push_back(
          {reference.label, reference.colour, true, Marker::kCircle, reference.dashed});
  }
  if (entries.empty()) return;
  double widest = 0.0;
  for (const Entry& entry : entries) widest = std::max(widest, textWidth(entry.label, 11.0));
  const double row = 20.0;
  const double box_width = widest + 52.0;
  const double box_height = row * static_cast<double>(entries.size()) + 8.0;
  // The corner of the plot where the box hides the fewest data points (top right on a tie).
  const cv::Rect2d corners[] = {
      {area.x + area.width - box_width - 8.0, area.y + 8.0, box_width, box_height},
      {area.x + 8.0, area.y + 8.0, box_width, box_height},
      {area.x + area.width - box_width - 8.0, area.y + area.height - box_height - 8.0, box_width,
       box_height},
      {area.x + 8.0, area.y + area.height - box_height - 8.0, box_width, box_height}};
  cv::Rect2d box = corners[0];
  std::size_t fewest = std::numeric_limits<std::size_t>::max();
  for (const cv::Rect2d& corner : corners) {
    std::size_t hidden = 0;
    for (const Series& series : figure.series) {
      for (const cv::Point2d& p : series.points) hidden += corner.contains(toCanvas(p)) ? 1 : 0;
    }
    if (hidden < fewest) {
      fewest = hidden;
      box = corner;
    }
  }
  canvas.rectangle(box, cv::Scalar(255, 255, 255), dark);
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const Entry& entry = entries[k];
    const double y = box.y + 4.0 + row * (static_cast<double>(k) + 0.5);
    if (entry.line) {
      canvas.line({box.x + 8.0, y}, {box.x + 32.0, y}, entry.colour, 2.0, entry.dashed);
    } else {
      canvas.marker({box.x + 20.0, y}, entry.marker, 4.0, entry.colour);
    }
    canvas.text({box.x + 40.0, y + 5.0}, entry.label, 11.0, black, Align::kLeft, false);
  }
}

bool endsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

cv::Mat renderFigure(const Figure& figure) {
  ImageCanvas canvas(figure.size);
  drawFigure(figure, canvas);
  return canvas.image();
}

void writeFigure(const Figure& figure, const std::string& path) {
  if (endsWith(path, ".svg")) {
    SvgCanvas canvas(figure.size);
    drawFigure(figure, canvas);
    std::ofstream out(path, std::ios::binary);
    out << canvas.finish();
    if (!out) throw IoError(path, "cannot write the figure");
    return;
  }
  if (!cv::imwrite(path, renderFigure(figure))) throw IoError(path, "cannot write the figure");
}

cv::Scalar categoryColour(std::size_t index) {
  // Hues away from the blue, red and green that mark the link kinds (BGR): orange, purple,
  // brown, magenta, olive, black, gold, grey.
  static const cv::Scalar kColours[] = {{14, 127, 255}, {189, 103, 148}, {40, 70, 140},
                                        {194, 60, 227}, {34, 150, 150},  {30, 30, 30},
                                        {0, 190, 240},  {150, 150, 150}};
  return kColours[index % (sizeof kColours / sizeof kColours[0])];
}

Marker categoryMarker(std::size_t index) {
  static const Marker kMarkers[] = {Marker::kCircle, Marker::kSquare, Marker::kTriangle,
                                    Marker::kDiamond, Marker::kCross};
  return kMarkers[index % 5];
}

}  // namespace engram::report
