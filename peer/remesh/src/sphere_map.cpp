#include "membrane/remesh/sphere_map.hpp"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "membrane/geometry/vec3.hpp"

namespace membrane::remesh {

using namespace geometry;  // grid fields, meshes and Vec3 arithmetic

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

// Tutte's barycentric embedding of the mesh minus one triangle, in the plane, lifted to the
// sphere by inverse stereographic projection; the removed triangle becomes the cap around the
// north pole. Any positive symmetric edge weights keep the planar map one to one (Tutte,
// Floater), so the weights are free to fight Tutte's squeeze of long parts: after each solve
// every vertex's stretch (input area against area on the sphere, around it) divides the
// weights of its edges, as in Yoshizawa, Belyaev and Seidel's stretch minimisation, and the
// best fold-free map is kept.
class TutteMap {
 public:
  /// capScale multiplies the share of the sphere the cut fan's cap gets (at most one half).
  /// pole: the vertex whose fan is cut out (see cutCandidates).
  TutteMap(const SurfaceMesh& mesh, const Adjacency& adj, std::uint32_t pole, double capScale)
      : mesh_(mesh), adj_(adj), pole_(pole) {
    const std::size_t n = mesh.vertices.size();
    share_.resize(mesh.triangles.size());
    double total = 0;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tri = mesh.triangles[t];
      total += share_[t] = 0.5 * norm(cross(mesh.vertices[tri[1]] - mesh.vertices[tri[0]], mesh.vertices[tri[2]] - mesh.vertices[tri[0]]));
    }
    for (double& a : share_) a /= total;
    // The pole goes to the north pole, its ring onto a regular polygon (a convex boundary
    // with as many sides as the vertex has neighbours, which keeps the triangles next to it
    // less obtuse than a triangular boundary would).
    std::vector<std::uint32_t> next(n, kNoVertex);
    double fanShare = 0;
    for (const std::uint32_t t : adj.triangles[pole_]) {
      const auto& tri = mesh.triangles[t];
      const int k = tri[0] == pole_ ? 0 : tri[1] == pole_ ? 1 : 2;
      next[tri[std::size_t((k + 1) % 3)]] = tri[std::size_t((k + 2) % 3)];
      fanShare += share_[t];
    }
    std::vector<std::uint32_t> ring{adj.neighbours[pole_].front()};
    while (ring.size() <= adj.neighbours[pole_].size()) {
      const std::uint32_t after = next[ring.back()];
      if (after == kNoVertex || after == ring.front()) break;
      ring.push_back(after);
    }
    if (ring.size() != adj.neighbours[pole_].size()) throw std::runtime_error("mesh to sphere: the cut vertex's ring is not one cycle");
    // The ring on a circle of radius R lifts to the circle at z = (R^2 - 1) / (R^2 + 1); the
    // cap above it, the fan, then holds 1 / (R^2 + 1) of the sphere: its share of the input.
    capShare_ = std::clamp(fanShare * capScale, 1e-9, 0.5);
    const double radius = std::sqrt(1.0 / capShare_ - 1.0);
    column_.assign(n, -1);
    u_.assign(n, 0);
    v_.assign(n, 0);
    std::vector<bool> fixed(n, false);
    fixed[pole_] = true;
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const double angle = 2.0 * std::numbers::pi * double(k) / double(ring.size());
      u_[ring[k]] = radius * std::cos(angle);
      v_[ring[k]] = radius * std::sin(angle);
      fixed[ring[k]] = true;
    }
    for (std::size_t i = 0; i < n; ++i)
      if (!fixed[i]) column_[i] = unknowns_++;
  }

  /// One solve with edge weight 1 / sqrt(s_i s_j) for vertex factors s.
  std::vector<Vec3> solve(const std::vector<double>& s) {
    std::vector<Eigen::Triplet<double>> entries;
    Eigen::VectorXd bu = Eigen::VectorXd::Zero(unknowns_), bv = Eigen::VectorXd::Zero(unknowns_);
    for (std::size_t i = 0; i < mesh_.vertices.size(); ++i) {
      if (column_[i] < 0) continue;
      double diagonal = 0;
      for (const std::uint32_t j : adj_.neighbours[i]) {
        const double w = 1.0 / std::sqrt(s[i] * s[j]);
        diagonal += w;
        if (column_[j] >= 0) {
          entries.emplace_back(column_[i], column_[j], -w);
        } else {
          bu[column_[i]] += w * u_[j];
          bv[column_[i]] += w * v_[j];
        }
      }
      entries.emplace_back(column_[i], column_[i], diagonal);
    }
    Eigen::SparseMatrix<double> L(unknowns_, unknowns_);
    L.setFromTriplets(entries.begin(), entries.end());
    if (!analysed_) {
      solver_.analyzePattern(L);  // the pattern never changes: analyse it once
      analysed_ = true;
    }
    solver_.factorize(L);
    if (solver_.info() != Eigen::Success) throw std::runtime_error("mesh to sphere: the Tutte system could not be factored");
    const Eigen::VectorXd su = solver_.solve(bu), sv = solver_.solve(bv);
    std::vector<Vec3> p(mesh_.vertices.size());
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double x = column_[i] >= 0 ? su[column_[i]] : u_[i];
      const double y = column_[i] >= 0 ? sv[column_[i]] : v_[i];
      const double r2 = x * x + y * y;
      p[i] = {2 * x / (1 + r2), 2 * y / (1 + r2), (r2 - 1) / (1 + r2)};
    }
    p[pole_] = {0, 0, 1};
    // The lift keeps or reverses orientation with the boundary's direction: mirror if the
    // triangles came out inside-out.
    if (countFolded(mesh_.triangles, p) * 2 > mesh_.triangles.size()) {
      for (Vec3& x : p) x[0] = -x[0];
    }
    return p;
  }

  /// Per vertex, sqrt of the input-area-weighted mean of (input share / sphere share) over
  /// its triangles; and the mean of that ratio over the mesh (1 for an area-preserving map).
  double capShare() const { return capShare_; }

  double stretch(const std::vector<Vec3>& p, std::vector<double>& perVertex) const {
    std::vector<double> sum(p.size(), 0), weight(p.size(), 0);
    double total = 0;
    for (std::size_t t = 0; t < mesh_.triangles.size(); ++t) {
      const auto& tri = mesh_.triangles[t];
      const double solid = std::max(sphericalArea(p[tri[0]], p[tri[1]], p[tri[2]]) / (4.0 * std::numbers::pi), 1e-300);
      const double ratio = share_[t] / solid;
      total += share_[t] * ratio;
      for (const std::uint32_t v : tri) {
        sum[v] += share_[t] * ratio;
        weight[v] += share_[t];
      }
    }
    perVertex.resize(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) perVertex[i] = weight[i] > 0 ? std::sqrt(sum[i] / weight[i]) : 1.0;
    return total;
  }

 private:
  const SurfaceMesh& mesh_;
  const Adjacency& adj_;
  static constexpr std::uint32_t kNoVertex = 0xffffffffu;
  double capShare_ = 0;
  std::uint32_t pole_;
  std::vector<int> column_;
  std::vector<double> u_, v_, share_;
  int unknowns_ = 0;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver_;
  bool analysed_ = false;
};

