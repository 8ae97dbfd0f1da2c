#include "membrane/remesh/sphere_lookup.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "membrane/geometry/vec3.hpp"

namespace membrane::remesh {

using namespace geometry;  // grid fields, meshes and Vec3 arithmetic

// Point location by walking: from a start triangle, cross the edge that the query point lies
// beyond until the point is inside all three edge planes. The start is the last hit (grid
// nodes and density queries come in spatially coherent order) or a triangle at the nearest
// vertex in a cube-map bucket grid. The walk picks among the edges the point is beyond with
// a cheap random choice, which keeps it from cycling on triangulations that are not
// Delaunay; if it still runs too long, every triangle is tested.
struct SphericalTriangleIndex::Impl {
  std::vector<Vec3> points;
  std::vector<protocol::Triangle> triangles;
  std::vector<std::array<std::uint32_t, 3>> across;  // triangle across edge (t[k], t[k+1])
  std::vector<std::uint32_t> triangleAt;             // one triangle per vertex
  int cells = 1;                                     // per cube face side
  std::vector<std::vector<std::uint32_t>> buckets;   // 6 * cells^2 lists of vertices
  mutable std::uint32_t last = 0;
  mutable std::uint64_t rng = 0x9E3779B97F4A7C15ull;

  static constexpr std::uint32_t kNone = 0xffffffffu;

  std::size_t bucketOf(const Vec3& p) const {
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (std::abs(p[std::size_t(k)]) > std::abs(p[std::size_t(axis)])) axis = k;
    const double m = std::abs(p[std::size_t(axis)]);
    const int face = 2 * axis + (p[std::size_t(axis)] < 0);
    const double s = p[std::size_t((axis + 1) % 3)] / m, t = p[std::size_t((axis + 2) % 3)] / m;  // in [-1, 1]
    const int i = std::clamp(int((s + 1) * 0.5 * cells), 0, cells - 1);
    const int j = std::clamp(int((t + 1) * 0.5 * cells), 0, cells - 1);
    return (std::size_t(face) * std::size_t(cells) + std::size_t(i)) * std::size_t(cells) + std::size_t(j);
  }

  bool inside(std::uint32_t t, const Vec3& p, std::array<double, 3>& d) const {
    const auto& tri = triangles[t];
    const Vec3 &a = points[tri[0]], &b = points[tri[1]], &c = points[tri[2]];
    d = {det(a, b, p), det(b, c, p), det(c, a, p)};
    return d[0] >= 0 && d[1] >= 0 && d[2] >= 0;
  }

  Hit hit(std::uint32_t t, const std::array<double, 3>& d) const {
    const double sum = d[0] + d[1] + d[2];
    // Weight of vertex k is the edge determinant opposite it.
    return {t, {d[1] / sum, d[2] / sum, d[0] / sum}};
  }

  std::optional<Hit> walk(std::uint32_t start, const Vec3& p, std::size_t maxSteps) const {
    std::uint32_t t = start;
    std::array<double, 3> d{};
    for (std::size_t step = 0; step < maxSteps; ++step) {
      if (inside(t, p, d)) return hit(t, d);
      int choices[3], count = 0;
      for (int k = 0; k < 3; ++k)
        if (d[std::size_t(k)] < 0) choices[count++] = k;
      rng ^= rng << 13;
      rng ^= rng >> 7;
      rng ^= rng << 17;
      const int k = choices[rng % std::uint64_t(count)];
      const std::uint32_t next = across[t][std::size_t(k)];
      if (next == kNone) return std::nullopt;
      t = next;
    }
    return std::nullopt;
  }

