// Import and validation: every shape written by assimp's exporters (and OFF by hand) reads
// back as the same closed surface, and each bad input gets its own one-line error.
#include "membrane/remesh/import.hpp"

#include <assimp/Exporter.hpp>
#include <assimp/scene.h>
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <functional>
#include <iterator>
#include <variant>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/remesh/contained.hpp"
#include "membrane/remesh/shapes.hpp"

namespace membrane::remesh {

using namespace geometry;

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
void writeObj(const SurfaceMesh& m, const fs::path& path, const std::string& extra = "") {
  std::ofstream out(path);
  out.precision(9);
  for (const Vec3& p : m.vertices) out << "v " << float(p[0]) << " " << float(p[1]) << " " << float(p[2]) << "\n";
  for (const Triangle& t : m.triangles) out << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  out << extra;
}
void writeText(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }
std::array<float, 3> asFloat(const Vec3& p) { return {float(p[0]), float(p[1]), float(p[2])}; }
// glTF 2 by hand (positions and indices in a .bin beside it): assimp's glTF exporter joins
// identical vertices before it writes, whatever the scene says.
void writeGltf(const SurfaceMesh& m, const fs::path& path) {
  fs::path bin = path;
  bin.replace_extension(".bin");
  std::ofstream out(bin, std::ios::binary);
  std::array<float, 3> low{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
  std::array<float, 3> high{-low[0], -low[1], -low[2]};
  for (const Vec3& p : m.vertices) {
    const std::array<float, 3> f = asFloat(p);
    for (std::size_t k = 0; k < 3; ++k) {
      low[k] = std::min(low[k], f[k]);
      high[k] = std::max(high[k], f[k]);
    }
    out.write(reinterpret_cast<const char*>(f.data()), sizeof f);
  }
  for (const Triangle& t : m.triangles) out.write(reinterpret_cast<const char*>(t.data()), sizeof t);
  const std::size_t positions = 12 * m.vertices.size(), indices = 12 * m.triangles.size();
  const nlohmann::json gltf = {
      {"asset", {{"version", "2.0"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {{{"mesh", 0}}}},
      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"mode", 4}}}}}}},
      {"buffers", {{{"uri", bin.filename().string()}, {"byteLength", positions + indices}}}},
      {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", positions}, {"target", 34962}},
                       {{"buffer", 0}, {"byteOffset", positions}, {"byteLength", indices}, {"target", 34963}}}},
      {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", m.vertices.size()}, {"type", "VEC3"}, {"min", low}, {"max", high}},
                     {{"bufferView", 1}, {"componentType", 5125}, {"count", 3 * m.triangles.size()}, {"type", "SCALAR"}}}}};
  std::ofstream(path) << gltf.dump();
}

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
        if (d < best) {
          best = d;
          match = w;
        }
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
::testing::AssertionResult failsWith(const fs::path& path, const std::string& fault) {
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
  bool turned = false;     // read back turned a quarter about x, (x, y, z) -> (x, z, -y)
  bool corners = false;    // stores each face's corners (STL): the weld joins them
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
    if (format.turned) {
      for (Vec3& p : got.mesh.vertices) p = {p[0], -p[2], p[1]};
    }
    EXPECT_TRUE(sameSurface(shapes[i], got.mesh, format.relative));
    EXPECT_EQ(closedGenusZeroFault(got.mesh), std::nullopt);
    EXPECT_EQ(got.report.facesRead, shapes[i].triangles.size());
    EXPECT_EQ(got.report.degenerateRemoved, 0u);
    if (format.corners) {
      EXPECT_GT(got.report.mergedVertices, 0u);
      EXPECT_EQ(got.report.verticesRead - got.report.mergedVertices, shapes[i].vertices.size());
    } else {  // the file's vertices are the surface's, whatever copies the reader made
      EXPECT_EQ(got.report.mergedVertices, 0u);
      EXPECT_EQ(got.report.verticesRead, shapes[i].vertices.size());
    }
    RecordProperty("vertices_read_shape" + std::to_string(i), std::to_string(got.report.verticesRead));
    RecordProperty("merged_shape" + std::to_string(i), std::to_string(got.report.mergedVertices));
  }
}

// Every format of the issue, and the others assimp 5.2 both writes and reads back. Not here:
// glTF 1 ("gltf" is not read back, reading "glb" back trips an assertion in assimp that aborts
// the process) and binary FBX (assimp cannot read what it wrote: "block offset is out of
// range"). ASCII FBX and X3D write 7 significant digits, 3MF 6. 3DS comes back turned
// (the reader takes the file as z-up and turns it y-up, the writer does not turn it back):
// a rigid turn, the same surface.
INSTANTIATE_TEST_SUITE_P(Formats, RoundTrip,
                         ::testing::Values(Format{"objnomtl", "obj"}, Format{"obj", "obj"}, Format{"plyb", "ply"},
                                           Format{"ply", "ply"}, Format{"stlb", "stl", 2e-7, false, true},
                                           Format{"stl", "stl", 2e-7, false, true}, Format{"off", "off"}, Format{"gltf2", "gltf"}, Format{"glb2", "glb"},
                                           Format{"3ds", "3ds", 2e-7, true}, Format{"collada", "dae"}, Format{"x", "x"},
                                           Format{"fbxa", "fbx", 1e-6}, Format{"3mf", "3mf", 1e-5}, Format{"assbin", "assbin"},
                                           Format{"x3d", "x3d", 1e-6}),
                         [](const ::testing::TestParamInfo<Format>& info) { return std::string(info.param.exporterId); });

// --- What the reader does to a good file ----------------------------------------------------

// A closed genus-0 surface whose connectivity is fine but two (or four) of whose distinct
// vertices share positions: the vertex farthest along -x moved onto the one farthest along +x
// (a pinch once welded by position), and with `edge` a neighbour of each too, so that two
// edges coincide (four triangles on one edge once welded, as in CGAL's diplodocus.off).
SurfaceMesh touching(bool edge) {
  SurfaceMesh m = ellipsoid(2, 1, 1, 3);
  const auto byX = [&](std::uint32_t a, std::uint32_t b) { return m.vertices[a][0] < m.vertices[b][0]; };
  std::vector<std::uint32_t> ids(m.vertices.size());
  std::iota(ids.begin(), ids.end(), 0u);
  const std::uint32_t low = *std::min_element(ids.begin(), ids.end(), byX), high = *std::max_element(ids.begin(), ids.end(), byX);
  const auto neighbour = [&](std::uint32_t v) {
    for (const Triangle& t : m.triangles)
      for (std::size_t k = 0; k < 3; ++k)
        if (t[k] == v) return t[(k + 1) % 3];
    return v;
  };
  const std::uint32_t lowNext = neighbour(low), highNext = neighbour(high);
  m.vertices[low] = m.vertices[high];
  if (edge) m.vertices[lowNext] = m.vertices[highNext];
  return m;
}

