#include "membrane/remesh/import.hpp"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <numeric>
#include <system_error>
#include <utility>
#include <variant>
#include <vector>

#include "membrane/remesh/contained.hpp"
#include "file_checks.hpp"
#include "membrane/geometry/vec3.hpp"

namespace membrane::remesh {

using namespace geometry;  // grid fields, meshes and Vec3 arithmetic

namespace {

using protocol::Triangle;
using Index = protocol::DistinctId;
constexpr Index kNoVertex = std::numeric_limits<Index>::max();  // an index no mesh has


// "1 boundary edge", "37 boundary edges".
std::string counted(std::size_t n, const char* one, const char* many) { return std::to_string(n) + " " + (n == 1 ? one : many); }

// Each triangle corner's edge (from corner k to k + 1 of triangle f, numbered 3 f + k) under
// its undirected key (smaller << 32 | larger), sorted by key: the corners of one edge adjacent.
std::vector<std::pair<std::uint64_t, std::uint32_t>> sortedHalfEdges(const std::vector<Triangle>& triangles) {
  std::vector<std::pair<std::uint64_t, std::uint32_t>> halfEdges;
  halfEdges.reserve(3 * triangles.size());
  for (std::size_t f = 0; f < triangles.size(); ++f) {
    const Triangle& t = triangles[f];
    for (std::size_t k = 0; k < 3; ++k) {
      const Index from = t[k], to = t[(k + 1) % 3];
      halfEdges.emplace_back((std::uint64_t(std::min(from, to)) << 32) | std::max(from, to), std::uint32_t(3 * f + k));
    }
  }
  std::sort(halfEdges.begin(), halfEdges.end());
  return halfEdges;
}

// The corner after `corner` in its triangle.
std::uint32_t nextCorner(std::uint32_t corner) { return corner - corner % 3 + (corner % 3 + 1) % 3; }

// Union-find with path halving; the sets are small integers.
class DisjointSets {
 public:
  explicit DisjointSets(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), std::uint32_t{0}); }
  std::uint32_t find(std::uint32_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void join(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<std::uint32_t> parent_;
};

// The weld's ids of positions: open addressing over ids into the mesh's own vertex list.
// Exactly equal positions only, as bits, through double (exact for assimp's float) and
// + 0.0, which makes -0 and +0 one position.
class PositionIndex {
 public:
  PositionIndex(std::vector<Vec3>& vertices, std::size_t expected) : vertices_(vertices) { rehash(expected); }

  Index idOf(const aiVector3D& p) {
    const Vec3 q{double(p.x) + 0.0, double(p.y) + 0.0, double(p.z) + 0.0};
    if (2 * (vertices_.size() + 1) > slots_.size()) rehash(2 * vertices_.size());
    for (std::size_t s = slotOf(q);; s = (s + 1) & (slots_.size() - 1)) {
      if (slots_[s] == kNoVertex) {
        slots_[s] = Index(vertices_.size());
        vertices_.push_back(q);
        return slots_[s];
      }
      if (same(vertices_[slots_[s]], q)) return slots_[s];
    }
  }

 private:
  static std::array<std::uint64_t, 3> bits(const Vec3& p) {
    return {std::bit_cast<std::uint64_t>(p[0]), std::bit_cast<std::uint64_t>(p[1]), std::bit_cast<std::uint64_t>(p[2])};
  }
  static bool same(const Vec3& a, const Vec3& b) { return bits(a) == bits(b); }  // NaN too, bit for bit
  std::size_t slotOf(const Vec3& p) const {
    std::uint64_t h = 0;
    for (const std::uint64_t b : bits(p)) {
      h = (h ^ b) * 0x9E3779B97F4A7C15ull;
      h ^= h >> 29;
    }
    return std::size_t(h) & (slots_.size() - 1);
  }
  void rehash(std::size_t count) {
    std::size_t size = 1024;
    while (size < 2 * count + 2) size *= 2;
    slots_.assign(size, kNoVertex);
    for (Index id = 0; id < vertices_.size(); ++id) {
      std::size_t s = slotOf(vertices_[id]);
      while (slots_[s] != kNoVertex) s = (s + 1) & (size - 1);
      slots_[s] = id;
    }
  }

  std::vector<Vec3>& vertices_;
  std::vector<Index> slots_;  // kNoVertex: empty
};

// How many vertices of a mesh differ in position or in some other attribute: the vertices
// as the file stores them (an OBJ's "v" lines with their uv and normal combinations, an
// STL's face corners, each with its face's normal), where a reader may have given every face
// corner its own copy. This is what assimp's JoinIdenticalVertices would leave, counted
// without paying for that step (seconds on a million STL corners). `position`: the weld's
// id of each vertex's position.
std::size_t distinctVertices(const aiMesh& in, const std::vector<Index>& position, std::vector<std::uint32_t>& stamp, std::uint32_t pass) {
  std::vector<std::pair<const unsigned char*, std::size_t>> attributes;  // array, bytes per vertex
  const auto add = [&](const void* array, std::size_t bytes) {
    if (array != nullptr) attributes.emplace_back(static_cast<const unsigned char*>(array), bytes);
  };
  add(in.mNormals, sizeof(aiVector3D));
  add(in.mTangents, sizeof(aiVector3D));
  add(in.mBitangents, sizeof(aiVector3D));
  for (unsigned c = 0; c < AI_MAX_NUMBER_OF_TEXTURECOORDS; ++c) add(in.mTextureCoords[c], sizeof(aiVector3D));
  for (unsigned c = 0; c < AI_MAX_NUMBER_OF_COLOR_SETS; ++c) add(in.mColors[c], sizeof(aiColor4D));
  const unsigned n = in.mNumVertices;
  if (attributes.empty()) {  // positions alone: count each weld id once per pass
    std::size_t count = 0;
    for (unsigned i = 0; i < n; ++i) {
      if (stamp[position[i]] != pass) {
        stamp[position[i]] = pass;
        ++count;
      }
    }
    return count;
  }
  const auto compare = [&](unsigned a, unsigned b) {
    if (position[a] != position[b]) return position[a] < position[b] ? -1 : 1;
    for (const auto& [array, bytes] : attributes) {
      if (const int c = std::memcmp(array + a * bytes, array + b * bytes, bytes)) return c;
    }
    return 0;
  };
  std::vector<unsigned> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](unsigned a, unsigned b) { return compare(a, b) < 0; });
  std::size_t count = n > 0 ? 1 : 0;
  for (unsigned k = 1; k < n; ++k) count += compare(order[k - 1], order[k]) != 0;
  return count;
}

