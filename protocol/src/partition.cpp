#include "membrane/protocol/partition.hpp"

#include <algorithm>
#include <limits>
#include <string>

#include "membrane/protocol/json_fields.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::protocol {

namespace jf = json_fields;

int planningTileDepth(int level) { return std::max(0, level - 3); }

nlohmann::json toJson(const PartitionPlan& plan) {
  return {{"version", plan.version},
          {"level", plan.level},
          {"tile_depth", plan.tileDepth},
          {"actors", plan.actors},
          {"owners", plan.owners},
          {"imbalance", plan.figures.imbalance},
          {"cut_edges", plan.figures.cutEdges},
          {"fragments", plan.figures.fragments},
          {"planning_ms", plan.planningMs}};
}

PartitionPlan partitionPlanFromJson(const nlohmann::json& json, std::string_view where) {
  jf::ObjectReader object(json, std::string(where));
  PartitionPlan plan;
  const auto kMaxId = std::int64_t(std::numeric_limits<PeerId>::max());
  plan.version = std::uint64_t(jf::readInteger(object.required("version"), object.pathOf("version"), 0,
                                               std::numeric_limits<std::int64_t>::max()));
  plan.level = int(jf::readInteger(object.required("level"), object.pathOf("level"), kMinLevel, kMaxLevel));
  plan.tileDepth = int(jf::readInteger(object.required("tile_depth"), object.pathOf("tile_depth"), 0, plan.level));

  const std::string actorsPath = object.pathOf("actors");
  const auto& actors = jf::readArray(object.required("actors"), actorsPath);
  for (std::size_t i = 0; i < actors.size(); ++i) {
    const auto id = PeerId(jf::readInteger(actors[i], jf::indexPath(actorsPath, i), 1, kMaxId));
    if (!plan.actors.empty() && id <= plan.actors.back()) {
      jf::fieldError(jf::indexPath(actorsPath, i), "actors must be distinct and increasing, got " +
                                                       std::to_string(id) + " after " + std::to_string(plan.actors.back()));
    }
    plan.actors.push_back(id);
  }

  const std::string ownersPath = object.pathOf("owners");
  const auto& owners = jf::readArray(object.required("owners"), ownersPath);
  const std::size_t tiles = std::size_t(2) << (2 * plan.tileDepth);
  const std::size_t expected = plan.actors.empty() ? 0 : tiles;
  if (owners.size() != expected) {
    jf::fieldError(ownersPath, "must have " + std::to_string(expected) + " entries (" +
                                   (plan.actors.empty() ? std::string("no actors") : std::to_string(tiles) + " tiles at depth " +
                                                                                       std::to_string(plan.tileDepth)) +
                                   "), got " + std::to_string(owners.size()));
  }
  plan.owners.reserve(owners.size());
  for (std::size_t i = 0; i < owners.size(); ++i) {
    const auto id = PeerId(jf::readInteger(owners[i], jf::indexPath(ownersPath, i), 1, kMaxId));
    if (!std::binary_search(plan.actors.begin(), plan.actors.end(), id)) {
      jf::fieldError(jf::indexPath(ownersPath, i), "peer " + std::to_string(id) + " is not one of the actors");
    }
    plan.owners.push_back(id);
  }

  plan.figures.imbalance = jf::readPositive(object.required("imbalance"), object.pathOf("imbalance"), false);
  plan.figures.cutEdges = std::size_t(jf::readInteger(object.required("cut_edges"), object.pathOf("cut_edges"), 0,
                                                      std::numeric_limits<std::int64_t>::max()));
  plan.figures.fragments = std::size_t(jf::readInteger(object.required("fragments"), object.pathOf("fragments"), 0,
                                                       std::numeric_limits<std::int64_t>::max()));
  plan.planningMs = jf::readPositive(object.required("planning_ms"), object.pathOf("planning_ms"), false);
  object.finish();
  return plan;
}

}  // namespace membrane::protocol
