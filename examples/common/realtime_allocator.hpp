// Allocator settings for programs that process frames in real time.
#pragma once

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace engram_examples {

/// Keeps freed memory in the process instead of returning it to the system after every frame.
/// glibc serves large blocks (OpenCV's per-image buffers) with mmap and hands them back on
/// free, so each frame pays the page faults of fresh memory again; on virtual machines that
/// is most of the feature-extraction time (measured: 13.6 -> 1.9 ms per image for GFTT+ORB on
/// the 512x384 samples). A process-wide choice, so it belongs to the application, not to the
/// library. No effect outside glibc.
inline void keepFreedMemoryForReuse() {
#if defined(__GLIBC__)
  constexpr int kLargeThreshold = 1 << 30;
  mallopt(M_MMAP_THRESHOLD, kLargeThreshold);
  mallopt(M_TRIM_THRESHOLD, kLargeThreshold);
#endif
}

}  // namespace engram_examples
