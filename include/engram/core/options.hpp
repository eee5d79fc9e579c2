// Conventions shared by every options struct of the library.
//
// Each configurable component has a `struct Options` (or `XxxOptions`) whose fields carry their
// default in-class and a comment with meaning, unit, valid range and default, and a
//   std::optional<std::string> validate() const;
// that returns std::nullopt when the options are usable, else a message naming the struct, the
// field, its value and the violated constraint: "CarmenReadOptions::max_beams = 0, violated: > 0".
#pragma once

#include <optional>
#include <sstream>
#include <string>

#include "engram/core/errors.hpp"

namespace engram {

/// Throws InvalidOptionsError with the message of `options.validate()` when it fails.
template <typename Options>
void requireValid(const Options& options) {
  if (std::optional<std::string> error = options.validate()) throw InvalidOptionsError(*error);
}

/// Formats the standard message "Struct::field = value, violated: constraint".
template <typename Value>
std::string optionViolation(const char* struct_and_field, const Value& value, const char* constraint) {
  std::ostringstream message;
  message << struct_and_field << " = " << value << ", violated: " << constraint;
  return message.str();
}

}  // namespace engram