TEST_F(ImportTest, CoincidentDistinctVerticesAreKeptInEveryFormatWithConnectivity) {
  for (const bool edge : {false, true}) {
    const SurfaceMesh shape = touching(edge);
    const std::size_t coincident = edge ? 2 : 1;
    for (const Format& format : {Format{"objnomtl", "obj"}, Format{"plyb", "ply"}, Format{"ply", "ply"}, Format{"off", "off"},
                                 Format{"gltf", "gltf"}, Format{"3ds", "3ds"}, Format{"collada", "dae"},
                                 Format{"x", "x"}, Format{"fbxa", "fbx"}, Format{"3mf", "3mf"}, Format{"assbin", "assbin"},
                                 Format{"x3d", "x3d"}}) {
      SCOPED_TRACE(testing::Message() << format.exporterId << (edge ? ", an edge" : ", a vertex"));
      const fs::path path = file(std::string(edge ? "edge." : "vertex.") + format.extension);
      if (std::string(format.exporterId) == "off") {
        writeOff(shape, path);
      } else if (std::string(format.exporterId) == "gltf") {
        writeGltf(shape, path);
      } else {
        ASSERT_TRUE(exported({shape}, format.exporterId, path));
      }
      ImportedMesh got;
      try {
        got = importMesh(path);
      } catch (const MeshError& e) {
        ADD_FAILURE() << e.what();
        continue;
      }
      EXPECT_EQ(got.mesh.vertices.size(), shape.vertices.size());
      EXPECT_EQ(got.mesh.triangles.size(), shape.triangles.size());
      EXPECT_EQ(closedGenusZeroFault(got.mesh), std::nullopt);
      EXPECT_EQ(got.report.coincidentVertices, coincident);
      EXPECT_EQ(got.report.verticesRead, shape.vertices.size());
      EXPECT_EQ(got.report.mergedVertices, 0u);
      EXPECT_EQ(got.report.degenerateRemoved, 0u);
      std::set<std::array<float, 3>> positions;
      for (const Vec3& p : got.mesh.vertices) positions.insert(asFloat(p));
      EXPECT_EQ(positions.size(), shape.vertices.size() - coincident);
    }
    // STL has no connectivity: the same triangles weld, and the weld is not a closed manifold.
    for (const char* id : {"stlb", "stl"}) {
      const fs::path path = file(std::string(edge ? "edge-" : "vertex-") + id + ".stl");
      ASSERT_TRUE(exported({shape}, id, path));
      EXPECT_TRUE(failsWith(path, edge ? "1 non-manifold edge" : "1 non-manifold vertex")) << id;
    }
  }
}

TEST_F(ImportTest, StlCornersAreWeldedIntoOneSurface) {
  const SurfaceMesh sphere = ellipsoid(1, 1, 1, 3);
  for (const char* id : {"stlb", "stl"}) {
    SCOPED_TRACE(id);
    const fs::path path = file(std::string("sphere-") + id + ".stl");
    ASSERT_TRUE(exported({sphere}, id, path));
    const ImportedMesh got = importMesh(path);
    // STL stores three corners per face with the face's normal: assimp's own join keeps them
    // apart, the weld by position joins them.
    EXPECT_EQ(got.report.verticesRead, 3 * sphere.triangles.size());
    EXPECT_EQ(got.report.mergedVertices, 3 * sphere.triangles.size() - sphere.vertices.size());
    EXPECT_GT(got.report.mergedVertices, 0u);
    EXPECT_TRUE(sameSurface(sphere, got.mesh));
  }
}

TEST_F(ImportTest, MeshesOfOneFileAreJoinedAlongTheirSeams) {
  // A sphere cut into two halves, each with its own copy of the vertices on the cut.
  const SurfaceMesh sphere = ellipsoid(2, 1, 1, 3);
  std::array<SurfaceMesh, 2> halves;
  for (const Triangle& t : sphere.triangles) {
    const double z = sphere.vertices[t[0]][2] + sphere.vertices[t[1]][2] + sphere.vertices[t[2]][2];
    halves[z > 0 ? 0 : 1].triangles.push_back(t);
  }
  std::size_t shared = 0;
  {
    std::array<std::vector<char>, 2> uses{std::vector<char>(sphere.vertices.size(), 0), std::vector<char>(sphere.vertices.size(), 0)};
    for (int h = 0; h < 2; ++h)
      for (const Triangle& t : halves[std::size_t(h)].triangles)
        for (const auto v : t) uses[std::size_t(h)][v] = 1;
    for (std::size_t v = 0; v < sphere.vertices.size(); ++v) shared += uses[0][v] && uses[1][v];
    for (SurfaceMesh& half : halves) {
      half.vertices = sphere.vertices;
      ASSERT_EQ(removeDegenerateTriangles(half), 0u);  // drops the other half's vertices
    }
  }
  ASSERT_GT(shared, 0u);
  for (const Format& format : {Format{"glb2", "glb"}, Format{"objnomtl", "obj"}, Format{"collada", "dae"}}) {
    SCOPED_TRACE(format.exporterId);
    const fs::path path = file(std::string("halves.") + format.extension);
    ASSERT_TRUE(exported({halves[0], halves[1]}, format.exporterId, path));
    const ImportedMesh got = importMesh(path);
    EXPECT_EQ(got.report.mergedVertices, shared);
    EXPECT_TRUE(sameSurface(sphere, got.mesh));
  }
}

TEST_F(ImportTest, NodeTransformsAreApplied) {
  const SurfaceMesh blob = starBlob(0.4, 3);
  struct Case {
    aiMatrix4x4 transform;
    Vec3 (*move)(const Vec3&);
  };
  const std::vector<Case> cases{
      // A quarter turn about z, then a move by (5, -2, 1).
      {aiMatrix4x4(0, -1, 0, 5, 1, 0, 0, -2, 0, 0, 1, 1, 0, 0, 0, 1), [](const Vec3& p) { return Vec3{-p[1] + 5, p[0] - 2, p[2] + 1}; }},
      // Close to the identity: assimp's IsIdentity() would take it for one.
      {aiMatrix4x4(1.005f, 0, 0, 0.004f, 0, 1, 0, 0, 0, 0, 1, -0.003f, 0, 0, 0, 1),
       [](const Vec3& p) { return Vec3{1.005 * p[0] + 0.004, p[1], p[2] - 0.003}; }},
  };
  for (std::size_t c = 0; c < cases.size(); ++c) {
    SurfaceMesh moved = blob;
    for (Vec3& p : moved.vertices) p = cases[c].move(p);
    for (const Format& format : {Format{"glb2", "glb"}, Format{"collada", "dae"}, Format{"assbin", "assbin"}}) {
      // assimp's glTF 2 writer leaves out a node's matrix when IsIdentity() says it is one.
      if (c == 1 && std::string(format.exporterId) == "glb2") continue;
      SCOPED_TRACE(testing::Message() << "case " << c << ", " << format.exporterId);
      const fs::path path = file(std::string("moved.") + format.extension);
      ASSERT_TRUE(exported({blob}, format.exporterId, path, cases[c].transform));
      EXPECT_TRUE(sameSurface(moved, importMesh(path).mesh, 1e-6));
    }
  }
}

