// Output helpers of the example tools: JSON written with nlohmann-json in the one-line layout
// the tools have always printed, numbers rounded as their printf formats rounded them, and a
// progress line on stderr (stdout stays parseable).
#pragma once

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstddef>
#include <string>

namespace engram_tools {

/// Objects keep the order their keys were inserted in: the order the tools document.
using Json = nlohmann::ordered_json;

/// `value` on one line as {"key": value, "list": [1, 2]} (": " and ", " separators), the layout
/// scripts grep and sed today; strings and numbers are written by nlohmann-json (a number that
/// is not finite becomes null).
std::string formatJsonLine(const Json& value);

/// An object with one member per line ("{\n  \"key\": {...},\n  ...\n}"), each member on one
/// line as formatJsonLine writes it: a summary file that reads as a table.
std::string formatJsonMembersPerLine(const Json& object);

/// The value printf("%.<decimals>f") prints, read back: the JSON keeps the digits the tools
/// have always written (0.123456 rather than 0.12345612345). Non-finite values pass through.
double roundedToDecimals(double value, int decimals);

/// The same for printf("%.<digits>g").
double roundedToSignificantDigits(double value, int digits);

/// One line of progress on stderr, rewritten in place; only on a terminal, so that logs and
/// pipes get none.
class ProgressLine {
 public:
  /// `total`: the frames expected (0 when unknown: no ETA).
  ProgressLine(std::size_t total, bool enabled);
  ~ProgressLine();
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;

  /// `done` frames so far; `detail` ends the line ("WM 120  map 2").
  void update(std::size_t done, const std::string& detail = {});
  /// Ends the line (also done by the destructor).
  void finish();

 private:
  using Clock = std::chrono::steady_clock;
  std::size_t total_;
  bool enabled_;
  bool shown_ = false;
  Clock::time_point start_ = Clock::now();
};

}  // namespace engram_tools