  std::uint32_t startNear(const Vec3& p) const {
    const std::size_t b = bucketOf(p);
    if (!buckets[b].empty()) return triangleAt[buckets[b].front()];
    return last;
  }
};

SphericalTriangleIndex::SphericalTriangleIndex(const std::vector<Vec3>& onSphere, const std::vector<protocol::Triangle>& triangles)
    : impl_(std::make_unique<Impl>()) {
  if (triangles.empty()) throw std::invalid_argument("a spherical triangle index needs triangles");
  Impl& m = *impl_;
  m.points = onSphere;
  m.triangles = triangles;
  m.triangleAt.assign(onSphere.size(), 0);
  // Neighbours through sorted directed edges: the triangle across (a, b) holds (b, a).
  std::vector<std::pair<std::uint64_t, std::uint32_t>> edges;
  edges.reserve(3 * triangles.size());
  for (std::uint32_t t = 0; t < triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t a = triangles[t][std::size_t(k)], b = triangles[t][std::size_t((k + 1) % 3)];
      if (a >= onSphere.size() || b >= onSphere.size()) throw std::invalid_argument("a triangle refers to a missing vertex");
      edges.emplace_back((a << 32) | b, t);
      m.triangleAt[a] = t;
    }
  std::sort(edges.begin(), edges.end());
  m.across.assign(triangles.size(), {Impl::kNone, Impl::kNone, Impl::kNone});
  for (std::uint32_t t = 0; t < triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t a = triangles[t][std::size_t(k)], b = triangles[t][std::size_t((k + 1) % 3)];
      const auto it = std::lower_bound(edges.begin(), edges.end(), std::make_pair((b << 32) | a, std::uint32_t(0)));
      if (it != edges.end() && it->first == ((b << 32) | a)) m.across[t][std::size_t(k)] = it->second;
    }
  m.cells = std::max(1, int(std::sqrt(double(onSphere.size()) / 12.0)));
  m.buckets.assign(6 * std::size_t(m.cells) * std::size_t(m.cells), {});
  for (std::uint32_t i = 0; i < onSphere.size(); ++i) m.buckets[m.bucketOf(onSphere[i])].push_back(i);
}

SphericalTriangleIndex::~SphericalTriangleIndex() = default;
SphericalTriangleIndex::SphericalTriangleIndex(SphericalTriangleIndex&&) noexcept = default;
SphericalTriangleIndex& SphericalTriangleIndex::operator=(SphericalTriangleIndex&&) noexcept = default;

std::optional<SphericalTriangleIndex::Hit> SphericalTriangleIndex::locate(const Vec3& p) const {
  const Impl& m = *impl_;
  const double length = norm(p);
  if (!(length > 0) || !std::isfinite(length)) return std::nullopt;
  const std::size_t budget = 64 + 4 * std::size_t(std::sqrt(double(m.triangles.size())));
  for (const std::uint32_t start : {m.last, m.startNear(p)}) {
    if (auto h = m.walk(start, p, budget)) {
      m.last = h->triangle;
      return h;
    }
  }
  // Every triangle: p lies in one of them (or on an edge, where the tolerance catches it).
  std::array<double, 3> d{};
  std::uint32_t best = 0;
  double bestMin = -INFINITY;
  for (std::uint32_t t = 0; t < m.triangles.size(); ++t) {
    if (m.inside(t, p, d)) {
      m.last = t;
      return m.hit(t, d);
    }
    const double worst = std::min({d[0], d[1], d[2]});
    if (worst > bestMin && d[0] + d[1] + d[2] > 0) {
      bestMin = worst;
      best = t;
    }
  }
  // On an edge between two triangles rounding may put p outside both: take the closest.
  m.inside(best, p, d);
  for (double& x : d) x = std::max(x, 0.0);
  if (!(d[0] + d[1] + d[2] > 0)) return std::nullopt;
  return m.hit(best, d);
}

GridField lookupExact(const SurfaceMesh& input, const std::vector<Vec3>& onSphere, const GridField& gridOnSphere) {
  if (onSphere.size() != input.vertices.size()) {
    throw std::invalid_argument("lookup: " + std::to_string(onSphere.size()) + " points on the sphere for " +
                                std::to_string(input.vertices.size()) + " vertices");
  }
  const SphericalTriangleIndex index(onSphere, input.triangles);
  const auto& grid = gridOnSphere.grid();
  GridField positions(gridOnSphere.level(), 3);
  for (protocol::DistinctId id = 0; id < grid.distinctNodeCount(); ++id) {
    const protocol::GridNode node = grid.canonicalNode(id);
    const double* q = gridOnSphere.at(node);
    const auto h = index.locate({q[0], q[1], q[2]});
    if (!h) {
      throw std::runtime_error("lookup: grid node (" + std::to_string(node.r) + ", " + std::to_string(node.c) +
                               ") is not on the sphere");
    }
    const auto& t = input.triangles[h->triangle];
    const Vec3 p = h->barycentric[0] * input.vertices[t[0]] + h->barycentric[1] * input.vertices[t[1]] +
                   h->barycentric[2] * input.vertices[t[2]];
    double* out = positions.at(node);
    out[0] = p[0];
    out[1] = p[1];
    out[2] = p[2];
  }
  positions.syncDuplicates();
  return positions;
}

}  // namespace membrane::remesh