// Every mesh the scene's nodes place, moved by its node's transform (as assimp's
// PreTransformVertices does, in float), as one mesh: vertices at exactly the same position
// joined, points and lines left out. Indices a mesh does not have become kNoVertex, which the
// validation names. Meshes no node places are not part of the scene.
class Welder {
 public:
  Welder(const aiScene& scene, const std::string& name) : scene_(scene), name_(name), ids_(mesh_.vertices, expectedVertices(scene)) {}

  SurfaceMesh weld(std::size_t& verticesRead) {
    if (scene_.mRootNode != nullptr) visit(*scene_.mRootNode, aiMatrix4x4(), 0);
    verticesRead = verticesRead_;
    return std::move(mesh_);
  }
  /// Per triangle of the welded mesh, the vertex each corner was in the file as the reader gave
  /// it (a number over all the meshes placed; kNoVertex where the index was out of range). A
  /// reader of an indexed format (OFF, PLY, glTF, ...) gives each file vertex once; one that
  /// expands faces (OBJ, STL) gives each corner its own.
  std::vector<Triangle> takeSources() { return std::move(sources_); }

 private:
  static std::size_t expectedVertices(const aiScene& scene) {
    std::size_t count = 0;
    for (unsigned m = 0; m < scene.mNumMeshes; ++m) count += scene.mMeshes[m] != nullptr ? scene.mMeshes[m]->mNumVertices : 0;
    return count;
  }