// The planar Tutte map never folds, but the lift can: a sliver whose circumcircle is huge
// becomes a spherical triangle the wrong way round. Local repair: each vertex of a folded
// triangle moves toward the mean of its neighbours, as far as makes fewer triangles around
// it folded, for a few rounds. Returns the folds left.
std::size_t repairFolds(std::vector<Vec3>& p, const Adjacency& adj, const std::vector<Triangle>& tris, int rounds) {
  std::size_t folded = countFolded(tris, p);
  std::vector<char> suspect(p.size());
  std::vector<std::uint32_t> suspects;
  for (int round = 0; round < rounds && folded > 0; ++round) {
    // The corners of folded triangles and their neighbours (a fold is sometimes undone by
    // moving the vertex next to it), each once, in index order.
    std::fill(suspect.begin(), suspect.end(), 0);
    for (const auto& t : tris) {
      if (positive(p, t)) continue;
      for (const std::uint32_t i : t) {
        suspect[i] = 1;
        for (const std::uint32_t j : adj.neighbours[i]) suspect[j] = 1;
      }
    }
    suspects.clear();
    for (std::uint32_t i = 0; i < p.size(); ++i)
      if (suspect[i]) suspects.push_back(i);
    for (const std::uint32_t i : suspects) {
      auto foldedAround = [&] {
        int count = 0;
        for (const std::uint32_t t : adj.triangles[i]) count += !positive(p, tris[t]);
        return count;
      };
      const int before = foldedAround();
      if (before == 0) continue;
      Vec3 mean{0, 0, 0};
      for (const std::uint32_t j : adj.neighbours[i]) mean = mean + p[j];
      if (!(norm(mean) > 0)) continue;
      const Vec3 start = p[i], target = unit(mean);
      for (double step = 1.0; step > 1.0 / 256; step *= 0.5) {
        p[i] = unit((1 - step) * start + step * target);
        if (foldedAround() < before) break;
        p[i] = start;
      }
    }
    const std::size_t before = folded;
    folded = countFolded(tris, p);
    if (folded >= before) break;  // no progress: on a bar squeezed below double precision, 20 rounds of it took seconds
  }
  return folded;
}

