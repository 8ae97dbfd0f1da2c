// The butterfly passes, included by butterfly_kernels_*.cpp: each compiles them for one
// instruction set inside its own namespace (MEMBRANE_KERNEL_NAMESPACE), and Subdivider picks
// one at run time. Only additions and multiplications, never contracted (-ffp-contract=off):
// every instruction set gives the same bits.
// IMPORTANT: no include guard; this file is meant to be compiled more than once.

#include <cstddef>

namespace membrane::geometry::MEMBRANE_KERNEL_NAMESPACE {
namespace {

constexpr double kHalf = 1.0 / 2.0;
constexpr double kEighth = 1.0 / 8.0;
constexpr double kSixteenth = 1.0 / 16.0;

// One output row pair from the padded input. `row(k)` points at padded row r+k, already
// offset so that index c*K is grid column c (ghost column -1 at index -K).
//   even output row 2r:   old nodes at 2c, row-edge midpoints at 2c+1
//   odd output row 2r+1:  column-edge midpoints at 2c, diagonal midpoints at 2c+1
template <int K>
void evenRow(const double* __restrict up, const double* __restrict mid, const double* __restrict down,
             double* __restrict out, int n) {
  // Edge (r,c)-(r,c+1): opposites (r+1,c), (r-1,c+1); wings (r+1,c-1), (r+1,c+1), (r-1,c), (r-1,c+2).
  // Here `up` is row r+1 and `down` row r-1 (rows grow "up" on the tetrahedron's faces).
  for (int c = 0; c < 2 * n; ++c) {
    const int i = c * K;
    for (int k = 0; k < K; ++k) {
      out[2 * i + k] = mid[i + k];
      const double a = mid[i + k] + mid[i + K + k];
      const double b = up[i + k] + down[i + K + k];
      const double w = up[i - K + k] + up[i + K + k] + down[i + k] + down[i + 2 * K + k];
      out[2 * i + K + k] = kHalf * a + kEighth * b - kSixteenth * w;
    }
  }
  for (int k = 0; k < K; ++k) out[4 * n * K + k] = mid[2 * n * K + k];
}

template <int K>
void oddRow(const double* __restrict below, const double* __restrict r0, const double* __restrict r1,
            const double* __restrict above, double* __restrict out, int n) {
  // below = row r-1, r0 = row r, r1 = row r+1, above = row r+2.
  for (int c = 0; c <= 2 * n; ++c) {
    const int i = c * K;
    for (int k = 0; k < K; ++k) {
      // Edge (r,c)-(r+1,c): opposites (r+1,c-1), (r,c+1); wings (r,c-1), (r-1,c+1), (r+2,c-1), (r+1,c+1).
      const double a = r0[i + k] + r1[i + k];
      const double b = r1[i - K + k] + r0[i + K + k];
      const double w = r0[i - K + k] + below[i + K + k] + above[i - K + k] + r1[i + K + k];
      out[2 * i + k] = kHalf * a + kEighth * b - kSixteenth * w;
    }
    if (c == 2 * n) break;
    for (int k = 0; k < K; ++k) {
      // Edge (r,c+1)-(r+1,c): opposites (r,c), (r+1,c+1); wings (r-1,c+1), (r,c+2), (r+1,c-1), (r+2,c).
      const double a = r0[i + K + k] + r1[i + k];
      const double b = r0[i + k] + r1[i + K + k];
      const double w = below[i + K + k] + r0[i + 2 * K + k] + r1[i - K + k] + above[i + k];
      out[2 * i + K + k] = kHalf * a + kEighth * b - kSixteenth * w;
    }
  }
}

template <int K>
void passes(const double* padded, int paddedCols, double* out, int n) {
  const int outCols = 4 * n + 1;
  // Padded row p holds grid row p-1; +K skips the ghost column so index 0 is column 0.
  auto row = [&](int r) { return padded + std::size_t(r + 1) * std::size_t(paddedCols) * K + K; };
  for (int r = 0; r <= n; ++r) {
    evenRow<K>(row(r + 1), row(r), row(r - 1), out + std::size_t(2 * r) * std::size_t(outCols) * K, n);
    if (r < n) oddRow<K>(row(r - 1), row(r), row(r + 1), row(r + 2), out + std::size_t(2 * r + 1) * std::size_t(outCols) * K, n);
  }
}

}  // namespace

void butterflyPasses(int components, const double* padded, int paddedCols, double* out, int n) {
  switch (components) {
    case 1: passes<1>(padded, paddedCols, out, n); break;
    case 2: passes<2>(padded, paddedCols, out, n); break;
    case 3: passes<3>(padded, paddedCols, out, n); break;
    default: passes<4>(padded, paddedCols, out, n); break;
  }
}

}  // namespace membrane::geometry::MEMBRANE_KERNEL_NAMESPACE
