#include "membrane/remesh/domain_embedding.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/geometry/vec3.hpp"

namespace membrane::remesh {

using namespace geometry;  // grid fields, meshes and Vec3 arithmetic

namespace {

using protocol::DistinctId;

struct Edge {
  DistinctId a, b;
  std::uint32_t left = 0, right = 0;  // the two triangles beside it
};

struct DomainGraph {
  std::vector<protocol::Triangle> triangles;
  std::vector<Edge> edges;
  std::vector<std::vector<std::pair<DistinctId, std::uint32_t>>> ring;  // neighbour, edge index

  explicit DomainGraph(const protocol::TetraGrid& grid) : triangles(grid.triangles()), ring(grid.distinctNodeCount()) {
    std::vector<std::pair<std::uint64_t, std::uint32_t>> directed;  // (a, b) -> triangle
    directed.reserve(3 * triangles.size());
    for (std::uint32_t t = 0; t < triangles.size(); ++t)
      for (int k = 0; k < 3; ++k) {
        const std::uint64_t a = triangles[t][std::size_t(k)], b = triangles[t][std::size_t((k + 1) % 3)];
        directed.emplace_back((a << 32) | b, t);
      }
    std::sort(directed.begin(), directed.end());
    for (const auto& [key, t] : directed) {
      const DistinctId a = DistinctId(key >> 32), b = DistinctId(key & 0xffffffffu);
      if (a > b) continue;
      const auto other = std::lower_bound(directed.begin(), directed.end(), std::make_pair((std::uint64_t(b) << 32) | a, 0u));
      const std::uint32_t e = std::uint32_t(edges.size());
      edges.push_back({a, b, t, other->second});
      ring[a].emplace_back(b, e);
      ring[b].emplace_back(a, e);
    }
  }
};

std::vector<double> sphericalAreas(const DomainGraph& g, const std::vector<Vec3>& p) {
  std::vector<double> areas(g.triangles.size());
  for (std::size_t t = 0; t < areas.size(); ++t) {
    const auto& tri = g.triangles[t];
    areas[t] = sphericalArea(unit(p[tri[0]]), unit(p[tri[1]]), unit(p[tri[2]]));
  }
  return areas;
}

double uniformity(const std::vector<double>& areas) {
  double mean = 0;
  for (const double a : areas) mean += a;
  mean /= double(areas.size());
  double var = 0;
  for (const double a : areas) var += (a - mean) * (a - mean);
  return std::sqrt(var / double(areas.size())) / mean;
}

constexpr int kSpringLevel = 4;

void projectToSphere(GridField& field) {
  const auto& grid = field.grid();
  for (protocol::DistinctId id = 0; id < grid.distinctNodeCount(); ++id) {
    double* q = field.at(grid.canonicalNode(id));
    const Vec3 u = unit({q[0], q[1], q[2]});
    q[0] = u[0];
    q[1] = u[1];
    q[2] = u[2];
  }
  field.syncDuplicates();
}

std::size_t countFoldedOnSphere(const GridField& field) {
  std::size_t folded = 0;
  const auto& grid = field.grid();
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    const auto t = grid.triangle(f);
    const double *a = field.at(t[0]), *b = field.at(t[1]), *c = field.at(t[2]);
    folded += !(det({a[0], a[1], a[2]}, {b[0], b[1], b[2]}, {c[0], c[1], c[2]}) > 0);
  }
  return folded;
}

// Level n -> n+1 with every new node at its edge's midpoint.
GridField midpointRefinement(const GridField& coarse) {
  GridField fine(coarse.level() + 1, coarse.components());
  const auto& g = coarse.grid();
  const int k = coarse.components();
  for (protocol::DistinctId id = 0; id < g.distinctNodeCount(); ++id) {
    const protocol::GridNode p = g.canonicalNode(id);
    std::copy_n(coarse.at(p), k, fine.at(protocol::GridNode{2 * p.r, 2 * p.c}));
    for (int e = 0; e < 6; ++e) {  // every lattice edge from p; each midpoint is written from both ends alike
      const protocol::GridNode d = protocol::kLatticeDirections[std::size_t(e)];
      const double* a = coarse.at(p);
      const double* b = coarse.at(g.fold(p + d));
      double* m = fine.at(fine.grid().fold({2 * p.r + d.r, 2 * p.c + d.c}));
      for (int i = 0; i < k; ++i) m[i] = 0.5 * (a[i] + b[i]);
    }
  }
  fine.syncDuplicates();
  return fine;
}

// The spring embedder proper, at one level.
GridField springEmbedding(int level, const DomainEmbeddingOptions& options, const std::function<double(const Vec3&)>& density,
                          DomainEmbeddingReport& r) {
  const GridField start = spherePositions(level);
  const auto& grid = start.grid();
  const DomainGraph g(grid);
  const std::size_t nodes = grid.distinctNodeCount();

  // Scale-down (the paper's 3.2): the radial force then pushes the nodes back out.
  constexpr double kScaleDown = 0.9;
  std::vector<Vec3> p(nodes);
  for (DistinctId i = 0; i < nodes; ++i) {
    const double* q = start.at(i);
    p[i] = kScaleDown * Vec3{q[0], q[1], q[2]};
  }
  std::vector<double> k(g.edges.size(), 1.0);
  std::vector<double> target(g.triangles.size(), 4.0 * std::numbers::pi / double(g.triangles.size()));

  auto updateTargets = [&] {
    if (options.fidelity == 0) return;
    // More grid where the input has more surface per solid angle: a triangle's target area
    // is inversely proportional to the density at its centre, blended with the uniform one.
    std::vector<double> inverse(g.triangles.size());
    double mean = 0;
    for (std::size_t t = 0; t < g.triangles.size(); ++t) {
      const auto& tri = g.triangles[t];
      const double d = density(unit(p[tri[0]] + p[tri[1]] + p[tri[2]]));
      inverse[t] = d > 0 && std::isfinite(d) ? 1.0 / d : 0.0;
      mean += inverse[t];
    }
    mean /= double(g.triangles.size());
    double total = 0;
    for (std::size_t t = 0; t < target.size(); ++t) total += target[t] = (1 - options.fidelity) + options.fidelity * inverse[t] / mean;
    for (double& a : target) a *= 4.0 * std::numbers::pi / total;
  };

  constexpr double kRadial = 4.0;      // stiffness of the radial force, per node
  constexpr int kInnerSweeps = 8;      // relaxation sweeps between stiffness updates
  constexpr double kAdaptation = 0.5;  // k_e *= (area / target)^kAdaptation
  std::vector<Vec3> next(nodes);
  std::vector<Vec3> lastGood = p;
  std::vector<double> w(nodes, 1.0), nodeRatio(nodes, 0.0);
  double bestError = INFINITY, bestRms = INFINITY;
  auto relax = [&] {
    for (int sweep = 0; sweep < kInnerSweeps; ++sweep) {
      for (DistinctId i = 0; i < nodes; ++i) {
        // Equilibrium of springs to the neighbours and the radial force, solved for p_i
        // (a weighted average): sum_j k_ij (p_j - p_i) + k_r (1 - |p_i|) p_i / |p_i| = 0.
        Vec3 pull{0, 0, 0};
        double weight = 0;
        for (const auto& [j, e] : g.ring[i]) {
          pull = pull + k[e] * p[j];
          weight += k[e];
        }
        const Vec3 onSphere = unit(p[i]);
        next[i] = (1.0 / (weight + kRadial)) * (pull + kRadial * onSphere);
      }
      std::swap(p, next);
    }
  };

  for (int iteration = 1; iteration <= std::max(1, options.maxIterations / kInnerSweeps); ++iteration) {
    updateTargets();
    relax();
    const std::vector<double> areas = sphericalAreas(g, p);
    std::size_t folded = 0;
    double worst = 0, squares = 0;
    for (std::size_t t = 0; t < areas.size(); ++t) {
      folded += !(areas[t] > 0);
      const double e = areas[t] / target[t] - 1;
      worst = std::max(worst, std::abs(e));
      squares += e * e;
    }
    const double rms = std::sqrt(squares / double(areas.size()));
    r.iterations = iteration * kInnerSweeps;
    if (folded > 0) break;  // a stiffness update went too far: keep the best unfolded layout
    if (rms < bestRms) {  // the layout closest to its targets on the whole, not at one triangle
      bestRms = rms;
      bestError = worst;
      lastGood = p;
    }
    if (worst < options.tolerance) break;
    // Node weights from the mean area ratio of the triangles around each node; an edge's
    // stiffness is the geometric mean of its ends' weights. Per node, not per edge, so that
    // the update is smooth across the grid and does not excite a checkerboard.
    std::fill(nodeRatio.begin(), nodeRatio.end(), 0.0);
    for (std::size_t t = 0; t < areas.size(); ++t)
      for (const DistinctId v : g.triangles[t]) nodeRatio[v] += areas[t] / target[t];
    for (DistinctId i = 0; i < nodes; ++i) {
      const double ratio = nodeRatio[i] / double(g.ring[i].size());  // as many triangles as neighbours
      w[i] = std::clamp(w[i] * std::pow(ratio, kAdaptation), 1e-3, 1e3);
    }
    for (std::size_t e = 0; e < g.edges.size(); ++e) k[e] = std::sqrt(w[g.edges[e].a] * w[g.edges[e].b]);
  }

  p = lastGood;
  r.targetError = bestError;
  r.targetRms = bestRms;
  GridField result(level, 3);
  for (DistinctId i = 0; i < nodes; ++i) {
    const Vec3 q = unit(p[i]);
    double* out = result.at(grid.canonicalNode(i));
    out[0] = q[0];
    out[1] = q[1];
    out[2] = q[2];
  }
  result.syncDuplicates();
  return result;
}

}  // namespace

