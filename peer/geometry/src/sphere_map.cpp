#include "membrane/geometry/sphere_map.hpp"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>

#include "vector_math.hpp"

namespace membrane::geometry {
namespace {

using protocol::Triangle;

// Vertex rings and incident triangles, built once.
struct Adjacency {
  std::vector<std::vector<std::uint32_t>> neighbours;
  std::vector<std::vector<std::uint32_t>> triangles;

  Adjacency(std::size_t vertexCount, const std::vector<Triangle>& tris) : neighbours(vertexCount), triangles(vertexCount) {
    for (std::uint32_t t = 0; t < tris.size(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = tris[t][std::size_t(k)], b = tris[t][std::size_t((k + 1) % 3)];
        neighbours[a].push_back(b);
        neighbours[b].push_back(a);
        triangles[a].push_back(t);
      }
    }
    for (auto& n : neighbours) {
      std::sort(n.begin(), n.end());
      n.erase(std::unique(n.begin(), n.end()), n.end());
    }
  }
};

bool positive(const std::vector<Vec3>& p, const Triangle& t) { return det(p[t[0]], p[t[1]], p[t[2]]) > 0; }

Vec3 areaCentroid(const SurfaceMesh& mesh) {
  Vec3 sum{0, 0, 0};
  double total = 0;
  for (const auto& t : mesh.triangles) {
    const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    const double area = 0.5 * norm(cross(b - a, c - a));
    sum = sum + area / 3.0 * (a + b + c);
    total += area;
  }
  return (1.0 / total) * sum;
}

// Moves the points so that their mean is at the origin, then back onto the sphere: the
// relaxation's drift toward one side (all points sliding into one cap) is undone each sweep.
void recentre(std::vector<Vec3>& p) {
  Vec3 mean{0, 0, 0};
  for (const Vec3& x : p) mean = mean + x;
  mean = (1.0 / double(p.size())) * mean;
  for (Vec3& x : p) x = unit(x - 0.5 * mean);
}

// The paper's relaxation: every vertex to the mean of its neighbours, reprojected.
void relaxSweep(std::vector<Vec3>& p, const Adjacency& adj) {
  for (std::size_t i = 0; i < p.size(); ++i) {
    Vec3 mean{0, 0, 0};
    for (const std::uint32_t j : adj.neighbours[i]) mean = mean + p[j];
    if (norm(mean) > 0) p[i] = unit(mean);
  }
}

// A relaxation sweep that never makes a folded triangle: a vertex moves toward the mean of
// its neighbours only as far as keeps every triangle around it positive (or, for a vertex
// that already has a folded triangle, as far as folds no more of them).
void checkedRelaxSweep(std::vector<Vec3>& p, const Adjacency& adj, const std::vector<Triangle>& tris) {
  for (std::size_t i = 0; i < p.size(); ++i) {
    Vec3 mean{0, 0, 0};
    for (const std::uint32_t j : adj.neighbours[i]) mean = mean + p[j];
    if (!(norm(mean) > 0)) continue;
    const Vec3 target = unit(mean);
    const Vec3 start = p[i];
    auto positiveAround = [&] {
      int count = 0;
      for (const std::uint32_t t : adj.triangles[i]) count += positive(p, tris[t]);
      return count;
    };
    const int before = positiveAround();
    double step = 1.0;
    for (int attempt = 0; attempt < 6; ++attempt, step *= 0.5) {
      p[i] = unit((1 - step) * start + step * target);
      if (positiveAround() >= before) break;
      p[i] = start;
    }
  }
}

// Tutte's barycentric embedding of the mesh minus one triangle, in the plane, lifted to the
// sphere by inverse stereographic projection. The removed triangle becomes the cap around
// the north pole.
std::vector<Vec3> tutteMap(const SurfaceMesh& mesh, const Adjacency& adj) {
  const std::size_t n = mesh.vertices.size();
  // Cut the largest triangle: its neighbourhood is the coarsest part of the mesh.
  std::size_t cut = 0;
  double largest = -1;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const double area = norm(cross(mesh.vertices[tri[1]] - mesh.vertices[tri[0]], mesh.vertices[tri[2]] - mesh.vertices[tri[0]]));
    if (area > largest) {
      largest = area;
      cut = t;
    }
  }
  const Triangle boundary = mesh.triangles[cut];
  // The boundary on a circle of radius sqrt(3): its vertices lift to z = 1/2, so the cut
  // triangle is a small cap around the pole, and the disc fills the rest of the sphere.
  // Walking the cut triangle a, b, c counter-clockwise on the outside of the mesh means
  // walking the disc's boundary clockwise; the plane's orientation is fixed after the lift.
  const double radius = std::sqrt(3.0);
  std::vector<int> column(n, -1);
  std::vector<double> u(n, 0), v(n, 0);
  for (int k = 0; k < 3; ++k) {
    const double angle = 2.0 * std::numbers::pi * k / 3.0;
    u[boundary[std::size_t(k)]] = radius * std::cos(angle);
    v[boundary[std::size_t(k)]] = radius * std::sin(angle);
  }
  int unknowns = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (i != boundary[0] && i != boundary[1] && i != boundary[2]) column[i] = unknowns++;

