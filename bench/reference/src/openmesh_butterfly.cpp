#include "membrane/reference/openmesh_butterfly.hpp"

// OpenMesh's VectorT leaves its components uninitialised by design, and PropertyT::push_back()
// copies one such T(); with the sanitizers' instrumentation GCC 12 then sees a
// maybe-uninitialized read inside the standard library. The value is always overwritten
// (every property element is assigned before use), so the warning is OpenMesh's, not ours.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/ModifiedButterFlyT.hh>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>

namespace membrane::reference {
namespace {

using protocol::DistinctId;
using protocol::GridNode;
using protocol::TetraGrid;

// Double precision throughout, so that OpenMesh and our subdivision differ only by rounding.
struct Traits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using Mesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;
using Butterfly = OpenMesh::Subdivider::Uniform::ModifiedButterflyT<Mesh, double>;

std::uint64_t edgeKey(DistinctId a, DistinctId b) {
  if (a > b) std::swap(a, b);
  return (std::uint64_t(a) << 32) | std::uint64_t(b);
}

std::string nodeText(GridNode p) { return "(" + std::to_string(p.r) + ", " + std::to_string(p.c) + ")"; }

}  // namespace

CoarseSource coarseSource(GridNode fine) {
  const int r = fine.r;
  const int c = fine.c;
  const bool oddRow = (r % 2) != 0;
  const bool oddCol = (c % 2) != 0;
  if (!oddRow && !oddCol) return {true, {r / 2, c / 2}, {r / 2, c / 2}};
  if (!oddRow) return {false, {r / 2, (c - 1) / 2}, {r / 2, (c + 1) / 2}};          // along e0
  if (!oddCol) return {false, {(r - 1) / 2, c / 2}, {(r + 1) / 2, c / 2}};          // along e1
  return {false, {(r - 1) / 2, (c + 1) / 2}, {(r + 1) / 2, (c - 1) / 2}};           // along e2
}

std::vector<unsigned char> cornerEdgeMidpoints(int levelFrom) {
  if (levelFrom < protocol::kMinLevel || levelFrom >= protocol::kMaxLevel) {
    throw std::invalid_argument("cornerEdgeMidpoints: level " + std::to_string(levelFrom) +
                                " cannot be subdivided (levels go from " + std::to_string(protocol::kMinLevel) +
                                " to " + std::to_string(protocol::kMaxLevel - 1) + ")");
  }
  const TetraGrid coarse(levelFrom);
  const TetraGrid fine(levelFrom + 1);
  std::vector<bool> isVertex(coarse.distinctNodeCount(), false);
  for (const GridNode v : coarse.tetrahedronVertices()) isVertex[coarse.distinctId(v)] = true;

  std::vector<unsigned char> mask(fine.gridNodeCount(), 0);
  for (std::size_t i = 0; i < mask.size(); ++i) {
    const CoarseSource s = coarseSource(fine.node(i));
    if (!s.isOldNode && (isVertex[coarse.distinctId(s.p)] || isVertex[coarse.distinctId(s.q)])) mask[i] = 1;
  }
  return mask;
}

struct OpenMeshButterfly::Impl {
  TetraGrid grid;
  Mesh base;
  Mesh work;
  bool fresh = false;      // work is an untouched copy of base
  bool hasResult = false;  // work holds one subdivision step of base
  Butterfly butterfly;     // weights computed once

