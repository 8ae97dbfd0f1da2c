// The butterfly passes, included by butterfly_kernels_*.cpp: each compiles them for one
// instruction set inside its own namespace (MEMBRANE_KERNEL_NAMESPACE), and Subdivider picks
// one at run time. Only additions and multiplications, never contracted (-ffp-contract=off):
// every instruction set gives the same bits.
// IMPORTANT: no include guard; this file is meant to be compiled more than once.

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace membrane::geometry::MEMBRANE_KERNEL_NAMESPACE {
namespace {

constexpr double kHalf = 1.0 / 2.0;
constexpr double kEighth = 1.0 / 8.0;
constexpr double kSixteenth = 1.0 / 16.0;

// The butterfly's mask a/2 + b/8 - w/16 of the sums a (the edge's ends), b (its opposites) and
// w (its wings), rounded as written: (a/2 + b/8) first, then less w/16. Products by powers of
// two are exact (outside the subnormal range), so where the instruction set fuses them the
// same two roundings give the same bits in two instructions fewer.
inline double mask(double a, double b, double w) {
#if defined(__FMA__)
  return std::fma(-kSixteenth, w, std::fma(kHalf, a, kEighth * b));
#else
  return kHalf * a + kEighth * b - kSixteenth * w;
#endif
}

// One output row from the padded input rows around it: each row pointer is its row's column
// 0, and index -K is the ghost column -1.
//   even output row 2r:   old nodes at 2c, row-edge midpoints at 2c+1
//   odd output row 2r+1:  column-edge midpoints at 2c, diagonal midpoints at 2c+1
// A row's values are K components a node, node after node, so with j = c K + k every mask is
// a stencil over j with shifts of K: one loop over j, contiguous loads, that vectorises for
// any K. The new values go to a small buffer (a chunk of columns, in L1) and are then
// interleaved with the old ones into the output. Each value is the same sum in the same order
// as the mask written node by node.
//
// The interleaved chunk is staged in L1 too and then copied out whole: node-by-node stores
// straight to an output row that is not in cache stall on every line they touch, where a
// copy writes each line with a few wide stores (or, streaming, past the caches). Where the
// interleave itself writes whole vectors (AVX2, 3 components) cached output needs no staging.
constexpr int kChunk = 128;  // columns a chunk

// Whether interleave<K> writes whole vectors: then it can write cached output directly, with
// no staging.
template <int K>
constexpr bool kWideInterleave =
#if defined(__AVX2__)
    K == 3;
#else
    false;
#endif

// dst[0..count) = src[0..count), with non-temporal stores where the instruction set has them
// (SSE2: every x86-64), or as memcpy does.
void copyOut(double* __restrict dst, const double* __restrict src, int count, bool stream) {
#if defined(__x86_64__)
  if (stream) {
    int i = 0;
    for (; i < count && (reinterpret_cast<std::uintptr_t>(dst + i) & 15) != 0; ++i) {
      _mm_stream_si64(reinterpret_cast<long long*>(dst + i), std::bit_cast<long long>(src[i]));
    }
#if defined(__AVX2__)
    // Whole 32-byte lines of it where the instruction set has them: half the stores.
    if (i + 2 <= count && (reinterpret_cast<std::uintptr_t>(dst + i) & 31) != 0) {
      _mm_stream_pd(dst + i, _mm_loadu_pd(src + i));
      i += 2;
    }
    for (; i + 4 <= count; i += 4) _mm256_stream_pd(dst + i, _mm256_loadu_pd(src + i));
#endif
    for (; i + 2 <= count; i += 2) _mm_stream_pd(dst + i, _mm_loadu_pd(src + i));
    for (; i < count; ++i) _mm_stream_si64(reinterpret_cast<long long*>(dst + i), std::bit_cast<long long>(src[i]));
    return;
  }
#endif
  (void)stream;
  std::memcpy(dst, src, std::size_t(count) * sizeof(double));
}

// out = even node 0, odd node 0, even node 1, ... (K values a node), for `columns` nodes each.
template <int K>
void interleave(const double* __restrict even, const double* __restrict odd, double* __restrict out, int columns) {
  int c = 0;
#if defined(__AVX2__)
  if constexpr (K == 3) {
    // Two nodes of each, 12 values, as three 4-wide stores: (e0 e1 e2 o0) (o1 o2 e3 e4) (e5 o3 o4 o5).
    for (; c + 2 <= columns; c += 2) {
      const double* e = even + 3 * c;
      const double* o = odd + 3 * c;
      const __m256d e0123 = _mm256_loadu_pd(e), e2345 = _mm256_loadu_pd(e + 2);
      const __m256d o0123 = _mm256_loadu_pd(o), o2345 = _mm256_loadu_pd(o + 2);
      const __m256d first = _mm256_blend_pd(e0123, _mm256_permute4x64_pd(o0123, _MM_SHUFFLE(0, 0, 0, 0)), 0b1000);
      const __m256d second = _mm256_blend_pd(_mm256_permute4x64_pd(o0123, _MM_SHUFFLE(3, 3, 2, 1)),
                                             _mm256_permute4x64_pd(e2345, _MM_SHUFFLE(2, 1, 0, 0)), 0b1100);
      const __m256d third = _mm256_blend_pd(o2345, _mm256_permute4x64_pd(e2345, _MM_SHUFFLE(3, 3, 3, 3)), 0b0001);
      double* target = out + 6 * c;
      _mm256_storeu_pd(target, first);
      _mm256_storeu_pd(target + 4, second);
      _mm256_storeu_pd(target + 8, third);
    }
  }
#endif
  for (; c < columns; ++c) {
    for (int k = 0; k < K; ++k) out[2 * c * K + k] = even[c * K + k];
    for (int k = 0; k < K; ++k) out[2 * c * K + K + k] = odd[c * K + k];
  }
}

template <int K>
void evenRow(const double* __restrict up, const double* __restrict mid, const double* __restrict down,
             double* __restrict out, int n, bool stream) {
  // Edge (r,c)-(r,c+1): opposites (r+1,c), (r-1,c+1); wings (r+1,c-1), (r+1,c+1), (r-1,c), (r-1,c+2).
  // Here `up` is row r+1 and `down` row r-1 (rows grow "up" on the tetrahedron's faces).
  double midpoint[kChunk * K], staged[2 * kChunk * K];
  for (int c0 = 0; c0 < 2 * n; c0 += kChunk) {
    const int columns = std::min(kChunk, 2 * n - c0);
    const int j0 = c0 * K;
    for (int t = 0; t < columns * K; ++t) {
      const int j = j0 + t;
      const double a = mid[j] + mid[j + K];
      const double b = up[j] + down[j + K];
      const double w = up[j - K] + up[j + K] + down[j] + down[j + 2 * K];
      midpoint[t] = mask(a, b, w);
    }
    if (kWideInterleave<K> && !stream) {
      interleave<K>(mid + j0, midpoint, out + 2 * j0, columns);
    } else {
      interleave<K>(mid + j0, midpoint, staged, columns);
      copyOut(out + 2 * j0, staged, 2 * columns * K, stream);
    }
  }
  copyOut(out + 4 * n * K, mid + 2 * n * K, K, stream);
}

template <int K>
void oddRow(const double* __restrict below, const double* __restrict r0, const double* __restrict r1,
            const double* __restrict above, double* __restrict out, int n, bool stream) {
  // below = row r-1, r0 = row r, r1 = row r+1, above = row r+2.
  double column[kChunk * K], diagonal[kChunk * K], staged[2 * kChunk * K];
  for (int c0 = 0; c0 <= 2 * n; c0 += kChunk) {
    const int columns = std::min(kChunk, 2 * n + 1 - c0);
    const int j0 = c0 * K;
    for (int t = 0; t < columns * K; ++t) {
      const int j = j0 + t;
      // Edge (r,c)-(r+1,c): opposites (r+1,c-1), (r,c+1); wings (r,c-1), (r-1,c+1), (r+2,c-1), (r+1,c+1).
      const double a = r0[j] + r1[j];
      const double b = r1[j - K] + r0[j + K];
      const double w = r0[j - K] + below[j + K] + above[j - K] + r1[j + K];
      column[t] = mask(a, b, w);
    }
    // The diagonal edges stop a column short: there are 2n of them to 2n + 1 column edges.
    const int diagonals = std::min(columns, 2 * n - c0);
    for (int t = 0; t < diagonals * K; ++t) {
      const int j = j0 + t;
      // Edge (r,c+1)-(r+1,c): opposites (r,c), (r+1,c+1); wings (r-1,c+1), (r,c+2), (r+1,c-1), (r+2,c).
      const double a = r0[j + K] + r1[j];
      const double b = r0[j] + r1[j + K];
      const double w = below[j + K] + r0[j + 2 * K] + r1[j - K] + above[j];
      diagonal[t] = mask(a, b, w);
    }
    double* target = kWideInterleave<K> && !stream ? out + 2 * j0 : staged;
    interleave<K>(column, diagonal, target, diagonals);
    if (diagonals < columns) {
      for (int k = 0; k < K; ++k) target[2 * diagonals * K + k] = column[diagonals * K + k];
    }
    if (target == staged) copyOut(out + 2 * j0, staged, (diagonals + columns) * K, stream);
  }
}

}  // namespace

void butterflyEvenRow(int components, const double* up, const double* mid, const double* down, double* out, int n,
                      bool stream) {
  switch (components) {
    case 1: evenRow<1>(up, mid, down, out, n, stream); break;
    case 2: evenRow<2>(up, mid, down, out, n, stream); break;
    case 3: evenRow<3>(up, mid, down, out, n, stream); break;
    default: evenRow<4>(up, mid, down, out, n, stream); break;
  }
}

void butterflyOddRow(int components, const double* below, const double* r0, const double* r1, const double* above,
                     double* out, int n, bool stream) {
  switch (components) {
    case 1: oddRow<1>(below, r0, r1, above, out, n, stream); break;
    case 2: oddRow<2>(below, r0, r1, above, out, n, stream); break;
    case 3: oddRow<3>(below, r0, r1, above, out, n, stream); break;
    default: oddRow<4>(below, r0, r1, above, out, n, stream); break;
  }
}

}  // namespace membrane::geometry::MEMBRANE_KERNEL_NAMESPACE
