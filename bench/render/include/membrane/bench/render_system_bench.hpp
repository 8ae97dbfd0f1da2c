#pragma once
// bench/render, the whole path (issue 12, section 5): real processes on 127.0.0.1 — a
// coordinator, one actor (membrane-peer host) and a viewer that renders (membrane-peer join
// --role viewer) — with scenes/observed-sphere.json unless given, and observers played here as
// WebSocket clients of the frame stream (Beast), as a browser is.
//
// One JSON object per line, bench "render":
//   case "observers": observers (1, 4, 16, each a view of its own: distinct cameras), width,
//     height, seconds (of measurement, after a second of warm-up), fps_each {"min", "median",
//     "max"} (frames received per second by each observer), fps_total, level_drawn (of the last
//     frame), render_ms (median of the frames' own figure), bytes_per_frame (median), and the
//     coordinator's frames relayed and dropped over the run (from /metrics).
//   case "poke_to_pixels": pokes, poke_to_pixels_ms {"p50", "p95", "max"}: from the POST of a poke
//     through the API (onset 0: it acts from when a peer hears it) to the first relayed frame whose
//     metadata counts it among the pokes acting (its `pokes` grows: the rendering peer drew a state
//     at or after the poke's start), one observer watching, on loopback. Also width, height.
// The machine's cores are shared by all the processes; the line says how many there are.

#include <filesystem>
#include <iosfwd>
#include <vector>

namespace membrane::bench {

struct RenderSystemBenchOptions {
  std::filesystem::path coordinator;  // membrane-coordinator; empty: beside this program in the build tree
  std::filesystem::path peer;         // membrane-peer; likewise
  std::filesystem::path scene = "scenes/observed-sphere.json";
  std::vector<int> observers{1, 4, 16};
  double seconds = 3;
  int pokes = 20;
  int width = 640;
  int height = 480;
};

/// runtime_error naming what failed to start.
void runRenderSystemBench(const RenderSystemBenchOptions& options, std::ostream& jsonLines, std::ostream* progress);

}  // namespace membrane::bench
