#pragma once
// Import of a closed triangle mesh from any format assimp reads, and the checks a mesh must
// pass before any work is done on it (DESIGN.md, "Geometry pipeline": import -> validate).

#include <cstddef>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

#include "membrane/geometry/surface.hpp"

namespace membrane::remesh {

/// A mesh that cannot be used: the message is one line naming the fault and its count
/// ("open surface: 37 boundary edges", "genus 1", "3 non-manifold edges"); importMesh puts
/// the file's path before it.
class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ImportReport {
  std::size_t verticesRead = 0;         // as the file has them (before merging)
  std::size_t facesRead = 0;            // as the file has them (before triangulation)
  std::size_t mergedVertices = 0;       // duplicates joined (STL stores each face's corners)
  // Distinct vertices kept apart at a position another vertex has too: the file's connectivity
  // says they are not one (touching parts, pinched scans). Only formats with connectivity (not
  // STL) keep them, and only where joining them would make the surface non-manifold.
  std::size_t coincidentVertices = 0;
  std::size_t degenerateRemoved = 0;    // zero-area triangles dropped
  bool reoriented = false;              // the file's faces pointed inward and were turned outward
};

struct ImportedMesh {
  geometry::SurfaceMesh mesh;  // vertices and triangles; no normals
  ImportReport report;
};

/// How far the reader of a file may go. assimp runs in a process of its own (fork), so that a
/// crash (Debian's assimp 5.2 aborts on some files), a hang or a runaway allocation ends in a
/// MeshError ("<path>: cannot read: the reader crashed (signal 6, Aborted)") and not in the
/// program's end.
struct ImportLimits {
  double seconds = 300;                          // wall clock, then the reader is killed
  std::size_t memoryBytes = std::size_t(8) << 30;  // the reader's address space (not under ASan or TSan)
  bool contained = true;                         // false: read in this process (no limits)
};

/// Reads the file with assimp (OBJ, PLY, STL, OFF, glTF 2, 3DS, Collada, ...), triangulates
/// polygons, merges duplicated vertices (by position; where that makes the surface
/// non-manifold, a format with connectivity keeps the vertices it has apart), removes
/// zero-area triangles, validates, and turns an inside-out mesh outward.
/// MeshError "<path>: <fault>" when the file cannot be read or the mesh is not a closed
/// genus-0 surface, or when the reader crashed or went past `limits`. IMPORTANT: with
/// limits.contained (the default) this forks: call it before starting threads of your own.
ImportedMesh importMesh(const std::filesystem::path& path, const ImportLimits& limits = {});

/// Removes zero-area triangles (and vertices no triangle uses any more); returns how many
/// triangles went.
std::size_t removeDegenerateTriangles(geometry::SurfaceMesh& mesh);

/// The first fault that keeps a mesh from being a closed, edge-manifold, connected, genus-0
/// surface with finite coordinates, non-zero area and at least 4 vertices; nullopt if none.
std::optional<std::string> closedGenusZeroFault(const geometry::SurfaceMesh& mesh);

}  // namespace membrane::remesh