  // Uniform weights: each interior vertex at the mean of its neighbours. L x = b with L the
  // graph Laplacian restricted to the interior: symmetric positive definite.
  std::vector<Eigen::Triplet<double>> entries;
  Eigen::VectorXd bu = Eigen::VectorXd::Zero(unknowns), bv = Eigen::VectorXd::Zero(unknowns);
  for (std::size_t i = 0; i < n; ++i) {
    if (column[i] < 0) continue;
    entries.emplace_back(column[i], column[i], double(adj.neighbours[i].size()));
    for (const std::uint32_t j : adj.neighbours[i]) {
      if (column[j] >= 0) {
        entries.emplace_back(column[i], column[j], -1.0);
      } else {
        bu[column[i]] += u[j];
        bv[column[i]] += v[j];
      }
    }
  }
  Eigen::SparseMatrix<double> L(unknowns, unknowns);
  L.setFromTriplets(entries.begin(), entries.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(L);
  if (solver.info() != Eigen::Success) throw std::runtime_error("mesh to sphere: the Tutte system could not be factored");
  const Eigen::VectorXd su = solver.solve(bu), sv = solver.solve(bv);
  std::vector<Vec3> p(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = column[i] >= 0 ? su[column[i]] : u[i];
    const double y = column[i] >= 0 ? sv[column[i]] : v[i];
    const double r2 = x * x + y * y;
    p[i] = {2 * x / (1 + r2), 2 * y / (1 + r2), (r2 - 1) / (1 + r2)};
  }
  // The lift reverses or keeps orientation depending on the boundary's direction: mirror if
  // the triangles came out inside-out.
  std::size_t folded = countFolded(mesh.triangles, p);
  if (folded * 2 > mesh.triangles.size()) {
    for (Vec3& x : p) x[0] = -x[0];
  }
  return p;
}

}  // namespace

std::string_view toString(SphereMapPath path) {
  switch (path) {
    case SphereMapPath::Projection: return "projection";
    case SphereMapPath::Relaxation: return "relaxation";
    case SphereMapPath::Tutte: return "tutte";
  }
  return "projection";
}

std::size_t countFolded(const std::vector<Triangle>& triangles, const std::vector<Vec3>& onSphere) {
  std::size_t folded = 0;
  for (const auto& t : triangles) folded += !positive(onSphere, t);
  return folded;
}

SphereMap mapToSphere(const SurfaceMesh& mesh, const SphereMapOptions& options) {
  SphereMap result;
  const Adjacency adj(mesh.vertices.size(), mesh.triangles);
  const Vec3 centre = areaCentroid(mesh);
  result.points.resize(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Vec3 d = mesh.vertices[i] - centre;
    result.points[i] = norm(d) > 0 ? unit(d) : Vec3{0, 0, 1};
  }
  result.foldedTriangles = countFolded(mesh.triangles, result.points);
  if (result.foldedTriangles == 0) {
    result.path = SphereMapPath::Projection;
    return result;
  }

  std::vector<Vec3> p = result.points;
  for (int sweep = 1; sweep <= options.maxRelaxationSweeps; ++sweep) {
    relaxSweep(p, adj);
    recentre(p);
    if (countFolded(mesh.triangles, p) == 0) {
      result.points = std::move(p);
      result.path = SphereMapPath::Relaxation;
      result.sweeps = sweep;
      result.foldedTriangles = 0;
      return result;
    }
  }

  p = tutteMap(mesh, adj);
  result.path = SphereMapPath::Tutte;
  for (int sweep = 1; sweep <= options.smoothingSweeps; ++sweep) {
    checkedRelaxSweep(p, adj, mesh.triangles);
    result.sweeps = sweep;
  }
  result.foldedTriangles = countFolded(mesh.triangles, p);
  if (result.foldedTriangles != 0) {
    throw std::runtime_error("mesh to sphere: " + std::to_string(result.foldedTriangles) +
                             " triangles are still folded after the Tutte fallback");
  }
  result.points = std::move(p);
  return result;
}

}  // namespace membrane::geometry
