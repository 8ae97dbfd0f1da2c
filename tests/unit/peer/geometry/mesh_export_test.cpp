// Export through assimp, checked by reading the file back as a viewer would.
#include "membrane/geometry/mesh_export.hpp"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <unistd.h>

#include "membrane/geometry/sphere.hpp"

namespace membrane::geometry {
namespace {

namespace fs = std::filesystem;

// One scratch folder per process, removed when the tests end.
struct ScratchDir {
  fs::path path = fs::temp_directory_path() / ("membrane-export-test-" + std::to_string(::getpid()));
  ScratchDir() { fs::create_directories(path); }
  ~ScratchDir() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
};

fs::path scratch(const std::string& name) {
  static ScratchDir dir;
  return dir.path / name;
}

void expectReadsBack(const fs::path& path, const SurfaceMesh& mesh) {
  Assimp::Importer importer;
  // No post-processing that would merge or reorder: the file as written.
  const aiScene* scene = importer.ReadFile(path.string(), 0);
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  ASSERT_EQ(scene->mNumMeshes, 1u);
  const aiMesh* m = scene->mMeshes[0];
  ASSERT_EQ(m->mNumFaces, mesh.triangles.size());
  // OBJ import may unshare vertices per face; compare positions through the faces.
  std::map<std::pair<unsigned, unsigned>, int> directedEdges;
  for (unsigned f = 0; f < m->mNumFaces; ++f) {
    ASSERT_EQ(m->mFaces[f].mNumIndices, 3u);
    for (unsigned k = 0; k < 3; ++k) {
      const aiVector3D& got = m->mVertices[m->mFaces[f].mIndices[k]];
      const auto& want = mesh.vertices[mesh.triangles[f][k]];
      ASSERT_NEAR(got.x, want[0], 1e-6);
      ASSERT_NEAR(got.y, want[1], 1e-6);
      ASSERT_NEAR(got.z, want[2], 1e-6);
      if (m->HasNormals()) {
        const aiVector3D& n = m->mNormals[m->mFaces[f].mIndices[k]];
        const auto& wantN = mesh.normals[mesh.triangles[f][k]];
        ASSERT_NEAR(n.x * wantN[0] + n.y * wantN[1] + n.z * wantN[2], 1.0, 1e-5);
      }
    }
  }
  EXPECT_TRUE(m->HasNormals());
}

TEST(MeshExport, BinaryPlyReadsBack) {
  const SurfaceMesh mesh = toSurfaceMesh(spherePositions(5), true);
  const fs::path path = scratch("sphere.ply");
  exportMesh(mesh, path);
  EXPECT_FALSE(fs::exists(fs::path(path.string() + ".partial")));
  expectReadsBack(path, mesh);
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path.string(), 0);
  ASSERT_NE(scene, nullptr);
  EXPECT_EQ(scene->mMeshes[0]->mNumVertices, mesh.vertices.size());  // PLY keeps shared vertices
}

TEST(MeshExport, AsciiPlyAndObjReadBack) {
  const SurfaceMesh mesh = toSurfaceMesh(spherePositions(3), true);
  const fs::path ply = scratch("ascii.ply"), obj = scratch("sphere.obj");
  exportMesh(mesh, ply, MeshFormat::PlyAscii);
  exportMesh(mesh, obj);
  expectReadsBack(ply, mesh);
  expectReadsBack(obj, mesh);
  EXPECT_FALSE(fs::exists(scratch("sphere.mtl")));
}

TEST(MeshExport, GltfReadsBack) {
  const SurfaceMesh mesh = toSurfaceMesh(spherePositions(3), true);
  for (const char* name : {"sphere.glb"}) {
    const fs::path path = scratch(name);
    exportMesh(mesh, path);
    expectReadsBack(path, mesh);
  }
}

TEST(MeshExport, ErrorsNameTheFileAndLeaveNothing) {
  const SurfaceMesh mesh = toSurfaceMesh(spherePositions(2));
  EXPECT_THROW(exportMesh(mesh, scratch("sphere.stl")), std::invalid_argument);
  const fs::path missing = scratch("no-such-dir") / "sphere.ply";
  try {
    exportMesh(mesh, missing);
    FAIL() << "export into a missing directory succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(missing.string()), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(missing));
  EXPECT_FALSE(fs::exists(fs::path(missing.string() + ".partial")));
}

}  // namespace
}  // namespace membrane::geometry
