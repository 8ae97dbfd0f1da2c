#pragma once
// Pokes as nodal forces (DESIGN.md, "Physics": f). A protocol::Poke names a point of a face on
// some level's grid; PokeLoads finds that point on the physics grid (the levels share the
// tetrahedron's parameter domain, so the point's lattice coordinates scale by 2^(P - L)),
// takes its position on the rest surface, and spreads the force over the nodes within its
// radius with the smooth kernel w(d) = (1 - (d/r)^2)^2 times each node's area (d the straight
// distance on the rest surface), normalised so the nodal forces sum to force_n. A radius
// smaller than the mesh around the point (no node inside) or 0 makes a point force, split over
// the containing face's three nodes by barycentric weight. The force acts along the rest normal
// (x's direction) from onset_s for duration_s: a square pulse, so integrators stop at its ends.

#include <array>
#include <cstddef>
#include <utility>
#include <optional>
#include <span>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/protocol/poke.hpp"

namespace membrane::physics {

/// Where a poke's point lies on a grid of another level.
struct GridPoint {
  protocol::FaceId face = 0;
  std::array<double, 3> barycentric{};  // of that face's nodes (TetraGrid's order), sum 1
};

/// The poke's point located on the grid of `level` (exact up to rounding: the same point of
/// the tetrahedron's net). On the poke's own level it is the poke's face with its weights
/// normalised to sum 1; elsewhere a point on an edge or node shared by several faces comes back
/// in one of them, a point on row N or column 2N in the cell below or left of it.
/// invalid_argument for an invalid poke (protocol::validate's message) or level.
GridPoint locate(const protocol::Poke& poke, int level);

class PokeLoads {
 public:
  /// rest: the rest surface on the physics grid (3 components). invalid_argument naming the
  /// poke's index for an invalid poke.
  PokeLoads(const geometry::GridField& rest, std::span<const protocol::Poke> pokes = {});

  /// Adds a poke (a live one from the network, or a script's). Same errors. Finds the nodes
  /// within the radius by a walk over the grid from the containing face, in time proportional
  /// to the nodes near the disc: exact on a flat patch of mesh, obtuse triangles included;
  /// nodes across a gap in space (the far side of a thin part) are not under the poke.
  void add(const protocol::Poke& poke);

  std::size_t size() const { return pokes_.size(); }
  bool empty() const { return pokes_.empty(); }

  /// f = the sum of the pokes active at time t (onset <= t < onset + duration), N per distinct
  /// node; f must have one entry per distinct node. Returns whether any poke is active.
  bool forcesAt(double t, std::span<double> f) const;

  /// The first time after t where a poke starts or stops; nullopt if none.
  std::optional<double> nextChange(double t) const;

  /// The nodal weights of poke i (distinct node, share of the force; shares sum to 1).
  const std::vector<std::pair<protocol::DistinctId, double>>& weights(std::size_t i) const { return pokes_.at(i).weights; }

 private:
  struct Load {
    protocol::Poke poke;
    std::vector<std::pair<protocol::DistinctId, double>> weights;
  };
  geometry::GridField rest_;  // a copy: loads outlive the caller's surface
  std::vector<double> area_;  // a third of the area around each distinct node
  std::vector<Load> pokes_;
};

}  // namespace membrane::physics
