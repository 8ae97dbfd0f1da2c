#pragma once
// The butterfly passes compiled per instruction set (private to peer/geometry). Each makes one
// output row from the input rows around it, read through a ghost border one node wide: a row
// pointer is column 0 of its row, and index -components is the ghost column -1.
//   even output row 2r from rows r+1 (up), r (mid), r-1 (down);
//   odd output row 2r+1 from rows r-1 (below), r, r+1 and r+2 (above).
// stream: write the output row with non-temporal stores, past the caches (x86-64; elsewhere
// the stores are plain). The caller fences after the last row.

namespace membrane::geometry {
namespace baseline {
void butterflyEvenRow(int components, const double* up, const double* mid, const double* down, double* out, int n, bool stream);
void butterflyOddRow(int components, const double* below, const double* r0, const double* r1, const double* above,
                     double* out, int n, bool stream);
}  // namespace baseline
namespace avx2 {
void butterflyEvenRow(int components, const double* up, const double* mid, const double* down, double* out, int n, bool stream);
void butterflyOddRow(int components, const double* below, const double* r0, const double* r1, const double* above,
                     double* out, int n, bool stream);
}  // namespace avx2
}  // namespace membrane::geometry