  void visit(const aiNode& node, const aiMatrix4x4& parent, int depth) {
    if (depth > 1000) throw MeshError(name_ + ": cannot read: nodes nested more than 1000 deep");
    const aiMatrix4x4 world = parent * node.mTransformation;
    for (unsigned i = 0; i < node.mNumMeshes; ++i) {
      if (node.mMeshes[i] < scene_.mNumMeshes && scene_.mMeshes[node.mMeshes[i]] != nullptr) add(*scene_.mMeshes[node.mMeshes[i]], world);
    }
    for (unsigned i = 0; i < node.mNumChildren; ++i) visit(*node.mChildren[i], world, depth + 1);
  }

  void add(const aiMesh& in, const aiMatrix4x4& world) {
    if (mesh_.vertices.size() + in.mNumVertices >= kNoVertex) {
      throw MeshError(name_ + ": more than " + std::to_string(kNoVertex - 1) + " vertices, more than this program takes");
    }
    // IMPORTANT: not IsIdentity(), which takes anything within 0.01 for the identity (and so
    // does PreTransformVertices): a node moved by 5 mm in metres would stay where it was.
    const bool moved = !(world == aiMatrix4x4());
    local_.resize(in.mNumVertices);
    for (unsigned i = 0; i < in.mNumVertices; ++i) local_[i] = ids_.idOf(moved ? world * in.mVertices[i] : in.mVertices[i]);
    stamp_.resize(mesh_.vertices.size(), 0);
    verticesRead_ += distinctVertices(in, local_, stamp_, ++pass_);
    for (unsigned f = 0; f < in.mNumFaces; ++f) {
      const aiFace& face = in.mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines: not part of a surface
      Triangle t{}, source{};
      for (unsigned k = 0; k < 3; ++k) {
        const bool inRange = face.mIndices[k] < in.mNumVertices;
        t[k] = inRange ? local_[face.mIndices[k]] : kNoVertex;
        source[k] = inRange ? Index(sourceBase_ + face.mIndices[k]) : kNoVertex;
      }
      mesh_.triangles.push_back(t);
      sources_.push_back(source);
    }
    sourceBase_ += in.mNumVertices;
  }

  const aiScene& scene_;
  const std::string& name_;
  SurfaceMesh mesh_;
  PositionIndex ids_;
  std::vector<Index> local_;          // weld id of each vertex of the mesh being added
  std::vector<std::uint32_t> stamp_;  // per weld id: the last pass that counted it
  std::uint32_t pass_ = 0;
  std::size_t verticesRead_ = 0;
  std::vector<Triangle> sources_;
  std::size_t sourceBase_ = 0;  // the first source number of the mesh being added
};

