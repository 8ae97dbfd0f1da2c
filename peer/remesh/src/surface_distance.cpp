#include "membrane/remesh/surface_distance.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "membrane/geometry/vec3.hpp"

namespace membrane::remesh {

using namespace geometry;  // grid fields, meshes and Vec3 arithmetic


namespace {

double norm2(const Vec3& a) { return dot(a, a); }
Vec3 along(const Vec3& a, const Vec3& d, double t) { return {a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]}; }

// The point of segment [a, b] nearest to p; a point segment gives a.
Vec3 closestPointOnSegment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = norm2(ab);
  if (!(l2 > 0)) return a;
  const double t = std::clamp(dot(p - a, ab) / l2, 0.0, 1.0);
  return along(a, ab, t);
}

// Fallback for triangles too thin for the face region: the nearest point of a (near-)degenerate
// triangle lies on, or within its thickness of, one of its edges.
Vec3 closestPointOnEdges(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  Vec3 best = closestPointOnSegment(p, a, b);
  double bestD2 = norm2(p - best);
  for (const Vec3& q : {closestPointOnSegment(p, b, c), closestPointOnSegment(p, c, a)}) {
    const double d2 = norm2(p - q);
    if (d2 < bestD2) bestD2 = d2, best = q;
  }
  return best;
}

// An axis-aligned box; the empty box has lo = +inf, hi = -inf.
struct Box {
  Vec3 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
          std::numeric_limits<double>::infinity()};
  Vec3 hi{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
          -std::numeric_limits<double>::infinity()};
  void add(const Vec3& p) {
    for (std::size_t k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
  }
  void add(const Box& b) { add(b.lo), add(b.hi); }
  // Squared distance from p to the box, zero inside: a lower bound for everything in it.
  double distance2(const Vec3& p) const {
    double d2 = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      const double d = std::max({lo[k] - p[k], 0.0, p[k] - hi[k]});
      d2 += d * d;
    }
    return d2;
  }
  std::size_t longestAxis() const {
    const Vec3 e = hi - lo;
    return e[0] >= e[1] ? (e[0] >= e[2] ? 0 : 2) : (e[1] >= e[2] ? 1 : 2);
  }
};

using Corners = std::array<Vec3, 3>;

// What a leaf tests before the exact closest point: the triangle lies in the ball of radius
// `radius` around `centre` and in the slab |normal . (x - centre)| <= `thickness`. Any unit
// normal makes this true (thickness is measured, not assumed zero), so slivers are safe.
// 8 doubles: one cache line.
struct TriangleBound {
  Vec3 centre;
  Vec3 normal;  // unit, or zero for a triangle without area
  double radius;
  double thickness;

  // A lower bound for the squared distance from p to the triangle: the distance to the disc.
  double distance2(const Vec3& p) const {
    const Vec3 v = p - centre;
    const double h = dot(normal, v);
    const double r = std::sqrt(std::max(norm2(v) - h * h, 0.0));
    const double across = std::max(std::abs(h) - thickness, 0.0), along = std::max(r - radius, 0.0);
    return across * across + along * along;
  }
};

TriangleBound boundOf(const Corners& t) {
  TriangleBound b{};
  for (std::size_t k = 0; k < 3; ++k) b.centre[k] = (t[0][k] + t[1][k] + t[2][k]) / 3;
  const Vec3 n = cross(t[1] - t[0], t[2] - t[0]);
  const double length = std::sqrt(norm2(n));
  if (length > 0 && std::isfinite(length)) b.normal = {n[0] / length, n[1] / length, n[2] / length};
  double scale = 0;
  for (const Vec3& v : t) {
    const Vec3 d = v - b.centre;
    b.radius = std::max(b.radius, std::sqrt(norm2(d)));
    b.thickness = std::max(b.thickness, std::abs(dot(b.normal, d)));
    scale = std::max({scale, std::abs(v[0]), std::abs(v[1]), std::abs(v[2])});
  }
  // IMPORTANT: widened by far more than the rounding of the bound itself, so a triangle is
  // never skipped for a rounding error; 1e-12 of the coordinates costs nothing in pruning.
  const double slack = 1e-12 * scale;
  b.radius += slack;
  b.thickness += slack;
  return b;
}

