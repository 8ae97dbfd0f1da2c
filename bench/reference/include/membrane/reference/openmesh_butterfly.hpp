#pragma once
// bench/reference: independent implementations that the tests and benchmarks hold ours
// against. They use geometry/ (GridField) and a peer library; nothing of ours depends on them.
// OpenMesh stays behind a pimpl, so including this header needs no OpenMesh headers.
//
// This header: OpenMesh's modified butterfly (ModifiedButterflyT, Zorin, Schroeder, Sweldens
// 1996) run on the closed mesh of a grid surface, and its result put back on the grid of the
// next level. OpenMesh applies Zorin's valence-3 rule at the tetrahedron's four vertices and
// the regular 8-point mask everywhere else, so it is the oracle for CornerRule::Zorin.
//
// Mapping the result back: OpenMesh keeps the old vertices (indices 0 .. V-1, V = 2N^2+2,
// DistinctId order) and adds one vertex per old edge, the only vertex adjacent to both of the
// edge's ends with index >= V. The level-(n+1) grid node (p.r + q.r, p.c + q.c) is the
// midpoint of the lattice edge p -> q = p + e_k of level n (coarseSource() below).

#include <cstddef>
#include <memory>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::reference {

/// Where a node of the level-(n+1) grid comes from on level n: an old node (isOldNode, p) or
/// the midpoint of the lattice edge p -> q (q = p + e0, e1 or e2; both inside the level-n grid).
struct CoarseSource {
  bool isOldNode = false;
  protocol::GridNode p;
  protocol::GridNode q;
};
/// IMPORTANT: fine must lie inside the level-(n+1) grid.
CoarseSource coarseSource(protocol::GridNode fine);

/// Grid-indexed mask over the level-(n+1) grid (duplicates included): 1 where the node is the
/// midpoint of one of the 12 edges incident to a tetrahedron vertex (the "corner edges", the
/// only ones where CornerRule::Paper and CornerRule::Zorin differ), 0 elsewhere.
/// invalid_argument unless kMinLevel <= levelFrom < kMaxLevel.
std::vector<unsigned char> cornerEdgeMidpoints(int levelFrom);

/// OpenMesh's modified butterfly on one base mesh, repeatable for timing:
///   OpenMeshButterfly om(positions);  // builds the base mesh (not timed)
///   om.prepare();                     // fresh copy of the base mesh (not timed)
///   om.subdivideOnce();               // the timed part
///   geometry::GridField fine = om.resultOnGrid();
class OpenMeshButterfly {
 public:
  /// positions: 3 components, read at each distinct node's canonical grid node. invalid_argument
  /// for another component count; runtime_error if OpenMesh rejects a face (never for a valid grid).
  explicit OpenMeshButterfly(const geometry::GridField& positions);
  ~OpenMeshButterfly();
  OpenMeshButterfly(OpenMeshButterfly&&) noexcept;
  OpenMeshButterfly& operator=(OpenMeshButterfly&&) noexcept;
  OpenMeshButterfly(const OpenMeshButterfly&) = delete;
  OpenMeshButterfly& operator=(const OpenMeshButterfly&) = delete;

  int levelFrom() const;

  /// Copies the base mesh into the working mesh, discarding any earlier result.
  void prepare();
  /// One step of ModifiedButterflyT<Mesh, double> on the working mesh: attach, (1), detach.
  /// logic_error unless prepare() came first (each step needs a fresh copy).
  void subdivideOnce();
  bool hasResult() const;

  /// The result as a level-(n+1) field, duplicates in sync. logic_error without a result;
  /// runtime_error if OpenMesh moved an old vertex, renumbered it, or left an edge without
  /// exactly one new vertex.
  geometry::GridField resultOnGrid() const;

  std::size_t baseVertexCount() const;
  std::size_t baseFaceCount() const;
  std::size_t resultVertexCount() const;  // 0 without a result
  std::size_t resultFaceCount() const;    // 0 without a result

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One call: OpenMesh's modified butterfly, level n -> n+1, on the grid.
geometry::GridField openMeshSubdivide(const geometry::GridField& positions);

}  // namespace membrane::reference