// The weld by position, undone where the file keeps vertices apart: each triangle corner of
// `welded` is a vertex of its own, and corners are joined again where they are one vertex by
// the file's connectivity: where the reader gave them one vertex (`sources`), and across each
// edge of the welded mesh that has exactly two triangles turning opposite ways (the corners at
// either end, as the fans of a manifold are joined). Corners that are one position but meet
// across no such edge and no shared vertex stay apart: touching parts, pinched scans, the
// coincident distinct vertices of a closed surface. Positions come from `welded`.
SurfaceMesh keepConnectivity(const SurfaceMesh& welded, const std::vector<Triangle>& sources) {
  const std::size_t faceCount = welded.triangles.size();
  DisjointSets corners(3 * faceCount);
  std::vector<std::uint32_t> firstCornerOf;  // per source vertex, one corner that uses it
  for (std::uint32_t c = 0; c < 3 * faceCount; ++c) {
    const Index source = sources[c / 3][c % 3];
    if (source == kNoVertex) continue;
    if (source >= firstCornerOf.size()) firstCornerOf.resize(std::size_t(source) + 1, std::numeric_limits<std::uint32_t>::max());
    if (firstCornerOf[source] == std::numeric_limits<std::uint32_t>::max()) {
      firstCornerOf[source] = c;
    } else {
      corners.join(firstCornerOf[source], c);
    }
  }
  const auto halfEdges = sortedHalfEdges(welded.triangles);
  const auto startsAt = [&](std::uint32_t c) { return welded.triangles[c / 3][c % 3]; };
  for (std::size_t i = 0; i < halfEdges.size();) {
    std::size_t j = i + 1;
    while (j < halfEdges.size() && halfEdges[j].first == halfEdges[i].first) ++j;
    if (j - i == 2) {
      const std::uint32_t a = halfEdges[i].second, b = halfEdges[i + 1].second;
      if (startsAt(a) != startsAt(b)) {  // a runs u -> v, b runs v -> u
        corners.join(a, nextCorner(b));
        corners.join(nextCorner(a), b);
      }
    }
    i = j;
  }
  SurfaceMesh kept;
  std::vector<Index> vertexOf(3 * faceCount, kNoVertex);  // per root corner
  kept.triangles.resize(faceCount);
  for (std::uint32_t c = 0; c < 3 * faceCount; ++c) {
    const Index w = startsAt(c);
    Index& v = vertexOf[corners.find(c)];
    if (w >= welded.vertices.size()) {
      kept.triangles[c / 3][c % 3] = kNoVertex;  // the validation names it
      continue;
    }
    if (v == kNoVertex) {
      v = Index(kept.vertices.size());
      kept.vertices.push_back(welded.vertices[w]);
    }
    kept.triangles[c / 3][c % 3] = v;
  }
  return kept;
}

// Whether a fault of the weld by position may be the weld's own doing: vertices the file keeps
// apart made one.
bool weldMayHaveJoined(const std::string& fault) {
  return fault.ends_with("non-manifold edge") || fault.ends_with("non-manifold edges") || fault.ends_with("non-manifold vertex") ||
         fault.ends_with("non-manifold vertices");
}

// STL stores each face's corners and nothing of which are one vertex: only the weld can say.
bool hasExtension(const std::filesystem::path& path, std::string_view wanted) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return extension == wanted;
}

bool carriesConnectivity(const std::filesystem::path& path) { return !hasExtension(path, ".stl"); }

// What the reader's process hands back: the mesh welded by position, each welded triangle's
// corners as the file numbered them, and the counts read.
struct ReadMesh {
  SurfaceMesh welded;
  std::vector<Triangle> sources;
  std::size_t verticesRead = 0, facesRead = 0;
};