TEST_F(ImportTest, PolygonsAreTriangulated) {
  // A cube of quads, turning outward.
  const fs::path cube = file("cube.obj");
  writeText(cube,
            "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n"
            "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n");
  const ImportedMesh got = importMesh(cube);
  EXPECT_EQ(got.mesh.vertices.size(), 8u);
  EXPECT_EQ(got.mesh.triangles.size(), 12u);
  EXPECT_EQ(got.report.facesRead, 6u);
  double volume = 0;
  for (const Triangle& t : got.mesh.triangles) {
    const Vec3 &a = got.mesh.vertices[t[0]], &b = got.mesh.vertices[t[1]], &c = got.mesh.vertices[t[2]];
    volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
  }
  EXPECT_DOUBLE_EQ(volume, 8);

  // A hexagonal prism as OFF: two hexagons and six quads.
  std::ostringstream off;
  off << "OFF\n12 8 0\n";
  for (const double z : {-1.0, 1.0})
    for (int k = 0; k < 6; ++k) off << std::cos(k * std::numbers::pi / 3) << " " << std::sin(k * std::numbers::pi / 3) << " " << z << "\n";
  off << "6 5 4 3 2 1 0\n6 6 7 8 9 10 11\n";
  for (int k = 0; k < 6; ++k) off << "4 " << k << " " << (k + 1) % 6 << " " << 6 + (k + 1) % 6 << " " << 6 + k << "\n";
  const fs::path prism = file("prism.off");
  writeText(prism, off.str());
  const ImportedMesh p = importMesh(prism);
  EXPECT_EQ(p.mesh.vertices.size(), 12u);
  EXPECT_EQ(p.mesh.triangles.size(), 2 * 4 + 6 * 2u);
  EXPECT_EQ(p.report.facesRead, 8u);
}

TEST_F(ImportTest, DegenerateTrianglesAreRemovedAndCounted) {
  const SurfaceMesh sphere = ellipsoid(1, 1, 1, 2);
  const fs::path path = file("slivers.obj");
  // A triangle that repeats a vertex, and one whose corner is a second vertex at the same
  // place as the first: the weld makes it repeat a vertex too.
  const Vec3& first = sphere.vertices[0];
  std::ostringstream extra;
  extra.precision(9);
  extra << "v " << float(first[0]) << " " << float(first[1]) << " " << float(first[2]) << "\n"
        << "f 1 1 2\nf 1 2 " << sphere.vertices.size() + 1 << "\n";
  writeObj(sphere, path, extra.str());
  const ImportedMesh got = importMesh(path);
  EXPECT_EQ(got.report.degenerateRemoved, 2u);
  EXPECT_EQ(got.report.facesRead, sphere.triangles.size() + 2);
  EXPECT_TRUE(sameSurface(sphere, got.mesh));
}

double signedVolumeOf(const SurfaceMesh& m) {
  double volume = 0;
  for (const auto& t : m.triangles) {
    const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
    volume += a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
  }
  return volume / 6;
}

TEST_F(ImportTest, InsideOutFilesAreTurnedOutward) {
  SurfaceMesh inward = ellipsoid(2, 1, 1, 2);
  for (auto& t : inward.triangles) std::swap(t[1], t[2]);
  const fs::path path = file("inward.obj");
  writeObj(inward, path);
  const ImportedMesh got = importMesh(path);
  EXPECT_TRUE(got.report.reoriented);
  EXPECT_GT(signedVolumeOf(got.mesh), 0);
  const fs::path outward = file("outward.obj");
  writeObj(ellipsoid(2, 1, 1, 2), outward);
  EXPECT_FALSE(importMesh(outward).report.reoriented);
}

TEST_F(ImportTest, PointsAndLinesAreLeftOut) {
  const SurfaceMesh sphere = ellipsoid(1, 1, 1, 1);
  const fs::path path = file("with-lines.obj");
  writeObj(sphere, path, "v 5 5 5\nl 1 2\nl 3 " + std::to_string(sphere.vertices.size() + 1) + "\np 4\n");
  const ImportedMesh got = importMesh(path);
  EXPECT_TRUE(sameSurface(sphere, got.mesh));
}

// --- Each bad input, its own error ------------------------------------------------------------

TEST_F(ImportTest, OpenSurfaceNamesItsBoundaryEdges) {
  SurfaceMesh sphere = ellipsoid(1, 1, 1, 2);
  for (const std::size_t f : {300u, 250u, 170u, 90u, 10u}) sphere.triangles.erase(sphere.triangles.begin() + long(f));
  std::map<std::pair<unsigned, unsigned>, int> uses;
  for (const Triangle& t : sphere.triangles)
    for (int k = 0; k < 3; ++k) ++uses[std::minmax(t[std::size_t(k)], t[std::size_t((k + 1) % 3)])];
  const auto boundary = std::count_if(uses.begin(), uses.end(), [](const auto& e) { return e.second == 1; });
  ASSERT_EQ(boundary, 15);  // the five holes share no edge
  const fs::path path = file("open.ply");
  ASSERT_TRUE(exported({sphere}, "plyb", path));
  EXPECT_TRUE(failsWith(path, "open surface: 15 boundary edges"));
  EXPECT_EQ(closedGenusZeroFault(sphere), "open surface: 15 boundary edges");
}

TEST_F(ImportTest, ThreeTrianglesOnAnEdgeAreNonManifold) {
  // Two tetrahedra on one face, the face kept between them: its three edges have three
  // triangles each.
  const fs::path path = file("two-cells.obj");
  writeText(path,
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0 0 -1\n"
            "f 1 2 4\nf 1 4 3\nf 2 3 4\n"
            "f 1 5 2\nf 1 3 5\nf 2 5 3\n"
            "f 1 3 2\n");
  EXPECT_TRUE(failsWith(path, "3 non-manifold edges"));
}

TEST_F(ImportTest, SurfacesTouchingAtAVertexAreNonManifold) {
  const fs::path path = file("bow-tie.obj");
  writeText(path,
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv -1 0 0\nv 0 -1 0\nv 0 0 -1\n"
            "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
            "f 1 5 6\nf 1 7 5\nf 1 6 7\nf 5 7 6\n");
  EXPECT_TRUE(failsWith(path, "1 non-manifold vertex"));
}

TEST_F(ImportTest, TwoSpheresInOneFileAreTwoComponents) {
  const SurfaceMesh a = ellipsoid(1, 1, 1, 2);
  SurfaceMesh b = ellipsoid(1, 2, 1, 2);
  for (Vec3& p : b.vertices) p[0] += 3;
  const fs::path path = file("two-spheres.obj");
  ASSERT_TRUE(exported({a, b}, "objnomtl", path));
  EXPECT_TRUE(failsWith(path, "2 connected components"));
}

