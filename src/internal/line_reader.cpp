#include "internal/line_reader.hpp"

#include <bzlib.h>
#include <zlib.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "engram/core/errors.hpp"

namespace engram::io {

class LineReader::Source {
 public:
  virtual ~Source() = default;
  /// Reads up to `size` bytes; returns 0 at the end of the stream. Throws IoError on failure.
  virtual std::size_t read(char* data, std::size_t size) = 0;
};

namespace {
constexpr std::size_t kChunkSize = 1 << 16;

class PlainSource final : public LineReader::Source {
 public:
  PlainSource(std::FILE* file, std::string path) : file_(file), path_(std::move(path)) {}
  ~PlainSource() override { std::fclose(file_); }
  std::size_t read(char* data, std::size_t size) override {
    const std::size_t count = std::fread(data, 1, size, file_);
    if (count == 0 && std::ferror(file_)) throw IoError(path_, "read failed");
    return count;
  }

 private:
  std::FILE* file_;
  std::string path_;
};

class GzipSource final : public LineReader::Source {
 public:
  explicit GzipSource(const std::string& path) : path_(path) {
    file_ = gzopen(path.c_str(), "rb");
    if (file_ == nullptr) throw IoError(path, "cannot open gzip stream");
  }
  ~GzipSource() override { gzclose(file_); }
  std::size_t read(char* data, std::size_t size) override {
    const int count = gzread(file_, data, static_cast<unsigned>(size));
    if (count < 0) {
      int code = 0;
      const char* message = gzerror(file_, &code);
      throw IoError(path_, std::string("corrupted gzip stream: ") + message);
    }
    // zlib reports a stream cut short only through gzerror after a short read at EOF.
    if (count == 0) {
      int code = 0;
      const char* message = gzerror(file_, &code);
      if (code != Z_OK && code != Z_STREAM_END) {
        throw IoError(path_, std::string("corrupted gzip stream: ") + message);
      }
    }
    return static_cast<std::size_t>(count);
  }

 private:
  std::string path_;
  gzFile file_ = nullptr;
};

class Bzip2Source final : public LineReader::Source {
 public:
  Bzip2Source(std::FILE* file, std::string path) : file_(file), path_(std::move(path)) {
    int error = BZ_OK;
    stream_ = BZ2_bzReadOpen(&error, file_, 0, 0, nullptr, 0);
    if (error != BZ_OK) {
      std::fclose(file_);
      throw IoError(path_, "cannot open bzip2 stream");
    }
  }
  ~Bzip2Source() override {
    int error = BZ_OK;
    BZ2_bzReadClose(&error, stream_);
    std::fclose(file_);
  }
  std::size_t read(char* data, std::size_t size) override {
    if (finished_) return 0;
    int error = BZ_OK;
    const int count = BZ2_bzRead(&error, stream_, data, static_cast<int>(size));
    if (error == BZ_STREAM_END) {
      finished_ = true;
    } else if (error != BZ_OK) {
      throw IoError(path_, error == BZ_UNEXPECTED_EOF
                               ? "truncated bzip2 stream"
                               : "corrupted bzip2 stream (code " + std::to_string(error) + ")");
    }
    return static_cast<std::size_t>(count);
  }

 private:
  std::FILE* file_;
  std::string path_;
  BZFILE* stream_ = nullptr;
  bool finished_ = false;
};

std::unique_ptr<LineReader::Source> openSource(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) throw IoError(path, std::string("cannot open: ") + std::strerror(errno));
  std::array<unsigned char, 3> magic{};
  const std::size_t count = std::fread(magic.data(), 1, magic.size(), file);
  std::rewind(file);
  if (count >= 2 && magic[0] == 0x1f && magic[1] == 0x8b) {
    std::fclose(file);
    return std::make_unique<GzipSource>(path);
  }
  if (count == 3 && magic[0] == 'B' && magic[1] == 'Z' && magic[2] == 'h') {
    return std::make_unique<Bzip2Source>(file, path);
  }
  return std::make_unique<PlainSource>(file, path);
}
}  // namespace

LineReader::LineReader(const std::string& path) : path_(path), source_(openSource(path)) {}

LineReader::~LineReader() = default;

bool LineReader::fill() {
  if (end_of_source_) return false;
  buffer_.erase(0, position_);
  position_ = 0;
  const std::size_t old_size = buffer_.size();
  buffer_.resize(old_size + kChunkSize);
  const std::size_t count = source_->read(buffer_.data() + old_size, kChunkSize);
  buffer_.resize(old_size + count);
  if (count == 0) end_of_source_ = true;
  return count > 0;
}

bool LineReader::next(std::string& line) {
  std::size_t searched_from = position_;
  while (true) {
    const std::size_t newline = buffer_.find('\n', searched_from);
    if (newline != std::string::npos) {
      line.assign(buffer_, position_, newline - position_);
      position_ = newline + 1;
      break;
    }
    const std::size_t consumed = position_;
    searched_from = buffer_.size() - consumed;
    if (!fill()) {
      if (position_ >= buffer_.size()) return false;
      line.assign(buffer_, position_, std::string::npos);  // Last line without a newline.
      position_ = buffer_.size();
      break;
    }
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  ++line_number_;
  return true;
}

}  // namespace engram::io
