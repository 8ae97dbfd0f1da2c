#include "membrane/geometry/sphere.hpp"

#include "membrane/geometry/butterfly.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace membrane::geometry {
namespace {

using Corner = std::array<double, 3>;

// Barycentric blend of three corners with integer weights over N: exact up to the final division.
Corner blend(const Corner& a, int wa, const Corner& b, int wb, const Corner& c, int wc, int n) {
  Corner p{};
  for (int i = 0; i < 3; ++i) p[std::size_t(i)] = (wa * a[std::size_t(i)] + wb * b[std::size_t(i)] + wc * c[std::size_t(i)]) / n;
  return p;
}

}  // namespace

std::array<std::array<double, 3>, 4> tetrahedronCorners() {
  const double s = 1.0 / std::sqrt(3.0);
  // A = (N,N), B = (0,N), C = (N,0), D = (0,0). The unfolded faces (D,B,C), (B,A,C), (B,D,A),
  // (D,C,A) are counter-clockwise in the plane; with these positions their normals point out.
  return {{{s, s, s}, {-s, -s, s}, {-s, s, -s}, {s, -s, -s}}};
}

GridField tetrahedronPositions(int level) {
  GridField field(level, 3);
  const auto& grid = field.grid();
  const int n = grid.n();
  const auto [A, B, C, D] = tetrahedronCorners();
  for (int r = 0; r <= n; ++r) {
    for (int c = 0; c < 2 * n; ++c) {
      if (!grid.isCanonical({r, c})) continue;
      Corner p;
      // Grid coordinates are affine on each face: (r, c) = corner0 + weights * edges.
      if (c + r <= n) {
        p = blend(D, n - c - r, B, c, C, r, n);             // face (0,0)(0,N)(N,0)
      } else if (c <= n) {
        p = blend(B, n - r, A, r + c - n, C, n - c, n);     // face (0,N)(N,N)(N,0)
      } else if (c + r <= 2 * n) {
        p = blend(B, 2 * n - c - r, D, c - n, A, r, n);     // face (0,N)(0,2N)(N,N)
      } else {
        p = blend(D, n - r, C, r + c - 2 * n, A, 2 * n - c, n);  // face (0,2N)(N,2N)(N,N)
      }
      double* out = field.at({r, c});
      out[0] = p[0];
      out[1] = p[1];
      out[2] = p[2];
    }
  }
  field.syncDuplicates();
  return field;
}

namespace {

void projectOntoSphere(GridField& field) {
  const auto& grid = field.grid();
  for (int r = 0; r <= grid.n(); ++r) {
    for (int c = 0; c < 2 * grid.n(); ++c) {
      if (!grid.isCanonical({r, c})) continue;
      double* p = field.at({r, c});
      const double length = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
      for (int i = 0; i < 3; ++i) p[i] /= length;
    }
  }
  field.syncDuplicates();
}

}  // namespace

GridField spherePositions(int level) {
  GridField field = tetrahedronPositions(level);
  projectOntoSphere(field);
  return field;
}

GridField subdividedSpherePositions(int level, int baseLevel) {
  if (baseLevel < protocol::kMinLevel || baseLevel > level || level > protocol::kMaxLevel) {
    throw std::invalid_argument("subdividedSpherePositions: need 1 <= base level (" + std::to_string(baseLevel) +
                                ") <= level (" + std::to_string(level) + ") <= " + std::to_string(protocol::kMaxLevel));
  }
  GridField field = spherePositions(baseLevel);
  for (int l = baseLevel; l < level; ++l) {
    field = subdivide(field, CornerRule::Zorin);
    projectOntoSphere(field);
  }
  return field;
}

}  // namespace membrane::geometry
