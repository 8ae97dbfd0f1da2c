// bench partition on a small setting: one line per case with every field, figures that agree
// with each other, METIS's re-evaluated the same way; spread points of interest; bad options.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "membrane/bench/partition_bench.hpp"

namespace {

using membrane::bench::PartitionBenchOptions;
using membrane::bench::runPartitionBench;

TEST(PartitionBench, WritesOneCheckedLinePerCase) {
  PartitionBenchOptions options;
  options.levels = {4, 6};
  options.actors = {1, 2, 3, 8};
  options.repeats = 2;
  std::ostringstream out, log;
  ASSERT_EQ(runPartitionBench(options, out, log), 0);
  std::istringstream lines(out.str());
  std::string line;
  std::set<std::pair<int, int>> cases;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);
    const int level = j.at("level"), k = j.at("actors");
    cases.insert({level, k});
    SCOPED_TRACE(line);
    EXPECT_EQ(j.at("bench"), "partition");
    EXPECT_EQ(j.at("tile_depth"), level - 3);
    EXPECT_EQ(j.at("tiles"), 2 << (2 * (level - 3)));
    const double n = std::ldexp(1.0, level);
    for (const char* field : {"cut_edges", "metis_cut_edges"}) {
      EXPECT_GE(j.at(field).get<double>(), k > 1 ? 1 : 0) << field;
      EXPECT_LE(j.at(field).get<double>(), 6 * n * n) << field;
    }
    for (const char* field : {"imbalance", "metis_imbalance", "planning_ms", "metis_ms"})
      EXPECT_GE(j.at(field).get<double>(), 0) << field;
    EXPECT_GT(j.at("planning_ms").get<double>(), 0);
    EXPECT_GE(j.at("fragments").get<int>(), 0);
    EXPECT_GE(j.at("metis_fragments").get<int>(), 0);
    EXPECT_EQ(j.at("metis_method"), k == 1 ? "none" : k == 2 ? "recursive" : "kway");
    const double cut = j.at("cut_edges"), metisCut = j.at("metis_cut_edges");
    EXPECT_NEAR(j.at("cut_ratio").get<double>(), metisCut > 0 ? cut / metisCut : 1.0, 1e-12);
    const auto& targets = j.at("within_target");
    EXPECT_EQ(targets.at("cut").get<bool>(), cut <= 1.3 * metisCut);
    EXPECT_EQ(targets.at("imbalance").get<bool>(), j.at("imbalance").get<double>() <= 0.05);
    EXPECT_TRUE(targets.at("planning").is_null());  // only level 9 has a timing target
    // METIS with ufactor 50 keeps its own 5% bound where the tiles allow it.
    if (level == 6 && k > 1) {
      EXPECT_LE(j.at("metis_imbalance").get<double>(), 0.0501);
    }
  }
  EXPECT_EQ(cases, (std::set<std::pair<int, int>>{{4, 1}, {4, 2}, {4, 3}, {4, 8}, {6, 1}, {6, 2}, {6, 3}, {6, 8}}));
  EXPECT_NE(log.str().find("level 6, 8 actors"), std::string::npos);
}

TEST(PartitionBench, QuickRunsLevelsSixAndSeven) {
  PartitionBenchOptions options;
  options.quick = true;
  options.actors = {2};
  std::ostringstream out, log;
  runPartitionBench(options, out, log);
  std::istringstream lines(out.str());
  std::string line;
  std::vector<int> levels;
  while (std::getline(lines, line)) levels.push_back(nlohmann::json::parse(line).at("level"));
  EXPECT_EQ(levels, (std::vector<int>{6, 7}));
}

TEST(PartitionBench, InterestsAreSpreadAndDistinct) {
  const membrane::planner::PartitionPlanner planner(7);
  for (int k : {1, 2, 5, 8}) {
    const auto interests = membrane::bench::benchInterests(planner, k, 99);
    ASSERT_EQ(interests.size(), std::size_t(k));
    std::set<std::uint32_t> tiles;
    for (const auto& poi : interests) {
      EXPECT_EQ(poi.level, 7);
      tiles.insert(planner.tileOf(poi));
    }
    EXPECT_EQ(tiles.size(), std::size_t(k));
    EXPECT_EQ(membrane::bench::benchInterests(planner, k, 99), interests);  // fixed by the seed
  }
  // Two points: the second as far as the graph allows from the first (the graph's diameter
  // in hops is at least a third of the tile rows, whatever the first).
  const auto two = membrane::bench::benchInterests(planner, 2, 5);
  const auto& g = planner.graph();
  std::vector<int> hops(g.tileCount(), -1);
  std::vector<std::uint32_t> queue{planner.tileOf(two[0])};
  hops[queue[0]] = 0;
  for (std::size_t h = 0; h < queue.size(); ++h)
    for (std::uint32_t e = g.offsets[queue[h]]; e < g.offsets[queue[h] + 1]; ++e)
      if (hops[g.neighbours[e]] < 0) {
        hops[g.neighbours[e]] = hops[queue[h]] + 1;
        queue.push_back(g.neighbours[e]);
      }
  EXPECT_EQ(hops[planner.tileOf(two[1])], *std::max_element(hops.begin(), hops.end()));
}

TEST(PartitionBench, RejectsBadOptions) {
  std::ostringstream out, log;
  PartitionBenchOptions options;
  options.levels = {};
  EXPECT_THROW(runPartitionBench(options, out, log), std::invalid_argument);
  options.levels = {3};
  EXPECT_THROW(runPartitionBench(options, out, log), std::invalid_argument);
  options.levels = {6};
  options.actors = {};
  EXPECT_THROW(runPartitionBench(options, out, log), std::invalid_argument);
  options.actors = {0};
  EXPECT_THROW(runPartitionBench(options, out, log), std::invalid_argument);
  options.actors = {129};  // level 6 has 128 tiles
  EXPECT_THROW(runPartitionBench(options, out, log), std::invalid_argument);
  options.actors = {2};
  options.repeats = 0;
  EXPECT_THROW(runPartitionBench(options, out, log), std::invalid_argument);
  EXPECT_TRUE(out.str().empty());
}

}  // namespace
