#pragma once
// Shared by the partitioned-simulation tests (peer/session): a plan splitting the planning
// tiles between two actors with a ragged boundary, and pokes that sit on that boundary.

#include <algorithm>
#include <vector>

#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/poke.hpp"
#include "membrane/protocol/tiles.hpp"
#include "membrane/session/region.hpp"

namespace membrane::test_support {

/// Tiles of the planning depth split between actors 1 and 2: the first half (in plan order)
/// to peer 1 but every fifth, the rest to peer 2, so the boundary has corners and seams.
inline protocol::PartitionPlan twoActorPlan(int level) {
  protocol::PartitionPlan plan;
  plan.version = 1;
  plan.level = level;
  plan.tileDepth = protocol::planningTileDepth(level);
  plan.actors = {1, 2};
  const std::size_t tiles = 2 * (std::size_t(1) << (2 * plan.tileDepth));
  for (std::size_t i = 0; i < tiles; ++i) plan.owners.push_back(i < tiles / 2 && i % 5 != 3 ? 1 : 2);
  return plan;
}

/// Two pokes on faces touching the boundary of twoActorPlan, one on each side (peer 1's at
/// t = 0, peer 2's at 0.02 s, both 0.05 s long), so the exchange carries motion from the start.
inline std::vector<protocol::Poke> boundaryPokes(int level) {
  const protocol::TetraGrid grid(level);
  const protocol::TileTree tree(grid);
  std::vector<protocol::Poke> out;
  for (const protocol::PeerId peer : {protocol::PeerId(1), protocol::PeerId(2)}) {
    const session::Region region = session::regionOf(tree, twoActorPlan(level), peer, 1);
    const auto ghost = region.ghosts.ids().at(region.ghosts.count() / 3);
    for (protocol::FaceId f = 0; f < protocol::FaceId(grid.triangleCount()); ++f) {
      const auto nodes = grid.faceNodes(f);
      if (std::any_of(nodes.begin(), nodes.end(), [&](const auto& n) { return grid.distinctId(n) == ghost; })) {
        out.push_back(protocol::Poke{level, f, {0.25, 0.25, 0.5}, peer == 1 ? 2.0 : -1.0, 0.2, peer == 1 ? 0.0 : 0.02, 0.05});
        break;
      }
    }
  }
  return out;
}

}  // namespace membrane::test_support
