#pragma once
// bench/partition (coordinator issue, section 4): our partition planner (server/planner)
// against METIS 5 (Debian's libmetis-dev) on the same tile graph.
//
// Per level and actor count: the tile graph of depth planningTileDepth(level) (vertex weight =
// owned nodes, edge weight = grid edges between two tiles); actors with peer ids 1..k and one
// point of interest each, a spread set of faces fixed by a seed (benchInterests); our
// PartitionPlanner::plan against METIS_PartGraphRecursive for 2 parts, METIS_PartGraphKway
// for more, with vwgt, adjwgt, ufactor 50 (5%) and a fixed seed (METIS ignores points of
// interest; for one actor it is not called: metis_method "none", metis_ms 0). Both
// assignments are judged by planner::evaluate, the same definitions for both.
// planning_ms is the median of the plans' own planningMs, metis_ms the median steady_clock
// time of the METIS call alone (graph arrays prepared beforehand), over `repeats` runs each.
//
// One JSON object per line and case: bench "partition", level, tile_depth, tiles, actors,
// imbalance, cut_edges, fragments, planning_ms, metis_method ("recursive" or "kway"),
// metis_cut_edges, metis_imbalance, metis_fragments, metis_ms, cut_ratio (cut_edges /
// metis_cut_edges; 1 when both are 0), within_target {cut (cut_edges <= 1.3 x metis_cut_edges), imbalance
// (imbalance <= 0.05), planning (planning_ms < 5, only at level 9; null elsewhere)}.

#include <cstdint>
#include <iosfwd>
#include <vector>

#include "membrane/planner/partition_planner.hpp"

namespace membrane::bench {

inline constexpr double kPartitionCutTarget = 1.3;        // x METIS's cut edges
inline constexpr double kPartitionImbalanceTarget = 0.05;
inline constexpr double kPartitionPlanningTargetMs = 5.0;  // at level 9
inline constexpr int kPartitionPlanningTargetLevel = 9;

struct PartitionBenchOptions {
  /// CI size: levels {6, 7} instead of `levels`, and at most 3 repeats.
  bool quick = false;
  std::vector<int> levels{6, 7, 8, 9};  // each 4 .. protocol::kMaxLevel
  std::vector<int> actors{2, 3, 4, 8};  // each 1 .. the smallest level's tile count
  int repeats = 21;                     // >= 1
  std::uint32_t seed = 20240611;        // points of interest and METIS's seed
};

/// One point of interest per actor on `planner`'s level: farthest-point sampling by hops in its
/// tile graph from a tile drawn with the seed, each the face at the centre of its tile.
std::vector<planner::PointOfInterest> benchInterests(const planner::PartitionPlanner& planner, int actors,
                                                     std::uint32_t seed);

/// Writes the JSON lines to out (flushed per line) and a line per case to log. Returns 0; the
/// lines say whether the targets were met. invalid_argument naming the option for an empty or
/// out-of-range levels or actors list or repeats < 1; runtime_error when METIS fails.
int runPartitionBench(const PartitionBenchOptions& options, std::ostream& out, std::ostream& log);

}  // namespace membrane::bench
