#pragma once
// bench/subdivide: geometry::Subdivider (the grid's three convolutions) against OpenMesh's
// modified butterfly on the same sphere mesh, in one process, plus the STREAM triad bandwidth
// of the machine, so that "fast" reads as a fraction of what the memory allows.
//
// One JSON object per line and per (level_from, corner):
//   bench "subdivide", level_from, level_to, grid_nodes_out, distinct_nodes_out, corner,
//   surface ("sphere": geometry::spherePositions), repetitions, ours_ms / ours_min_ms (median / best of the runs of Subdivider::apply into a
//   preallocated output, after one warm-up), openmesh_ms / openmesh_min_ms (median / best of
//   ModifiedButterflyT, each run on a fresh copy of the base mesh; neither the copy nor the
//   mesh build is timed), speedup = openmesh_ms / ours_ms, max_regular_diff (largest
//   |ours - OpenMesh| off the midpoints of the 12 corner edges), max_diff_all (over every
//   node), bytes_moved (input grid read once + output grid written once, 8 bytes per
//   component), gbytes_per_s = bytes_moved / ours_ms, stream_gbs (measured before each
//   level's timings, on both of its lines), stream_ratio = gbytes_per_s / stream_gbs, stores ("streaming"
//   where Subdivider writes the output past the caches, "cached"), in_cache (input and output
//   together within last_level_cache_bytes, geometry::lastLevelCacheBytes), and targets
//   {"speedup_ge_100", and "bandwidth_ge_0.6_stream" in cache or "bandwidth_ge_0.5_stream"
//   out of it} (issue 16 §3; the speedup target is meant for level 8).
//
// OpenMesh always applies Zorin's valence-3 rule: it is timed once per level and its figures
// appear on the lines of every corner rule of that level.

#include <iosfwd>
#include <vector>

#include "membrane/bench/stream.hpp"
#include "membrane/geometry/butterfly.hpp"

namespace membrane::bench {

struct SubdivideBenchOptions {
  std::vector<int> levels{6, 7, 8, 9};  // levels subdivided from; each in kMinLevel .. kMaxLevel - 1
  int repetitions = 7;               // timed runs per measurement, >= 5
  std::vector<geometry::CornerRule> rules{geometry::CornerRule::Zorin, geometry::CornerRule::Paper};
  StreamTriadOptions stream{};
};

/// Writes the JSON lines to jsonLines; human-readable progress to progress when non-null.
/// invalid_argument naming the option for a bad level, repetitions < 5, or no levels or rules.
void runSubdivideBench(const SubdivideBenchOptions& options, std::ostream& jsonLines, std::ostream* progress);

}  // namespace membrane::bench
