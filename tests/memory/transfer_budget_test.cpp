#include "memory/transfer_budget.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <random>
#include <vector>

namespace engram::memory {
namespace {

// A synthetic map (issue 20's case): every frame adds a node and retrieves two from LTM, and
// costs a fixed part (40 ms, spread uniformly +-15 ms) plus 0.05 ms per WM node; T = 100 ms.
struct CostModel {
  double time_limit_ms = 100.0;
  double per_node_ms = 0.05;
  double fixed_ms = 40.0;
  double spread_ms = 15.0;
  std::size_t added_per_frame = 1;
  std::size_t retrieved_per_frame = 2;
};

struct SimulatedRun {
  std::vector<double> times;
  std::vector<std::size_t> working_memory;
};

double percentile(std::vector<double> values, double fraction) {
  std::sort(values.begin(), values.end());
  return values[static_cast<std::size_t>(fraction * static_cast<double>(values.size() - 1))];
}

// Runs `frames` frames of the model; `paper` applies the paper's count instead of the budget.
SimulatedRun simulate(const CostModel& model, int frames, bool paper) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> noise(-model.spread_ms, model.spread_ms);
  TransferBudget budget(model.time_limit_ms);
  SimulatedRun run;
  std::size_t working_memory = 0;
  for (int frame = 0; frame < frames; ++frame) {
    working_memory += model.added_per_frame;
    const double scaling = model.per_node_ms * static_cast<double>(working_memory);
    const double total = model.fixed_ms + noise(random) + scaling;
    run.times.push_back(total);
    working_memory += model.retrieved_per_frame;  // after the posterior, as Rtabmap retrieves
    std::size_t count = 0;
    if (total > model.time_limit_ms)
      count = model.added_per_frame + model.retrieved_per_frame + 1;
    if (!paper) {
      budget.record({total, scaling}, working_memory - model.retrieved_per_frame);
      // Towards the budget less the node the next frame adds before its likelihood: this
      // frame's arrivals and a tenth of the rest of the excess, as Memory::transfer.
      const std::size_t next = working_memory + model.added_per_frame;
      if (const auto size = budget.budget(); size && next > *size) {
        const std::size_t excess = next - *size;
        const std::size_t arrived = model.added_per_frame + model.retrieved_per_frame;
        const std::size_t rest = excess > arrived ? excess - arrived : 0;
        const std::size_t step = TransferBudget::kConvergenceFrames;
        count = std::max(count, std::min(excess, arrived + (rest + step - 1) / step));
      }
    }
    working_memory -= std::min(count, working_memory);
    run.working_memory.push_back(working_memory);
  }
  return run;
}

TEST(TransferBudget, HoldsTheFramesUnderTAndWorkingMemoryFlatWhereThePapersCountCannot) {
  const CostModel model;
  const int frames = 4000;
  const SimulatedRun budget = simulate(model, frames, /*paper=*/false);
  const SimulatedRun paper = simulate(model, frames, /*paper=*/true);
  // After warm-up (the first quarter).
  const std::vector<double> budget_times(budget.times.begin() + frames / 4, budget.times.end());
  const std::vector<double> paper_times(paper.times.begin() + frames / 4, paper.times.end());
  // The fixed part is planned at its 95th percentile, so p95 is T up to the estimate's jitter.
  EXPECT_LE(percentile(budget_times, 0.95), 1.01 * model.time_limit_ms);
  EXPECT_LE(*std::max_element(budget_times.begin(), budget_times.end()),
            1.2 * model.time_limit_ms);
  // The paper's count removes 4 nodes after a frame over T and 3 come every frame: WM settles
  // where three frames of four are over T.
  EXPECT_GT(percentile(paper_times, 0.5), model.time_limit_ms);
  // Flat, near the size that fits: (100 - 53.5) / 0.05 = 930 (53.5 ms: the 95th percentile of
  // the fixed part, uniform on 25-55 ms). The quantile estimate wanders by a few steps of 1 ms,
  // 20 nodes each: WM within 10 % while the fixed part alone varies by 30 % of T.
  const auto begin = budget.working_memory.begin() + frames / 2;
  const auto [low, high] = std::minmax_element(begin, budget.working_memory.end());
  EXPECT_LE(static_cast<double>(*high - *low), 0.1 * 930.0);
  EXPECT_NEAR(static_cast<double>(*low + *high) / 2.0, 930.0, 0.05 * 930.0);
}

TEST(TransferBudget, ASlowFrameDoesNotEmptyWorkingMemory) {
  TransferBudget budget(100.0);
  for (int frame = 0; frame < 50; ++frame) budget.record({20.0 + 0.1 * 500.0, 0.1 * 500.0}, 500);
  ASSERT_TRUE(budget.budget().has_value());
  const std::size_t before = *budget.budget();
  // (100 - 20) / 0.1, less the quantile's sawtooth of up to one step (1 ms, 10 nodes).
  EXPECT_NEAR(static_cast<double>(before), 800.0, 10.0);
  budget.record({20.0 + 300.0 + 50.0, 50.0}, 500);  // one loop closure optimised: +300 ms
  ASSERT_TRUE(budget.budget().has_value());
  // The fixed part's 95th percentile moves up by 0.95 ms (0.95 of a step of 1 % of T), not by
  // 300 ms: 10 nodes less.
  EXPECT_NEAR(static_cast<double>(*budget.budget()), static_cast<double>(before) - 9.5, 1.0);
}

TEST(TransferBudget, NoBudgetBeforeTheWarmUpNorWithoutAMeasuredWorkingMemoryCost) {
  TransferBudget budget(100.0);
  for (std::size_t frame = 0; frame < 100; ++frame) budget.record({500.0, 0.0}, 100);
  EXPECT_FALSE(budget.budget().has_value());  // the WM cost was never measured
  for (std::size_t frame = 1; frame < TransferBudget::kWarmUpFrames; ++frame) {
    budget.record({60.0, 10.0}, 100);
    EXPECT_FALSE(budget.budget().has_value()) << "frame " << frame;
  }
  budget.record({60.0, 10.0}, 100);
  ASSERT_TRUE(budget.budget().has_value());
  // (100 - 50) / 0.1: a constant fixed part is its own quantile, up to one step (10 nodes).
  EXPECT_NEAR(static_cast<double>(*budget.budget()), 500.0, 10.0);
}

TEST(TransferBudget, AFixedPartOverTGivesNoBudgetRatherThanAnEmptyWorkingMemory) {
  TransferBudget budget(100.0);
  for (int frame = 0; frame < 30; ++frame) budget.record({150.0, 10.0}, 100);
  EXPECT_FALSE(budget.budget().has_value());
}

}  // namespace
}  // namespace engram::memory