// The boundary of a set of unit cubes, outward: each cube face without a cube behind it.
SurfaceMesh cubesSurface(const std::set<std::array<int, 3>>& cubes) {
  SurfaceMesh m;
  std::map<std::array<int, 3>, std::uint32_t> ids;
  const auto vertex = [&](std::array<int, 3> p) {
    const auto [it, inserted] = ids.try_emplace(p, std::uint32_t(m.vertices.size()));
    if (inserted) m.vertices.push_back({double(p[0]), double(p[1]), double(p[2])});
    return it->second;
  };
  for (const auto& cube : cubes) {
    for (std::size_t a = 0; a < 3; ++a) {
      for (const int side : {-1, 1}) {
        std::array<int, 3> behind = cube;
        behind[a] += side;
        if (cubes.count(behind)) continue;
        const std::size_t b = (a + 1) % 3, c = (a + 2) % 3;  // e_b x e_c = e_a
        std::array<std::uint32_t, 4> q{};
        const int corners[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        for (int k = 0; k < 4; ++k) {
          std::array<int, 3> p = cube;
          p[a] += side > 0 ? 1 : 0;
          p[b] += corners[k][0];
          p[c] += corners[k][1];
          q[std::size_t(side > 0 ? k : 3 - k)] = vertex(p);
        }
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
      }
    }
  }
  return m;
}

// A slab of nx x ny cubes without those at `holes`.
SurfaceMesh slab(int nx, int ny, const std::set<std::array<int, 3>>& holes) {
  std::set<std::array<int, 3>> cubes;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      if (!holes.count({i, j, 0})) cubes.insert({i, j, 0});
  return cubesSurface(cubes);
}

TEST_F(ImportTest, TorusIsGenusOne) {
  // A smooth torus...
  SurfaceMesh torus;
  const int n = 32, m = 12;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      const double u = 2 * std::numbers::pi * i / n, v = 2 * std::numbers::pi * j / m;
      torus.vertices.push_back({(1 + 0.3 * std::cos(v)) * std::cos(u), (1 + 0.3 * std::cos(v)) * std::sin(u), 0.3 * std::sin(v)});
    }
  }
  const auto at = [&](int i, int j) { return std::uint32_t((i % n) * m + j % m); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      torus.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      torus.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  }
  const fs::path smooth = file("torus.ply");
  ASSERT_TRUE(exported({torus}, "plyb", smooth));
  EXPECT_TRUE(failsWith(smooth, "genus 1"));
  // ...and a ring of cubes.
  const fs::path ring = file("ring.obj");
  writeObj(slab(3, 3, {{1, 1, 0}}), ring);
  EXPECT_TRUE(failsWith(ring, "genus 1"));
}

TEST_F(ImportTest, DoubleTorusIsGenusTwo) {
  const SurfaceMesh pretzel = slab(5, 3, {{1, 1, 0}, {3, 1, 0}});
  const fs::path path = file("double-torus.stl");
  ASSERT_TRUE(exported({pretzel}, "stlb", path));
  EXPECT_TRUE(failsWith(path, "genus 2"));
  const fs::path triple = file("triple-torus.glb");
  ASSERT_TRUE(exported({slab(7, 3, {{1, 1, 0}, {3, 1, 0}, {5, 1, 0}})}, "glb2", triple));
  EXPECT_TRUE(failsWith(triple, "genus 3"));
  // The cubes themselves, without holes, are fine.
  const fs::path block = file("block.stl");
  ASSERT_TRUE(exported({slab(5, 3, {})}, "stlb", block));
  EXPECT_NO_THROW(importMesh(block));
}

