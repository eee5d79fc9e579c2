// <flann/flann.hpp> with the flags its code needs; private to the library (FLANN never reaches
// a public header). FLANN 1.9.2's LshTable<unsigned char>::getKey isolates the lowest mask bit
// with `mask & -(ptrdiff_t)mask`, which overflows (undefined behaviour, an UBSan abort) whenever
// bit 63 of a 64-bit mask block is drawn into an LSH key. The code is right under
// two's-complement wrapping, so with GCC FLANN's functions (only those declared in this region)
// get -fwrapv semantics; clang has no per-function -fwrapv, so there they are only exempted
// from the signed-overflow check. Include the standard headers FLANN uses (and OpenCV) before
// this one, so that they keep the project's flags.
#pragma once

#if defined(__clang__)
#pragma clang attribute push(__attribute__((no_sanitize("signed-integer-overflow"))), \
                             apply_to = function)
#elif defined(__GNUC__)
#pragma GCC push_options
#pragma GCC optimize("wrapv")
#endif
#include <flann/flann.hpp>
#if defined(__clang__)
#pragma clang attribute pop
#elif defined(__GNUC__)
#pragma GCC pop_options
#endif
