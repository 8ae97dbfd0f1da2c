// Partition plans as the API carries them: JSON round trip, and every fault named by its field.
#include "membrane/protocol/partition.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace membrane::protocol {
namespace {

using nlohmann::json;

PartitionPlan twoActors() {
  PartitionPlan plan;
  plan.version = 7;
  plan.level = 4;
  plan.tileDepth = planningTileDepth(4);
  plan.actors = {2, 5};
  plan.owners.assign(std::size_t(2) << (2 * plan.tileDepth), 2);
  plan.owners[3] = 5;
  plan.figures = {0.03, 40, 1};
  plan.planningMs = 0.25;
  return plan;
}

std::string faultOf(const json& j) {
  try {
    partitionPlanFromJson(j);
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  return "accepted";
}

TEST(PartitionPlan, RoundTripsThroughJson) {
  const PartitionPlan plan = twoActors();
  EXPECT_EQ(partitionPlanFromJson(toJson(plan)), plan);
  EXPECT_EQ(toJson(plan)["cut_edges"], 40);
  PartitionPlan empty;
  empty.level = 6;
  empty.tileDepth = 3;
  EXPECT_EQ(partitionPlanFromJson(toJson(empty)), empty) << "no actors: no owners";
}

TEST(PartitionPlan, TileDepthKeepsTilesAtEightCells) {
  EXPECT_EQ(planningTileDepth(1), 0);
  EXPECT_EQ(planningTileDepth(3), 0);
  EXPECT_EQ(planningTileDepth(6), 3);
  EXPECT_EQ(planningTileDepth(9), 6);
}

TEST(PartitionPlan, FaultsNameTheirField) {
  const json good = toJson(twoActors());
  json j = good;
  j["owners"][3] = 9;
  EXPECT_EQ(faultOf(j).rfind("partition.owners[3]: ", 0), 0u) << faultOf(j);
  j = good;
  j["owners"].erase(0);
  EXPECT_EQ(faultOf(j).rfind("partition.owners: ", 0), 0u) << faultOf(j);
  j = good;
  j["actors"] = {5, 2};
  EXPECT_EQ(faultOf(j).rfind("partition.actors[1]: ", 0), 0u) << faultOf(j);
  j = good;
  j["tile_depth"] = 5;
  EXPECT_EQ(faultOf(j).rfind("partition.tile_depth: ", 0), 0u) << faultOf(j);
  j = good;
  j["level"] = 12;
  EXPECT_EQ(faultOf(j).rfind("partition.level: ", 0), 0u) << faultOf(j);
  j = good;
  j["imbalance"] = -1;
  EXPECT_EQ(faultOf(j).rfind("partition.imbalance: ", 0), 0u) << faultOf(j);
  j = good;
  j["extra"] = 1;
  EXPECT_EQ(faultOf(j).rfind("partition.extra: unknown field", 0), 0u) << faultOf(j);
  j = good;
  j.erase("version");
  EXPECT_EQ(faultOf(j).rfind("partition.version: missing", 0), 0u) << faultOf(j);
  EXPECT_NE(faultOf(json::array()), "accepted");
}

}  // namespace
}  // namespace membrane::protocol
