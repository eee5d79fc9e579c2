// Figures: drawn where the data says, with axes and legend, the same in PNG and SVG.
#include "plot.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engram/core/errors.hpp"
#include "test_data.hpp"

namespace engram::report {
namespace {

Figure squareFigure() {
  Figure figure;
  figure.title = "A square";
  figure.x_label = "x (m)";
  figure.y_label = "y (m)";
  figure.equal_aspect = true;
  Series square = makeSeries("square", SeriesStyle::kLine, cv::Scalar(0, 0, 255), 3.0);
  square.points = {{0, 0}, {10, 0}, {10, 10}, {0, 10}, {0, 0}};
  figure.series.push_back(square);
  figure.reference_lines.push_back({5.0, "limit", cv::Scalar(255, 0, 0), true});
  return figure;
}

// Pixels of (about) this BGR colour.
int countColour(const cv::Mat& image, const cv::Scalar& colour) {
  cv::Mat mask;
  cv::inRange(image, colour - cv::Scalar(40, 40, 40), colour + cv::Scalar(40, 40, 40), mask);
  return cv::countNonZero(mask);
}

TEST(Plot, DrawsTheDataInsideTheAxesWithEqualAspect) {
  Figure figure = squareFigure();
  figure.series[0].label.clear();  // no legend, whose samples would share the colours
  figure.reference_lines[0].label.clear();
  const cv::Mat image = renderFigure(figure);
  ASSERT_EQ(image.size(), figure.size);
  ASSERT_EQ(image.type(), CV_8UC3);
  // The red square: its left and right sides are as far apart as its top and bottom.
  cv::Mat red;
  cv::inRange(image, cv::Scalar(0, 0, 200), cv::Scalar(60, 60, 255), red);
  const cv::Rect box = cv::boundingRect(red);
  EXPECT_GT(box.width, 300);
  EXPECT_NEAR(box.width, box.height, 4) << "equal aspect";
  // The blue dashed reference line crosses the plot at mid height of the square.
  cv::Mat blue;
  cv::inRange(image, cv::Scalar(200, 0, 0), cv::Scalar(255, 60, 60), blue);
  const cv::Rect line = cv::boundingRect(blue);
  EXPECT_GT(line.width, box.width);
  EXPECT_NEAR(line.y + line.height / 2.0, box.y + box.height / 2.0, 12.0);
  EXPECT_GT(countColour(image, cv::Scalar(0, 0, 0)), 500) << "axes, ticks and text";
}

TEST(Plot, WritesPngAndSvgAndNamesAFileThatCannotBeWritten) {
  testing::TemporaryDirectory folder;
  const Figure figure = squareFigure();
  writeFigure(figure, folder.file("square.png"));
  writeFigure(figure, folder.file("square.svg"));
  const cv::Mat png = cv::imread(folder.file("square.png"));
  EXPECT_EQ(png.size(), figure.size);
  std::ifstream svg_file(folder.file("square.svg"));
  std::stringstream svg;
  svg << svg_file.rdbuf();
  for (const char* part : {"<svg", "A square", "x (m)", "y (m)", "square", "limit", "polyline",
                           "stroke-dasharray", "</svg>"}) {
    EXPECT_NE(svg.str().find(part), std::string::npos) << part;
  }
  try {
    writeFigure(figure, folder.file("missing/square.svg"));
    FAIL() << "wrote into a missing folder";
  } catch (const IoError& error) {
    EXPECT_NE(std::string(error.what()).find("missing/square.svg"), std::string::npos);
  }
}

TEST(Plot, FlatOrEmptyDataStillGivesAFigure) {
  Figure figure;
  figure.title = "flat";
  Series flat = makeSeries("flat", SeriesStyle::kMarkers, cv::Scalar(0, 120, 0), 3.0);
  flat.points = {{1, 2}, {1, 2}};
  figure.series.push_back(flat);
  EXPECT_GT(countColour(renderFigure(figure), cv::Scalar(0, 120, 0)), 10);
  figure.series.clear();
  EXPECT_EQ(renderFigure(figure).size(), figure.size);
}

}  // namespace
}  // namespace engram::report
