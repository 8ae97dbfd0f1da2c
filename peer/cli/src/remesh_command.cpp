#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "membrane/cli/commands.hpp"
#include "membrane/geometry/mesh_export.hpp"
#include "membrane/physics/integrators.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "membrane/remesh/import.hpp"
#include "membrane/remesh/remesh.hpp"
#include "membrane/remesh/surface_distance.hpp"
#ifdef MEMBRANE_WITH_RENDER
#include "membrane/render/raster_lookup.hpp"
#endif

namespace membrane::cli {
namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// One line redrawn in place on a terminal; nothing at all otherwise.
class ProgressBar {
 public:
  ProgressBar(std::ostream& err, bool enabled) : err_(err), enabled_(enabled && ::isatty(STDERR_FILENO)) {}
  ~ProgressBar() { finish(); }
  void show(std::string_view stage, double fraction) {
    if (!enabled_) return;
    constexpr int kWidth = 30;
    const int filled = int(fraction * kWidth + 0.5);
    err_ << "\r[" << std::string(std::size_t(filled), '#') << std::string(std::size_t(kWidth - filled), ' ') << "] "
         << int(fraction * 100 + 0.5) << "% " << stage << "\x1b[K" << std::flush;
    shown_ = true;
  }
  void finish() {
    if (shown_) err_ << "\r\x1b[K" << std::flush;
    shown_ = false;
  }

 private:
  std::ostream& err_;
  bool enabled_;
  bool shown_ = false;
};

}  // namespace