TEST_F(ImportTest, FewerThanFourVerticesIsNoClosedSurface) {
  const fs::path path = file("pillow.obj");
  writeText(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n");
  EXPECT_TRUE(failsWith(path, "3 vertices: a closed surface needs at least 4"));
}

TEST_F(ImportTest, NonFiniteCoordinatesAreCounted) {
  const SurfaceMesh sphere = ellipsoid(1, 1, 1, 1);
  std::ostringstream text;
  for (std::size_t v = 0; v < sphere.vertices.size(); ++v) {
    if (v == 4) {
      text << "v nan 0 0\n";
    } else if (v == 9) {
      text << "v 0 -inf 0\n";
    } else {
      text << "v " << sphere.vertices[v][0] << " " << sphere.vertices[v][1] << " " << sphere.vertices[v][2] << "\n";
    }
  }
  for (const Triangle& t : sphere.triangles) text << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  const fs::path path = file("nan.obj");
  writeText(path, text.str());
  EXPECT_TRUE(failsWith(path, "non-finite coordinates at 2 vertices"));
}

TEST_F(ImportTest, InconsistentOrientationNamesItsEdges) {
  SurfaceMesh sphere = ellipsoid(1, 1, 1, 2);
  std::swap(sphere.triangles[17][1], sphere.triangles[17][2]);
  const fs::path path = file("flipped.ply");
  ASSERT_TRUE(exported({sphere}, "plyb", path));
  EXPECT_TRUE(failsWith(path, "inconsistent orientation: 3 edges"));
}

TEST_F(ImportTest, OnlyDegenerateTrianglesIsAZeroAreaSurface) {
  const fs::path path = file("needle.obj");
  writeText(path, "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  EXPECT_TRUE(failsWith(path, "zero-area surface: all 4 triangles are degenerate"));
}

TEST_F(ImportTest, NoTrianglesIsAnError) {
  const fs::path path = file("wire.obj");
  writeText(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\np 1\n");
  EXPECT_TRUE(failsWith(path, "no triangles"));
}

TEST_F(ImportTest, MissingFileIsNamed) { EXPECT_TRUE(failsWith(file("nowhere.obj"), "no such file")); }

TEST_F(ImportTest, DirectoryIsNotAFile) {
  fs::create_directories(file("folder.obj"));
  EXPECT_TRUE(failsWith(file("folder.obj"), "cannot read: not a regular file"));
}

TEST_F(ImportTest, GarbageCannotBeRead) {
  std::mt19937 random(7);
  std::string bytes(4096, '\0');
  for (char& c : bytes) c = char(random() & 0xff);
  for (const char* name : {"garbage.bin", "garbage.stl", "garbage.ply", "garbage.off", "garbage.glb", "garbage.dae", "empty.ply"}) {
    SCOPED_TRACE(name);
    const fs::path path = file(name);
    writeText(path, std::string(name) == "empty.ply" ? std::string() : bytes);
    try {
      importMesh(path);
      ADD_FAILURE() << "no error";
    } catch (const MeshError& e) {
      const std::string prefix = path.string() + ": cannot read: ";
      EXPECT_EQ(std::string(e.what()).substr(0, prefix.size()), prefix) << e.what();
      EXPECT_GT(std::string(e.what()).size(), prefix.size()) << "assimp's reason is missing";
    }
  }
  // The OBJ reader skips what it does not understand: nothing is left of the garbage.
  const fs::path obj = file("garbage.obj");
  writeText(obj, bytes);
  EXPECT_TRUE(failsWith(obj, "no triangles"));
}

// --- Hostile files: the reader runs in a process of its own ---------------------------------

// Whatever a file does to the reader, importMesh ends in one MeshError line naming the file,
// and this process goes on (a test that got here after each file says so).
::testing::AssertionResult failsCleanly(const fs::path& path, std::string* message = nullptr) {
  try {
    const ImportedMesh m = importMesh(path);
    return ::testing::AssertionFailure() << "imported " << m.mesh.triangles.size() << " triangles without an error";
  } catch (const MeshError& e) {
    const std::string what = e.what();
    if (message != nullptr) *message = what;
    if (!what.starts_with(path.string() + ": ")) return ::testing::AssertionFailure() << "does not name the file: " << what;
    if (what.find('\n') != std::string::npos) return ::testing::AssertionFailure() << "not one line: " << what;
    if (what.size() <= path.string().size() + 2) return ::testing::AssertionFailure() << "no reason given";
    return ::testing::AssertionSuccess();
  }
}

/// A file of these bytes at `path` is refused with `reason` by the checks before assimp
/// (file_checks.hpp): not the reader's crash nor its time limit.
void expectRefusedBeforeTheReader(const fs::path& path, const std::string& bytes, const std::string& reason) {
  writeText(path, bytes);
  std::string message;
  ASSERT_TRUE(failsCleanly(path, &message)) << reason;
  EXPECT_NE(message.find(path.string() + ": cannot read: "), std::string::npos) << message;
  EXPECT_NE(message.find(reason), std::string::npos) << message;
  EXPECT_EQ(message.find("reader"), std::string::npos) << message;
}

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A file on which Debian's assimp 5.2 ends the process (tests/data/hostile_meshes/README.md):
// a corrupted glTF 1 binary fails an ai_assert (abort). In a process of its own, it is an
// error naming what happened, and the next file reads as ever.
TEST_F(ImportTest, AReaderThatCrashesIsAnErrorAndTheProgramGoesOn) {
  const fs::path glb = fs::path(MEMBRANE_SOURCE_DIR) / "tests/data/hostile_meshes/corrupted-gltf1.glb";
  std::string message;
  ASSERT_TRUE(failsCleanly(glb, &message));
  EXPECT_EQ(message, glb.string() + ": cannot read: the reader crashed (signal 6, Aborted)");
  std::printf("  %s\n", message.c_str());

  const fs::path good = file("good.ply");
  ASSERT_TRUE(exported({ellipsoid(2, 1, 1, 2)}, "plyb", good));
  EXPECT_EQ(importMesh(good).mesh.triangles.size(), ellipsoid(2, 1, 1, 2).triangles.size());
  // Read in this process, the same file ends it: `contained` is what saves the program.
  EXPECT_DEATH(importMesh(glb, ImportLimits{.contained = false}), "ai_assert");
}

// A binary PLY tetrahedron: four vertices of three floats, four faces of a COUNT-TYPE count
// and three ints, in the given byte order; `firstCount` replaces the first face's count bytes.
std::string binaryTetraPly(bool bigEndian, const std::string& countType, const std::string& firstCount = "") {
  const auto put = [&](std::string& out, const void* value, std::size_t size) {
    const auto* bytes = static_cast<const char*>(value);
    for (std::size_t i = 0; i < size; ++i) out += bytes[bigEndian ? size - 1 - i : i];
  };
  std::string out = std::string("ply\nformat binary_") + (bigEndian ? "big" : "little") + "_endian 1.0\nelement vertex 4\n"
                    "property float x\nproperty float y\nproperty float z\nelement face 4\nproperty list " + countType +
                    " int vertex_indices\nend_header\n";
  const float corners[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const auto& corner : corners) {
    for (const float c : corner) put(out, &c, sizeof c);
  }
  const std::int32_t faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  const std::size_t countBytes = countType == "uchar" || countType == "char" ? 1 : countType == "ushort" || countType == "short" ? 2 : 4;
  for (std::size_t f = 0; f < 4; ++f) {
    if (f == 0 && !firstCount.empty()) {
      out += firstCount;
    } else {
      const std::uint32_t three = 3;
      put(out, &three, countBytes);  // its low bytes: the machine is little-endian
    }
    for (const std::int32_t corner : faces[f]) put(out, &corner, sizeof corner);
  }
  return out;
}

// PLY files assimp would read past the end of (a binary body cut short: a segmentation fault)
// or loop on forever (a header without its end_header line, fuzz_mesh_file's first finding):
// refused by the header's check before assimp sees them, each with its reason. Good PLY files,
// ASCII and binary, still read.
TEST_F(ImportTest, APlyHeaderIsCheckedBeforeTheReaderSeesTheFile) {
  const std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex 642\nproperty float x\nproperty float y\n"
                             "property float z\nelement face 1280\nproperty list uchar int vertex_index\nend_header\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {header + std::string(20, '\x01'), "truncated PLY: its header declares 642 vertex, 1280 face, more than the 20 bytes"},
      {"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nend_header\xfd\xcf\n0\n1\n", "line 5: a byte past ASCII (\"\\xfd\")"},
      // assimp reserves what an ASCII list's count says before it reads a value: 17.7 GB for this one.
      {"ply\nformat ascii 1.0\nelement vertex 8\nproperty list char int i\nend_header\n100090000", "the count \"100090000\" is out of range for char"},
      {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n0\n\x01\n", "ASCII PLY, line 7: a control character (\"\\x01\")"},
      {"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n3 0 1\n", "line 6 (element face 0 of 1), property vertex_indices: the line ends in it"},
      // A NUL in a header line: assimp ends the line there and reads another header than the check.
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x_" + std::string(1, '\0') + "y\nend_header\n0\n",
       "line 4: a control character (\"\\x00\")"},
      {"ply\nformat ascii 1.0\npropert \x84\nelement vertex 1\nproperty float x\nend_header\n0\n", "line 3: a byte past ASCII (\"\\x84\")"},
      // Rows of no properties, 2^32 - 1 of them, which assimp would read one by one.
      {"ply\nformat ascii 1.0\nelement vertex 4294967295\nelement face 1\nproperty list uchar int vertex_indices\n"
       "end_header\n3 0 1 2\n", "element \"vertex\" has rows but no property"},
      {"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n+3 0 1 x\n",
       "line 6 (element face 0 of 1), property vertex_indices: the count \"+3\" is not an unsigned integer (digits only)"},
      // assimp reads a row from its line alone, into one buffer for every line: where the line
      // holds fewer values than the row's properties, the rest comes from an earlier, longer line
      // past this one's end. fuzz_mesh_file's fifth finding: a face line "3 0 2 1" read a second
      // list's count from "4444...43" left by a longer vertex line, 477 million values (3.8 GB).
      {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nelement face 1\n"
       "property list uchar int ver4\nproperty list uchar int vertex_indices\nend_header\n0 4444444444444444443\n0 0\n3 0 2 1\n",
       "line 12 (element face 0 of 1), property vertex_indices: the line ends before its count"},
      {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n0\n3 0 2 1\n",
       "line 7 (element vertex 1 of 2): 3 value(s) past its properties, from \"0\""},
      {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n0\n\n1\n", "line 7 (element vertex 1 of 2): an empty line"},
      {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n0\n1", "line 7 (element vertex 1 of 2): the file ends without a line end"},
      {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n0\r1\n", "line 6: a carriage return not followed by a line feed"},
      {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n0\n", "the file ends before element vertex 1 of 2"},
      // Values assimp stops inside, so that the next property starts there: digits before the
      // point past 64 bits (it does not move at all), "nan(...)" (it stops at the parenthesis).
      {"ply\nformat ascii 1.0\nelement face 1\nproperty float area\nproperty list uchar int vertex_indices\nend_header\n"
       "44444444444444444444444444 3 0 1 2\n", "property area: \"44444444444444444444444444\" has more than 19 digits before its point"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\nnan(1) 0\n", "property x: \"nan(1)\" is not a number"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1e\n", "no digits after its exponent's e"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0e99999\n", "more than 4 digits in its exponent"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty char x\nend_header\n-\n", "property x: \"-\" is not an integer"},
      {"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n", "no \"end_header\" line"},
      {"ply\nformat ascii 2.0\nend_header\n", "line 2: the format is"},
      {"ply\nformat ascii 1.0\nproperty float x\nelement vertex 1\nend_header\n0\n", "a property before any element"},
      {"ply\nformat ascii 1.0\nelement face 1\nproperty list float int vertex_index\nend_header\n3 0 1 2\n", "an integer count type"},
      {"ply\nformat binary_big_endian 1.0\nelement vertex 4294967295\nproperty double x\nend_header\n", "truncated PLY"},
      // assimp sizes a binary list for its count before it reads a value: 8 GB here, and a char
      // count of -1 it takes as 2^32 - 1.
      {binaryTetraPly(false, "uint", std::string("\x00\x00\x00\x40", 4)),
       "element face 0 of 4, property vertex_indices: its count 1073741824 asks for 1073741824 x 4 bytes, and 60 are left"},
      {binaryTetraPly(true, "uint", std::string("\xff\xff\xff\xfe", 4)), "its count 4294967294 asks for"},
      {binaryTetraPly(false, "char", "\xff"), "element face 0 of 4, property vertex_indices: a negative count"},
      {binaryTetraPly(false, "int", std::string("\x00\x00\x00\x80", 4)), "a negative count"},
      // assimp keeps a count in 32 bits.
      {"ply\nformat binary_big_endian 1.0\nelement vertex 4294967296\nproperty double x\nend_header\n", "(COUNT below 2^32)"},
      // An element of a name assimp does not know: it reads the count from the name's digits
      // (fuzz_mesh_file's sixth finding: "222...2vertex", 1.4 billion rows, 57 GB), or 0, and
      // then takes the rows after for the next element's.
      {"ply\nformat binary_little_endian 1.0\nelement " + std::string(100, '2') + "vertex 4\nproperty float x\nend_header\n" +
       std::string(16, '\0'), "line 3: an element \"2222"},
      {"ply\nformat ascii 1.0\nelement normals 2\nproperty float q\nelement vertex 4\nproperty float x\nend_header\n5\n6\n1\n2\n3\n4\n",
       "line 3: an element \"normals\" of rows: assimp reads rows of vertex, face, tristrips, edge and material elements only"},
      {"ply\nformat ascii 1.0\nelement 2x 0\nelement vertex 4\nproperty float x\nend_header\n1\n2\n3\n4\n", "line 3: an element \"2x\""},
      // assimp ends an element's properties at the first other line, a comment too, and skips
      // the properties after it: it would read the rows with fewer values than they hold.
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\ncomment between\nproperty float y\nend_header\n1 2\n",
       "line 6: a property of element \"vertex\" after line 5, which is none: assimp ends the element's properties there"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nobj_info first\nproperty float x\nend_header\n1\n", "line 5: a property of element \"vertex\" after line 4"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nno keyword\nproperty float y\nend_header\n1 2\n", "after line 5"},
      {"ply\nformat ascii 1.0\nelement vertex -4\nend_header\n", "\"element NAME COUNT\""},
      // A count past 2^64: read as 0 by from_chars alone, as 3 billion by assimp (a 40 GB array).
      {"ply\nformat ascii 1.0\nelement vertex " + std::string(100, '1') + "\nproperty float x\nend_header\n0\n", "\"element NAME COUNT\""},
      {"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n99999999999999999999 0\n",
       "the count \"99999999999999999999\" is not an integer in range"},
      {"ply\nformat ascii 1.0\nend_header\n", "no element"},
      // Two vertex elements: assimp wrote 5 vertices into an array of 4 (fuzz_mesh_file, seen by
      // valgrind; under ASan only as its quarantine's bookkeeping broken, thousands of inputs later).
      {"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
       "element vertex 5\nproperty float x\nproperty float y\nproperty float z\nelement face 4\n"
       "property list uchar int vertex_indices\nend_header\n" + std::string(4 * 12 + 5 * 12 + 4 * 13, '\0'),
       "line 7: a second element \"vertex\""},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n0 0\n",
       "line 5: a second property \"x\" of element \"vertex\""},
      {"not a ply\n", "not a PLY file"},
      {"", "not a PLY file"},
  };
  for (const auto& [bytes, reason] : cases) expectRefusedBeforeTheReader(file("hostile.ply"), bytes, reason);
  // A header line without a keyword is skipped, as assimp skips it (Blender 2.47 wrote one); an
  // ASCII body larger than the first read is checked whole.
  std::string blender = "ply\nformat ascii 1.0\ncomment by J\xc3\xbcrgen\nCreated by Blender3D 247\nelement vertex 4\nproperty float x\nproperty float y\n"
                        "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
                        "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  const fs::path tetra = file("blender.ply");
  writeText(tetra, blender);
  EXPECT_EQ(importMesh(tetra).mesh.triangles.size(), 4u);
  // The same with CR LF line ends, and values as writers write them: signs, a point with no
  // digits after it, exponents.
  std::string crlf = "ply\r\nformat ascii 1.0\r\nelement vertex 4\r\nproperty double x\r\nproperty float y\r\nproperty float z\r\n"
                     "element face 4\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
                     "-0 +0. 0e0\r\n1.0 0 0\r\n0 1 -0.0E+00\r\n.0 0 1\r\n3 0 2 1\r\n3 0 1 3\r\n3 0 3 2\r\n3 1 2 3\r\n";
  writeText(tetra, crlf);
  EXPECT_EQ(importMesh(tetra).mesh.triangles.size(), 4u);
  // Binary, in both byte orders and with each count type.
  for (const bool bigEndian : {false, true}) {
    for (const char* countType : {"uchar", "char", "ushort", "short", "uint", "int"}) {
      writeText(tetra, binaryTetraPly(bigEndian, countType));
      EXPECT_EQ(importMesh(tetra).mesh.triangles.size(), 4u) << countType << (bigEndian ? " big-endian" : " little-endian");
    }
  }
  // A comment after an element's last property, before the next element, takes nothing away.
  std::string between = blender;
  between.insert(between.find("element face"), "comment faces next\n");
  writeText(tetra, between);
  EXPECT_EQ(importMesh(tetra).mesh.triangles.size(), 4u);
  std::string rows;
  for (int i = 0; i < 20000; ++i) rows += "0.25 0.5 0.75\n";  // 280 KB of vertices: past the first read
  expectRefusedBeforeTheReader(file("long.ply"),
                               "ply\nformat ascii 1.0\nelement vertex 20000\nproperty float x\nproperty float y\nproperty float z\n"
                               "element face 1\nproperty list uchar int vertex_indices\nend_header\n" + rows + "3 0 1 x\n",
                               "line 20010 (element face 0 of 1), property vertex_indices: \"x\" is not an integer");
  for (const char* exporter : {"ply", "plyb"}) {
    const fs::path good = file(std::string("good-") + exporter + ".ply");
    ASSERT_TRUE(exported({ellipsoid(2, 1, 1, 2)}, exporter, good));
    EXPECT_EQ(importMesh(good).mesh.triangles.size(), ellipsoid(2, 1, 1, 2).triangles.size()) << exporter;
  }
}

// OFF as writers write it reads: the keyword after comments, colours after a vertex or a face;
// what the check refuses is named. (Without its keyword, which Geomview's format makes
// optional, the check lets a file through and assimp refuses it.)
TEST_F(ImportTest, AnOffFileIsCheckedBeforeTheReaderSeesIt) {
  const std::string body = "4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  for (const std::string& good : {"# written by hand\n#CBP\nOFF\n" + body,
                                  std::string("COFF\n4 4 6\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n"
                                              "0 0 1 9 9 9 255\n3 0 2 1 1 1 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")}) {
    const fs::path path = file("good.off");
    writeText(path, good);
    EXPECT_EQ(importMesh(path).mesh.triangles.size(), 4u) << good;
  }
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"f 1 2 3\n", "not an OFF file"},
      {"OFF\n4 four 6\n", "three counts"},
      {"OFF\n4 4 6\n0 0 0\n1 0 x\n", "vertex 1 has a non-number"},
      {"OFF\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 9\n", "no vertex index below 4"},
      {"OFF\n4 1 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n", "the file ends in face 0 of 1"},
  };
  for (const auto& [bytes, reason] : bad) expectRefusedBeforeTheReader(file("bad.off"), bytes, reason);
}

// Faces assimp's readers get wrong and then end the process on: OFF face lines it cannot parse
// leave faces without corners (an assertion) or are read past (a segmentation fault), a binary
// PLY polygon names vertices past the last (a segmentation fault in the triangulation). fuzz_mesh_file's findings, kept in
// tests/fuzz/corpus/fuzz_mesh_file (byte 0 there picks the format). Read in this process (not
// contained), each is an error line, and the program goes on.
TEST_F(ImportTest, FacesTheReaderGetsWrongAreAnErrorEvenInThisProcess) {
  const std::string vertices = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
  const fs::path corpus = fs::path(MEMBRANE_SOURCE_DIR) / "tests/fuzz/corpus/fuzz_mesh_file";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"OFF\n4 4 0\n0 0 0\n1 0 0\n0 0 3 2\n3 1 2 3\n", "off"},                                  // faces missing
      {vertices + "3 0 2 1\n3 0 1 3\nC" + std::string(7, '\0') + "3 1 2 3\n", "off"},           // a face line of junk
      {readBytes(corpus / "off-faces-unread").substr(1), "off"},
      {readBytes(corpus / "off-face-line-of-junk").substr(1), "off"},
      {readBytes(corpus / "off-without-its-keyword").substr(1), "off"},
      {readBytes(corpus / "ply-polygon-past-the-vertices").substr(1), "ply"},
  };
  for (const auto& [bytes, extension] : files) {
    ASSERT_FALSE(bytes.empty());
    const fs::path path = file("hostile." + extension);
    writeText(path, bytes);
    try {
      const ImportedMesh m = importMesh(path, ImportLimits{.contained = false});
      EXPECT_FALSE(closedGenusZeroFault(m.mesh).has_value());
    } catch (const MeshError& e) {
      EXPECT_TRUE(std::string(e.what()).starts_with(path.string() + ": ")) << e.what();
      std::printf("  %s\n", e.what());
    }
  }
}

