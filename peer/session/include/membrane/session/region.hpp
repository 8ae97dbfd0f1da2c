#pragma once
// A peer's region of the surface under a partition plan (DESIGN.md, "Tiles, partitions,
// packets"): the tiles it owns, their nodes, the ghost rings around them and the domain its
// integrator computes.
//
// Ghost ring k is the set of nodes at graph distance k from the owned nodes over the folded
// grid's edges (seams included). With R ghost rings of the state at a step's start, the
// integrator computes over the owned nodes and rings 1..R-1; its stages hold ring R at the
// step's starting values (MembraneModel::halo). Each acceleration after the first then spoils
// one more ring from the outside in, so:
// - lockstep: with R = protocol::lockstepGhostRings(method) (symplectic_euler 1, rk4 3) the
//   owned nodes come out exact, bit for bit the one-peer result, and rings 1..R-1 are wrong
//   until the neighbours' next states overwrite them (tests/unit/peer/session/region_test.cpp);
//   k steps between exchanges need k R rings (NetworkSession, protocol::kLockstepStepsPerExchange);
// - loose: R = 1, the domain is the owned nodes, and ring 1 is whatever arrived last, frozen
//   over each step: an error of first order in the time between exchanges (the same test).

#include <cstddef>
#include <vector>

#include "membrane/physics/node_domain.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/tiles.hpp"

namespace membrane::session {

struct Region {
  std::vector<protocol::TileId> tiles;  // owned, in the plan's order
  physics::NodeDomain owned;            // the owned tiles' nodes
  physics::NodeDomain domain;           // owned plus ghost rings 1 .. rings-1: what the integrator computes
  physics::NodeDomain ghosts;           // ghost rings 1 .. rings: what must come from the other peers
};

/// peer's region under plan (on tree's grid: plan.level must be its level), with `rings` >= 1
/// ghost rings. A peer that owns nothing (a viewer) has an empty region. invalid_argument for a
/// plan of another level or rings < 1.
Region regionOf(const protocol::TileTree& tree, const protocol::PartitionPlan& plan, protocol::PeerId peer, int rings);

/// The nodes within `rings` edges of `nodes` and not in it, ring by ring: result[k - 1] is
/// ring k, increasing ids.
std::vector<std::vector<protocol::DistinctId>> ghostRings(const protocol::TetraGrid& grid, const physics::NodeDomain& nodes,
                                                          int rings);

/// The tiles of plan's depth whose owned nodes include any of `nodes`, in plan order.
std::vector<protocol::TileId> tilesTouching(const protocol::TileTree& tree, int depth, const physics::NodeDomain& nodes);

}  // namespace membrane::session
