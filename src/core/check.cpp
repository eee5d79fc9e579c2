#include "engram/core/check.hpp"

#include <cstdlib>
#include <utility>

#include "engram/core/errors.hpp"

namespace engram {
namespace {
CheckFailureHandler& handlerSlot() {
  static CheckFailureHandler handler;
  return handler;
}
}  // namespace

CheckFailureHandler setCheckFailureHandler(CheckFailureHandler handler) {
  return std::exchange(handlerSlot(), std::move(handler));
}

namespace detail {
void checkFailed(const char* expression, const char* file, int line, const std::string& message) {
  if (const CheckFailureHandler& handler = handlerSlot()) {
    handler(expression, file, line, message);
    std::abort();  // A handler that returns breaks the contract: do not continue past a failed check.
  }
  std::string text = std::string(file) + ":" + std::to_string(line) + ": check failed: " + expression;
  if (!message.empty()) text += " (" + message + ")";
  throw LogicError(text);
}
}  // namespace detail
}  // namespace engram