// Truncated and corrupted files of the binary formats, and files under the wrong extension:
// each one error line (assimp's reason, or what the validation found in what it gave).
TEST_F(ImportTest, TruncatedCorruptedAndMisnamedFilesFailCleanly) {
  const SurfaceMesh shape = starBlob(0.4, 3);
  std::mt19937 random(11);
  std::size_t tried = 0;
  for (const Format& format : {Format{"glb2", "glb"}, Format{"glb", "glb"}, Format{"fbx", "fbx"}, Format{"fbxa", "fbx"},
                               Format{"plyb", "ply"}, Format{"ply", "ply"}, Format{"stlb", "stl"}, Format{"collada", "dae"}}) {
    const fs::path whole = file(std::string("whole-") + format.exporterId + "." + format.extension);
    ASSERT_TRUE(exported({shape}, format.exporterId, whole));
    const std::string bytes = readBytes(whole);
    for (const double keep : {0.0, 0.02, 0.5, 0.97}) {
      const fs::path cut = file(std::string("cut-") + format.exporterId + "-" + std::to_string(int(keep * 100)) + "." + format.extension);
      writeText(cut, bytes.substr(0, std::size_t(keep * double(bytes.size()))));
      SCOPED_TRACE(cut.filename().string());
      EXPECT_TRUE(failsCleanly(cut));
      ++tried;
    }
    for (int round = 0; round < 4; ++round) {
      std::string corrupted = bytes;
      // A run of random bytes somewhere past the first 16 (the magic stays, so the reader
      // meant for the format gets the file).
      const std::size_t at = 16 + random() % (corrupted.size() - 48), length = 1 + random() % 32;
      for (std::size_t k = 0; k < length; ++k) corrupted[at + k] = char(random() & 0xff);
      const fs::path bad = file(std::string("bad-") + format.exporterId + "-" + std::to_string(round) + "." + format.extension);
      writeText(bad, corrupted);
      ++tried;
      // A corruption can land in padding or a name: the file may still read as a good mesh.
      try {
        importMesh(bad);
      } catch (const MeshError& e) {
        const std::string what = e.what();
        EXPECT_TRUE(what.starts_with(bad.string() + ": ") && what.find('\n') == std::string::npos) << what;
      }
    }
  }
  // The wrong extension: PLY bytes as .stl, OBJ text as .glb, binary STL as .obj.
  const fs::path ply = file("shape.ply"), obj = file("shape.obj"), stl = file("shape.stl");
  ASSERT_TRUE(exported({shape}, "plyb", ply));
  ASSERT_TRUE(exported({shape}, "objnomtl", obj));
  ASSERT_TRUE(exported({shape}, "stlb", stl));
  for (const auto& [from, to] : std::vector<std::pair<fs::path, std::string>>{{ply, "ply-as.stl"}, {obj, "obj-as.glb"}, {stl, "stl-as.obj"}}) {
    const fs::path misnamed = file(to);
    fs::copy_file(from, misnamed);
    SCOPED_TRACE(to);
    // assimp may look past the extension and read it after all; then it is the same surface.
    try {
      const ImportedMesh got = importMesh(misnamed);
      EXPECT_EQ(got.mesh.triangles.size(), shape.triangles.size());
    } catch (const MeshError& e) {
      EXPECT_TRUE(std::string(e.what()).starts_with(misnamed.string() + ": ")) << e.what();
    }
    ++tried;
  }
  RecordProperty("bad_files_tried", std::to_string(tried));
  std::printf("  %zu truncated, corrupted or misnamed files: each one error line, or a good mesh\n", tried);
}

