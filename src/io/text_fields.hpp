// TextFields: the whitespace-separated fields of one line of a text format, parsed with errors
// that name the file, the line and the field. Private to the io module.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace engram::io {

class TextFields {
 public:
  /// Splits `line` (of `path`, 1-based `line_number`) at spaces and tabs.
  TextFields(std::string_view line, const std::string& path, std::size_t line_number);

  std::size_t size() const { return fields_.size(); }
  std::size_t lineNumber() const { return line_number_; }
  const std::string& path() const { return path_; }
  bool empty() const { return fields_.empty(); }
  std::string_view operator[](std::size_t index) const { return fields_[index]; }

  /// Throws ParseError unless there are exactly / at least `count` fields; `what` names the
  /// record ("EDGE_SE2") in the message.
  void requireCount(std::size_t count, std::string_view what) const;
  void requireAtLeast(std::size_t count, std::string_view what) const;

  /// Field `index` as a finite double / an integer; throws ParseError naming the field when it
  /// is missing, not a number, NaN or infinite.
  double finiteDouble(std::size_t index, std::string_view what) const;
  /// Like finiteDouble but accepts "inf"/"nan" (e.g. laser ranges with no return).
  double anyDouble(std::size_t index, std::string_view what) const;
  std::int64_t integer(std::size_t index, std::string_view what) const;

  /// Throws ParseError with `message` located at this line.
  [[noreturn]] void fail(const std::string& message) const;

 private:
  std::vector<std::string_view> fields_;
  const std::string& path_;
  std::size_t line_number_;
};

/// True for an empty line or one whose first non-blank character is '#'.
bool isBlankOrComment(std::string_view line);

}  // namespace engram::io
