// Import and validation: every shape written by assimp's exporters (and OFF by hand) reads
// back as the same closed surface, and each bad input gets its own one-line error.
#include "membrane/geometry/import.hpp"

#include <assimp/Exporter.hpp>
#include <assimp/scene.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>
#include <unistd.h>

#include "membrane/geometry/shapes.hpp"

namespace membrane::geometry {
namespace {

namespace fs = std::filesystem;
using protocol::Triangle;

// A directory of its own for each test, removed when the test ends.
class ImportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "-" + info->name();
    std::replace_if(name.begin(), name.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)) && c != '-'; }, '_');
    dir_ = fs::temp_directory_path() / ("membrane-import-test-" + std::to_string(::getpid())) / name;
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
    fs::remove(dir_.parent_path(), ignored);  // only once empty: other tests may still use it
  }
  fs::path file(const std::string& name) const { return dir_ / name; }

 private:
  fs::path dir_;
};

// A scene with one assimp mesh per surface, each in a child node of the root (the 3MF
// exporter writes only meshes below the root), moved by `transform`.
std::unique_ptr<aiScene> sceneOf(const std::vector<SurfaceMesh>& meshes, const aiMatrix4x4& transform = aiMatrix4x4()) {
  auto scene = std::make_unique<aiScene>();  // frees everything hung below it
  scene->mRootNode = new aiNode("root");
  scene->mRootNode->mNumChildren = unsigned(meshes.size());
  scene->mRootNode->mChildren = new aiNode*[meshes.size()];
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1]{new aiMaterial()};
  scene->mNumMeshes = unsigned(meshes.size());
  scene->mMeshes = new aiMesh*[meshes.size()];
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    aiNode* node = scene->mRootNode->mChildren[i] = new aiNode("part" + std::to_string(i));
    node->mParent = scene->mRootNode;
    node->mTransformation = transform;
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned int[1]{unsigned(i)};
    aiMesh* m = scene->mMeshes[i] = new aiMesh();
    m->mName = "surface" + std::to_string(i);
    m->mMaterialIndex = 0;
    m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    m->mNumVertices = unsigned(meshes[i].vertices.size());
    m->mVertices = new aiVector3D[meshes[i].vertices.size()];
    for (std::size_t v = 0; v < meshes[i].vertices.size(); ++v) {
      const Vec3& p = meshes[i].vertices[v];
      m->mVertices[v] = aiVector3D(ai_real(p[0]), ai_real(p[1]), ai_real(p[2]));
    }
    m->mNumFaces = unsigned(meshes[i].triangles.size());
    m->mFaces = new aiFace[meshes[i].triangles.size()];
    for (std::size_t f = 0; f < meshes[i].triangles.size(); ++f) {
      const Triangle& t = meshes[i].triangles[f];
      m->mFaces[f].mNumIndices = 3;
      m->mFaces[f].mIndices = new unsigned int[3]{t[0], t[1], t[2]};
    }
  }
  return scene;
}

::testing::AssertionResult exported(const std::vector<SurfaceMesh>& meshes, const std::string& formatId, const fs::path& path,
                                    const aiMatrix4x4& transform = aiMatrix4x4()) {
  const auto scene = sceneOf(meshes, transform);
  Assimp::Exporter exporter;
  if (exporter.Export(scene.get(), formatId, path.string()) != aiReturn_SUCCESS) {
    return ::testing::AssertionFailure() << "assimp cannot export " << formatId << ": " << exporter.GetErrorString();
  }
  return ::testing::AssertionSuccess();
}

