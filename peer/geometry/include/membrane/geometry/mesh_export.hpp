#pragma once
// Export of a grid surface through assimp: PLY (binary or ASCII) and OBJ, with normals.

#include <filesystem>
#include <string_view>

#include "membrane/geometry/surface.hpp"

namespace membrane::geometry {

enum class MeshFormat { PlyBinary, PlyAscii, Obj };

/// From a file name: .ply -> PlyBinary, .obj -> Obj; invalid_argument otherwise.
MeshFormat formatFromPath(const std::filesystem::path& path);

/// Writes the mesh; runtime_error naming the file and assimp's message on failure. Writes to
/// a temporary file beside the target and renames it, so a failed export leaves nothing.
void exportMesh(const SurfaceMesh& mesh, const std::filesystem::path& path, MeshFormat format);
void exportMesh(const SurfaceMesh& mesh, const std::filesystem::path& path);

}  // namespace membrane::geometry
