#include "membrane/geometry/surface.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>

#include "membrane/geometry/vec3.hpp"

namespace membrane::geometry {
namespace {

using protocol::DistinctId;

double angleBetween(const Vec3& a, const Vec3& b) {
  // atan2 of |a x b| and a.b keeps small angles accurate where acos would not.
  return std::atan2(norm(cross(a, b)), dot(a, b));
}
Vec3 faceNormal(const GridField& f, const protocol::Triangle& t) {
  const Vec3 a = load(f, t[0]);
  return unit(cross(load(f, t[1]) - a, load(f, t[2]) - a));
}

void requirePositions(const GridField& positions, const char* what) {
  if (positions.components() != 3) {
    throw std::invalid_argument(std::string(what) + " needs positions (3 components), got " +
                                std::to_string(positions.components()));
  }
}

}  // namespace

SurfaceMesh toSurfaceMesh(const GridField& positions, bool withNormals) {
  requirePositions(positions, "a surface mesh");
  const auto& grid = positions.grid();
  SurfaceMesh mesh;
  mesh.vertices.resize(grid.distinctNodeCount());
  for (DistinctId id = 0; id < mesh.vertices.size(); ++id) mesh.vertices[id] = load(positions, id);
  mesh.triangles = grid.triangles();
  if (withNormals) {
    const GridField normals = vertexNormals(positions);
    mesh.normals.resize(mesh.vertices.size());
    for (DistinctId id = 0; id < mesh.normals.size(); ++id) mesh.normals[id] = load(normals, id);
  }
  return mesh;
}

GridField vertexNormals(const GridField& positions) {
  requirePositions(positions, "vertex normals");
  const auto& grid = positions.grid();
  GridField normals(positions.level(), 3);
  for (DistinctId id = 0; id < grid.distinctNodeCount(); ++id) {
    const protocol::Neighbours ring = grid.neighbours(id);
    const Vec3 p = load(positions, id);
    Vec3 sum{0, 0, 0};
    for (int i = 0; i < ring.count; ++i) {
      const Vec3 a = load(positions, ring.ids[std::size_t(i)]) - p;
      const Vec3 b = load(positions, ring.ids[std::size_t((i + 1) % ring.count)]) - p;
      const Vec3 c = cross(a, b);  // twice the area of the face (p, a, b), along its normal
      for (int j = 0; j < 3; ++j) sum[std::size_t(j)] += c[std::size_t(j)];
    }
    const double length = norm(sum);
    if (!(length > 0) || !std::isfinite(length)) {
      const auto node = grid.canonicalNode(id);
      throw std::runtime_error("no normal at grid node (" + std::to_string(node.r) + ", " + std::to_string(node.c) +
                               "): its ring of faces has zero or non-finite area");
    }
    double* out = normals.at(grid.canonicalNode(id));
    for (int j = 0; j < 3; ++j) out[j] = sum[std::size_t(j)] / length;
  }
  normals.syncDuplicates();
  return normals;
}

CornerFigures cornerFigures(const GridField& positions) {
  requirePositions(positions, "corner figures");
  const auto& grid = positions.grid();
  CornerFigures figures;
  figures.shortestEdge = std::numeric_limits<double>::infinity();
  figures.shortestCornerEdge = std::numeric_limits<double>::infinity();
  for (DistinctId id = 0; id < grid.distinctNodeCount(); ++id) {
    const protocol::Neighbours ring = grid.neighbours(id);
    for (int i = 0; i < ring.count; ++i) {
      const DistinctId other = ring.ids[std::size_t(i)];
      if (other > id) figures.shortestEdge = std::min(figures.shortestEdge, norm(load(positions, other) - load(positions, id)));
    }
  }
  for (const auto corner : grid.tetrahedronVertices()) {
    const DistinctId v = grid.distinctId(corner);
    const protocol::Neighbours ring = grid.neighbours(v);
    // Faces around v, and across each corner edge (v, ring[i]) the two faces beside it.
    std::array<Vec3, 3> around{};
    for (int i = 0; i < 3; ++i) {
      around[std::size_t(i)] = faceNormal(positions, {v, ring.ids[std::size_t(i)], ring.ids[std::size_t((i + 1) % 3)]});
      figures.shortestCornerEdge = std::min(figures.shortestCornerEdge, norm(load(positions, ring.ids[std::size_t(i)]) - load(positions, v)));
    }
    for (int i = 0; i < 3; ++i)
      figures.maxCornerEdgeAngle = std::max(figures.maxCornerEdgeAngle, angleBetween(around[std::size_t(i)], around[std::size_t((i + 2) % 3)]));
    // Spread: every face touching v or one of its neighbours.
    std::set<DistinctId> patch{v};
    for (int i = 0; i < 3; ++i) patch.insert(ring.ids[std::size_t(i)]);
    std::vector<Vec3> normals;
    for (const DistinctId u : patch) {
      const protocol::Neighbours r = grid.neighbours(u);
      for (int i = 0; i < r.count; ++i) normals.push_back(faceNormal(positions, {u, r.ids[std::size_t(i)], r.ids[std::size_t((i + 1) % r.count)]}));
    }
    for (std::size_t i = 0; i < normals.size(); ++i)
      for (std::size_t j = i + 1; j < normals.size(); ++j)
        figures.maxCornerSpread = std::max(figures.maxCornerSpread, angleBetween(normals[i], normals[j]));
  }
  return figures;
}

double signedVolume(const GridField& positions) {
  requirePositions(positions, "a volume");
  const auto& grid = positions.grid();
  double volume = 0;
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    const auto t = grid.triangle(f);
    volume += dot(load(positions, t[0]), cross(load(positions, t[1]), load(positions, t[2])));
  }
  return volume / 6.0;
}

GridField displacedAlongNormals(const GridField& rest, const GridField& normals, std::span<const double> x) {
  const protocol::TetraGrid& grid = rest.grid();
  if (rest.components() != 3 || normals.components() != 3 || normals.level() != rest.level() || x.size() != grid.distinctNodeCount()) {
    throw std::invalid_argument("displacedAlongNormals: rest and normals need 3 components on one grid, x one value per distinct node");
  }
  GridField out = rest;
  for (std::size_t index = 0; index < grid.gridNodeCount(); ++index) {
    const auto node = grid.node(index);
    const double d = x[grid.distinctId(node)];
    double* p = out.at(node);
    const double* n = normals.at(node);
    for (int k = 0; k < 3; ++k) p[k] += d * n[k];
  }
  return out;
}

}  // namespace membrane::geometry
