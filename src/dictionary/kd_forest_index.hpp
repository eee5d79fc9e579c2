// KdForestIndex: randomized kd-trees (Silpa-Anan & Hartley 2008, as in FLANN) with a seeded
// generator, so that the dictionary gives the same words run after run. Private to the
// dictionary module.
#pragma once

#include <memory>

#include "nearest_neighbor_index.hpp"

namespace engram::dictionary {

/// A forest of `trees` randomized kd-trees searched best-bin-first, examining at most `checks`
/// points per query (0 = exhaustive, exact). Binary descriptors are split on single bits and
/// compared by Hamming distance (as a kd-tree over their unpacked 0/1 bits, whose squared L2
/// distance is the Hamming distance); float descriptors by squared L2 distance.
/// Incremental: added points are inserted into the existing trees (a leaf splits when it
/// overflows), removed points are skipped, and the forest is rebuilt from scratch when it has
/// grown to `rebuild_factor` times its size at the last build.
std::unique_ptr<NearestNeighborIndex> makeKdForestIndex(const DescriptorFormat& format, int trees,
                                                        int checks, double rebuild_factor);

}  // namespace engram::dictionary
