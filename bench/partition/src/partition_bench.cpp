#include "membrane/bench/partition_bench.hpp"

#include <metis.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <ostream>
#include <random>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "membrane/planner/tile_graph.hpp"
#include "membrane/protocol/tiles.hpp"

namespace membrane::bench {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kMinBenchLevel = 4;   // planning depth 1, 8 tiles
constexpr int kMaxBenchLevel = protocol::kMaxLevel;
constexpr int kQuickRepeats = 3;
constexpr idx_t kMetisUfactor = 50;  // METIS's balance bound: 1 + ufactor / 1000

double median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const std::size_t m = x.size() / 2;
  return x.size() % 2 == 1 ? x[m] : 0.5 * (x[m - 1] + x[m]);
}

// The tile graph in METIS's arrays, prepared once per level.
struct MetisGraph {
  std::vector<idx_t> xadj, adjncy, vwgt, adjwgt;
  explicit MetisGraph(const planner::TileGraph& g)
      : xadj(g.offsets.begin(), g.offsets.end()),
        adjncy(g.neighbours.begin(), g.neighbours.end()),
        vwgt(g.weight.begin(), g.weight.end()),
        adjwgt(g.edgeWeight.begin(), g.edgeWeight.end()) {}
};

struct MetisRun {
  std::vector<int> part;
  double ms = 0;
};

MetisRun runMetis(MetisGraph& graph, int parts, std::uint32_t seed) {
  MetisRun run;
  if (parts == 1) {  // METIS 5.1's k-way divides by zero for one part; the answer is obvious
    run.part.assign(graph.vwgt.size(), 0);
    return run;
  }
  idx_t nvtxs = idx_t(graph.vwgt.size());
  idx_t ncon = 1;
  idx_t nparts = parts;
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_UFACTOR] = kMetisUfactor;
  options[METIS_OPTION_SEED] = idx_t(seed % std::uint32_t(std::numeric_limits<idx_t>::max()));
  options[METIS_OPTION_NUMBERING] = 0;
  idx_t objval = 0;
  std::vector<idx_t> part(graph.vwgt.size(), 0);
  const auto start = Clock::now();
  const int status = parts == 2
                         ? METIS_PartGraphRecursive(&nvtxs, &ncon, graph.xadj.data(), graph.adjncy.data(),
                                                    graph.vwgt.data(), nullptr, graph.adjwgt.data(), &nparts, nullptr,
                                                    nullptr, options, &objval, part.data())
                         : METIS_PartGraphKway(&nvtxs, &ncon, graph.xadj.data(), graph.adjncy.data(), graph.vwgt.data(),
                                               nullptr, graph.adjwgt.data(), &nparts, nullptr, nullptr, options, &objval,
                                               part.data());
  run.ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  if (status != METIS_OK) {
    throw std::runtime_error("bench partition: METIS failed (status " + std::to_string(status) + ") for " +
                             std::to_string(parts) + " parts of " + std::to_string(nvtxs) + " tiles");
  }
  run.part.assign(part.begin(), part.end());
  return run;
}

const char* metisMethod(int parts) { return parts == 1 ? "none" : parts == 2 ? "recursive" : "kway"; }

void checkOptions(const PartitionBenchOptions& options, const std::vector<int>& levels) {
  if (levels.empty()) throw std::invalid_argument("bench partition: levels is empty");
  for (const int level : levels) {
    if (level < kMinBenchLevel || level > kMaxBenchLevel) {
      throw std::invalid_argument("bench partition: level " + std::to_string(level) + " is out of range " +
                                  std::to_string(kMinBenchLevel) + ".." + std::to_string(kMaxBenchLevel));
    }
  }
  if (options.actors.empty()) throw std::invalid_argument("bench partition: actors is empty");
  const int fewestTiles = 2 << (2 * protocol::planningTileDepth(*std::min_element(levels.begin(), levels.end())));
  for (const int k : options.actors) {
    if (k < 1 || k > fewestTiles) {
      throw std::invalid_argument("bench partition: actors " + std::to_string(k) + " is out of range 1.." +
                                  std::to_string(fewestTiles) + " (the smallest level's tile count)");
    }
  }
  if (options.repeats < 1) {
    throw std::invalid_argument("bench partition: repeats must be at least 1, got " + std::to_string(options.repeats));
  }
}

}  // namespace

