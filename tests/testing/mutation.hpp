// Mutated copies of real files, for robustness tests of the readers: each reader must either
// succeed or throw an engram::Error naming the file, never crash or throw anything else.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace engram::testing {

/// Writes, into `folder`, `count` copies of `source` truncated at evenly spread byte offsets
/// (never at 0 or at the full size) and `count` copies with `flips` random bytes replaced,
/// from a fixed seed. Returns the paths written; each keeps the source's file name suffix so
/// readers that dispatch on the extension still do.
std::vector<std::filesystem::path> writeMutatedCopies(const std::filesystem::path& source,
                                                      const std::filesystem::path& folder,
                                                      int count, int flips, std::uint32_t seed);

/// Writes a copy of `source` into `folder` whose text lines are mutated one kind at a time:
/// a line cut in the middle, a field replaced by "nan", by "abc", a field removed, a field
/// added, the first word replaced by an unknown tag. `line_index` chooses the line (0-based,
/// counted among non-empty lines; it wraps). Only for uncompressed text files.
std::vector<std::filesystem::path> writeTextLineMutations(const std::filesystem::path& source,
                                                          const std::filesystem::path& folder,
                                                          std::size_t line_index);

}  // namespace engram::testing