// Vertices whose fan to cut, best first: the one nearest the area centroid (the middle of
// the shape, so that Tutte's squeeze, which grows with the distance from the cut, is split
// between the shape's ends), then a few spread over the mesh (fixed choice) in case the
// first one's lift folds.
std::vector<std::uint32_t> cutCandidates(const SurfaceMesh& mesh) {
  const Vec3 centre = areaCentroid(mesh);
  std::uint32_t nearestVertex = 0;
  double nearest = INFINITY;
  for (std::uint32_t i = 0; i < mesh.vertices.size(); ++i) {
    const double d = norm(mesh.vertices[i] - centre);
    if (d < nearest) {
      nearest = d;
      nearestVertex = i;
    }
  }
  std::vector<std::uint32_t> result{nearestVertex};
  const std::size_t n = mesh.vertices.size();
  for (const std::size_t k : {n / 3, (2 * n) / 3, n / 7}) result.push_back(std::uint32_t(k));
  return result;
}

std::vector<Vec3> tutteMap(const SurfaceMesh& mesh, const Adjacency& adj, int reweightings, int& accepted) {
  constexpr int kRepairRounds = 20;
  // The lift folds slivers next to the cap; a larger cap (the cut ring nearer the equator)
  // usually folds fewer. Start with the fan's fair share of the sphere and grow the cap up
  // to a hemisphere until the lift is clean, keeping the cap that folds least.
  std::vector<double> factor(mesh.vertices.size(), 1.0), stretch, trial(mesh.vertices.size()), trialStretch;
  std::vector<Vec3> best;
  std::size_t bestFolded = SIZE_MAX;
  double bestScale = 1.0;
  std::uint32_t bestPole = 0;
  for (const std::uint32_t pole : cutCandidates(mesh)) {
    for (double capScale = 1.0;; capScale *= 4.0) {
      TutteMap candidate(mesh, adj, pole, capScale);
      std::vector<Vec3> p = candidate.solve(factor);
      const std::size_t folded = repairFolds(p, adj, mesh.triangles, kRepairRounds);
      if (folded < bestFolded) {
        bestFolded = folded;
        best = std::move(p);
        bestScale = capScale;
        bestPole = pole;
      }
      if (bestFolded == 0 || candidate.capShare() >= 0.5) break;
    }
    // A lift that leaves more than 1% of the triangles folded has a part squeezed below
    // double precision, and no other cut has mended one: the 57,504-face dumbbell's four cuts
    // left 3,232 to 3,453 folded each, after 31 factorizations (2.4 s); the stretch map then
    // takes over.
    if (bestFolded == 0 || bestFolded > mesh.triangles.size() / 100) break;
  }
  TutteMap map(mesh, adj, bestPole, bestScale);
  double bestStretch = map.stretch(best, stretch);
  // Reweighting, keeping the best map by (folded triangles, stretch): a step that spreads
  // the squeezed parts often unfolds what the first lift left folded.
  double exponent = 1.0;  // halved whenever a step overshoots
  for (int k = 0; k < reweightings && exponent > 1.0 / 16; ++k) {
    for (std::size_t i = 0; i < factor.size(); ++i) trial[i] = std::clamp(factor[i] * std::pow(stretch[i], exponent), 1e-12, 1e12);
    std::vector<Vec3> p = map.solve(trial);
    const std::size_t folded = repairFolds(p, adj, mesh.triangles, kRepairRounds);
    const double s = map.stretch(p, trialStretch);
    if (folded > bestFolded || (folded == bestFolded && !(s < bestStretch))) {
      exponent *= 0.5;
      continue;
    }
    factor.swap(trial);
    stretch.swap(trialStretch);
    ++accepted;
    best = std::move(p);
    bestStretch = s;
    bestFolded = folded;
  }
  return best;
}

}  // namespace

