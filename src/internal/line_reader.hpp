// LineReader: reads a text file line by line, transparently decompressing .gz and .bz2.
// Private to the io module.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

namespace engram::io {

/// Reads lines from a plain, gzip (.gz) or bzip2 (.bz2) file; the compression is detected
/// from the file's magic bytes, not its name. Throws IoError (naming the file) when the file
/// cannot be opened or its compressed stream is corrupted or truncated.
class LineReader {
 public:
  explicit LineReader(const std::string& path);
  ~LineReader();
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  /// Reads the next line without its end-of-line ("\n" or "\r\n"); false at end of file.
  bool next(std::string& line);
  /// 1-based number of the line last returned by next().
  std::size_t lineNumber() const { return line_number_; }
  const std::string& path() const { return path_; }

  class Source;  // Byte source: plain file, zlib or bzip2 stream.

 private:
  bool fill();

  std::string path_;
  std::unique_ptr<Source> source_;
  std::string buffer_;
  std::size_t position_ = 0;
  std::size_t line_number_ = 0;
  bool end_of_source_ = false;
};

}  // namespace engram::io