// One line: assimp's messages sometimes end in (or hold) a newline.
std::string oneLine(std::string text) {
  std::replace(text.begin(), text.end(), '\n', ' ');
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

// What assimp would read past the end of or loop on (file_checks.hpp): checked before it reads,
// in the reader's process, so that the program's own holds nothing of the file.
void checkBeforeTheReader(const std::string& name) {
  const std::filesystem::path path = name;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MeshError(name + ": cannot read: cannot open the file");
  std::string head(detail::kMaxPlyHeaderBytes, '\0');
  in.read(head.data(), std::streamsize(head.size()));
  head.resize(std::size_t(in.gcount()));
  std::optional<std::string> problem;
  if (detail::looksLikePly(head) || hasExtension(path, ".ply")) {
    std::error_code ec;
    const std::uint64_t size = std::filesystem::file_size(path, ec);
    if (head.size() < size) {  // the body is checked too: the whole file
      in.clear();
      in.seekg(0);
      head.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    problem = detail::plyFault(head, size);
  } else if (detail::looksLikeOff(head) || hasExtension(path, ".off")) {
    // The whole file: an OFF is text, small beside the meshes it makes.
    in.clear();
    in.seekg(0);
    problem = detail::offFault(std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()));
  }
  if (problem) throw MeshError(name + ": cannot read: " + *problem);
}

ReadMesh readAndWeld(const std::string& name) {
  checkBeforeTheReader(name);
  Assimp::Importer importer;
  // Read the file as it is, to count its faces before triangulation, then triangulate in
  // place. Nothing that drops faces (FindDegenerates, FindInvalidData): removal is ours,
  // counted and reported. Joining and the nodes' transforms are the Welder's.
  if (importer.ReadFile(name, 0) == nullptr) throw MeshError(name + ": cannot read: " + oneLine(importer.GetErrorString()));
  ReadMesh read;
  for (unsigned m = 0; m < importer.GetScene()->mNumMeshes; ++m) {
    aiMesh& mesh = *importer.GetScene()->mMeshes[m];
    read.facesRead += mesh.mNumFaces;
    // Each mesh's primitive types as its faces have them: a reader may flag a mesh as holding
    // polygons when none has more than three corners (assimp 5.2.5's OFF reader, on face lines
    // it cannot parse), and the triangulation then ends the process on an assertion
    // (TriangulateProcess.cpp:238, found by fuzz_mesh_file). The importer's scene is its own to
    // change until post-processing, as its own steps do.
    // A face without corners is what a reader leaves of face lines it could not read (OFF):
    // refused here, before the triangulation asserts on it too.
    unsigned types = 0;
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const unsigned corners = mesh.mFaces[f].mNumIndices;
      if (corners == 0 || mesh.mFaces[f].mIndices == nullptr) {
        throw MeshError(name + ": cannot read: face " + std::to_string(f) + " of " + std::to_string(mesh.mNumFaces) +
                        " has no corners (the file is cut short or malformed)");
      }
      // A polygon's index past the vertices: the triangulation would read past them (a
      // segmentation fault on a binary PLY, fuzz_mesh_file's finding). A triangle's is left to
      // the weld and the validation, which count them.
      for (unsigned c = 0; corners > 3 && c < corners; ++c) {
        if (mesh.mFaces[f].mIndices[c] >= mesh.mNumVertices) {
          throw MeshError(name + ": cannot read: face " + std::to_string(f) + " names vertex " +
                          std::to_string(mesh.mFaces[f].mIndices[c]) + ", and there are " + std::to_string(mesh.mNumVertices));
        }
      }
      if (corners == 1) types |= aiPrimitiveType_POINT;
      if (corners == 2) types |= aiPrimitiveType_LINE;
      if (corners == 3) types |= aiPrimitiveType_TRIANGLE;
      if (corners > 3) types |= aiPrimitiveType_POLYGON;
    }
    mesh.mPrimitiveTypes = types;
  }
  const aiScene* scene = importer.ApplyPostProcessing(aiProcess_Triangulate);
  if (scene == nullptr) throw MeshError(name + ": cannot read: " + oneLine(importer.GetErrorString()));
  // By position: many files give each face its own normals or uvs, or each part its own copy
  // of the vertices on a seam, and STL stores every face's corners. Where that makes the
  // surface non-manifold, the file may have kept two vertices apart that share a position: a
  // format with connectivity then keeps them apart (they are counted in the report).
  Welder welder(*scene, name);
  read.welded = welder.weld(read.verticesRead);
  read.sources = welder.takeSources();
  return read;
}

// ReadMesh as bytes and back, between the reader's process and ours (one program, one
// machine: native byte order). Counts first, then the arrays.
template <class T>
void append(std::vector<char>& out, const T* data, std::size_t count) {
  const std::size_t at = out.size(), size = count * sizeof(T);
  out.resize(at + size);
  if (size > 0) std::memcpy(out.data() + at, data, size);
}

std::vector<char> encode(const ReadMesh& read) {
  const std::uint64_t counts[4] = {read.verticesRead, read.facesRead, read.welded.vertices.size(), read.welded.triangles.size()};
  std::vector<char> out;
  append(out, counts, 4);
  append(out, read.welded.vertices.data(), read.welded.vertices.size());
  append(out, read.welded.triangles.data(), read.welded.triangles.size());
  append(out, read.sources.data(), read.sources.size());
  return out;
}