std::string_view toString(SphereMapPath path) {
  switch (path) {
    case SphereMapPath::Projection: return "projection";
    case SphereMapPath::Relaxation: return "relaxation";
    case SphereMapPath::Tutte: return "tutte";
    case SphereMapPath::Stretch: return "stretch";
  }
  return "projection";
}

namespace detail {

namespace {

// The arc between two unit vectors from their chord c: 2 asin(c / 2), by its Taylor series
// where c < 0.3 (to 1e-16; nearly every face of a fine level is that small, and libm's asin
// and atan2 were half the stretch map's time).
double arcOfChord(double c) {
  const double x = 0.5 * c;
  if (!(x < 0.15)) return 2 * std::asin(std::min(x, 1.0));
  const double y = x * x;
  // asin x = x (1 + y/6 + 3y^2/40 + 5y^3/112 + 35y^4/1152 + 63y^5/2816 + 231y^6/13312 + 143y^7/10240)
  const double series =
      1 + y * (1.0 / 6 + y * (3.0 / 40 + y * (5.0 / 112 + y * (35.0 / 1152 + y * (63.0 / 2816 + y * (231.0 / 13312 + y * (143.0 / 10240)))))));
  return 2 * x * series;
}

// The area of a spherical triangle, 2 atan(det / (1 + a.b + b.c + c.a)) (Van Oosterom and
// Strackee), by atan's series where that ratio is under 0.1 (to 1e-16).
double areaOfSphericalTriangle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double num = det(a, b, c), den = 1 + dot(a, b) + dot(b, c) + dot(c, a);
  if (!(den > 0) || !(std::abs(num) < 0.1 * den)) return 2 * std::atan2(num, den);
  const double t = num / den, u = t * t;
  return 2 * t * (1 - u * (1.0 / 3 - u * (1.0 / 5 - u * (1.0 / 7 - u * (1.0 / 9 - u * (1.0 / 11 - u * (1.0 / 13 - u * (1.0 / 15))))))));
}

}  // namespace

double arcBetween(const Vec3& a, const Vec3& b) { return arcOfChord(norm(b - a)); }

std::optional<FlatTriangle> layFlat(const Vec3& a, const Vec3& b, const Vec3& c) { return layFlat(a, b, c, arcBetween(b, c)); }

std::optional<FlatTriangle> layFlat(const Vec3& a, const Vec3& b, const Vec3& c, double bc) {
  FlatTriangle flat;
  flat.area = areaOfSphericalTriangle(a, b, c);
  if (!(flat.area > 0)) return std::nullopt;
  const double ab = arcOfChord(norm(b - a)), ca = arcOfChord(norm(a - c));
  if (!(ab > 0)) return std::nullopt;
  flat.x1 = ab;
  flat.x2 = (ab * ab + ca * ca - bc * bc) / (2 * ab);
  const double height2 = ca * ca - flat.x2 * flat.x2;
  if (!(height2 > 0)) return std::nullopt;
  flat.y2 = std::sqrt(height2);
  return flat;
}

}  // namespace detail