// The error figures need only "how far is p from the surface", so a tree of triangles, flat in
// memory: nodes in depth-first order (the left child follows its parent), each leaf a run of
// slots holding its triangles and their discs, which a leaf reads as one block. The corners
// stay in the mesh: after the discs only a few triangles a query are read, and not copying
// them cuts the tree's memory by a third and its build time by a fifth.
class TriangleTree {
 public:
  // IMPORTANT: keeps a reference to the mesh's vertices, which must outlive the tree.
  explicit TriangleTree(const SurfaceMesh& mesh) : vertices_(mesh.vertices) {
    const std::size_t n = mesh.triangles.size();
    std::vector<Item> items(n);
    for (std::size_t t = 0; t < n; ++t) {
      const auto& tri = mesh.triangles[t];
      for (std::size_t k = 0; k < 3; ++k)
        items[t].centroid[k] = (mesh.vertices[tri[0]][k] + mesh.vertices[tri[1]][k] + mesh.vertices[tri[2]][k]) / 3;
      items[t].triangle = std::uint32_t(t);
    }
    // Leaves come out left to right, so their slots are appended in order.
    triangles_.reserve(n);
    bounds_.reserve(n);
    nodes_.reserve(2 * n / (kLeafSize / 2) + 1);  // leaves hold at least kLeafSize / 2 (or all n)
    build(mesh, items, 0, std::uint32_t(n));
  }

  // Squared distance from p to the nearest triangle: depth first, nearer child first, skipping
  // every box (and every triangle's disc) no nearer than the best triangle so far.
  double nearestDistance2(const Vec3& p) const {
    struct Pending {
      std::uint32_t node;
      double distance2;
    };
    // Median splits halve the triangle count at each level, so the depth stays under 33 and
    // the stack (one pending sibling per level) under 64.
    std::array<Pending, 64> stack;
    std::size_t top = 0;
    double best = std::numeric_limits<double>::infinity();
    std::uint32_t node = 0;
    for (;;) {
      const Node& current = nodes_[node];
      if (current.count > 0) {
        for (std::uint32_t i = current.first; i < current.first + current.count; ++i) {
          if (!(bounds_[i].distance2(p) < best)) continue;
          const protocol::Triangle& t = triangles_[i];
          const Vec3 q = detail::closestPointOnTriangle(p, vertices_[t[0]], vertices_[t[1]], vertices_[t[2]]);
          best = std::min(best, norm2(p - q));
        }
      } else {
        std::uint32_t nearer = node + 1, farther = current.first;
        double nearD2 = nodes_[nearer].box.distance2(p), farD2 = nodes_[farther].box.distance2(p);
        if (farD2 < nearD2) std::swap(nearer, farther), std::swap(nearD2, farD2);
        if (nearD2 < best) {
          if (farD2 < best) stack[top++] = {farther, farD2};
          node = nearer;
          continue;
        }
      }
      // Next pending box that may still hold something nearer than `best`.
      for (;;) {
        if (top == 0) return best;
        const Pending next = stack[--top];
        if (next.distance2 < best) {
          node = next.node;
          break;
        }
      }
    }
  }

 private:
  // Median halving leaves between kLeafSize / 2 and kLeafSize triangles: 3 to 6, about 4.
  // (Measured on 327,680-triangle spheres: 6 beats 4 by a fifth and 8 by a little.)
  static constexpr std::uint32_t kLeafSize = 6;

  struct Node {
    Box box;
    std::uint32_t first = 0;  // leaf: its first slot; inner node: the right child
    std::uint32_t count = 0;  // triangles in a leaf, 0 for an inner node
  };

  // Build-time stand-in of a triangle, sorted in place (no indirection while splitting).
  struct Item {
    Vec3 centroid;
    std::uint32_t triangle;
  };

  std::uint32_t build(const SurfaceMesh& mesh, std::vector<Item>& items, std::uint32_t begin, std::uint32_t end) {
    const auto index = std::uint32_t(nodes_.size());
    nodes_.emplace_back();
    if (end - begin <= kLeafSize) {
      Box box;
      for (std::uint32_t i = begin; i < end; ++i) {
        const auto& tri = mesh.triangles[items[i].triangle];
        const Corners corners{mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]]};
        triangles_.push_back(tri);
        bounds_.push_back(boundOf(corners));
        for (const Vec3& v : corners) box.add(v);
      }
      nodes_[index] = {box, begin, end - begin};
      return index;
    }
    // Median split on the longest axis of the centroids; ties broken by triangle index so
    // the tree does not depend on how nth_element orders equal keys.
    Box centres;
    for (std::uint32_t i = begin; i < end; ++i) centres.add(items[i].centroid);
    const std::size_t axis = centres.longestAxis();
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(items.begin() + begin, items.begin() + mid, items.begin() + end,
                     [axis](const Item& s, const Item& t) {
                       return s.centroid[axis] < t.centroid[axis] ||
                              (s.centroid[axis] == t.centroid[axis] && s.triangle < t.triangle);
                     });
    build(mesh, items, begin, mid);
    const std::uint32_t right = build(mesh, items, mid, end);
    Box box = nodes_[index + 1].box;
    box.add(nodes_[right].box);
    nodes_[index].box = box;
    nodes_[index].first = right;
    return index;
  }

  const std::vector<Vec3>& vertices_;
  std::vector<Node> nodes_;
  std::vector<protocol::Triangle> triangles_;  // the triangle in each leaf slot
  std::vector<TriangleBound> bounds_;          // its disc, tested before the triangle itself
};

