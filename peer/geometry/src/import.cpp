#include "membrane/geometry/import.hpp"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <system_error>
#include <unordered_map>
#include <utility>
#include <vector>

namespace membrane::geometry {
namespace {

using protocol::Triangle;
using Index = protocol::DistinctId;
constexpr Index kNoVertex = std::numeric_limits<Index>::max();  // an index no mesh has

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

// "1 boundary edge", "37 boundary edges".
std::string counted(std::size_t n, const char* one, const char* many) { return std::to_string(n) + " " + (n == 1 ? one : many); }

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

// A position as its exact bits: the weld joins only vertices at exactly the same point.
// Through double (exact for assimp's float) and + 0.0, which makes -0 and +0 one position.
struct PositionKey {
  std::array<std::uint64_t, 3> bits;
  bool operator==(const PositionKey&) const = default;
};
struct PositionKeyHash {
  std::size_t operator()(const PositionKey& k) const {
    std::uint64_t h = 0x9E3779B97F4A7C15ull;
    for (const std::uint64_t b : k.bits) {
      h ^= b + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
      h *= 0xBF58476D1CE4E5B9ull;
      h ^= h >> 31;
    }
    return std::size_t(h);
  }
};
PositionKey keyOf(const aiVector3D& p) {
  return {{std::bit_cast<std::uint64_t>(double(p.x) + 0.0), std::bit_cast<std::uint64_t>(double(p.y) + 0.0),
           std::bit_cast<std::uint64_t>(double(p.z) + 0.0)}};
}

// Every mesh of the (pre-transformed) scene as one mesh, vertices at the same position
// joined, points and lines left out. Indices a mesh does not have become kNoVertex, which
// the validation names.
SurfaceMesh weld(const aiScene& scene, const std::string& name, std::size_t& verticesIn) {
  verticesIn = 0;
  std::size_t faces = 0;
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    verticesIn += scene.mMeshes[m]->mNumVertices;
    faces += scene.mMeshes[m]->mNumFaces;
  }
  if (verticesIn >= kNoVertex) throw MeshError(name + ": " + std::to_string(verticesIn) + " vertices are more than this program takes");
  SurfaceMesh mesh;
  mesh.triangles.reserve(faces);
  std::unordered_map<PositionKey, Index, PositionKeyHash> ids;
  ids.reserve(verticesIn);
  std::vector<Index> local;
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh& in = *scene.mMeshes[m];
    local.resize(in.mNumVertices);
    for (unsigned i = 0; i < in.mNumVertices; ++i) {
      const aiVector3D& p = in.mVertices[i];
      const auto [it, inserted] = ids.try_emplace(keyOf(p), Index(mesh.vertices.size()));
      if (inserted) mesh.vertices.push_back({double(p.x), double(p.y), double(p.z)});
      local[i] = it->second;
    }
    for (unsigned f = 0; f < in.mNumFaces; ++f) {
      const aiFace& face = in.mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines: not part of a surface
      Triangle t{};
      for (unsigned k = 0; k < 3; ++k) t[k] = face.mIndices[k] < in.mNumVertices ? local[face.mIndices[k]] : kNoVertex;
      mesh.triangles.push_back(t);
    }
  }
  return mesh;
}

}  // namespace

ImportedMesh importMesh(const std::filesystem::path& path) {
  const std::string name = path.string();
  const auto fault = [&](const std::string& what) { return MeshError(name + ": " + what); };
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) throw fault("no such file");
  if (!std::filesystem::is_regular_file(status)) throw fault("cannot read: not a regular file");

  Assimp::Importer importer;
  // Read the file as it is first, to count its faces before triangulation; then triangulate,
  // join identical vertices and apply the nodes' transforms, in place. Nothing that drops
  // faces (FindDegenerates, FindInvalidData): removal is ours, counted and reported.
  if (importer.ReadFile(name, 0) == nullptr) throw fault(std::string("cannot read: ") + importer.GetErrorString());
  ImportedMesh result;
  for (unsigned m = 0; m < importer.GetScene()->mNumMeshes; ++m) result.report.facesRead += importer.GetScene()->mMeshes[m]->mNumFaces;
  const aiScene* scene = importer.ApplyPostProcessing(aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices);
  if (scene == nullptr) throw fault(std::string("cannot read: ") + importer.GetErrorString());

  // JoinIdenticalVertices joins only vertices whose every attribute agrees, and many files
  // give each face its own normals or uvs: weld by position alone.
  result.mesh = weld(*scene, name, result.report.verticesRead);
  result.report.mergedVertices = result.report.verticesRead - result.mesh.vertices.size();
  if (result.mesh.triangles.empty()) throw fault("no triangles");
  result.report.degenerateRemoved = removeDegenerateTriangles(result.mesh);
  if (const auto problem = closedGenusZeroFault(result.mesh)) throw fault(*problem);
  return result;
}

std::size_t removeDegenerateTriangles(SurfaceMesh& mesh) {
  const std::size_t n = mesh.vertices.size();
  const auto degenerate = [&](const Triangle& t) {
    if (t[0] >= n || t[1] >= n || t[2] >= n) return false;  // not ours to judge: the validation names it
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) return true;
    const Vec3 c = cross(sub(mesh.vertices[t[1]], mesh.vertices[t[0]]), sub(mesh.vertices[t[2]], mesh.vertices[t[0]]));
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
    area += norm(cross(sub(mesh.vertices[t[1]], a), sub(mesh.vertices[t[2]], a)));
  }
  if (!(area > 0)) return std::string("zero-area surface");

  // Undirected edges as sorted keys (smaller << 32 | larger), each with the corner it starts
  // at (3 f + k: the edge runs from triangle f's corner k to corner k + 1).
  std::vector<std::pair<std::uint64_t, std::uint32_t>> halfEdges;
  halfEdges.reserve(3 * faceCount);
  for (std::size_t f = 0; f < faceCount; ++f) {
    const Triangle& t = mesh.triangles[f];
    for (std::size_t k = 0; k < 3; ++k) {
      const Index from = t[k], to = t[(k + 1) % 3];
      halfEdges.emplace_back((std::uint64_t(std::min(from, to)) << 32) | std::max(from, to), std::uint32_t(3 * f + k));
    }
  }
  std::sort(halfEdges.begin(), halfEdges.end());
  const auto startsAt = [&](std::uint32_t corner) { return mesh.triangles[corner / 3][corner % 3]; };
  const auto nextCorner = [](std::uint32_t corner) { return corner - corner % 3 + (corner % 3 + 1) % 3; };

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

}  // namespace membrane::geometry
