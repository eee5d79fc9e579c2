#include "text_fields.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "engram/core/errors.hpp"

namespace engram::io {

TextFields::TextFields(std::string_view line, const std::string& path, std::size_t line_number)
    : path_(path), line_number_(line_number) {
  std::size_t position = 0;
  while (position < line.size()) {
    while (position < line.size() && (line[position] == ' ' || line[position] == '\t')) ++position;
    std::size_t end = position;
    while (end < line.size() && line[end] != ' ' && line[end] != '\t') ++end;
    if (end > position) fields_.push_back(line.substr(position, end - position));
    position = end;
  }
}

void TextFields::fail(const std::string& message) const {
  throw ParseError(path_, line_number_, message);
}

void TextFields::requireCount(std::size_t count, std::string_view what) const {
  if (fields_.size() != count) {
    fail(std::string(what) + ": expected " + std::to_string(count) + " fields, found " +
         std::to_string(fields_.size()));
  }
}

void TextFields::requireAtLeast(std::size_t count, std::string_view what) const {
  if (fields_.size() < count) {
    fail(std::string(what) + ": expected at least " + std::to_string(count) + " fields, found " +
         std::to_string(fields_.size()));
  }
}

double TextFields::anyDouble(std::size_t index, std::string_view what) const {
  if (index >= fields_.size()) {
    fail(std::string(what) + ": field " + std::to_string(index + 1) + " is missing");
  }
  const std::string text(fields_[index]);
  errno = 0;
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') {
    fail(std::string(what) + ": field " + std::to_string(index + 1) + " '" + text +
         "' is not a number");
  }
  if (errno == ERANGE && std::isinf(value)) {
    fail(std::string(what) + ": field " + std::to_string(index + 1) + " '" + text +
         "' is out of range");
  }
  return value;
}

double TextFields::finiteDouble(std::size_t index, std::string_view what) const {
  const double value = anyDouble(index, what);
  if (!std::isfinite(value)) {
    fail(std::string(what) + ": field " + std::to_string(index + 1) + " '" +
         std::string(fields_[index]) + "' is not finite");
  }
  return value;
}

std::int64_t TextFields::integer(std::size_t index, std::string_view what) const {
  if (index >= fields_.size()) {
    fail(std::string(what) + ": field " + std::to_string(index + 1) + " is missing");
  }
  const std::string text(fields_[index]);
  errno = 0;
  char* end = nullptr;
  const long long value = std::strtoll(text.c_str(), &end, 10);
  if (end == text.c_str() || *end != '\0' || errno == ERANGE) {
    fail(std::string(what) + ": field " + std::to_string(index + 1) + " '" + text +
         "' is not an integer");
  }
  return static_cast<std::int64_t>(value);
}

bool isBlankOrComment(std::string_view line) {
  for (char c : line) {
    if (c == ' ' || c == '\t' || c == '\r') continue;
    return c == '#';
  }
  return true;
}

}  // namespace engram::io
