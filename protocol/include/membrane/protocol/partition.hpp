#pragma once
// Partition plans: which actor simulates which tile (DESIGN.md, "Tiles, partitions, packets").
// The coordinator plans them (server/planner) and sends them to peers; peers read them here.
//
// A plan covers every tile of one depth of the tile quad-tree (TileTree::tilesAtDepth order)
// on the grid of `level`, the scene's physics level. owners[i] is the peer id of the actor that
// simulates tile i; viewers own nothing. With no actor, actors and owners are both empty.
//
// JSON (snake_case, the API's): {"version": 3, "level": 6, "tile_depth": 3, "actors": [1, 4],
// "owners": [1, 1, 4, ...], "imbalance": 0.012, "cut_edges": 96, "fragments": 2,
// "planning_ms": 0.21}.

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace membrane::protocol {

using PeerId = std::uint32_t;

/// The figures a plan is judged by (server/planner computes them; bench partition compares).
struct PartitionFigures {
  /// Heaviest actor's owned node count over the mean, minus 1 (0: perfectly balanced).
  double imbalance = 0;
  /// Grid edges of the folded surface (seams included) whose two nodes belong to different actors.
  std::size_t cutEdges = 0;
  /// Connected pieces of tiles summed over the actors, minus the number of actors (0: each
  /// actor's tiles form one piece).
  std::size_t fragments = 0;
  friend bool operator==(const PartitionFigures&, const PartitionFigures&) = default;
};

struct PartitionPlan {
  std::uint64_t version = 0;       // increases with every new plan of a session
  int level = 0;                   // the grid level the tiles are cut from
  int tileDepth = 0;               // 0 <= tileDepth <= level
  std::vector<PeerId> actors;      // distinct, increasing
  std::vector<PeerId> owners;      // 2 * 4^tileDepth entries, each one of actors; or empty
  PartitionFigures figures;
  double planningMs = 0;           // how long planning took
  friend bool operator==(const PartitionPlan&, const PartitionPlan&) = default;
};

/// The tile depth plans use at a grid level: tiles of 8 x 8 cells (a tile owns at most 72
/// nodes, 64 but on the grid's last row; one field of them as float64 fits a 1200-byte packet,
/// x and v together do not, so packets carry one field: protocol/packet.hpp); the whole block
/// below level 3.
int planningTileDepth(int level);

nlohmann::json toJson(const PartitionPlan& plan);

/// Parses and validates (level in range, depth <= level, actors distinct and increasing, owners
/// the right length and each an actor); std::invalid_argument naming the field under `where`.
PartitionPlan partitionPlanFromJson(const nlohmann::json& json, std::string_view where = "partition");

}  // namespace membrane::protocol
