#pragma once
// The exact 1-D squared distance transforms the distance field is built from (private to the mapping module;
// the tests include it directly).
#include <cstdint>

namespace naograsp::mapping::detail {

/// In place, the exact 1-D squared distance transform (Felzenszwalb-Huttenlocher lower envelope of
/// parabolas) of the `n` values f[0], f[stride], ... (large values = no site). Scratch of n (v, d) and
/// n + 1 (z) entries is passed in.
void squaredDistance1d(float* f, std::int64_t n, std::int64_t stride, float* d, std::int64_t* v, float* z);
/// squaredDistance1d of a line whose values are all 0 (site) or infinity (contiguous, n values), by two
/// scans for the nearest site (the same values: squares of integer distances, exact in float).
void squaredDistanceToSites1d(float* f, std::int64_t n);
/// squaredDistance1d of a line of `n` values that are infinite except at the `count` increasing positions
/// pos[i] (values val[i]): the same results, written to out[q * out_stride] (q < n), in O(count + n).
/// Scratch of count (v) and count + 1 (z) entries is passed in.
void squaredDistanceSparse1d(const std::int64_t* pos, const float* val, std::int64_t count, std::int64_t n, float* out,
                             std::int64_t out_stride, std::int64_t* v, float* z);

}  // namespace naograsp::mapping::detail
