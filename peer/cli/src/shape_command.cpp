#include <algorithm>
#include <ostream>

#include "membrane/cli/commands.hpp"
#include "membrane/geometry/mesh_export.hpp"
#include "membrane/remesh/shapes.hpp"

namespace membrane::cli {

int runShape(const ShapeOptions& o, std::ostream& out, std::ostream& err) {
  geometry::SurfaceMesh mesh;
  try {
    (void)geometry::formatFromPath(o.output);
  } catch (const std::invalid_argument& e) {
    err << "membrane-peer shape: " << e.what() << "\n";
    return kExitUsage;
  }
  try {
    if (o.name == "ellipsoid") {
      mesh = remesh::ellipsoid(o.axes[0], o.axes[1], o.axes[2], o.detail);
    } else if (o.name == "blob") {
      mesh = remesh::starBlob(o.depth, o.detail, o.seed);
    } else if (o.name == "tube") {
      mesh = remesh::bentTube(16 * std::max(1, o.detail), 4 * std::max(2, o.detail));
    } else if (o.name == "uneven-blob") {
      mesh = remesh::uneven(remesh::starBlob(o.depth, o.detail, o.seed), 0.3, o.seed);
    } else if (o.name == "dumbbell") {
      mesh = remesh::dumbbell(6, 0.15, 100 * std::max(1, o.detail), 8 * std::max(1, o.detail));
    } else if (o.name == "star") {
      mesh = remesh::armedStar(8, 16 * std::max(3, o.detail));
    } else if (o.name == "hand") {
      mesh = remesh::hand(16 * std::max(2, o.detail));
    } else {
      err << "membrane-peer shape: unknown shape \"" << o.name << "\" (ellipsoid, blob, tube, uneven-blob, dumbbell, star, hand)\n";
      return kExitUsage;
    }
  } catch (const std::exception& e) {
    err << "membrane-peer shape: " << e.what() << "\n";
    return kExitUsage;
  }
  try {
    geometry::exportMesh(mesh, o.output);
  } catch (const std::exception& e) {
    err << "membrane-peer shape: " << e.what() << "\n";
    return kExitFailure;
  }
  out << "wrote " << o.output.string() << ": " << o.name << ", " << mesh.vertices.size() << " vertices, "
      << mesh.triangles.size() << " triangles\n";
  return kExitOk;
}

}  // namespace membrane::cli
