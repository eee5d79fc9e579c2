// Options of loop-closure hypothesis selection (algorithm notes section 4).
#pragma once

#include <optional>
#include <string>

#include "engram/export.hpp"
#include "engram/loop/likelihood.hpp"

namespace engram::loop {

struct ENGRAM_EXPORT LoopClosureOptions {
  /// Raw likelihood (default kTfIdf, as the reference implementation).
  LikelihoodType likelihood = LikelihoodType::kTfIdf;
  /// H: a loop closure is proposed when the hypothesis value (1 - p(vp)) >= H, [0, 1]
  /// (default 0.11, the paper's).
  double loop_threshold = 0.11;
  /// Optional ratio test: the value must also be >= loop_ratio * the previous frame's value,
  /// [0, 1] (default 0: off, as the reference implementation).
  double loop_ratio = 0.0;

  std::optional<std::string> validate() const;
};

}  // namespace engram::loop
