#pragma once
// bench/render (issue 12, section 5): frames of a level-8 surface (131,841 grid nodes) rendered
// off-screen by render::SurfaceRenderer and encoded as JPEG, on one core: llvmpipe with
// LP_NUM_THREADS=0 (set here before the first context, unless the environment already sets it)
// and the process pinned to one CPU (sched_setaffinity; `pinned_cpu` says which, null if it
// could not). The surface: the unit sphere at level 8 with three dents and a low-order wobble
// (a poked membrane's shape), fixed for the run.
//
// The peer in the same run is what the planning figures describe: the whole level-8
// surface drawn with per-vertex (Gouraud) lighting, the plain VBO draw, at each size.
//
// One JSON object per line, bench "render":
//   case "frame": width, height, shading ("phong", "gouraud"), choice ("screen": the level the
//     renderer picks from the view, edge_pixels its knob; "fixed": level_drawn asked for),
//     grid_nodes (of the surface shown), level_drawn, drawn_triangles, frames, fps (1000 /
//     the median ms of render() = preparation, drawing, read-back and JPEG), p95_ms, draw_ms
//     and encode_ms (medians), psnr_db (the frame's pixels against the Phong drawing of the
//     surface's full level at the same size, before JPEG; null for that drawing itself, +inf
//     never: equal pictures are reported as 99), jpeg_psnr_db (the decoded JPEG against its own
//     pixels), bytes_per_frame (the JPEG's, median), quality, lp_num_threads, pinned_cpu,
//     baseline_fps (the Gouraud full-level line's at the same size), speedup_vs_baseline (fps /
//     baseline_fps), image (the frame written with --images, else null), and targets where the issue sets them (640x480: fps >= 30,
//     1280x720: fps >= 15, both with psnr_db >= 40; on the screen-chosen Phong lines).
//   A sweep of the fixed levels below the surface's (5..7) at the first size (640x480) gives the
//   knob's error against time.

#include <filesystem>
#include <iosfwd>
#include <vector>

namespace membrane::bench {

struct RenderBenchOptions {
  int frames = 30;               // timed frames per line (after 3 warm-up frames), >= 5
  int level = 8;                 // the surface shown
  double edgePixels = 12;        // the renderer's knob for the screen-chosen lines (its default)
  int quality = 80;
  std::vector<std::pair<int, int>> sizes{{640, 480}, {1280, 720}};
  std::vector<int> sweepLevels{5, 6, 7, 8};
  std::filesystem::path images;  // when set, each line's last frame is written here as JPEG
};

/// invalid_argument naming the option for frames < 5 or a size outside protocol/frame.hpp's.
void runRenderBench(const RenderBenchOptions& options, std::ostream& jsonLines, std::ostream* progress);

}  // namespace membrane::bench
