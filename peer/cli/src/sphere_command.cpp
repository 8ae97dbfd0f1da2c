#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>

#include "membrane/cli/commands.hpp"
#include "membrane/geometry/mesh_export.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/geometry/surface.hpp"
#include "membrane/protocol/mgrid.hpp"

namespace membrane::cli {
namespace {

using Clock = std::chrono::steady_clock;

double millisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double largestRadiusError(const geometry::GridField& positions) {
  double worst = 0;
  const auto v = positions.values();
  for (std::size_t i = 0; i < v.size(); i += 3) worst = std::max(worst, std::abs(std::sqrt(v[i] * v[i] + v[i + 1] * v[i + 1] + v[i + 2] * v[i + 2]) - 1.0));
  return worst;
}

}  // namespace

int runSphere(const SphereOptions& o, std::ostream& out, std::ostream& err) {
  if (o.level < protocol::kMinLevel || o.level > protocol::kMaxLevel) {
    err << "membrane-peer sphere: --level " << o.level << " is out of range " << protocol::kMinLevel << ".." << protocol::kMaxLevel << "\n";
    return kExitUsage;
  }
  if (o.toLevel < o.level || o.toLevel > protocol::kMaxLevel) {
    err << "membrane-peer sphere: --to " << o.toLevel << " must be between --level (" << o.level << ") and " << protocol::kMaxLevel << "\n";
    return kExitUsage;
  }
  const bool writesGrid = o.output && o.output->extension() == ".mgrid";
  if (o.output && !writesGrid) {
    try {
      (void)geometry::formatFromPath(*o.output);
    } catch (const std::invalid_argument& e) {
      err << "membrane-peer sphere: " << e.what() << "\n";
      return kExitUsage;
    }
  }
  auto start = Clock::now();
  geometry::GridField current = geometry::spherePositions(o.level);
  double ms = millisecondsSince(start);
  char line[256];
  auto row = [&](const geometry::GridField& f, double detail) {
    const auto& g = f.grid();
    if (o.json) {
      std::snprintf(line, sizeof line,
                    "{\"level\":%d,\"grid_nodes\":%zu,\"distinct_nodes\":%zu,\"triangles\":%zu,\"ms\":%.3f,"
                    "\"max_detail\":%.6e,\"max_radius_error\":%.6e,\"corner\":\"%s\"}\n",
                    g.level(), g.gridNodeCount(), g.distinctNodeCount(), g.triangleCount(), ms, detail,
                    largestRadiusError(f), std::string(protocol::toString(o.corner)).c_str());
    } else {
      std::snprintf(line, sizeof line, "%5d %10zu %10zu %10zu %10.2f %12.3e %12.3e\n", g.level(), g.gridNodeCount(),
                    g.distinctNodeCount(), g.triangleCount(), ms, detail, largestRadiusError(f));
    }
    out << line << std::flush;
  };
  if (!o.json) {
    out << "sphere at level " << o.level << ", butterfly subdivision to level " << o.toLevel << " (corner rule "
        << protocol::toString(o.corner) << ")\n"
        << "level grid_nodes   distinct  triangles         ms   max_detail  radius_error\n";
  }
  row(current, 0.0);
  while (current.level() < o.toLevel) {
    geometry::GridField next(current.level() + 1, 3);  // allocation is not the subdivision's time
    geometry::Subdivider subdivider(current.level(), 3, o.corner);
    start = Clock::now();
    subdivider.apply(current, next);
    ms = millisecondsSince(start);
    row(next, geometry::largestDetail(current, next));
    current = std::move(next);
  }
  if (o.output) {
    try {
      start = Clock::now();
      if (writesGrid) {
        const auto v = current.values();
        protocol::writeMgrid(*o.output, {current.level(), std::vector<double>(v.begin(), v.end())});
      } else {
        geometry::exportMesh(geometry::toSurfaceMesh(current, /*withNormals=*/true), *o.output);
      }
      if (!o.json) {
        out << "wrote " << o.output->string() << " (" << current.grid().distinctNodeCount() << " vertices, "
            << current.grid().triangleCount() << " triangles" << (writesGrid ? ", level-" + std::to_string(current.level()) + " grid" : ", with normals")
            << ") in " << millisecondsSince(start) << " ms\n";
      }
    } catch (const std::exception& e) {
      err << "membrane-peer sphere: " << e.what() << "\n";
      return kExitFailure;
    }
  }
  return kExitOk;
}

}  // namespace membrane::cli
