#include "membrane/geometry/mesh_export.hpp"

#include <assimp/Exporter.hpp>
#include <assimp/scene.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <system_error>

namespace membrane::geometry {
namespace {

std::unique_ptr<aiScene> toScene(const SurfaceMesh& mesh) {
  auto scene = std::make_unique<aiScene>();  // owns (and frees) everything hung below it
  scene->mRootNode = new aiNode();
  scene->mRootNode->mNumMeshes = 1;
  scene->mRootNode->mMeshes = new unsigned int[1]{0};
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1]{new aiMaterial()};
  scene->mNumMeshes = 1;
  scene->mMeshes = new aiMesh*[1]{new aiMesh()};

  aiMesh* m = scene->mMeshes[0];
  m->mName = "membrane";
  m->mMaterialIndex = 0;
  m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  m->mNumVertices = static_cast<unsigned int>(mesh.vertices.size());
  m->mVertices = new aiVector3D[mesh.vertices.size()];
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& p = mesh.vertices[i];
    m->mVertices[i] = aiVector3D(ai_real(p[0]), ai_real(p[1]), ai_real(p[2]));
  }
  if (!mesh.normals.empty()) {
    if (mesh.normals.size() != mesh.vertices.size()) throw std::invalid_argument("a mesh needs one normal per vertex or none");
    m->mNormals = new aiVector3D[mesh.normals.size()];
    for (std::size_t i = 0; i < mesh.normals.size(); ++i) {
      const auto& n = mesh.normals[i];
      m->mNormals[i] = aiVector3D(ai_real(n[0]), ai_real(n[1]), ai_real(n[2]));
    }
  }
  m->mNumFaces = static_cast<unsigned int>(mesh.triangles.size());
  m->mFaces = new aiFace[mesh.triangles.size()];
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    aiFace& face = m->mFaces[f];
    face.mNumIndices = 3;
    face.mIndices = new unsigned int[3]{mesh.triangles[f][0], mesh.triangles[f][1], mesh.triangles[f][2]};
  }
  return scene;
}

const char* assimpFormatId(MeshFormat format) {
  switch (format) {
    case MeshFormat::PlyBinary: return "plyb";
    case MeshFormat::PlyAscii: return "ply";
    case MeshFormat::Obj: return "objnomtl";  // one file, no material library beside it
    case MeshFormat::Glb: return "glb2";
  }
  return "plyb";
}

}  // namespace

MeshFormat formatFromPath(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".ply" || ext == ".PLY") return MeshFormat::PlyBinary;
  if (ext == ".obj" || ext == ".OBJ") return MeshFormat::Obj;
  if (ext == ".glb" || ext == ".GLB") return MeshFormat::Glb;
  throw std::invalid_argument(path.string() + ": unknown mesh format \"" + ext + "\" (use .ply, .obj or .glb)");
}

void exportMesh(const SurfaceMesh& mesh, const std::filesystem::path& path) { exportMesh(mesh, path, formatFromPath(path)); }

void exportMesh(const SurfaceMesh& mesh, const std::filesystem::path& path, MeshFormat format) {
  const auto scene = toScene(mesh);
  std::filesystem::path temporary = path;
  temporary += ".partial";
  Assimp::Exporter exporter;
  if (exporter.Export(scene.get(), assimpFormatId(format), temporary.string()) != aiReturn_SUCCESS) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw std::runtime_error(path.string() + ": cannot export the mesh: " + exporter.GetErrorString());
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) {
    std::filesystem::remove(temporary, ec);
    throw std::runtime_error(path.string() + ": cannot move the exported mesh into place: " + ec.message());
  }
}

}  // namespace membrane::geometry
