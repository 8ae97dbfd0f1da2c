#include "membrane/session/region.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace membrane::session {

std::vector<std::vector<protocol::DistinctId>> ghostRings(const protocol::TetraGrid& grid, const physics::NodeDomain& nodes,
                                                          int rings) {
  if (rings < 1) throw std::invalid_argument("ghostRings: rings must be >= 1, got " + std::to_string(rings));
  const std::size_t n = grid.distinctNodeCount();
  // Breadth-first from the whole set at once: distance 0 for its nodes.
  std::vector<int> distance(n, -1);
  std::vector<protocol::DistinctId> frontier = nodes.ids();
  for (const auto id : frontier) distance.at(id) = 0;
  std::vector<std::vector<protocol::DistinctId>> out;
  for (int k = 1; k <= rings; ++k) {
    std::vector<protocol::DistinctId> next;
    for (const auto id : frontier) {
      const protocol::Neighbours ring = grid.neighbours(id);
      for (int j = 0; j < ring.count; ++j) {
        const auto other = ring.ids[std::size_t(j)];
        if (distance[other] >= 0) continue;
        distance[other] = k;
        next.push_back(other);
      }
    }
    std::sort(next.begin(), next.end());
    out.push_back(next);
    frontier = std::move(next);
  }
  return out;
}

std::vector<protocol::TileId> tilesTouching(const protocol::TileTree& tree, int depth, const physics::NodeDomain& nodes) {
  const std::vector<protocol::TileId> all = tree.tilesAtDepth(depth);
  std::vector<char> touched(all.size(), 0);
  // Tiles in tilesAtDepth order are indexed by their code minus the depth's first code.
  const std::uint32_t first = all.front().code();
  nodes.forEachRange([&](std::size_t begin, std::size_t end) {
    for (std::size_t id = begin; id < end; ++id) {
      touched[tree.ownerAt(depth, protocol::DistinctId(id)).code() - first] = 1;
    }
  });
  std::vector<protocol::TileId> out;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (touched[i]) out.push_back(all[i]);
  }
  return out;
}

Region regionOf(const protocol::TileTree& tree, const protocol::PartitionPlan& plan, protocol::PeerId peer, int rings) {
  if (plan.level != tree.grid().level()) {
    throw std::invalid_argument("regionOf: the plan is for level " + std::to_string(plan.level) + ", the grid is level " +
                                std::to_string(tree.grid().level()));
  }
  if (rings < 1) throw std::invalid_argument("regionOf: rings must be >= 1, got " + std::to_string(rings));
  Region region;
  if (plan.owners.empty()) return region;
  const std::vector<protocol::TileId> all = tree.tilesAtDepth(plan.tileDepth);
  std::vector<protocol::DistinctId> owned;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (plan.owners.at(i) != peer) continue;
    region.tiles.push_back(all[i]);
    const auto nodes = tree.ownedNodes(all[i]);
    owned.insert(owned.end(), nodes.begin(), nodes.end());
  }
  if (owned.empty()) return region;
  region.owned = physics::NodeDomain::of(owned);
  const auto ringSets = ghostRings(tree.grid(), region.owned, rings);
  std::vector<protocol::DistinctId> domain = owned, ghosts;
  for (int k = 1; k <= rings; ++k) {
    const auto& ring = ringSets[std::size_t(k - 1)];
    ghosts.insert(ghosts.end(), ring.begin(), ring.end());
    if (k < rings) domain.insert(domain.end(), ring.begin(), ring.end());
  }
  region.domain = physics::NodeDomain::of(domain);
  region.ghosts = physics::NodeDomain::of(ghosts);
  return region;
}

}  // namespace membrane::session