std::vector<planner::PointOfInterest> benchInterests(const planner::PartitionPlanner& planner, int actors,
                                                     std::uint32_t seed) {
  const planner::TileGraph& g = planner.graph();
  if (actors < 0 || std::size_t(actors) > g.tileCount()) {
    throw std::invalid_argument("bench partition: " + std::to_string(actors) + " actors for " +
                                std::to_string(g.tileCount()) + " tiles");
  }
  std::mt19937 random(seed);  // mt19937's sequence is fixed by the standard
  constexpr auto kFar = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> hops(g.tileCount(), kFar);
  std::vector<std::uint32_t> chosen;
  std::vector<std::uint32_t> queue;
  for (int a = 0; a < actors; ++a) {
    std::uint32_t next = 0;
    if (chosen.empty()) {
      next = std::uint32_t(random() % g.tileCount());
    } else {
      next = std::uint32_t(std::max_element(hops.begin(), hops.end()) - hops.begin());
    }
    chosen.push_back(next);
    // Hops to the nearest chosen tile, updated from the new one.
    hops[next] = 0;
    queue.assign(1, next);
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const std::uint32_t v = queue[head];
      for (std::uint32_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) {
        const std::uint32_t u = g.neighbours[e];
        if (hops[u] > hops[v] + 1) {
          hops[u] = hops[v] + 1;
          queue.push_back(u);
        }
      }
    }
  }
  const protocol::TetraGrid grid(planner.level());
  const protocol::TileTree tree(grid);
  std::vector<planner::PointOfInterest> interests;
  for (const std::uint32_t t : chosen) {
    const protocol::NodeRange range = tree.range(g.tiles[t]);
    const int half = (range.lowerRight.r - range.upperLeft.r) / 2;
    const int r = range.upperLeft.r + half;
    const int c = range.upperLeft.c + half;
    const std::size_t cell = std::size_t(r) * std::size_t(2 * grid.n()) + std::size_t(c);
    interests.push_back({planner.level(), protocol::FaceId(2 * cell)});  // the cell's first triangle
  }
  return interests;
}

int runPartitionBench(const PartitionBenchOptions& options, std::ostream& out, std::ostream& log) {
  const std::vector<int> levels = options.quick ? std::vector<int>{6, 7} : options.levels;
  const int repeats = options.quick ? std::min(options.repeats, kQuickRepeats) : options.repeats;
  checkOptions(options, levels);
  for (const int level : levels) {
    const planner::PartitionPlanner planner(level);
    const planner::TileGraph& graph = planner.graph();
    MetisGraph metisGraph(graph);
    for (const int k : options.actors) {
      std::vector<protocol::PeerId> actors(static_cast<std::size_t>(k));
      for (int a = 0; a < k; ++a) actors[std::size_t(a)] = protocol::PeerId(a + 1);
      const auto interests = benchInterests(planner, k, options.seed + std::uint32_t(level));

      std::vector<double> planMs, metisMs;
      protocol::PartitionPlan plan;
      MetisRun metis;
      for (int i = 0; i < repeats; ++i) {  // taking turns, so that a busy machine slows both alike
        plan = planner.plan(actors, interests);
        planMs.push_back(plan.planningMs);
        metis = runMetis(metisGraph, k, options.seed);
        metisMs.push_back(metis.ms);
      }
      const protocol::PartitionFigures ours = plan.figures;
      const protocol::PartitionFigures theirs = planner::evaluate(graph, metis.part, k);
      const double planningMs = median(planMs);
      double cutRatio = 1.0;  // both 0 (one actor)
      if (theirs.cutEdges > 0) {
        cutRatio = double(ours.cutEdges) / double(theirs.cutEdges);
      } else if (ours.cutEdges > 0) {
        cutRatio = std::numeric_limits<double>::infinity();  // written as null
      }
      nlohmann::json line = {
          {"bench", "partition"},
          {"level", level},
          {"tile_depth", graph.tileDepth},
          {"tiles", graph.tileCount()},
          {"actors", k},
          {"imbalance", ours.imbalance},
          {"cut_edges", ours.cutEdges},
          {"fragments", ours.fragments},
          {"planning_ms", planningMs},
          {"metis_method", metisMethod(k)},
          {"metis_cut_edges", theirs.cutEdges},
          {"metis_imbalance", theirs.imbalance},
          {"metis_fragments", theirs.fragments},
          {"metis_ms", median(metisMs)},
          {"cut_ratio", cutRatio},
          {"within_target",
           {{"cut", double(ours.cutEdges) <= kPartitionCutTarget * double(theirs.cutEdges)},
            {"imbalance", ours.imbalance <= kPartitionImbalanceTarget},
            {"planning", level == kPartitionPlanningTargetLevel ? nlohmann::json(planningMs < kPartitionPlanningTargetMs)
                                                                : nlohmann::json(nullptr)}}}};
      out << line.dump() << std::endl;
      log << "bench partition: level " << level << ", " << k << " actors: cut " << ours.cutEdges << " (METIS "
          << theirs.cutEdges << "), imbalance " << ours.imbalance << " (METIS " << theirs.imbalance << "), fragments "
          << ours.fragments << ", " << planningMs << " ms (METIS " << median(metisMs) << " ms)\n";
    }
  }
  return 0;
}

}  // namespace membrane::bench