// A million faces (binary STL written here: 80 header bytes, the count, 50 bytes a face) read
// in the reader's process and come back whole.
TEST_F(ImportTest, AMillionFacesComeBackFromTheReadersProcess) {
  const SurfaceMesh big = ellipsoid(3, 2, 1, 8);
  ASSERT_GE(big.triangles.size(), 1000000u);
  const fs::path path = file("million.stl");
  {
    std::ofstream out(path, std::ios::binary);
    const std::string header(80, ' ');
    out.write(header.data(), 80);
    const std::uint32_t count = std::uint32_t(big.triangles.size());
    out.write(reinterpret_cast<const char*>(&count), 4);
    for (const Triangle& t : big.triangles) {
      std::array<float, 12> face{};
      for (int k = 0; k < 3; ++k) {
        const auto p = asFloat(big.vertices[t[k]]);
        std::copy(p.begin(), p.end(), face.begin() + 3 + 3 * k);
      }
      out.write(reinterpret_cast<const char*>(face.data()), sizeof face);
      const std::uint16_t attributes = 0;
      out.write(reinterpret_cast<const char*>(&attributes), 2);
    }
  }
  const auto start = std::chrono::steady_clock::now();
  const ImportedMesh got = importMesh(path);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(got.mesh.triangles.size(), big.triangles.size());
  EXPECT_EQ(got.mesh.vertices.size(), big.vertices.size());
  EXPECT_EQ(got.report.facesRead, big.triangles.size());
  RecordProperty("import_seconds", std::to_string(seconds));
  std::printf("  %zu faces of binary STL: read, welded and validated in %.2f s\n", got.mesh.triangles.size(), seconds);
}

