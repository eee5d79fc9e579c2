#include "engram/io/image_sequence.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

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

std::vector<std::string> expectedSampleNames(int count, const std::string& extension) {
  std::vector<std::string> names;
  for (int i = 1; i <= count; ++i) names.push_back(std::to_string(i) + extension);
  return names;
}

// --- natural order ---------------------------------------------------------------------------

TEST(NaturalLess, DigitRunsCompareByValue) {
  EXPECT_TRUE(naturalLess("2.jpg", "10.jpg"));
  EXPECT_FALSE(naturalLess("10.jpg", "2.jpg"));
  EXPECT_TRUE(naturalLess("10.jpg", "img10b.jpg"));
  EXPECT_TRUE(naturalLess("img2.png", "img10.png"));
  EXPECT_TRUE(naturalLess("img10a.png", "img10b.png"));
  EXPECT_TRUE(naturalLess("a1b2", "a1b10"));
  EXPECT_TRUE(naturalLess("frame_9_left", "frame_10_left"));
}

TEST(NaturalLess, LongDigitRunsDoNotOverflow) {
  EXPECT_TRUE(naturalLess("f99999999999999999999999.png", "f100000000000000000000000.png"));
  EXPECT_TRUE(naturalLess("f123456789012345678901234567890", "f123456789012345678901234567891"));
  EXPECT_FALSE(naturalLess("f123456789012345678901234567891", "f123456789012345678901234567890"));
  EXPECT_TRUE(naturalLess("f00000000000000000000000000000000001", "f2"));
}

TEST(NaturalLess, LeadingZerosTieBreakByRawStringSoTheOrderIsStrict) {
  // Same value: the raw strings decide, so exactly one of the two is less.
  EXPECT_NE(naturalLess("01.jpg", "1.jpg"), naturalLess("1.jpg", "01.jpg"));
  EXPECT_TRUE(naturalLess("01.jpg", "1.jpg"));
  EXPECT_TRUE(naturalLess("001", "2"));
  EXPECT_FALSE(naturalLess("1.jpg", "1.jpg"));
  EXPECT_FALSE(naturalLess("", ""));
}

TEST(NaturalLess, OtherCharactersCompareCaseSensitivelyAndPrefixesComeFirst) {
  EXPECT_TRUE(naturalLess("B.jpg", "a.jpg"));  // 'B' < 'a' in ASCII.
  EXPECT_TRUE(naturalLess("a", "a1"));
  EXPECT_TRUE(naturalLess("", "a"));
  EXPECT_TRUE(naturalLess("a.jpg", "a1.jpg"));  // '.' sorts before every number.
  EXPECT_TRUE(naturalLess("a9z", "a~"));        // '~' sorts after every number.
}

TEST(NaturalLess, IsAStrictTotalOrderOnTrickyNames) {
  const std::vector<std::string> names = {"",
                                          "0",
                                          "00",
                                          "000",
                                          "1",
                                          "01",
                                          "10",
                                          "2",
                                          "a",
                                          "A",
                                          "a0",
                                          "a00",
                                          "a1",
                                          "a01",
                                          "a1b",
                                          "a1b2",
                                          "a1b10",
                                          "a10",
                                          "a2",
                                          "a.jpg",
                                          "a~",
                                          "a_1",
                                          "a 1",
                                          "1a",
                                          "1.jpg",
                                          "10.jpg",
                                          "2.jpg",
                                          "9999999999999999999999",
                                          "10000000000000000000000",
                                          "x-1",
                                          "x-01",
                                          "\xff",
                                          "\x01"};
  for (const std::string& a : names) {
    EXPECT_FALSE(naturalLess(a, a)) << a;
    for (const std::string& b : names) {
      if (a == b) continue;
      EXPECT_NE(naturalLess(a, b), naturalLess(b, a)) << "'" << a << "' vs '" << b << "'";
      for (const std::string& c : names) {
        if (naturalLess(a, b) && naturalLess(b, c)) {
          EXPECT_TRUE(naturalLess(a, c)) << "'" << a << "' < '" << b << "' < '" << c << "'";
        }
      }
    }
  }
}

// --- folder listing --------------------------------------------------------------------------

TEST(ListImagesInNaturalOrder, FiltersByExtensionAnyCaseAndSortsNaturally) {
  testing::TemporaryDirectory folder;
  for (const char* name : {"10.jpg", "2.PNG", "1.jpeg", "3.TIFF", "4.bmp", "5.pgm", "6.ppm",
                           "7.tif", "notes.txt", "image", "8.jpg.bak"}) {
    writeBytes(folder.file(name), "x");
  }
  std::filesystem::create_directory(folder.path() / "9.jpg");  // A folder, not an image.
  const std::vector<std::string> expected = {"1.jpeg", "2.PNG", "3.TIFF", "4.bmp",
                                             "5.pgm",  "6.ppm", "7.tif",  "10.jpg"};
  EXPECT_EQ(listImagesInNaturalOrder(folder.path().string()), expected);
}