// OFF and OBJ by hand, for the formats assimp does not write and the inputs it would not.
void writeOff(const SurfaceMesh& m, const fs::path& path) {
  std::ofstream out(path);
  out.precision(9);
  out << "OFF\n" << m.vertices.size() << " " << m.triangles.size() << " 0\n";
  for (const Vec3& p : m.vertices) out << float(p[0]) << " " << float(p[1]) << " " << float(p[2]) << "\n";
  for (const Triangle& t : m.triangles) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
}
[[maybe_unused]] void writeObj(const SurfaceMesh& m, const fs::path& path, const std::string& extra = "") {
  std::ofstream out(path);
  out.precision(9);
  for (const Vec3& p : m.vertices) out << "v " << float(p[0]) << " " << float(p[1]) << " " << float(p[2]) << "\n";
  for (const Triangle& t : m.triangles) out << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  out << extra;
}
[[maybe_unused]] void writeText(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::array<float, 3> asFloat(const Vec3& p) { return {float(p[0]), float(p[1]), float(p[2])}; }

// The imported mesh is the original one: the same number of vertices and triangles, every
// vertex at its original position to float precision, the same triangles turning the same way.
::testing::AssertionResult sameSurface(const SurfaceMesh& want, const SurfaceMesh& got, double relative = 2e-7) {
  if (got.vertices.size() != want.vertices.size() || got.triangles.size() != want.triangles.size()) {
    return ::testing::AssertionFailure() << got.vertices.size() << " vertices and " << got.triangles.size() << " triangles, want "
                                         << want.vertices.size() << " and " << want.triangles.size();
  }
  std::map<std::array<float, 3>, std::uint32_t> byPosition;
  for (std::uint32_t v = 0; v < want.vertices.size(); ++v) byPosition.emplace(asFloat(want.vertices[v]), v);
  if (byPosition.size() != want.vertices.size()) return ::testing::AssertionFailure() << "the original has vertices equal in float";
  std::vector<std::uint32_t> toWant(got.vertices.size());
  std::vector<char> taken(want.vertices.size(), 0);
  for (std::size_t v = 0; v < got.vertices.size(); ++v) {
    const Vec3& p = got.vertices[v];
    const auto exact = byPosition.find(asFloat(p));
    std::uint32_t match = 0;
    if (exact != byPosition.end()) {
      match = exact->second;
    } else {  // a text format may read back an ulp away
      double best = std::numeric_limits<double>::infinity();
      for (std::uint32_t w = 0; w < want.vertices.size(); ++w) {
        const Vec3& q = want.vertices[w];
        const double d = std::max({std::abs(p[0] - q[0]), std::abs(p[1] - q[1]), std::abs(p[2] - q[2])});
        if (d < best) best = d, match = w;
      }
    }
    const Vec3& q = want.vertices[match];
    const double scale = std::max({1.0, std::abs(q[0]), std::abs(q[1]), std::abs(q[2])});
    for (int k = 0; k < 3; ++k) {
      if (std::abs(p[std::size_t(k)] - q[std::size_t(k)]) > relative * scale) {
        return ::testing::AssertionFailure() << "vertex " << v << " at (" << p[0] << ", " << p[1] << ", " << p[2] << "), nearest original "
                                             << match << " at (" << q[0] << ", " << q[1] << ", " << q[2] << ")";
      }
    }
    if (taken[match]++) return ::testing::AssertionFailure() << "two vertices read back at original vertex " << match;
    toWant[v] = match;
  }
  // Triangles as rotations with the smallest index first: orientation counts, the start does not.
  const auto canonical = [](Triangle t) {
    while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
    return t;
  };
  std::vector<Triangle> a, b;
  for (const Triangle& t : want.triangles) a.push_back(canonical(t));
  for (const Triangle& t : got.triangles) b.push_back(canonical({toWant[t[0]], toWant[t[1]], toWant[t[2]]}));
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  if (a != b) {
    std::size_t flipped = 0;
    for (const Triangle& t : b) flipped += std::binary_search(a.begin(), a.end(), canonical({t[0], t[2], t[1]}));
    return ::testing::AssertionFailure() << "the triangles differ (" << flipped << " of " << b.size() << " read back flipped)";
  }
  return ::testing::AssertionSuccess();
}

// The error names the file first, then the fault.
[[maybe_unused]] ::testing::AssertionResult failsWith(const fs::path& path, const std::string& fault) {
  try {
    const ImportedMesh m = importMesh(path);
    return ::testing::AssertionFailure() << "imported " << m.mesh.vertices.size() << " vertices, " << m.mesh.triangles.size()
                                         << " triangles without an error";
  } catch (const MeshError& e) {
    const std::string want = path.string() + ": " + fault;
    if (e.what() != want) return ::testing::AssertionFailure() << "got \"" << e.what() << "\", want \"" << want << "\"";
    if (std::string(e.what()).find('\n') != std::string::npos) return ::testing::AssertionFailure() << "not one line";
    return ::testing::AssertionSuccess();
  }
}

// --- Round trips through every format ----------------------------------------------------

struct Format {
  const char* exporterId;  // assimp's, or "off" written by hand
  const char* extension;
  double relative = 2e-7;  // how close positions read back, relative to max(1, |coordinate|)
  bool yUpToZUp = false;   // read back turned by -90 degrees about x: (x, y, z) -> (x, z, -y)
};
void PrintTo(const Format& f, std::ostream* os) { *os << f.exporterId; }

std::vector<SurfaceMesh> roundTripShapes() {
  return {ellipsoid(3, 2, 1, 3), starBlob(0.5, 3), bentTube(24, 8), uneven(ellipsoid(1, 1, 1, 2), 0.3)};
}

class RoundTrip : public ImportTest, public ::testing::WithParamInterface<Format> {};

TEST_P(RoundTrip, EveryShapeReadsBackAsItWasWritten) {
  const Format format = GetParam();
  const auto shapes = roundTripShapes();
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    SCOPED_TRACE(testing::Message() << format.exporterId << ", shape " << i);
    const fs::path path = file("shape" + std::to_string(i) + "." + format.extension);
    if (std::string(format.exporterId) == "off") {
      writeOff(shapes[i], path);
    } else {
      ASSERT_TRUE(exported({shapes[i]}, format.exporterId, path));
    }
    ImportedMesh got;
    ASSERT_NO_THROW(got = importMesh(path));
    if (format.yUpToZUp) {
      for (Vec3& p : got.mesh.vertices) p = {p[0], -p[2], p[1]};
    }
    EXPECT_TRUE(sameSurface(shapes[i], got.mesh, format.relative));
    EXPECT_EQ(closedGenusZeroFault(got.mesh), std::nullopt);
    EXPECT_EQ(got.report.facesRead, shapes[i].triangles.size());
    EXPECT_EQ(got.report.degenerateRemoved, 0u);
    EXPECT_EQ(got.report.verticesRead - got.report.mergedVertices, shapes[i].vertices.size());
    RecordProperty("vertices_read_shape" + std::to_string(i), std::to_string(got.report.verticesRead));
    RecordProperty("merged_shape" + std::to_string(i), std::to_string(got.report.mergedVertices));
  }
}