std::optional<ReadMesh> decode(const std::vector<char>& bytes) {
  std::uint64_t counts[4];
  if (bytes.size() < sizeof counts) return std::nullopt;
  std::memcpy(counts, bytes.data(), sizeof counts);
  const std::uint64_t vertices = counts[2], triangles = counts[3];
  if (vertices > bytes.size() / sizeof(Vec3) || triangles > bytes.size() / (2 * sizeof(Triangle))) return std::nullopt;
  if (bytes.size() != sizeof counts + vertices * sizeof(Vec3) + 2 * triangles * sizeof(Triangle)) return std::nullopt;
  ReadMesh read;
  read.verticesRead = counts[0];
  read.facesRead = counts[1];
  read.welded.vertices.resize(vertices);
  read.welded.triangles.resize(triangles);
  read.sources.resize(triangles);
  const char* p = bytes.data() + sizeof counts;
  const auto take = [&](void* to, std::size_t size) {
    if (size > 0) std::memcpy(to, p, size);  // an empty vector's data() may be null
    p += size;
  };
  take(read.welded.vertices.data(), vertices * sizeof(Vec3));
  take(read.welded.triangles.data(), triangles * sizeof(Triangle));
  take(read.sources.data(), triangles * sizeof(Triangle));
  return read;
}

// The reader in a process of its own, where a crash, a hang or a runaway allocation in
// assimp ends in a MeshError instead of taking the program down.
ReadMesh readContained(const std::string& name, const ImportLimits& limits) {
  ChildLimits child;
  child.seconds = limits.seconds;
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  child.memoryBytes = limits.memoryBytes;  // ASan and TSan reserve terabytes of shadow memory up front
#endif
  auto answer = runContained([&] { return encode(readAndWeld(name)); }, child);
  if (auto* failure = std::get_if<ChildFailure>(&answer)) throw MeshError(name + ": cannot read: " + failure->reason);
  if (auto* message = std::get_if<std::string>(&answer)) {
    // A MeshError names the file already; anything else is the reader's own failure.
    if (message->starts_with(name + ": ")) throw MeshError(oneLine(*message));
    throw MeshError(name + ": cannot read: " + oneLine(*message));
  }
  auto read = decode(std::get<std::vector<char>>(answer));
  if (!read) throw MeshError(name + ": cannot read: the reader's answer does not add up");
  return std::move(*read);
}

}  // namespace

