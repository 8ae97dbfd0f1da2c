#pragma once
// Points on the surface given on one grid level, found on another (pokes and points of
// interest name a face of the level they were made on; the planner and the peers each work on
// their own level).

#include <array>

#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::planner {

/// The distinct node of `grid` nearest (in the plane of the unfolded strip, which is the
/// surface's own metric inside a face) to the point at `barycentric` weights of `face`'s nodes
/// (TetraGrid::faceNodes order) on the grid of `level`. Lattice coordinates scale by
/// 2^(grid.level() - level), so a coarser point lands between finer nodes and a finer one on
/// the coarse node nearest it; ties go to the first of (r, c), (r, c+1), (r+1, c), (r+1, c+1)
/// around the point's cell. invalid_argument for a level outside protocol::kMinLevel ..
/// kMaxLevel, a face not of that level, or weights that are not finite, below
/// -kBarycentricTolerance or do not sum to 1 within it.
protocol::DistinctId nearestNode(const protocol::TetraGrid& grid, int level, protocol::FaceId face,
                                 std::array<double, 3> barycentric);

}  // namespace membrane::planner
