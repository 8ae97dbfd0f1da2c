#pragma once
// Export of a surface through assimp: PLY (binary or ASCII), OBJ and glTF 2 (binary), with normals.

#include <filesystem>
#include <string_view>

#include "membrane/geometry/surface.hpp"

namespace membrane::geometry {

/// Glb is glTF 2 binary: one file (text glTF would write its buffer beside it).
enum class MeshFormat { PlyBinary, PlyAscii, Obj, Glb };

/// From a file name: .ply -> PlyBinary, .obj -> Obj, .glb -> Glb; invalid_argument otherwise.
MeshFormat formatFromPath(const std::filesystem::path& path);

/// Writes the mesh; runtime_error naming the file and assimp's message on failure. Writes to
/// a temporary file beside the target and renames it, so a failed export leaves nothing.
void exportMesh(const SurfaceMesh& mesh, const std::filesystem::path& path, MeshFormat format);
void exportMesh(const SurfaceMesh& mesh, const std::filesystem::path& path);

}  // namespace membrane::geometry
