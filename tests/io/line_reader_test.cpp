#include "internal/line_reader.hpp"

#include <bzlib.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>
#include <string>
#include <vector>

#include "engram/core/errors.hpp"
#include "test_data.hpp"

namespace engram::io {
namespace {

const std::string kText = "first line\r\nsecond\n\nfourth, last without newline";
const std::vector<std::string> kLines = {"first line", "second", "",
                                         "fourth, last without newline"};

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

void writeGzip(const std::string& path, const std::string& text) {
  gzFile file = gzopen(path.c_str(), "wb");
  ASSERT_NE(file, nullptr);
  ASSERT_EQ(gzwrite(file, text.data(), static_cast<unsigned>(text.size())),
            static_cast<int>(text.size()));
  gzclose(file);
}

std::string bzip2Compress(const std::string& text) {
  std::string compressed(text.size() * 2 + 600, '\0');
  unsigned int size = static_cast<unsigned int>(compressed.size());
  std::string input = text;
  const int status = BZ2_bzBuffToBuffCompress(compressed.data(), &size, input.data(),
                                              static_cast<unsigned int>(input.size()), 9, 0, 0);
  EXPECT_EQ(status, BZ_OK);
  compressed.resize(size);
  return compressed;
}

std::vector<std::string> readAllLines(const std::string& path) {
  LineReader reader(path);
  std::vector<std::string> lines;
  for (std::string line; reader.next(line);) {
    lines.push_back(line);
    EXPECT_EQ(reader.lineNumber(), lines.size());
  }
  return lines;
}

TEST(LineReader, ReadsPlainTextWithMixedLineEnds) {
  testing::TemporaryDirectory folder;
  writeBytes(folder.file("plain.txt"), kText);
  EXPECT_EQ(readAllLines(folder.file("plain.txt")), kLines);
}

TEST(LineReader, DetectsGzipFromTheMagicBytesNotTheName) {
  testing::TemporaryDirectory folder;
  writeGzip(folder.file("compressed.txt"), kText);
  EXPECT_EQ(readAllLines(folder.file("compressed.txt")), kLines);
}

TEST(LineReader, ReadsBzip2) {
  testing::TemporaryDirectory folder;
  writeBytes(folder.file("compressed.bz2"), bzip2Compress(kText));
  EXPECT_EQ(readAllLines(folder.file("compressed.bz2")), kLines);
}

TEST(LineReader, ReadsLinesLongerThanItsBuffer) {
  testing::TemporaryDirectory folder;
  const std::string long_line(300000, 'x');
  writeBytes(folder.file("long.txt"), long_line + "\nshort\n");
  EXPECT_EQ(readAllLines(folder.file("long.txt")), (std::vector<std::string>{long_line, "short"}));
}

TEST(LineReader, EmptyFileHasNoLine) {
  testing::TemporaryDirectory folder;
  writeBytes(folder.file("empty.txt"), "");
  EXPECT_TRUE(readAllLines(folder.file("empty.txt")).empty());
}

TEST(LineReader, MissingFileIsAnIoErrorNamingIt) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("missing.txt");
  try {
    LineReader reader(path);
    FAIL() << "no exception";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), path);
    EXPECT_NE(std::string(error.what()).find("missing.txt"), std::string::npos);
  }
}

TEST(LineReader, TruncatedCompressedStreamsAreIoErrors) {
  testing::TemporaryDirectory folder;
  std::string big;
  for (int i = 0; i < 20000; ++i) big += "line " + std::to_string(i) + " with some text\n";
  const std::string bz2 = bzip2Compress(big);
  writeBytes(folder.file("cut.bz2"), bz2.substr(0, bz2.size() / 2));
  EXPECT_THROW(readAllLines(folder.file("cut.bz2")), IoError);

  writeGzip(folder.file("whole.gz"), big);
  std::ifstream in(folder.file("whole.gz"), std::ios::binary);
  const std::string gz((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  writeBytes(folder.file("cut.gz"), gz.substr(0, gz.size() / 2));
  EXPECT_THROW(readAllLines(folder.file("cut.gz")), IoError);
}

TEST(LineReader, CorruptedBzip2IsAnIoError) {
  testing::TemporaryDirectory folder;
  std::string bz2 = bzip2Compress(std::string(5000, 'a') + "\n" + std::string(5000, 'b'));
  for (std::size_t i = 20; i < bz2.size(); i += 7) bz2[i] = static_cast<char>(bz2[i] ^ 0x5a);
  writeBytes(folder.file("bad.bz2"), bz2);
  EXPECT_THROW(readAllLines(folder.file("bad.bz2")), IoError);
}

TEST(LineReader, ReadsTheRealBzip2LaserLog) {
  ENGRAM_REQUIRE_DATA(path, "laser/intel.clf.bz2");
  LineReader reader(path.string());
  std::size_t flaser = 0;
  for (std::string line; reader.next(line);) flaser += line.rfind("FLASER ", 0) == 0 ? 1 : 0;
  EXPECT_EQ(flaser, 13631U);
}

}  // namespace
}  // namespace engram::io
