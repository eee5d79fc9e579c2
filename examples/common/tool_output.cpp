#include "tool_output.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace engram_tools {
namespace {

void appendJsonLine(const Json& value, std::string& out) {
  if (value.is_object()) {
    out += '{';
    bool first = true;
    for (const auto& [key, member] : value.items()) {
      if (!first) out += ", ";
      first = false;
      out += Json(key).dump(-1, ' ', false, Json::error_handler_t::replace);
      out += ": ";
      appendJsonLine(member, out);
    }
    out += '}';
  } else if (value.is_array()) {
    out += '[';
    for (std::size_t k = 0; k < value.size(); ++k) {
      if (k > 0) out += ", ";
      appendJsonLine(value[k], out);
    }
    out += ']';
  } else {
    // A path that is not UTF-8 gets U+FFFD in place of its bad bytes rather than an exception.
    out += value.dump(-1, ' ', false, Json::error_handler_t::replace);
  }
}

double readBack(const char* format, int precision, double value) {
  if (!std::isfinite(value)) return value;
  char text[64];
  std::snprintf(text, sizeof text, format, precision, value);
  return std::strtod(text, nullptr);
}

}  // namespace

std::string formatJsonLine(const Json& value) {
  std::string out;
  appendJsonLine(value, out);
  return out;
}

std::string formatJsonMembersPerLine(const Json& object) {
  if (!object.is_object() || object.empty()) return formatJsonLine(object) + "\n";
  std::string out = "{\n";
  std::size_t index = 0;
  for (const auto& [key, member] : object.items()) {
    out += "  " + Json(key).dump(-1, ' ', false, Json::error_handler_t::replace) + ": " + formatJsonLine(member);
    out += ++index < object.size() ? ",\n" : "\n";
  }
  return out + "}\n";
}

double roundedToDecimals(double value, int decimals) { return readBack("%.*f", decimals, value); }

double roundedToSignificantDigits(double value, int digits) {
  return readBack("%.*g", digits, value);
}

ProgressLine::ProgressLine(std::size_t total, bool enabled)
    : total_(total), enabled_(enabled && isatty(STDERR_FILENO) != 0) {}

ProgressLine::~ProgressLine() { finish(); }

void ProgressLine::update(std::size_t done, const std::string& detail) {
  if (!enabled_) return;
  const double seconds = std::chrono::duration<double>(Clock::now() - start_).count();
  const double rate = seconds > 0.0 ? static_cast<double>(done) / seconds : 0.0;
  if (total_ > 0) {
    const double eta =
        rate > 0.0 && done <= total_ ? static_cast<double>(total_ - done) / rate : 0.0;
    std::fprintf(stderr, "\r%zu/%zu frames  %.1f frames/s  ETA %.0f s  %s   ", done, total_, rate,
                 eta, detail.c_str());
  } else {
    std::fprintf(stderr, "\r%zu frames  %.1f frames/s  %s   ", done, rate, detail.c_str());
  }
  shown_ = true;
}

void ProgressLine::finish() {
  if (shown_) std::fputc('\n', stderr);
  shown_ = false;
}

}  // namespace engram_tools