// Every format of the issue, and the others assimp 5.2 both writes and reads back. Not here:
// glTF 1 ("gltf" is not read back, reading "glb" back trips an assertion in assimp that aborts
// the process) and binary FBX (assimp cannot read what it wrote: "block offset is out of
// range"). ASCII FBX and X3D write 7 significant digits, 3MF 6; 3DS comes back
// turned from y-up to z-up (a rigid turn: the surface is the same).
INSTANTIATE_TEST_SUITE_P(Formats, RoundTrip,
                         ::testing::Values(Format{"objnomtl", "obj"}, Format{"obj", "obj"}, Format{"plyb", "ply"},
                                           Format{"ply", "ply"}, Format{"stlb", "stl"}, Format{"stl", "stl"},
                                           Format{"off", "off"}, Format{"gltf2", "gltf"}, Format{"glb2", "glb"},
                                           Format{"3ds", "3ds", 2e-7, true}, Format{"collada", "dae"}, Format{"x", "x"},
                                           Format{"fbxa", "fbx", 1e-6}, Format{"3mf", "3mf", 1e-5}, Format{"assbin", "assbin"},
                                           Format{"x3d", "x3d", 1e-6}),
                         [](const ::testing::TestParamInfo<Format>& info) { return std::string(info.param.exporterId); });

}  // namespace
}  // namespace membrane::geometry