// Checks what the distance needs of a mesh and returns the vertices its triangles use
// (an unused vertex is not a point of the surface), each once, in index order.
std::vector<Vec3> surfaceVertices(const SurfaceMesh& mesh, const char* name) {
  if (mesh.triangles.empty())
    throw std::invalid_argument(std::string("surface distance: mesh `") + name + "` has no triangles (" +
                                std::to_string(mesh.vertices.size()) + " vertices)");
  if (mesh.triangles.size() >= std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument(std::string("surface distance: mesh `") + name + "` has too many triangles");
  std::vector<char> used(mesh.vertices.size(), 0);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (const auto v : mesh.triangles[t]) {
      if (v >= mesh.vertices.size())
        throw std::invalid_argument(std::string("surface distance: triangle ") + std::to_string(t) + " of mesh `" +
                                    name + "` names vertex " + std::to_string(v) + " of " +
                                    std::to_string(mesh.vertices.size()));
      used[v] = 1;
    }
  std::vector<Vec3> vertices;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    if (!used[v]) continue;
    const Vec3& p = mesh.vertices[v];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      throw std::invalid_argument(std::string("surface distance: vertex ") + std::to_string(v) + " of mesh `" + name +
                                  "` is not finite");
    vertices.push_back(p);
  }
  return vertices;
}

// A uniform double in [0, 1) from 53 random bits, spelled out rather than through
// std::uniform_real_distribution so the samples are the same with every standard library.
double uniform01(std::mt19937& random) {
  const std::uint64_t hi = random() >> 5, lo = random() >> 6;
  return double((hi << 26) | lo) * 0x1p-53;
}

// The samples of one side: its vertices, then `count` points uniform in area. They depend only
// on the mesh, the count and the seed, so swapping the meshes measures the same samples.
// A surface of zero area has no area to sample and keeps its vertices only.
std::vector<Vec3> samplePoints(const SurfaceMesh& mesh, std::vector<Vec3> vertices, std::size_t count,
                               std::uint32_t seed) {
  std::vector<double> cumulative(mesh.triangles.size());
  double total = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Vec3& a = mesh.vertices[tri[0]];
    total += 0.5 * std::sqrt(norm2(cross(mesh.vertices[tri[1]] - a, mesh.vertices[tri[2]] - a)));
    cumulative[t] = total;
  }
  if (!(total > 0) || !std::isfinite(total)) return vertices;
  std::mt19937 random(seed);
  vertices.reserve(vertices.size() + count);
  for (std::size_t i = 0; i < count; ++i) {
    const double target = uniform01(random) * total;
    const auto found = std::upper_bound(cumulative.begin(), cumulative.end(), target);
    const auto t = std::min(std::size_t(found - cumulative.begin()), cumulative.size() - 1);
    // Uniform in the triangle: s = sqrt(r1) picks the distance from corner a in area measure.
    const double s = std::sqrt(uniform01(random)), r2 = uniform01(random);
    const auto& tri = mesh.triangles[t];
    const Vec3 &a = mesh.vertices[tri[0]], &b = mesh.vertices[tri[1]], &c = mesh.vertices[tri[2]];
    const double wa = 1 - s, wb = s * (1 - r2), wc = s * r2;
    vertices.push_back({wa * a[0] + wb * b[0] + wc * c[0], wa * a[1] + wb * b[1] + wc * c[1],
                        wa * a[2] + wb * b[2] + wc * c[2]});
  }
  return vertices;
}

struct Directed {
  double max2 = 0;  // largest squared distance
  double sum2 = 0;  // sum of squared distances
};

// Spreads the low 21 bits of x to every third bit.
std::uint64_t spreadBits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

