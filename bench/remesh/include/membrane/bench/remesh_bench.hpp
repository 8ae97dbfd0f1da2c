#pragma once
// bench/remesh: remesh::remesh (issue 3, section 6) on procedural genus-0 inputs from
// remesh/shapes.hpp: its run time against the targets, the geometric error it leaves, and
// the exact lookup against the paper's raster one (peer/render, when built with
// MEMBRANE_WITH_RENDER). Uses peer/remesh, and peer/render for the raster lookup only.
//
// One JSON object per line, each with bench "remesh", kind (the table it belongs to) and
// input (the name of the input, below). Errors are symmetric sampled distances relative to the
// input's bounding-box diagonal (remesh::surfaceDistance: hausdorff, rms_distance).
// folded_triangles counts, recomputed here with remesh::countFolded, the input's triangles
// folded on the parameter sphere plus the grid's triangles folded on it; beside it on every
// line that has it: folded_input_on_sphere, folded_grid_on_sphere (the two parts) and
// domain_folded_triangles (DomainEmbeddingReport::foldedTriangles, the embedder's own count).
//
// kind "case", one per input at its case level:
//   shape, input_vertices, input_faces, level, grid_nodes, runs, seconds / min_seconds (median
//   / best of `runs` >= 3 calls of remesh::remesh, the distance measurement not included),
//   stage_seconds {mesh_to_sphere, domain_to_sphere, lookup} (medians of
//   RemeshResult::seconds), path, sphere_map_sweeps, folded_triangles, hausdorff,
//   rms_distance, distance_samples, area_uniformity (remesh::areaUniformity of the result),
//   sphere_area_uniformity (RemeshResult::domain.areaUniformity), l2_stretch_efficiency,
//   max_stretch and map_degree (remesh::measureStretch of the map from the sphere onto the
//   input), shortest_edge (of the grid, in the input's units) and stable_step_s (rkf45's on a
//   membrane of unit wave speed over the grid: physics::unitWaveStableStep), and targets:
//   {"folded_zero"} on every input, {"seconds_lt_0.5"} on paper_size, {"seconds_lt_5"} on
//   large, {"hausdorff_le_0.01"} on the smooth shapes; each computed from the measurement, and
//   null where the measured case is not the target's (quick inputs, or a smooth shape's case
//   not at level 7). Issue 13's inputs (the limb shapes and the real meshes) add
//   {"degree_one"} (the map covers the sphere once) and, at 40,000 faces or more,
//   {"seconds_le_10"} (null unless full size at level 7).
// kind "lookup", one per input at its case level, on the sphere map and grid of that case:
//   raster_available, raster_width / raster_height, exact_seconds and raster_seconds (median
//   of the lookup function alone over `runs` calls; the raster's first call, which creates its
//   GL context, is raster_first_seconds and not in the median), max_difference (largest
//   |exact - raster| position over the grid nodes, relative to the diagonal), exact_hausdorff,
//   raster_hausdorff, raster_rms_distance. The raster fields are null without rendering.
// kind "level", per input and level of `levels`: level, grid_nodes, runs, seconds, hausdorff,
//   rms_distance, area_uniformity, folded_triangles, path; at level 8 issue 13's inputs add
//   targets {"hausdorff_le_0.005"} (null at --quick size).
// kind "fidelity", per input and value of `fidelities` (DomainEmbeddingOptions::fidelity) at
//   fidelityLevel: fidelity, level, runs, seconds, hausdorff, rms_distance, area_uniformity,
//   sphere_area_uniformity, folded_triangles.
// The sweeps (level, fidelity) time one run, and repeat it up to `repetitions` times while the
// runs together stay under a second; `runs` says how many the median is of. A configuration met
// twice (fidelity 0 at the case level, in the case and both sweeps) is run once and printed on
// every line that names it.
//
// Inputs (full size; --quick makes each small, cases at level 4 or 5):
//   paper_size        bentTube(36, 30): 1,472 vertices, the paper's example size, level 6
//   large             bentTube(400, 120): 110,160 faces, level 7 (not star-shaped: Tutte path)
//   ellipsoid_10_1_1  ellipsoid(10, 1, 1, 5), level 7, smooth
//   blob              starBlob(0.5, 5), deep concavities, level 7, smooth
//   uneven_blob       uneven(starBlob(0.5, 5), 0.3): triangle sizes over orders of magnitude, level 7
//   bent_tube         bentTube(48, 30): a "C", not star-shaped (Tutte fallback), level 7
//   dumbbell          dumbbell(6, 0.15, 600, 48): two balls and a long thin bar, a limb, level 7
//   star              armedStar(8, 96): a ball with eight thin arms (marching tetrahedra), level 7
//   hand              hand(64): a palm with four fingers and a thumb (marching tetrahedra), level 7
//   cgal_<name>       CGAL's closed genus-0 demo meshes (issue 13): hand, handle, bear_bis,
//                     retinal, fandisk_large, spool, diplodocus, level 7 (--quick: hand and
//                     spool at level 5); the Hausdorff target is every one's

#include <cstddef>
#include <filesystem>
#include <iosfwd>
#include <vector>

namespace membrane::bench {

enum class RemeshBenchSize { Full, Quick };

struct RemeshBenchOptions {
  RemeshBenchSize size = RemeshBenchSize::Full;
  std::vector<int> levels{4, 5, 6, 7, 8};          // the level sweep; each in kMinLevel .. kMaxLevel
  std::vector<double> fidelities{0, 0.25, 0.5, 0.75, 1};
  int fidelityLevel = 7;
  int repetitions = 3;                             // timed runs of each case, >= 3
  std::size_t distanceSamples = 100000;            // random samples per surface, >= 100
  // Where CGAL's demo meshes are (Debian libcgal-demo's data/meshes, extracted by the build):
  // the real inputs. Empty: none (the bench says so).
  std::filesystem::path realMeshes = defaultRealMeshes();
  /// The folder the build extracted them to; empty when it was built without libcgal-demo.
  static std::filesystem::path defaultRealMeshes();
};

/// The defaults of one size: Quick has small inputs, levels 3 to 5, the fidelity sweep at
/// level 5 and 10,000 distance samples per surface (a smoke test for CI).
RemeshBenchOptions remeshBenchOptions(RemeshBenchSize size);

/// Writes the JSON lines to jsonLines; human-readable progress to progress when non-null.
/// invalid_argument naming the option for a bad level or fidelity, no levels or fidelities,
/// repetitions < 3 or distanceSamples < 100. An input the pipeline fails on gets one case
/// line with shape, input_vertices, input_faces, level and `failed` (the error), and no other
/// lines; the bench goes on with the next.
void runRemeshBench(const RemeshBenchOptions& options, std::ostream& jsonLines, std::ostream* progress);

}  // namespace membrane::bench
