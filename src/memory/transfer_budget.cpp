#include "transfer_budget.hpp"

#include <algorithm>
#include <cmath>

#include "engram/core/check.hpp"

namespace engram::memory {
namespace {

// Weight of the newest frame in the cost per node: a time constant of 10 frames, long enough
// to average out one frame, short enough to follow a map whose cost per node grows.
constexpr double kSmoothing = 0.1;
// The fixed part is planned at its 95th percentile (the p95 <= T), tracked by
// stochastic approximation: up by 0.95 step after a frame above it, down by 0.05 step after
// one below, which settles where 5 % of the frames are above. A step of 1 % of T: one slow
// frame (a loop closure optimised) moves the estimate by under 1 % of T, not by its own size.
constexpr double kQuantile = 0.95;
constexpr double kStepOfLimit = 0.01;

}  // namespace

TransferBudget::TransferBudget(double time_limit_ms) : time_limit_ms_(time_limit_ms) {
  ENGRAM_CHECK(time_limit_ms > 0.0 && std::isfinite(time_limit_ms),
               "TransferBudget: time limit ", time_limit_ms, " ms");
}

void TransferBudget::record(const FrameCost& cost, std::size_t working_memory_size) {
  // A frame without WM or without a measured WM cost says nothing about the cost per node.
  if (working_memory_size == 0 || !(cost.wm_scaling_ms > 0.0) || !std::isfinite(cost.total_ms))
    return;
  const double per_node = cost.wm_scaling_ms / static_cast<double>(working_memory_size);
  const double fixed = std::max(0.0, cost.total_ms - cost.wm_scaling_ms);
  if (frames_ == 0) {
    per_node_ms_ = per_node;
    fixed_quantile_ms_ = fixed;
  } else {
    per_node_ms_ += kSmoothing * (per_node - per_node_ms_);
    const double step = kStepOfLimit * time_limit_ms_;
    fixed_quantile_ms_ += fixed > fixed_quantile_ms_ ? kQuantile * step : -(1.0 - kQuantile) * step;
    fixed_quantile_ms_ = std::max(0.0, fixed_quantile_ms_);
  }
  ++frames_;
}

std::optional<std::size_t> TransferBudget::budget() const {
  if (frames_ < kWarmUpFrames || !(per_node_ms_ > 0.0)) return std::nullopt;
  // When the work that does not depend on WM alone reaches T at its 95th percentile, no WM
  // size meets the aim, and emptying WM would only lose the map: the paper's count then.
  const double room = time_limit_ms_ - fixed_quantile_ms_;
  if (!(room > 0.0)) return std::nullopt;
  return static_cast<std::size_t>(std::floor(room / per_node_ms_));
}

}  // namespace engram::memory