TEST(ListImagesInNaturalOrder, MissingFolderOrFileThrowsIoError) {
  testing::TemporaryDirectory folder;
  const std::string missing = folder.file("missing");
  try {
    listImagesInNaturalOrder(missing);
    FAIL() << "expected IoError";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), missing);
  }
  writeBytes(folder.file("file.jpg"), "x");
  EXPECT_THROW(listImagesInNaturalOrder(folder.file("file.jpg")), IoError);
  EXPECT_THROW(openImageFolder(missing), IoError);
}

TEST(ListImagesInNaturalOrder, EmptyFolderGivesAnEmptySource) {
  testing::TemporaryDirectory folder;
  EXPECT_TRUE(listImagesInNaturalOrder(folder.path().string()).empty());
  const auto source = openImageFolder(folder.path().string());
  EXPECT_EQ(source->size(), std::optional<std::size_t>(0));
  EXPECT_FALSE(source->next().has_value());
}

// --- options ---------------------------------------------------------------------------------

TEST(ImageSourceOptions, RateMustBePositiveAndFinite) {
  EXPECT_FALSE(ImageSourceOptions{}.validate().has_value());
  testing::TemporaryDirectory folder;
  for (double rate : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                      std::numeric_limits<double>::infinity()}) {
    ImageSourceOptions options;
    options.rate_hz = rate;
    ASSERT_TRUE(options.validate().has_value()) << rate;
    EXPECT_NE(options.validate()->find("ImageSourceOptions::rate_hz"), std::string::npos);
    EXPECT_THROW(openImageFolder(folder.path().string(), options), InvalidOptionsError);
    EXPECT_THROW(openVideo(folder.file("video.avi"), options), InvalidOptionsError);
    EXPECT_THROW(openImageSource(folder.path().string(), options), InvalidOptionsError);
  }
}

// --- real image folders ----------------------------------------------------------------------

TEST(ImageFolder, RtabmapSamplesLoadInNaturalOrderWithStamps) {
  ENGRAM_REQUIRE_DATA(folder, "lcd/rtabmap_samples/samples");
  EXPECT_EQ(listImagesInNaturalOrder(folder.string()), expectedSampleNames(84, ".jpg"));
  ImageSourceOptions options;
  options.rate_hz = 2.0;
  const auto source = openImageFolder(folder.string(), options);
  ASSERT_EQ(source->size(), std::optional<std::size_t>(84));
  for (int k = 0; k < 84; ++k) {
    const std::optional<SensorData> frame = source->next();
    ASSERT_TRUE(frame.has_value()) << "frame " << k;
    EXPECT_EQ(frame->id, k + 1);
    EXPECT_DOUBLE_EQ(frame->stamp, k / 2.0);
    EXPECT_EQ(frame->image.type(), CV_8UC3);
    EXPECT_EQ(frame->image.cols, 512);
    EXPECT_EQ(frame->image.rows, 384);
    EXPECT_FALSE(frame->validate().has_value()) << *frame->validate();
  }
  EXPECT_FALSE(source->next().has_value());
  EXPECT_FALSE(source->next().has_value());
}

TEST(ImageFolder, FolderFramesMatchTheFilesInOrder) {
  ENGRAM_REQUIRE_DATA(folder, "lcd/rtabmap_samples/samples");
  const auto source = openImageSource(folder.string());  // Dispatches to the folder source.
  for (int k = 1; k <= 3; ++k) {
    const std::optional<SensorData> frame = source->next();
    ASSERT_TRUE(frame.has_value());
    const cv::Mat expected = cv::imread((folder / (std::to_string(k) + ".jpg")).string());
    EXPECT_EQ(cv::norm(frame->image, expected, cv::NORM_INF), 0.0) << "frame " << k;
    EXPECT_DOUBLE_EQ(frame->stamp, k - 1.0);  // Default rate 1 Hz.
  }
}

TEST(ImageFolder, SlambookImagesLoadInColourAndGrey) {
  ENGRAM_REQUIRE_DATA(folder, "lcd/slambook_ch11");
  EXPECT_EQ(listImagesInNaturalOrder(folder.string()), expectedSampleNames(10, ".png"));
  ImageSourceOptions grey;
  grey.grayscale = true;
  for (const ImageSourceOptions& options : {ImageSourceOptions{}, grey}) {
    const auto source = openImageFolder(folder.string(), options);
    ASSERT_EQ(source->size(), std::optional<std::size_t>(10));
    int count = 0;
    while (const std::optional<SensorData> frame = source->next()) {
      ++count;
      EXPECT_EQ(frame->id, count);
      EXPECT_EQ(frame->image.cols, 640);
      EXPECT_EQ(frame->image.rows, 480);
      EXPECT_EQ(frame->image.type(), options.grayscale ? CV_8UC1 : CV_8UC3);
    }
    EXPECT_EQ(count, 10);
  }
}

