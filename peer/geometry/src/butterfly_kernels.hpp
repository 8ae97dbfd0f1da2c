#pragma once
// The butterfly passes compiled per instruction set (private to peer/geometry).

namespace membrane::geometry {
namespace baseline {
void butterflyPasses(int components, const double* padded, int paddedCols, double* out, int n);
}
namespace avx2 {
void butterflyPasses(int components, const double* padded, int paddedCols, double* out, int n);
}
}  // namespace membrane::geometry
