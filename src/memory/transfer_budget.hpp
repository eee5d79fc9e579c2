// The WM size that keeps frames under the time limit T, learned from the frames themselves
// (issue 20): the transfer policy MemoryOptions::TransferPolicy::kTimeBudget.
#pragma once

#include <cstddef>
#include <optional>

#include "engram/memory/memory.hpp"

namespace engram::memory {

/// A frame's time modelled as fixed + per_node * |WM|: `per_node` from the stages whose cost
/// grows with WM (FrameCost::wm_scaling_ms over the WM size they ran on, a moving average),
/// `fixed` the rest, planned at its 95th percentile (tracked by stochastic approximation), so
/// that the budget leaves room for the WM-independent work of all but the slowest 5 % of the
/// frames (the verification and optimisation of a loop closure, a slow scan match):
///
///   budget = (T - fixed_95) / per_node
///
/// Transferring down to the budget after every frame converges where the paper's count
/// (added + retrieved + 1 after a frame over T) cannot: it reacts to how far WM is from the
/// size that fits, and a retrieval is answered by the transfer of as many other nodes.
class TransferBudget {
 public:
  explicit TransferBudget(double time_limit_ms);

  /// Records a frame whose WM-scaling stages ran on `working_memory_size` nodes.
  void record(const FrameCost& cost, std::size_t working_memory_size);
  /// The WM size the next frame's WM-scaling stages may run on; std::nullopt while fewer than
  /// kWarmUpFrames frames with a measurable WM cost were recorded, or when the fixed part's
  /// 95th percentile alone reaches T (no WM size meets the aim: the paper's count applies).
  std::optional<std::size_t> budget() const;

  /// Frames before the model is used: twice the cost per node's time constant.
  static constexpr std::size_t kWarmUpFrames = 20;
  /// WM goes down to the budget by 1 / kConvergenceFrames of the excess per frame (the cost
  /// per node's time constant), so that a budget that dips for a frame or two costs WM little.
  static constexpr std::size_t kConvergenceFrames = 10;

 private:
  double time_limit_ms_;
  std::size_t frames_ = 0;
  double per_node_ms_ = 0.0;
  double fixed_quantile_ms_ = 0.0;
};

}  // namespace engram::memory