// The limits themselves, on work that misbehaves on purpose.
TEST(Contained, AnAbortACrashAHangAndARunawayAllocationEachGiveAReason) {
  ChildLimits limits;
  limits.seconds = 1;
  const auto failure = [&](const std::function<std::vector<char>()>& work) {
    auto answer = runContained(work, limits);
    return std::holds_alternative<ChildFailure>(answer) ? std::get<ChildFailure>(answer).reason : std::string("(no failure)");
  };
  EXPECT_TRUE(failure([]() -> std::vector<char> { std::abort(); }).starts_with("the reader crashed (signal 6, Aborted)"));
#if !defined(__SANITIZE_ADDRESS__)  // ASan turns a SIGSEGV into its report and exit status 1
  EXPECT_TRUE(failure([]() -> std::vector<char> {
                std::raise(SIGSEGV);
                return {};
              }).starts_with("the reader crashed (signal 11"));
#endif
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(failure([]() -> std::vector<char> { for (;;) ::pause(); }), "the reader ran past its limit of 1 s and was stopped");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
  // What work returns or throws comes back as it was.
  auto answer = runContained([] { return std::vector<char>{'o', 'k'}; }, limits);
  ASSERT_TRUE(std::holds_alternative<std::vector<char>>(answer));
  EXPECT_EQ(std::get<std::vector<char>>(answer), (std::vector<char>{'o', 'k'}));
  answer = runContained([]() -> std::vector<char> { throw std::runtime_error("no such thing"); }, limits);
  ASSERT_TRUE(std::holds_alternative<std::string>(answer));
  EXPECT_EQ(std::get<std::string>(answer), "no such thing");
  // 64 MiB of address space, and a vector of 1 GiB asked for.
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  limits.memoryBytes = std::size_t(64) << 20;
  answer = runContained([]() -> std::vector<char> { return std::vector<char>(std::size_t(1) << 30, 'x'); }, limits);
  ASSERT_TRUE(std::holds_alternative<std::string>(answer));
  EXPECT_EQ(std::get<std::string>(answer), "needs more than the reader's 64 MiB of memory");
#endif
  // A big answer (more than a pipe holds) comes back whole. Its time is not what is tested: a
  // 1 s limit stopped it once under ASan on a loaded machine.
  limits.memoryBytes = 0;
  limits.seconds = 60;
  answer = runContained([] { return std::vector<char>(std::size_t(50) << 20, 'y'); }, limits);
  ASSERT_TRUE(std::holds_alternative<std::vector<char>>(answer));
  EXPECT_EQ(std::get<std::vector<char>>(answer).size(), std::size_t(50) << 20);
}

// --- The checks themselves --------------------------------------------------------------------

TEST(Validation, FaultsOfMeshesNoFileGives) {
  const SurfaceMesh sphere = ellipsoid(1, 1, 1, 1);
  EXPECT_EQ(closedGenusZeroFault(sphere), std::nullopt);
  {
    SurfaceMesh m = sphere;
    m.triangles[3][1] = 1000;
    m.triangles[5][2] = 42;
    EXPECT_EQ(closedGenusZeroFault(m), "vertex index out of range (42 vertices) in 2 triangles");
  }
  {
    SurfaceMesh m = sphere;
    m.triangles[3][1] = m.triangles[3][0];
    EXPECT_EQ(closedGenusZeroFault(m), "1 triangle repeats a vertex");
  }
  {
    SurfaceMesh m = sphere;
    m.vertices.push_back({0, 0, 0});
    EXPECT_EQ(closedGenusZeroFault(m), "1 vertex in no triangle");
  }
  {
    SurfaceMesh m = sphere;
    for (Vec3& p : m.vertices) p = {1, 2, 3};
    EXPECT_EQ(closedGenusZeroFault(m), "zero-area surface");
  }
  {
    SurfaceMesh m = sphere;
    m.vertices[0][1] = std::numeric_limits<double>::infinity();
    m.triangles[0][0] = 99;  // the first fault in the order wins
    EXPECT_EQ(closedGenusZeroFault(m), "non-finite coordinates at 1 vertex");
  }
  EXPECT_EQ(closedGenusZeroFault(SurfaceMesh{}), "0 vertices: a closed surface needs at least 4");
}

TEST(Validation, RemovingDegenerateTrianglesCompactsVertices) {
  // A tetrahedron, a collinear triangle on a vertex of its own, and one repeating a vertex.
  SurfaceMesh m;
  m.vertices = {{0, 0, 0}, {9, 9, 9}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {2, 0, 0}};
  m.triangles = {{0, 3, 2}, {0, 2, 4}, {0, 5, 2}, {0, 4, 3}, {2, 3, 4}, {2, 2, 3}};
  EXPECT_EQ(removeDegenerateTriangles(m), 2u);
  const std::vector<Vec3> vertices{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::vector<Triangle> triangles{{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  EXPECT_EQ(m.vertices, vertices);  // the unused (9, 9, 9) goes too, order kept
  EXPECT_EQ(m.triangles, triangles);
  EXPECT_EQ(closedGenusZeroFault(m), std::nullopt);
  EXPECT_EQ(removeDegenerateTriangles(m), 0u);
}

// --- Size -------------------------------------------------------------------------------------

TEST_F(ImportTest, TwoHundredThousandFacesImportAndValidateQuickly) {
  const SurfaceMesh big = uneven(starBlob(0.5, 6), 0.3);
  ASSERT_GE(big.triangles.size(), 200000u);
  RecordProperty("faces", std::to_string(big.triangles.size()));
  const auto seconds = [](auto start) { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };

  auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(closedGenusZeroFault(big), std::nullopt);
  RecordProperty("validate_seconds", std::to_string(seconds(start)));

  for (const Format& format : {Format{"plyb", "ply"}, Format{"stlb", "stl"}}) {
    SCOPED_TRACE(format.exporterId);
    const fs::path path = file(std::string("big.") + format.extension);
    ASSERT_TRUE(exported({big}, format.exporterId, path));
    start = std::chrono::steady_clock::now();
    const ImportedMesh got = importMesh(path);
    const double elapsed = seconds(start);
    RecordProperty(std::string("import_seconds_") + format.exporterId, std::to_string(elapsed));
    std::printf("%zu faces from %s: imported and validated in %.3f s\n", got.mesh.triangles.size(), format.exporterId, elapsed);
    EXPECT_EQ(got.mesh.triangles.size(), big.triangles.size());
    EXPECT_EQ(got.mesh.vertices.size(), big.vertices.size());
  }
  // This process and the readers' (the largest of them): each holds the mesh once.
  rusage self{}, readers{};
  ::getrusage(RUSAGE_SELF, &self);
  ::getrusage(RUSAGE_CHILDREN, &readers);
  const long peak = std::max(self.ru_maxrss, readers.ru_maxrss) / 1024;
  RecordProperty("peak_resident_mib", std::to_string(peak));
  EXPECT_LT(peak, 2048) << "the issue allows 2 GB for a 200K-face input";
}

}  // namespace
}  // namespace membrane::remesh