ImportedMesh importMesh(const std::filesystem::path& path, const ImportLimits& limits) {
  const std::string name = path.string();
  const auto fault = [&](const std::string& what) { return MeshError(name + ": " + what); };
  if (!(limits.seconds > 0)) throw std::invalid_argument("import limits: seconds must be positive");
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) throw fault("no such file");
  if (!std::filesystem::is_regular_file(status)) throw fault("cannot read: not a regular file");

  ReadMesh read = limits.contained ? readContained(name, limits) : readAndWeld(name);
  ImportedMesh result;
  result.report.verticesRead = read.verticesRead;
  result.report.facesRead = read.facesRead;
  result.mesh = std::move(read.welded);
  const std::vector<Triangle> sources = std::move(read.sources);
  if (result.mesh.triangles.empty()) throw fault("no triangles");
  SurfaceMesh welded = result.mesh;
  result.report.mergedVertices = result.report.verticesRead - welded.vertices.size();
  result.report.degenerateRemoved = removeDegenerateTriangles(result.mesh);
  if (result.mesh.triangles.empty()) {
    throw fault("zero-area surface: all " + std::to_string(result.report.degenerateRemoved) + " triangles are degenerate");
  }
  if (const auto problem = closedGenusZeroFault(result.mesh)) {
    if (!weldMayHaveJoined(*problem) || !carriesConnectivity(path)) throw fault(*problem);
    SurfaceMesh kept = keepConnectivity(welded, sources);
    const std::size_t keptVertices = kept.vertices.size();
    const std::size_t degenerate = removeDegenerateTriangles(kept);
    if (closedGenusZeroFault(kept)) throw fault(*problem);  // the weld's fault says more than the split's
    std::vector<char> used(welded.vertices.size(), 0);  // a reader's points and lines have weld ids too
    for (const Triangle& t : welded.triangles)
      for (const Index v : t)
        if (v < used.size()) used[v] = 1;
    result.report.coincidentVertices = keptVertices - std::size_t(std::count(used.begin(), used.end(), 1));
    result.report.verticesRead += result.report.coincidentVertices;  // read as one position, kept as the file's vertices
    result.report.mergedVertices = result.report.verticesRead - keptVertices;
    result.report.degenerateRemoved = degenerate;
    result.mesh = std::move(kept);
  }
  // Consistently oriented and closed, so the enclosed volume's sign says which way all the
  // faces point: turn an inside-out file outward, as every later stage expects.
  double volume = 0;
  for (const Triangle& t : result.mesh.triangles) {
    const Vec3 c = cross(result.mesh.vertices[t[1]], result.mesh.vertices[t[2]]);
    const Vec3& a = result.mesh.vertices[t[0]];
    volume += a[0] * c[0] + a[1] * c[1] + a[2] * c[2];
  }
  if (volume < 0) {
    for (Triangle& t : result.mesh.triangles) std::swap(t[1], t[2]);
    result.report.reoriented = true;
  }
  return result;
}

std::size_t removeDegenerateTriangles(SurfaceMesh& mesh) {
  const std::size_t n = mesh.vertices.size();
  const auto degenerate = [&](const Triangle& t) {
    if (t[0] >= n || t[1] >= n || t[2] >= n) return false;  // not ours to judge: the validation names it
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) return true;
    const Vec3 c = cross(mesh.vertices[t[1]] - mesh.vertices[t[0]], mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    return c[0] == 0 && c[1] == 0 && c[2] == 0;  // exactly; NaN is not zero area
  };
  const auto kept = std::remove_if(mesh.triangles.begin(), mesh.triangles.end(), degenerate);
  const std::size_t removed = std::size_t(mesh.triangles.end() - kept);
  mesh.triangles.erase(kept, mesh.triangles.end());

  // Compact: vertices keep their order, those no triangle uses go.
  std::vector<Index> renumbered(n, kNoVertex);
  for (const Triangle& t : mesh.triangles)
    for (const Index v : t)
      if (v < n) renumbered[v] = 0;
  Index next = 0;
  const bool withNormals = mesh.normals.size() == n;
  for (std::size_t v = 0; v < n; ++v) {
    if (renumbered[v] == kNoVertex) continue;
    renumbered[v] = next;
    mesh.vertices[next] = mesh.vertices[v];
    if (withNormals) mesh.normals[next] = mesh.normals[v];
    ++next;
  }
  mesh.vertices.resize(next);
  if (withNormals) mesh.normals.resize(next);
  for (Triangle& t : mesh.triangles)
    for (Index& v : t) v = v < n ? renumbered[v] : kNoVertex;
  return removed;
}