MapStretch measureStretch(const SurfaceMesh& mesh, const std::vector<Vec3>& parameter, double shareAbove) {
  double surfaceArea = 0, parameterArea = 0, weightedL2 = 0, solid = 0;
  std::vector<double> largestOf(mesh.triangles.size()), areaOf(mesh.triangles.size());  // G before scaling, surface area
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    const Triangle& t = mesh.triangles[i];
    const Vec3 p0 = unit(parameter[t[0]]), p1 = unit(parameter[t[1]]), p2 = unit(parameter[t[2]]);
    const Vec3 &q0 = mesh.vertices[t[0]], &q1 = mesh.vertices[t[1]], &q2 = mesh.vertices[t[2]];
    solid += sphericalArea(p0, p1, p2);
    const double area = 0.5 * norm(cross(q1 - q0, q2 - q0));
    surfaceArea += area;
    areaOf[i] = area;
    const auto flat = detail::layFlat(p0, p1, p2);
    if (!flat) {
      largestOf[i] = std::numeric_limits<double>::infinity();
      continue;
    }
    parameterArea += flat->area;
    // The Jacobian's columns, d/ds and d/dt of the surface point, with the flat triangle
    // scaled to the spherical area: lengths by sqrt(area / flat area).
    const double toSpherical = std::sqrt(flat->area / (0.5 * flat->x1 * flat->y2));
    const Vec3 ds = (1.0 / (toSpherical * flat->x1)) * (q1 - q0);
    const Vec3 dt = (1.0 / (toSpherical * flat->y2)) * ((q2 - q0) - (toSpherical * flat->x2) * ds);
    const double a = dot(ds, ds), b = dot(ds, dt), c = dot(dt, dt);
    weightedL2 += 0.5 * (a + c) * area;
    largestOf[i] = std::sqrt(0.5 * (a + c + std::sqrt((a - c) * (a - c) + 4 * b * b)));
  }
  MapStretch out;
  out.degree = solid / (4.0 * std::numbers::pi);
  if (!(surfaceArea > 0) || !(parameterArea > 0)) return out;
  // Scaling the domain by k divides the Jacobian by k: k^2 = surface area / parameter area.
  const double k = std::sqrt(surfaceArea / parameterArea);
  out.l2Efficiency = 1.0 / (weightedL2 / surfaceArea / (k * k));
  double stretched = 0;
  for (std::size_t i = 0; i < largestOf.size(); ++i) {
    const double g = largestOf[i] / k;
    out.maxStretch = std::max(out.maxStretch, g);
    if (g > shareAbove) stretched += areaOf[i];
  }
  out.stretchedShare = stretched / surfaceArea;
  return out;
}

std::size_t countFolded(const std::vector<Triangle>& triangles, const std::vector<Vec3>& onSphere) {
  std::size_t folded = 0;
  for (const auto& t : triangles) folded += !positive(onSphere, t);
  return folded;
}

namespace {

// The paper's projection and relaxation, else the Tutte fallback.
SphereMap fastMap(const SurfaceMesh& mesh, const SphereMapOptions& options) {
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

  // No relaxation after it: uniform smoothing would undo what the reweighting balanced.
  result.path = SphereMapPath::Tutte;
  p = tutteMap(mesh, adj, options.reweightings, result.sweeps);
  result.foldedTriangles = countFolded(mesh.triangles, p);
  if (result.foldedTriangles != 0) {
    throw std::runtime_error("mesh to sphere: " + std::to_string(result.foldedTriangles) +
                             " triangles are still folded after the Tutte fallback");
  }
  result.points = std::move(p);
  return result;
}

}  // namespace

SphereMap mapToSphere(const SurfaceMesh& mesh, const SphereMapOptions& options) {
  // The fast paths first: where the map they give stretches little of the surface by more
  // than stretchAbove (a limb squeezed into a small cap stretches by hundreds or more), it
  // stands.
  // Otherwise, or where even the Tutte fallback cannot keep a long limb apart in double
  // precision, the stretch-minimizing map is made and the one with the better L2 stretch kept.
  if (options.progress) options.progress(0.0);
  std::optional<SphereMap> fast;
  std::string fastError;
  double fastEfficiency = 0;
  try {
    fast = fastMap(mesh, options);
    const MapStretch stretch = measureStretch(mesh, fast->points, options.stretchAbove);
    fastEfficiency = stretch.l2Efficiency;
    if (!(stretch.stretchedShare > options.stretchedShare)) return *fast;
  } catch (const std::runtime_error& e) {
    fastError = e.what();
  }
  StretchMapOptions stretchOptions = options.stretch;
  if (options.progress && !stretchOptions.progress) stretchOptions.progress = options.progress;
  auto stretched = stretchMinimizingMap(mesh, stretchOptions);
  if (stretched && (!fast || measureStretch(mesh, *stretched).l2Efficiency > fastEfficiency)) {
    SphereMap result;
    result.points = std::move(*stretched);
    result.path = SphereMapPath::Stretch;
    return result;
  }
  if (!fast) throw std::runtime_error(fastError + ", and the stretch-minimizing map failed too");
  return *fast;
}

}  // namespace membrane::remesh