  explicit Impl(int level) : grid(level) {}
};

OpenMeshButterfly::OpenMeshButterfly(const geometry::GridField& positions)
    : impl_(std::make_unique<Impl>(positions.level())) {
  if (positions.components() != 3) {
    throw std::invalid_argument("OpenMeshButterfly: positions need 3 components, this field has " +
                                std::to_string(positions.components()));
  }
  const TetraGrid& grid = impl_->grid;
  Mesh& mesh = impl_->base;
  const std::size_t vertexCount = grid.distinctNodeCount();
  mesh.reserve(vertexCount, grid.edgeCount(), grid.triangleCount());
  std::vector<Mesh::VertexHandle> handles(vertexCount);
  for (std::size_t id = 0; id < vertexCount; ++id) {
    const double* x = positions.at(DistinctId(id));
    handles[id] = mesh.add_vertex(Mesh::Point(x[0], x[1], x[2]));
  }
  const std::vector<protocol::Triangle> triangles = grid.triangles();
  for (std::size_t f = 0; f < triangles.size(); ++f) {
    const protocol::Triangle& t = triangles[f];
    const Mesh::FaceHandle face = mesh.add_face(handles[t[0]], handles[t[1]], handles[t[2]]);
    if (!face.is_valid()) {
      throw std::runtime_error("OpenMeshButterfly: OpenMesh rejected face " + std::to_string(f) + " (" +
                               std::to_string(t[0]) + ", " + std::to_string(t[1]) + ", " + std::to_string(t[2]) +
                               ") of the level-" + std::to_string(grid.level()) + " grid");
    }
  }
}

OpenMeshButterfly::~OpenMeshButterfly() = default;
OpenMeshButterfly::OpenMeshButterfly(OpenMeshButterfly&&) noexcept = default;
OpenMeshButterfly& OpenMeshButterfly::operator=(OpenMeshButterfly&&) noexcept = default;

int OpenMeshButterfly::levelFrom() const { return impl_->grid.level(); }

void OpenMeshButterfly::prepare() {
  impl_->work = impl_->base;
  impl_->fresh = true;
  impl_->hasResult = false;
}

void OpenMeshButterfly::subdivideOnce() {
  if (!impl_->fresh) {
    throw std::logic_error("OpenMeshButterfly::subdivideOnce: call prepare() first; each step runs on a fresh copy");
  }
  impl_->fresh = false;
  Butterfly& butterfly = impl_->butterfly;
  if (!butterfly.attach(impl_->work) || !butterfly(1)) {
    butterfly.detach();
    throw std::runtime_error("OpenMeshButterfly: OpenMesh's ModifiedButterflyT failed");
  }
  butterfly.detach();
  impl_->hasResult = true;
}

bool OpenMeshButterfly::hasResult() const { return impl_->hasResult; }

geometry::GridField OpenMeshButterfly::resultOnGrid() const {
  if (!impl_->hasResult) throw std::logic_error("OpenMeshButterfly::resultOnGrid: no result; call subdivideOnce()");
  const TetraGrid& coarse = impl_->grid;
  const Mesh& base = impl_->base;
  const Mesh& mesh = impl_->work;
  const std::size_t oldCount = base.n_vertices();
  const std::string where = "OpenMeshButterfly (level " + std::to_string(coarse.level()) + " -> " +
                            std::to_string(coarse.level() + 1) + "): ";

  if (mesh.n_vertices() != oldCount + coarse.edgeCount()) {
    throw std::runtime_error(where + "expected " + std::to_string(oldCount + coarse.edgeCount()) +
                             " vertices after one step, OpenMesh has " + std::to_string(mesh.n_vertices()));
  }
  // An interpolating scheme keeps the old vertices; checking them bit for bit also proves
  // that OpenMesh did not renumber them.
  for (std::size_t i = 0; i < oldCount; ++i) {
    const auto v = mesh.vertex_handle(static_cast<unsigned int>(i));
    const auto& now = mesh.point(v);
    const auto& before = base.point(base.vertex_handle(static_cast<unsigned int>(i)));
    if (std::memcmp(now.data(), before.data(), 3 * sizeof(double)) != 0) {
      throw std::runtime_error(where + "old vertex " + std::to_string(i) + " (grid node " +
                               nodeText(coarse.canonicalNode(DistinctId(i))) + ") moved or was renumbered");
    }
  }

  // The new vertex of each old edge: its only two old neighbours are the edge's ends.
  std::unordered_map<std::uint64_t, unsigned int> newVertexOfEdge;
  newVertexOfEdge.reserve(coarse.edgeCount());
  for (std::size_t i = oldCount; i < mesh.n_vertices(); ++i) {
    const auto v = mesh.vertex_handle(static_cast<unsigned int>(i));
    DistinctId ends[2] = {0, 0};
    int oldNeighbours = 0;
    for (const auto w : mesh.vv_range(v)) {
      if (std::size_t(w.idx()) < oldCount) {
        if (oldNeighbours < 2) ends[oldNeighbours] = DistinctId(w.idx());
        ++oldNeighbours;
      }
    }
    if (oldNeighbours != 2) {
      throw std::runtime_error(where + "new vertex " + std::to_string(i) + " has " + std::to_string(oldNeighbours) +
                               " old neighbours instead of 2");
    }
    if (!newVertexOfEdge.emplace(edgeKey(ends[0], ends[1]), static_cast<unsigned int>(i)).second) {
      throw std::runtime_error(where + "old edge (" + std::to_string(ends[0]) + ", " + std::to_string(ends[1]) +
                               ") has more than one new vertex");
    }
  }

  geometry::GridField result(coarse.level() + 1, 3);
  const TetraGrid& fine = result.grid();
  for (std::size_t i = 0; i < fine.gridNodeCount(); ++i) {
    const GridNode node = fine.node(i);
    const CoarseSource s = coarseSource(node);
    unsigned int vertex = 0;
    if (s.isOldNode) {
      vertex = coarse.distinctId(s.p);
    } else {
      const DistinctId a = coarse.distinctId(s.p);
      const DistinctId b = coarse.distinctId(s.q);
      const auto found = newVertexOfEdge.find(edgeKey(a, b));
      if (found == newVertexOfEdge.end()) {
        throw std::runtime_error(where + "no new vertex on the edge " + nodeText(s.p) + " - " + nodeText(s.q) +
                                 " (distinct " + std::to_string(a) + " - " + std::to_string(b) +
                                 ") whose midpoint is grid node " + nodeText(node));
      }
      vertex = found->second;
    }
    const auto& x = mesh.point(mesh.vertex_handle(vertex));
    double* out = result.at(node);
    out[0] = x[0];
    out[1] = x[1];
    out[2] = x[2];
  }
  result.syncDuplicates();
  return result;
}

std::size_t OpenMeshButterfly::baseVertexCount() const { return impl_->base.n_vertices(); }
std::size_t OpenMeshButterfly::baseFaceCount() const { return impl_->base.n_faces(); }
std::size_t OpenMeshButterfly::resultVertexCount() const { return impl_->hasResult ? impl_->work.n_vertices() : 0; }
std::size_t OpenMeshButterfly::resultFaceCount() const { return impl_->hasResult ? impl_->work.n_faces() : 0; }

geometry::GridField openMeshSubdivide(const geometry::GridField& positions) {
  OpenMeshButterfly butterfly(positions);
  butterfly.prepare();
  butterfly.subdivideOnce();
  return butterfly.resultOnGrid();
}

}  // namespace membrane::reference
