// The simulator's random numbers: portable, so that a seed gives the same worlds everywhere.
#pragma once

#include <cstdint>
#include <random>

#include "engram/sim/export.hpp"

namespace engram::sim {

/// splitmix64's finaliser (Steele et al. 2014): a fast, well-mixed, portable hash of a 64-bit
/// value; decorrelates seeds that differ in a few bits and hashes texture coordinates.
ENGRAM_SIM_EXPORT std::uint64_t splitMix64(std::uint64_t x);

/// Gaussian and uniform variates drawn from std::mt19937_64, whose output the C++ standard fixes
/// bit for bit, by formulas of our own (Marsaglia's polar method; the standard's distributions
/// are implementation-defined). Results are identical across standard libraries up to the last
/// bits of std::log and std::sqrt.
class ENGRAM_SIM_EXPORT Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// An independent stream for one purpose (e.g. session 2's odometry) of a run's seed.
  Random(std::uint64_t seed, std::uint64_t stream, std::uint64_t substream = 0);

  /// Uniform in [0, 1), 53 random bits.
  double uniform();
  /// Standard normal N(0, 1).
  double gaussian();

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace engram::sim