int runRemesh(const RemeshCommandOptions& o, std::ostream& out, std::ostream& err) {
  if (o.output.extension() != ".mgrid") {
    err << "membrane-peer remesh: the output " << o.output << " must end in .mgrid\n";
    return kExitUsage;
  }
  if (o.exportMesh) {
    try {
      (void)geometry::formatFromPath(*o.exportMesh);
    } catch (const std::invalid_argument& e) {
      err << "membrane-peer remesh: --export: " << e.what() << "\n";
      return kExitUsage;
    }
  }
#ifndef MEMBRANE_WITH_RENDER
  if (o.lookup == LookupMethod::Raster) {
    err << "membrane-peer remesh: --lookup raster needs a build with rendering (MEMBRANE_WITH_RENDER=ON)\n";
    return kExitUsage;
  }
#endif
  ProgressBar bar(err, o.progress);
  const auto total = Clock::now();
  remesh::ImportedMesh imported;
  auto start = Clock::now();
  try {
    bar.show("import", 0.0);
    imported = remesh::importMesh(o.input);
  } catch (const remesh::MeshError& e) {
    bar.finish();
    err << e.what() << "\n";
    return kExitUsage;
  }
  const double importSeconds = secondsSince(start);

  remesh::RemeshOptions options;
  options.level = o.level;
  options.domain.fidelity = o.fidelity;
#ifdef MEMBRANE_WITH_RENDER
  if (o.lookup == LookupMethod::Raster) options.lookup = render::rasterLookupFunction();
#endif
  options.progress = [&](std::string_view stage, double fraction) { bar.show(stage, 0.05 + 0.75 * fraction); };
  remesh::RemeshResult result{geometry::GridField(o.level, 3), geometry::GridField(o.level, 3), {}, {}, {}};
  try {
    result = remesh::remesh(imported.mesh, options);
    bar.show("measuring the error", 0.85);
    start = Clock::now();
    const geometry::SurfaceMesh grid = geometry::toSurfaceMesh(result.positions);
    const remesh::SurfaceDistance distance = remesh::surfaceDistance(imported.mesh, grid, o.distanceSamples);
    const double distanceSeconds = secondsSince(start);

    bar.show("writing", 0.95);
    start = Clock::now();
    const auto v = result.positions.values();
    protocol::writeMgrid(o.output, {o.level, std::vector<double>(v.begin(), v.end())});
    if (o.exportMesh) geometry::exportMesh(geometry::toSurfaceMesh(result.positions, /*withNormals=*/true), *o.exportMesh);
    const double writeSeconds = secondsSince(start);
    bar.finish();

    nlohmann::ordered_json report;
    report["input"] = o.input.string();
    report["input_vertices"] = imported.mesh.vertices.size();
    report["input_faces"] = imported.mesh.triangles.size();
    report["merged_vertices"] = imported.report.mergedVertices;
    report["coincident_vertices"] = imported.report.coincidentVertices;  // distinct, at one position: legal, kept apart
    report["degenerate_removed"] = imported.report.degenerateRemoved;
    report["reoriented"] = imported.report.reoriented;
    report["level"] = o.level;
    report["grid_nodes"] = result.positions.grid().gridNodeCount();
    report["distinct_nodes"] = result.positions.grid().distinctNodeCount();
    report["lookup"] = o.lookup == LookupMethod::Exact ? "exact" : "raster";
    report["fidelity"] = o.fidelity;
    report["path"] = std::string(remesh::toString(result.sphereMap.path));
    report["relaxation_sweeps"] = result.sphereMap.sweeps;
    report["folded_triangles"] = result.sphereMap.foldedTriangles;
    report["hausdorff"] = distance.relativeHausdorff();
    report["rms_distance"] = distance.relativeRms();
    report["distance_samples"] = distance.samples;
    report["area_uniformity"] = remesh::areaUniformity(result.positions);
    // The map from the sphere onto the input (its vertices' points): how far from an isometry,
    // and whether it covers the sphere once; then what the grid's smallest triangles cost.
    const remesh::MapStretch stretch = remesh::measureStretch(imported.mesh, result.sphereMap.points);
    report["l2_stretch_efficiency"] = stretch.l2Efficiency;
    report["max_stretch"] = stretch.maxStretch;
    report["map_degree"] = stretch.degree;
    report["shortest_edge"] = remesh::shortestEdge(result.positions);
    report["stable_step_s"] = physics::unitWaveStableStep(result.positions);  // rkf45, unit wave speed
    report["sphere_area_uniformity"] = result.domain.areaUniformity;
    report["seconds"] = secondsSince(total);
    report["stage_seconds"] = {{"import", importSeconds},
                               {"mesh_to_sphere", result.seconds.meshToSphere},
                               {"domain_to_sphere", result.seconds.domainToSphere},
                               {"lookup", result.seconds.lookup},
                               {"distance", distanceSeconds},
                               {"write", writeSeconds}};
    if (o.compareLookups) {
#ifdef MEMBRANE_WITH_RENDER
      bar.show("comparing the lookups", 0.97);
      const remesh::LookupFunction exact = remesh::lookupExact, raster = render::rasterLookupFunction();
      auto timed = [&](const remesh::LookupFunction& f, double& seconds) {
        const auto begin = Clock::now();
        geometry::GridField g = f(imported.mesh, result.sphereMap.points, result.gridOnSphere);
        seconds = secondsSince(begin);
        return g;
      };
      double exactSeconds = 0, rasterSeconds = 0;
      const geometry::GridField a = timed(exact, exactSeconds), b = timed(raster, rasterSeconds);
      double largest = 0;
      for (std::size_t i = 0; i < a.values().size(); i += 3) {
        const double dx = a.values()[i] - b.values()[i], dy = a.values()[i + 1] - b.values()[i + 1], dz = a.values()[i + 2] - b.values()[i + 2];
        largest = std::max(largest, std::sqrt(dx * dx + dy * dy + dz * dz));
      }
      report["lookup_comparison"] = {{"exact_seconds", exactSeconds},
                                     {"raster_seconds", rasterSeconds},
                                     {"max_difference", largest / distance.diagonal}};
      bar.finish();
#else
      report["lookup_comparison"] = nullptr;  // no raster lookup in this build
#endif
    }
    if (o.report) {
      std::ofstream file(*o.report);
      file << report.dump(2) << "\n";
      if (!file) {
        err << "membrane-peer remesh: cannot write the report " << o.report->string() << "\n";
        return kExitFailure;
      }
    }
    char line[512];
    std::snprintf(line, sizeof line,
                  "%s: %zu vertices, %zu faces -> level %d (%zu grid nodes) in %.2f s; path %s, hausdorff %.3g, rms %.3g "
                  "(of the diagonal), area uniformity %.3f\nwrote %s\n",
                  o.input.string().c_str(), imported.mesh.vertices.size(), imported.mesh.triangles.size(), o.level,
                  result.positions.grid().gridNodeCount(), double(report["seconds"]),
                  std::string(remesh::toString(result.sphereMap.path)).c_str(), distance.relativeHausdorff(),
                  distance.relativeRms(), double(report["area_uniformity"]), o.output.string().c_str());
    out << line;
  } catch (const std::invalid_argument& e) {
    bar.finish();
    err << "membrane-peer remesh: " << o.input.string() << ": " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    bar.finish();
    err << "membrane-peer remesh: " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace membrane::cli