// The samples in Morton (Z-curve) order of their position: consecutive queries then walk the
// same part of the tree, which stays in cache; in random order each one would fetch its own.
std::vector<std::size_t> spatialOrder(const std::vector<Vec3>& points) {
  Box box;
  for (const Vec3& p : points) box.add(p);
  std::vector<std::pair<std::uint64_t, std::size_t>> keyed(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::uint64_t key = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      const double extent = box.hi[k] - box.lo[k];
      const double t = extent > 0 ? (points[i][k] - box.lo[k]) / extent : 0.0;
      key |= spreadBits(std::uint64_t(std::clamp(t, 0.0, 1.0) * double(0x1fffff))) << k;
    }
    keyed[i] = {key, i};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::size_t> order(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) order[i] = keyed[i].second;
  return order;
}

Directed measure(const std::vector<Vec3>& samples, const TriangleTree& other) {
  Directed d;
  for (const std::size_t i : spatialOrder(samples)) {
    const double d2 = other.nearestDistance2(samples[i]);
    d.max2 = std::max(d.max2, d2);
    d.sum2 += d2;
  }
  return d;
}

}  // namespace

namespace detail {

// Region by region, in the order of Ericson, "Real-Time Collision Detection" (2005), 5.1.5:
// the corners, the edges, then the face. With ab = b - a, ac = c - a and the dot products
// d1..d6 of ab and ac with p - a, p - b, p - c, the quantities va, vb, vc are the signed areas
// (times |ab x ac|) that make the barycentric coordinates of p's projection onto the plane.
Vec3 closestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a;
  const Vec3 ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;

  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;

  // An edge region needs an edge of positive length: d1 - d3 = |ab|^2, d2 - d6 = |ac|^2 and
  // (d4 - d3) + (d5 - d6) = |bc|^2.
  const double vc = d1 * d4 - d3 * d2, ab2 = d1 - d3;
  if (vc <= 0 && d1 >= 0 && d3 <= 0 && ab2 > 0) return along(a, ab, d1 / ab2);

  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;

  const double vb = d5 * d2 - d1 * d6, ac2 = d2 - d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0 && ac2 > 0) return along(a, ac, d2 / ac2);

  const double va = d3 * d6 - d5 * d4;
  const double e = d4 - d3, f = d5 - d6;
  if (va <= 0 && e >= 0 && f >= 0 && e + f > 0) return along(b, c - b, e / (e + f));

  // Face region: the foot of the perpendicular. It is taken along the normal ab x ac rather
  // than from the barycentrics vb, vc over va + vb + vc: those come out of cancellation and
  // lose twice the digits on a thin triangle. IMPORTANT: accuracy falls with thinness
  // t = |ab x ac| / (longest edge)^2, to about 1e-16 / t longest edges; below t = 1e-8 neither
  // the normal nor the region tests above can be trusted, and the nearest point of the edges,
  // within t / 2 longest edges of the true one, is the answer.
  const Vec3 n = cross(ab, ac);
  const double n2 = norm2(n);
  const double longest2 = std::max({norm2(ab), norm2(ac), norm2(c - b)});
  if (n2 > 1e-16 * longest2 * longest2 && std::isfinite(n2)) return along(p, n, -dot(n, ap) / n2);
  return closestPointOnEdges(p, a, b, c);
}

std::vector<double> distancesToSurface(const SurfaceMesh& surface, const std::vector<Vec3>& points) {
  surfaceVertices(surface, "surface");
  const TriangleTree tree(surface);
  std::vector<double> distances(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) distances[i] = std::sqrt(tree.nearestDistance2(points[i]));
  return distances;
}

}  // namespace detail

SurfaceDistance surfaceDistance(const SurfaceMesh& a, const SurfaceMesh& b, std::size_t samplesPerSide,
                                std::uint32_t seed) {
  std::vector<Vec3> verticesA = surfaceVertices(a, "a");
  std::vector<Vec3> verticesB = surfaceVertices(b, "b");
  Box boxA;
  for (const Vec3& p : verticesA) boxA.add(p);

  const TriangleTree treeA(a), treeB(b);
  const std::vector<Vec3> samplesA = samplePoints(a, std::move(verticesA), samplesPerSide, seed);
  const std::vector<Vec3> samplesB = samplePoints(b, std::move(verticesB), samplesPerSide, seed);
  const Directed ab = measure(samplesA, treeB), ba = measure(samplesB, treeA);

  SurfaceDistance result;
  result.samples = samplesA.size() + samplesB.size();
  // max and + are commutative in floating point too: swapping a and b gives the same figures.
  result.hausdorff = std::sqrt(std::max(ab.max2, ba.max2));
  result.rms = std::sqrt((ab.sum2 + ba.sum2) / double(result.samples));
  result.diagonal = std::sqrt(norm2(boxA.hi - boxA.lo));
  return result;
}

}  // namespace membrane::remesh
