#pragma once
// server/planner: partition planning for the coordinator (DESIGN.md, "Tiles, partitions,
// packets"). Pure computation over protocol/'s vocabulary, no I/O; nothing from peer/.
//   tile_graph.hpp       the tile graph of a level and depth, figures of an assignment
//   nearest_node.hpp     a point given on one level's grid, found on another's
//   partition_planner.hpp (this header) plans: every tile to one actor
//
// A plan gives every tile of depth protocol::planningTileDepth(level) to one actor: the tile
// holding an actor's point of interest goes to that actor (the lowest peer id when two share a
// tile), node counts balanced within kMaxImbalance where the tiles' sizes allow it, few cut
// grid edges, few fragments (a piece apart from an actor's heaviest holds its point of
// interest). Viewers are not actors and get nothing.
//
// How: multilevel over the quad-tree, which coarsens the tile graph for free (a parent tile is
// its four children). Regions are grown on a coarse depth from the actors' tiles there (the
// lightest region takes the frontier tile most connected to it; a second rule, the one adding
// the least boundary), then each finer depth is projected from its parent, balanced
// (boundary moves out of the heaviest part, passed along a chain of parts when its neighbours
// are full) and refined by greedy boundary moves (gain = cut edges saved) under the bound; graphs
// of at most 512 tiles also get Fiduccia-Mattheyses style passes that accept losing moves and
// keep the best prefix. No move cuts a part in two (checked within two steps of the tile).
// Both rules from each of three coarse depths (from the shallowest with a tile per actor) are
// tried, the one with the fewest cut edges kept up to three depths down (at most 512 tiles),
// and only it goes on to the fine depths. At the planning depth, pieces cut off from a part are
// given to the neighbour they touch most; a point-of-interest tile stranded from its part (two
// actors' points shared a coarse tile) is joined back by the shortest corridor of tiles.
// Deterministic: no randomness, ties broken by index.

#include <cstdint>
#include <span>
#include <vector>

#include "membrane/planner/tile_graph.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::planner {

/// The largest imbalance a plan aims at (heaviest actor's nodes / mean - 1).
inline constexpr double kMaxImbalance = 0.05;

/// Where an actor works: a face numbered on the grid of `level` (a poke's face, say).
struct PointOfInterest {
  int level = protocol::kMinLevel;
  protocol::FaceId face = 0;
  friend bool operator==(const PointOfInterest&, const PointOfInterest&) = default;
};

/// Plans for one grid level; holds the tile graphs of every depth down to the planning depth,
/// built once, so each plan only partitions.
class PartitionPlanner {
 public:
  /// invalid_argument unless protocol::kMinLevel <= level <= protocol::kMaxLevel.
  explicit PartitionPlanner(int level);

  int level() const { return level_; }
  int tileDepth() const { return tileDepth_; }
  /// The graph plans are made on (depth tileDepth()).
  const TileGraph& graph() const { return graphs_.back(); }

  /// The index (in graph()) of the tile owning the node nearest the centroid of the point's
  /// face; invalid_argument (from nearestNode) for a bad level or face.
  std::uint32_t tileOf(const PointOfInterest& interest) const;

  /// Plans for actors (peer ids, distinct, non-zero, any order) with one point of interest each,
  /// or none at all (interests empty: seeds spread by distance). The plan's actors are sorted,
  /// owners[i] is tile i's actor, figures are evaluate()'s, planningMs is this call's
  /// steady_clock time; version 0 (the coordinator numbers plans). No actors: empty actors and
  /// owners. invalid_argument for a zero or repeated actor, interests of another count than
  /// actors, or a bad point of interest (naming the actor).
  protocol::PartitionPlan plan(std::span<const protocol::PeerId> actors,
                               std::span<const PointOfInterest> interests) const;

 private:
  int level_;
  int tileDepth_;
  protocol::TetraGrid grid_;
  std::vector<TileGraph> graphs_;                   // depth 0 .. tileDepth_
  std::vector<std::vector<std::uint32_t>> parents_;  // parents_[d][i]: tile i of depth d's parent (d >= 1)
};

/// One call: PartitionPlanner(level).plan(actors, interests) (builds the graphs each time).
protocol::PartitionPlan planPartition(int level, std::span<const protocol::PeerId> actors,
                                      std::span<const PointOfInterest> interests);

}  // namespace membrane::planner