TEST(ImageFolder, CorruptedImageThrowsIoErrorNamingItAndTheSourceContinues) {
  testing::TemporaryDirectory folder;
  ASSERT_TRUE(cv::imwrite(folder.file("1.png"), cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3))));
  writeBytes(folder.file("x.jpg"), "this is not a JPEG at all \x01\x02\x03\xff\xd8");
  ASSERT_TRUE(cv::imwrite(folder.file("y.png"), cv::Mat(8, 8, CV_8UC1, cv::Scalar(7))));
  const auto source = openImageFolder(folder.path().string());
  ASSERT_EQ(source->size(), std::optional<std::size_t>(3));
  ASSERT_TRUE(source->next().has_value());
  try {
    source->next();
    FAIL() << "expected IoError for x.jpg";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), folder.file("x.jpg"));
    EXPECT_NE(std::string(error.what()).find("x.jpg"), std::string::npos);
  }
  const std::optional<SensorData> last = source->next();
  ASSERT_TRUE(last.has_value());
  EXPECT_EQ(last->id, 3);
  EXPECT_EQ(last->image.type(), CV_8UC3);  // A grey file is converted to BGR.
  EXPECT_FALSE(source->next().has_value());
}

TEST(ImageFolder, MutatedJpegsEitherDecodeOrThrowEngramErrors) {
  ENGRAM_REQUIRE_DATA(image, "lcd/rtabmap_samples/samples/1.jpg");
  testing::TemporaryDirectory folder;
  const auto copies = testing::writeMutatedCopies(image, folder.path(), 8, 20, 1234U);
  ASSERT_EQ(copies.size(), 16U);
  const auto source = openImageFolder(folder.path().string());
  ASSERT_EQ(source->size(), std::optional<std::size_t>(copies.size()));
  std::size_t calls = 0;
  bool ended = false;
  while (!ended && calls <= copies.size()) {
    ++calls;
    try {
      ended = !source->next().has_value();
    } catch (const Error&) {
      // Allowed: a typed error naming the file.
    } catch (const std::exception& error) {
      ADD_FAILURE() << "non-engram exception: " << error.what();
    } catch (...) {
      ADD_FAILURE() << "unknown exception";
    }
  }
  EXPECT_TRUE(ended);
}

// --- video -----------------------------------------------------------------------------------

constexpr int kVideoFrames = 5;

int frameLevel(int k) {
  return 30 + 45 * k;
}

/// Writes kVideoFrames uniform grey frames (levels 30, 75, ...) with the MJPEG encoder.
void writeTestVideo(const std::string& path) {
  const int fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  cv::VideoWriter writer(path, fourcc, 10.0, cv::Size(160, 120), true);
  if (!writer.isOpened()) {
    // OpenCV's own MJPEG writer is always compiled in, whatever the other backends.
    writer.open(path, cv::CAP_OPENCV_MJPEG, fourcc, 10.0, cv::Size(160, 120), true);
  }
  ASSERT_TRUE(writer.isOpened()) << "cv::VideoWriter cannot write MJPG .avi on this OpenCV build";
  for (int k = 0; k < kVideoFrames; ++k) {
    const int level = frameLevel(k);
    writer.write(cv::Mat(120, 160, CV_8UC3, cv::Scalar(level, level, level)));
  }
  writer.release();
}

TEST(Video, WrittenFramesReadBackInOrder) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("video.avi");
  ASSERT_NO_FATAL_FAILURE(writeTestVideo(path));
  ImageSourceOptions options;
  options.rate_hz = 4.0;
  const auto source = openVideo(path, options);
  // An MJPEG AVI has an index, so every decoding backend knows the frame count.
  EXPECT_EQ(source->size(), std::optional<std::size_t>(kVideoFrames));
  int count = 0;
  while (const std::optional<SensorData> frame = source->next()) {
    ASSERT_LT(count, kVideoFrames);
    EXPECT_EQ(frame->id, count + 1);
    EXPECT_DOUBLE_EQ(frame->stamp, count / 4.0);
    EXPECT_EQ(frame->image.type(), CV_8UC3);
    EXPECT_EQ(frame->image.size(), cv::Size(160, 120));
    EXPECT_NEAR(cv::mean(frame->image)[0], frameLevel(count), 6.0) << "frame " << count;
    ++count;
  }
  EXPECT_EQ(count, kVideoFrames);
  EXPECT_FALSE(source->next().has_value());
}

TEST(Video, GrayscaleAndDispatchFromOpenImageSource) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("video.avi");
  ASSERT_NO_FATAL_FAILURE(writeTestVideo(path));
  ImageSourceOptions options;
  options.grayscale = true;
  const auto source = openImageSource(path, options);
  int count = 0;
  while (const std::optional<SensorData> frame = source->next()) {
    EXPECT_EQ(frame->image.type(), CV_8UC1);
    EXPECT_NEAR(cv::mean(frame->image)[0], frameLevel(count), 6.0);
    ++count;
  }
  EXPECT_EQ(count, kVideoFrames);
}

TEST(Video, MissingOrUndecodableFileThrowsIoError) {
  testing::TemporaryDirectory folder;
  const std::string missing = folder.file("missing.avi");
  try {
    openVideo(missing);
    FAIL() << "expected IoError";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), missing);
  }
  EXPECT_THROW(openImageSource(missing), IoError);
  const std::string garbage = folder.file("garbage.avi");
  writeBytes(garbage, std::string(4096, '\x5a'));
  EXPECT_THROW(openVideo(garbage), IoError);
}

}  // namespace
}  // namespace engram::io