GridField embedDomain(int level, const DomainEmbeddingOptions& options, const std::function<double(const Vec3&)>& density,
                      DomainEmbeddingReport* report) {

  if (!(options.fidelity >= 0 && options.fidelity <= 1)) {
    throw std::invalid_argument("domain embedding: fidelity must be between 0 and 1, got " + std::to_string(options.fidelity));
  }
  if (options.fidelity > 0 && !density) {
    throw std::invalid_argument("domain embedding: fidelity above 0 needs the input's area density");
  }
  if (options.maxIterations < 0) throw std::invalid_argument("domain embedding: maxIterations must not be negative");
  DomainEmbeddingReport r;
  // The springs balance areas at a coarse level, where a few hundred sweeps reach every
  // scale of the grid; finer levels are butterfly subdivisions of that layout, put back on
  // the sphere, which keeps its smooth distribution of areas.
  GridField field = springEmbedding(std::min(level, kSpringLevel), options, density, r);
  while (field.level() < level) {
    GridField finer = subdivide(field, CornerRule::Zorin);
    projectToSphere(finer);
    // Strong size contrasts (fidelity near 1) can make the smooth refinement fold a
    // triangle; the midpoint refinement of a fold-free spherical triangulation never folds.
    if (countFoldedOnSphere(finer) > 0) {
      finer = midpointRefinement(field);
      projectToSphere(finer);
    }
    field = std::move(finer);
  }
  const DomainGraph g(field.grid());
  std::vector<Vec3> p(field.grid().distinctNodeCount());
  for (protocol::DistinctId id = 0; id < p.size(); ++id) {
    const double* q = field.at(id);
    p[id] = {q[0], q[1], q[2]};
  }
  const std::vector<double> areas = sphericalAreas(g, p);
  r.areaUniformity = uniformity(areas);
  r.foldedTriangles = std::size_t(std::count_if(areas.begin(), areas.end(), [](double a) { return !(a > 0); }));
  if (report) *report = r;
  return field;
}

}  // namespace membrane::remesh