std::optional<std::string> closedGenusZeroFault(const SurfaceMesh& mesh) {
  const std::size_t vertexCount = mesh.vertices.size();
  const std::size_t faceCount = mesh.triangles.size();
  if (vertexCount < 4) return counted(vertexCount, "vertex", "vertices") + ": a closed surface needs at least 4";
  if (vertexCount >= kNoVertex || faceCount >= kNoVertex / 3) return std::to_string(faceCount) + " triangles are more than this program takes";

  const std::size_t nonFinite = std::size_t(std::count_if(mesh.vertices.begin(), mesh.vertices.end(), [](const Vec3& p) {
    return !std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]);
  }));
  if (nonFinite > 0) return "non-finite coordinates at " + counted(nonFinite, "vertex", "vertices");

  std::size_t outOfRange = 0, repeated = 0;
  std::vector<char> used(vertexCount, 0);
  for (const Triangle& t : mesh.triangles) {
    if (t[0] >= vertexCount || t[1] >= vertexCount || t[2] >= vertexCount) {
      ++outOfRange;
      continue;
    }
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) ++repeated;
    for (const Index v : t) used[v] = 1;
  }
  if (outOfRange > 0) return "vertex index out of range (" + std::to_string(vertexCount) + " vertices) in " + counted(outOfRange, "triangle", "triangles");
  if (repeated > 0) return counted(repeated, "triangle repeats a vertex", "triangles repeat a vertex");
  const std::size_t unused = std::size_t(std::count(used.begin(), used.end(), 0));
  if (unused > 0) return counted(unused, "vertex", "vertices") + " in no triangle";

  double area = 0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3& a = mesh.vertices[t[0]];
    area += norm(cross(mesh.vertices[t[1]] - a, mesh.vertices[t[2]] - a));
  }
  if (!(area > 0)) return std::string("zero-area surface");

  const auto halfEdges = sortedHalfEdges(mesh.triangles);
  const auto startsAt = [&](std::uint32_t corner) { return mesh.triangles[corner / 3][corner % 3]; };

  std::size_t edges = 0, boundary = 0, nonManifold = 0, inconsistent = 0;
  DisjointSets fans(3 * faceCount);  // corners joined across the edges they share: one set per fan
  for (std::size_t i = 0; i < halfEdges.size();) {
    std::size_t j = i + 1;
    while (j < halfEdges.size() && halfEdges[j].first == halfEdges[i].first) ++j;
    ++edges;
    if (j - i == 1) {
      ++boundary;
    } else if (j - i > 2) {
      ++nonManifold;
    } else {
      const std::uint32_t a = halfEdges[i].second, b = halfEdges[i + 1].second;
      if (startsAt(a) == startsAt(b)) {
        ++inconsistent;
      } else {  // a runs u -> v, b runs v -> u
        fans.join(a, nextCorner(b));
        fans.join(nextCorner(a), b);
      }
    }
    i = j;
  }
  if (boundary > 0) return "open surface: " + counted(boundary, "boundary edge", "boundary edges");
  if (nonManifold > 0) return counted(nonManifold, "non-manifold edge", "non-manifold edges");
  if (inconsistent > 0) return "inconsistent orientation: " + counted(inconsistent, "edge", "edges");

  std::vector<std::uint32_t> fanCount(vertexCount, 0);
  for (std::uint32_t corner = 0; corner < 3 * faceCount; ++corner)
    if (fans.find(corner) == corner) ++fanCount[startsAt(corner)];
  const std::size_t pinched = std::size_t(std::count_if(fanCount.begin(), fanCount.end(), [](std::uint32_t c) { return c > 1; }));
  if (pinched > 0) return counted(pinched, "non-manifold vertex", "non-manifold vertices");

  DisjointSets parts(vertexCount);
  for (const Triangle& t : mesh.triangles) {
    parts.join(t[0], t[1]);
    parts.join(t[1], t[2]);
  }
  std::size_t components = 0;
  for (std::uint32_t v = 0; v < vertexCount; ++v)
    if (parts.find(v) == v) ++components;
  if (components > 1) return counted(components, "connected component", "connected components");

  // A closed orientable connected surface: V - E + F = 2 - 2 g.
  const long long euler = (long long)vertexCount - (long long)edges + (long long)faceCount;
  if (euler != 2) {
    if (euler < 2 && (2 - euler) % 2 == 0) return "genus " + std::to_string((2 - euler) / 2);
    return "Euler characteristic " + std::to_string(euler);  // not reachable for a closed manifold
  }
  return std::nullopt;
}

}  // namespace membrane::remesh
