#pragma once
// protocol/: the shared vocabulary of membrane, without I/O. Both programs (peer, coordinator)
// depend on it; it depends on nothing of ours.
//
// This header: the regular grid over a tetrahedron that every surface lives on (DESIGN.md,
// "The tetrahedral grid"). Level n, N = 2^n: N+1 rows (r = 0..N), 2N+1 columns (c = 0..2N).
// In the plane the node (r, c) sits at x = c + r/2, y = r*sqrt(3)/2; cell (r, c) holds the
// triangles (r,c)(r,c+1)(r+1,c) and (r,c+1)(r+1,c+1)(r+1,c), both counter-clockwise in the
// plane, which is outward on the folded surface.
//
// Folding the strip into the tetrahedron identifies grid nodes: (r,0) = (r,2N),
// (N,N-k) = (N,N+k), (0,N-k) = (0,N+k). Seen from the infinite lattice, the surface is the
// quotient of Z^2 by the 180-degree rotations about the points (aN, bN): translations by 2N
// along rows and columns and the half-turns about (0,N) and (N,N). fold() applies that map,
// so any lattice point (a ghost node just outside the grid, a neighbour across a seam) names
// one canonical grid node. Canonical nodes: rows 1..N-1 with c < 2N; rows 0 and N with c <= N.
//
// Distinct nodes (2N^2+2) are numbered in grid order of their canonical nodes.

#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace membrane::protocol {

inline constexpr int kMinLevel = 1;
inline constexpr int kMaxLevel = 11;

/// A node of the grid (or of the infinite lattice around it): row r, column c.
struct GridNode {
  int r = 0;
  int c = 0;
  friend constexpr bool operator==(GridNode, GridNode) = default;
  friend constexpr GridNode operator+(GridNode a, GridNode b) { return {a.r + b.r, a.c + b.c}; }
};

/// Index of a distinct node of the closed surface, 0 .. 2N^2+1.
using DistinctId = std::uint32_t;
/// Index of a triangle of the closed surface, 0 .. 4N^2-1: face = 2 * (r * 2N + c) + half,
/// half 0 = (r,c)(r,c+1)(r+1,c), half 1 = (r,c+1)(r+1,c+1)(r+1,c).
using FaceId = std::uint32_t;
using Triangle = std::array<DistinctId, 3>;

/// The six lattice directions, counter-clockwise in the plane (outward on the surface),
/// starting along a row: e0 = (0,1), e1 = (1,0), e2 = (1,-1), e3 = (0,-1), e4 = (-1,0), e5 = (-1,1).
inline constexpr std::array<GridNode, 6> kLatticeDirections = {
    {{0, 1}, {1, 0}, {1, -1}, {0, -1}, {-1, 0}, {-1, 1}}};

/// The neighbours of a distinct node on the closed surface, counter-clockwise seen from outside.
struct Neighbours {
  int count = 0;  // 6, or 3 at the tetrahedron's vertices
  std::array<DistinctId, 6> ids{};
};

class TetraGrid {
 public:
  /// Throws std::invalid_argument unless kMinLevel <= level <= kMaxLevel.
  explicit TetraGrid(int level);

  int level() const { return level_; }
  int n() const { return n_; }                 // N = 2^level
  int rows() const { return n_ + 1; }          // N + 1
  int cols() const { return 2 * n_ + 1; }      // 2N + 1
  std::size_t gridNodeCount() const { return std::size_t(rows()) * std::size_t(cols()); }
  std::size_t distinctNodeCount() const { return 2 * std::size_t(n_) * std::size_t(n_) + 2; }
  std::size_t edgeCount() const { return 6 * std::size_t(n_) * std::size_t(n_); }
  std::size_t triangleCount() const { return 4 * std::size_t(n_) * std::size_t(n_); }

  bool contains(GridNode p) const { return p.r >= 0 && p.r <= n_ && p.c >= 0 && p.c <= 2 * n_; }
  /// Row-major index of a grid node; IMPORTANT: p must be inside the grid.
  std::size_t index(GridNode p) const { return std::size_t(p.r) * std::size_t(cols()) + std::size_t(p.c); }
  GridNode node(std::size_t index) const {
    return {int(index / std::size_t(cols())), int(index % std::size_t(cols()))};
  }

  /// Any lattice point to the canonical grid node it names on the folded surface.
  GridNode fold(GridNode lattice) const;
  /// A grid node to its canonical node; throws std::out_of_range outside the grid.
  GridNode canonical(GridNode p) const;
  bool isCanonical(GridNode p) const;

  DistinctId distinctId(GridNode p) const;        // of any lattice point, through fold()
  GridNode canonicalNode(DistinctId id) const;    // throws std::out_of_range for a bad id

  /// Neighbours in counter-clockwise order; the first is the one along e0 (or the first
  /// new one met turning counter-clockwise at a valence-3 vertex).
  Neighbours neighbours(DistinctId id) const;
  int valence(DistinctId id) const { return neighbours(id).count; }

  /// The four valence-3 vertices: (N,N), (0,N), (N,0) = (N,2N), (0,0) = (0,2N).
  std::array<GridNode, 4> tetrahedronVertices() const;

  /// Grid nodes of a face, counter-clockwise (outward); throws std::out_of_range for a bad id.
  std::array<GridNode, 3> faceNodes(FaceId f) const;
  Triangle triangle(FaceId f) const;
  std::vector<Triangle> triangles() const;

  /// Every grid node that duplicates another, paired with its canonical node, as grid
  /// indices: 3N - 1 pairs. Keeping duplicates equal = copying second -> first.
  std::vector<std::pair<std::size_t, std::size_t>> duplicates() const;

 private:
  int level_;
  int n_;
};

}  // namespace membrane::protocol
