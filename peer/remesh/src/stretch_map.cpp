// The coarse-to-fine stretch-minimizing map of a closed genus-0 mesh onto the sphere, after
// Praun and Hoppe, "Spherical parametrization and remeshing" (SIGGRAPH 2003):
//
// 1. Simplify: half-edge collapses, least quadric error first (Garland and Heckbert), each
//    kept only if the link condition holds (the mesh stays a triangulated sphere) and no face
//    turns by more than 60 degrees or becomes a sliver, down to four vertices. Every collapse
//    is recorded so that it can be undone, with the input area it hands on (below).
// 2. Embed the tetrahedron left as a regular tetrahedron on the sphere.
// 3. Refine: undo the collapses in reverse. Each split places both ends of its edge (the
//    vertex kept may step aside, the vertex put back goes into the kernel of its ring), so
//    the map stays one to one at every step; then they and their ring move to lower the
//    energy. Each time the vertex count has grown by `growth`, every vertex moves again.
//
// The energy is Sander et al.'s L2 stretch of the map from the sphere onto the surface,
// weighted by surface area: the sum over faces of A (G^2 + g^2) / 2, with each parameter
// triangle at its spherical area and each coarse face standing for the input's area it
// represents (see faceEnergy and Optimizer). It is +infinity where a face folds: a barrier
// that keeps every move inside the one-to-one maps.
//
// Four things the paper leaves open decide whether this works at all. Three were found on a
// 642-vertex sphere, whose best map (central projection) is known: chord triangles let the
// coarse levels drift from it (efficiency 0.00 at the end; 1.00 at spherical areas); a split
// that keeps `to` where it was leaves `from` a kernel a hair wide; and a ring can be positive
// face by face yet wind twice (a cover of degree 2, seen on CGAL's handle). The fourth: the
// flat triangle through a face's corners is the wrong shape for a face that is a band along a
// great circle (fat where the band is thin), so the energy did not see the bands the map laid
// across big faces, and grid edges crossing them spanned half the object. The parameter
// triangle is now the one with the arcs for sides (detail::layFlat); that took the level-7
// Hausdorff distance of CGAL's handle from 0.019 to 0.005 and of the star from 0.024 to 0.007.
//
// Known weakness, measured with the chord triangles: the result depends on the collapse order
// down to rounding. Summing the quadrics in another order (Eigen's Matrix4d) left the level-7
// Hausdorff distance of CGAL's hand and retinal as they were, but took handle's from 0.019 to
// 0.033, and a 6,368-face dumbbell's map from efficiency 0.096 to 1.4e-7: the local moves end
// in whichever minimum the coarse levels lead to.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <queue>
#include <vector>

#include "membrane/geometry/vec3.hpp"
#include "membrane/remesh/sphere_map.hpp"

namespace membrane::remesh {

using namespace geometry;

namespace {

using protocol::Triangle;
using Index = std::uint32_t;
constexpr Index kNone = std::numeric_limits<Index>::max();

struct Collapse {
  Index from = 0, to = 0;          // from went into to
  Index removed[2] = {kNone, kNone};  // the faces on the edge
  std::uint32_t firstRewritten = 0, rewrittenCount = 0;  // into Progressive::rewritten
  std::uint32_t firstSaved = 0, savedCount = 0;          // into Progressive::saved
};

// The face's corners turned so that v comes first (v must be one of them).
Triangle startingAt(Triangle t, Index v) {
  while (t[0] != v) t = {t[1], t[2], t[0]};
  return t;
}

// The mesh as collapses and their undoing leave it: each face's corners now, which faces each
// vertex is in now, and the record of the collapses.
class Progressive {
 public:
  explicit Progressive(const SurfaceMesh& mesh) : mesh_(mesh), faces_(mesh.triangles), alive_(faces_.size(), 1), of_(mesh.vertices.size()) {
    for (Index f = 0; f < faces_.size(); ++f)
      for (const Index v : faces_[f]) of_[v].push_back(f);
    active_.assign(mesh.vertices.size(), 1);
    activeCount_ = mesh.vertices.size();
    represented_.resize(faces_.size());
    for (Index f = 0; f < faces_.size(); ++f) represented_[f] = area3(f);
  }

  const std::vector<Index>& facesOf(Index v) const { return of_[v]; }
  const Triangle& face(Index f) const { return faces_[f]; }
  /// The input's area a face stands for now: its own at the finest level; each collapse gives
  /// the area of the two faces it removes to the faces around the vertex kept.
  double represented(Index f) const { return represented_[f]; }
  double area3(Index f) const {
    const Triangle& t = faces_[f];
    return 0.5 * norm(cross(mesh_.vertices[t[1]] - mesh_.vertices[t[0]], mesh_.vertices[t[2]] - mesh_.vertices[t[0]]));
  }
  std::size_t activeCount() const { return activeCount_; }
  bool active(Index v) const { return active_[v] != 0; }

  void neighbours(Index v, std::vector<Index>& out) const {
    out.clear();
    for (const Index f : of_[v])
      for (const Index w : faces_[f])
        if (w != v) out.push_back(w);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

  /// Collapses from into to if that keeps a triangulated sphere whose faces neither turn much
  /// nor become slivers.
  bool tryCollapse(Index from, Index to) {
    if (!active_[from] || !active_[to] || from == to || activeCount_ <= 4) return false;
    Index onEdge[2] = {kNone, kNone};
    int edgeFaces = 0;
    for (const Index f : of_[from]) {
      const Triangle& t = faces_[f];
      if (t[0] == to || t[1] == to || t[2] == to) {
        if (edgeFaces == 2) return false;
        onEdge[edgeFaces++] = f;
      }
    }
    if (edgeFaces != 2) return false;
    // The link condition: the vertices next to both are exactly the two opposite the edge.
    neighbours(from, scratchA_);
    neighbours(to, scratchB_);
    std::size_t common = 0;
    for (std::size_t i = 0, j = 0; i < scratchA_.size() && j < scratchB_.size();) {
      if (scratchA_[i] < scratchB_[j]) {
        ++i;
      } else if (scratchB_[j] < scratchA_[i]) {
        ++j;
      } else {
        ++common;
        ++i;
        ++j;
      }
    }
    if (common != 2) return false;
    // No face of from's that stays may turn by more than 60 degrees when from moves onto to
    // (unless flips are allowed, the last resort: the coarse mesh only guides the map, its
    // topology is what must hold).
    const Vec3& target = mesh_.vertices[to];
    for (const Index f : of_[from]) {
      if (allowFlips_) break;
      if (f == onEdge[0] || f == onEdge[1]) continue;
      const Triangle& t = faces_[f];
      Vec3 p[3], q[3];
      for (int k = 0; k < 3; ++k) {
        p[k] = mesh_.vertices[t[std::size_t(k)]];
        q[k] = t[std::size_t(k)] == from ? target : p[k];
      }
      const Vec3 before = cross(p[1] - p[0], p[2] - p[0]), after = cross(q[1] - q[0], q[2] - q[0]);
      if (!(dot(before, after) > 0.5 * norm(before) * norm(after))) return false;
      // Nor become a sliver: the coarse mesh's shapes are the map's at its coarse levels, and a
      // sliver there leaves a thin kernel for every vertex put back into it later.
      const double longest = std::max({norm(q[1] - q[0]), norm(q[2] - q[1]), norm(q[0] - q[2])});
      if (norm(after) < minQuality_ * longest * longest) return false;
    }
    Collapse c;
    c.from = from;
    c.to = to;
    c.removed[0] = onEdge[0];
    c.removed[1] = onEdge[1];
    c.firstRewritten = std::uint32_t(rewritten_.size());
    c.firstSaved = std::uint32_t(saved_.size());
    double given = 0;
    for (const Index f : onEdge) given += represented_[f];
    for (const Index f : onEdge) {
      alive_[f] = 0;
      for (const Index w : faces_[f]) {
        if (w != from) std::erase(of_[w], f);
      }
    }
    for (const Index f : of_[from]) {
      if (f == onEdge[0] || f == onEdge[1]) continue;
      for (int k = 0; k < 3; ++k) {
        if (faces_[f][std::size_t(k)] == from) {
          faces_[f][std::size_t(k)] = to;
          rewritten_.push_back({f, k});
        }
      }
      of_[to].push_back(f);
    }
    of_[from].clear();
    c.rewrittenCount = std::uint32_t(rewritten_.size()) - c.firstRewritten;
    double sum = 0;
    for (const Index f : of_[to]) sum += represented_[f];
    for (const Index f : of_[to]) {
      saved_.push_back({f, represented_[f]});
      represented_[f] += sum > 0 ? given * represented_[f] / sum : given / double(of_[to].size());
    }
    c.savedCount = std::uint32_t(saved_.size()) - c.firstSaved;
    collapses_.push_back(c);
    active_[from] = 0;
    --activeCount_;
    return true;
  }

  /// Undoes the last collapse not yet undone; returns it.
  const Collapse& split() {
    const Collapse& c = collapses_[--undone_];
    for (std::uint32_t i = 0; i < c.savedCount; ++i) represented_[saved_[c.firstSaved + i].first] = saved_[c.firstSaved + i].second;
    for (std::uint32_t i = 0; i < c.rewrittenCount; ++i) {
      const auto [f, k] = rewritten_[c.firstRewritten + i];
      faces_[f][std::size_t(k)] = c.from;
      std::erase(of_[c.to], f);
      if (of_[c.from].empty() || of_[c.from].back() != f) of_[c.from].push_back(f);
    }
    for (const Index f : c.removed) {
      alive_[f] = 1;
      for (const Index w : faces_[f]) of_[w].push_back(f);
    }
    active_[c.from] = 1;
    ++activeCount_;
    return c;
  }
  void startRefining() { undone_ = collapses_.size(); }
  void allowFlips() { allowFlips_ = true; }
  void setMinQuality(double q) { minQuality_ = q; }
  std::size_t toUndo() const { return undone_; }

  std::vector<Index> activeVertices() const {
    std::vector<Index> out;
    for (Index v = 0; v < active_.size(); ++v)
      if (active_[v]) out.push_back(v);
    return out;
  }

 private:
  const SurfaceMesh& mesh_;
  std::vector<Triangle> faces_;
  std::vector<char> alive_;
  std::vector<std::vector<Index>> of_;
  std::vector<char> active_;
  std::size_t activeCount_ = 0;
  std::vector<Collapse> collapses_;
  std::vector<std::pair<Index, int>> rewritten_;  // (face, corner) that held `from`
  std::vector<double> represented_;
  std::vector<std::pair<Index, double>> saved_;   // (face, represented area before a collapse)
  std::size_t undone_ = 0;
  bool allowFlips_ = false;
  double minQuality_ = 0;  // twice the area over the longest edge squared: sqrt(3)/2 for an equilateral face
  std::vector<Index> scratchA_, scratchB_;
};

// Quadric error (Garland, Heckbert 1997) of a vertex: the area-weighted sum of the squared
// distances to the planes of the input faces it stands for, x^T Q x with x = (p, 1), Q kept as
// its upper triangle. (Eigen's Matrix4d sums in another order: the last bits of near-equal
// costs then break ties differently, and this map depends on its collapse order: see the top
// of this file.)
struct Quadric {
  std::array<double, 10> q{};
  void addPlane(const Vec3& n, double d, double w) {
    const double v[4] = {n[0], n[1], n[2], d};
    int k = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) q[std::size_t(k++)] += w * v[i] * v[j];
  }
  void add(const Quadric& o) {
    for (std::size_t k = 0; k < 10; ++k) q[k] += o.q[k];
  }
  double at(const Vec3& p) const {
    const double v[4] = {p[0], p[1], p[2], 1.0};
    double sum = 0;
    int k = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i; j < 4; ++j) sum += (i == j ? 1.0 : 2.0) * q[std::size_t(k++)] * v[i] * v[j];
    return sum;
  }
};

// Half-edge collapses, least quadric error first (plus a little of the edge's length, so that
// flat regions coarsen evenly), until four vertices are left; false if it got stuck.
bool simplify(const SurfaceMesh& mesh, Progressive& pm) {
  const std::size_t n = mesh.vertices.size();
  std::vector<Quadric> quadric(n);
  double totalArea = 0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    const Vec3 normal = cross(b - a, c - a);
    const double twice = norm(normal);
    if (!(twice > 0)) continue;
    const Vec3 u = (1.0 / twice) * normal;
    totalArea += 0.5 * twice;
    for (const Index v : t) quadric[v].addPlane(u, -dot(u, a), 0.5 * twice);
  }
  const double lengthWeight = 1e-2 * totalArea / double(mesh.triangles.size());
  struct Candidate {
    double cost;
    Index from, to;
    std::uint32_t stamp;  // of `to`'s quadric when pushed
    bool operator>(const Candidate& o) const { return cost > o.cost; }
  };
  std::vector<std::uint32_t> stamp(n, 0);
  std::vector<Index> ring;
  bool flipsAllowed = false;
  double quality = 0.2;
  pm.setMinQuality(quality);
  for (int pass = 0; pass < 32 && pm.activeCount() > 4; ++pass) {
    std::priority_queue<Candidate, std::vector<Candidate>, std::greater<>> queue;
    const auto push = [&](Index v) {
      pm.neighbours(v, ring);
      for (const Index w : ring) {
        Quadric both = quadric[v];
        both.add(quadric[w]);
        const double length2 = dot(mesh.vertices[w] - mesh.vertices[v], mesh.vertices[w] - mesh.vertices[v]);
        queue.push({both.at(mesh.vertices[w]) + lengthWeight * length2, v, w, stamp[w]});
        queue.push({both.at(mesh.vertices[v]) + lengthWeight * length2, w, v, stamp[v]});
      }
    };
    for (const Index v : pm.activeVertices()) push(v);
    const std::size_t before = pm.activeCount();
    while (!queue.empty() && pm.activeCount() > 4) {
      const Candidate c = queue.top();
      queue.pop();
      if (c.stamp != stamp[c.to] || !pm.active(c.from) || !pm.active(c.to)) continue;
      if (pm.tryCollapse(c.from, c.to)) {
        quadric[c.to].add(quadric[c.from]);
        ++stamp[c.to];
        push(c.to);
      }
    }
    if (pm.activeCount() == before) {
      if (quality > 0) {
        quality = quality > 0.05 ? quality / 2 : 0.0;
        pm.setMinQuality(quality);
        continue;
      }
      if (flipsAllowed) return false;
      pm.allowFlips();
      flipsAllowed = true;
    }
  }
  return pm.activeCount() == 4;
}

struct FaceWeights {
  double represented = 0;  // the input's area the face stands for
  double toSurface = 1;    // 4 pi over the input's area
  double inverse = 0;      // the weight of the inverse stretch
};

// The L2 stretch energy of one face: surface area times (G^2 + g^2) / 2 of the affine map from
// its parameter triangle to its surface triangle, +infinity when the parameter triangle is not
// positive. The parameter triangle is the spherical one laid flat (detail::layFlat: a band
// along a great circle stays a sliver; the flat triangle through its corners would be fat)
// and scaled to its spherical area: the parameter triangles then cover exactly 4 pi whatever
// the map, and no map lowers its energy by making every chord longer (with plain chords the
// coarse levels drift from the isometric map of a sphere, and their kernels with them).
double stretchEnergy(const detail::FlatTriangle& flat, const Vec3& q01, const Vec3& q02, double area, const FaceWeights& w) {
  const Vec3 ds = (1.0 / flat.x1) * q01;
  const Vec3 dt = (1.0 / flat.y2) * (q02 - flat.x2 * ds);
  // |J|^2 = G^2 + g^2 with the parameter triangle at its spherical area and the surface
  // triangle at the area it stands for; |J^-1|^2 = |J|^2 / det(J)^2.
  const double scale = w.represented / std::max(area, 1e-3 * w.represented);
  const double stretch2 = (dot(ds, ds) + dot(dt, dt)) * (0.5 * flat.x1 * flat.y2 / flat.area) * scale;
  const double ratio = flat.area / w.represented;
  const double inverse2 = stretch2 * ratio * ratio;
  return 0.5 * w.represented * (w.toSurface * stretch2 + w.inverse / w.toSurface * inverse2);
}

double faceEnergy(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& q0, const Vec3& q1, const Vec3& q2,
                  const FaceWeights& w) {
  const auto flat = detail::layFlat(p0, p1, p2);
  if (!flat) return std::numeric_limits<double>::infinity();
  return stretchEnergy(*flat, q1 - q0, q2 - q0, 0.5 * norm(cross(q1 - q0, q2 - q0)), w);
}

// The energy of a face at a coarse level stands for the input's area the face represents
// (Progressive::represented), not its own: its surface triangle is scaled to that area, which
// multiplies its energy by (represented / own)^2. A split then gives back area that the coarse
// map had already made room for, instead of asking for room its neighbours have taken.
class Optimizer {
 public:
  Optimizer(const SurfaceMesh& mesh, const Progressive& pm, std::vector<Vec3>& p, double inverse) : mesh_(mesh), pm_(pm), p_(p), inverse_(inverse) {
    double total = 0;
    for (const Triangle& t : mesh.triangles) total += 0.5 * norm(cross(mesh.vertices[t[1]] - mesh.vertices[t[0]], mesh.vertices[t[2]] - mesh.vertices[t[0]]));
    toSurface_ = 4 * std::numbers::pi / total;
  }

  /// The energy of face f where the map has its corners now.
  double faceEnergyOf(Index f) const {
    const Triangle& t = pm_.face(f);
    return faceEnergy(p_[t[0]], p_[t[1]], p_[t[2]], mesh_.vertices[t[0]], mesh_.vertices[t[1]], mesh_.vertices[t[2]], weights(f));
  }

  /// The energy of v's faces with v at x.
  double energyAt(Index v, const Vec3& x) const {
    ringOf(v, ring_);
    return ringEnergy(ring_, x);
  }

  /// The same for many places of v while its ring stays: hold the ring, then ask.
  void holdRing(Index v) { ringOf(v, held_); }
  double heldEnergyAt(const Vec3& x) const { return ringEnergy(held_, x); }

  /// Whether v's faces go once around it: their angles at v add up to 2 pi. Every face can be
  /// positive and the ring still wind twice (a vertex inside a pentagram), which covers the
  /// sphere twice; only a placement that jumps can make one, and each is checked.
  bool windsOnce(Index v) const {
    const Vec3& x = p_[v];
    double sum = 0;
    for (const Index f : pm_.facesOf(v)) {
      const Triangle t = startingAt(pm_.face(f), v);
      const Vec3 a = p_[t[1]] - dot(p_[t[1]], x) * x, b = p_[t[2]] - dot(p_[t[2]], x) * x;
      sum += std::atan2(dot(x, cross(a, b)), dot(a, b));
    }
    return std::abs(sum - 2 * std::numbers::pi) < std::numbers::pi;
  }

  /// Up to `steps` descent steps of v, until one no longer lowers its energy.
  void improve(Index v, int steps) {
    for (int i = 0; i < steps && step(v); ++i) {
    }
  }

 private:
  FaceWeights weights(Index f) const { return {pm_.represented(f), toSurface_, inverse_}; }

  // One of v's faces as v sees it, turned to start at v (orientation kept), with what stays
  // when v moves worked out once: the arc between its other two corners and the surface's
  // edges from v. The energy (|J|^2, the areas) does not depend on which corner comes first.
  struct RingFace {
    Index a = 0, b = 0;
    double arcAB = 0;
    Vec3 qa{}, qb{};  // surface: a - v, b - v
    double area = 0;  // surface
    FaceWeights w;
  };

  void ringOf(Index v, std::vector<RingFace>& ring) const {
    ring.clear();
    const Vec3& q = mesh_.vertices[v];
    for (const Index f : pm_.facesOf(v)) {
      const Triangle t = startingAt(pm_.face(f), v);
      RingFace r;
      r.a = t[1];
      r.b = t[2];
      r.arcAB = detail::arcBetween(p_[r.a], p_[r.b]);
      r.qa = mesh_.vertices[r.a] - q;
      r.qb = mesh_.vertices[r.b] - q;
      r.area = 0.5 * norm(cross(r.qa, r.qb));
      r.w = weights(f);
      ring.push_back(r);
    }
  }

  double ringEnergy(const std::vector<RingFace>& ring, const Vec3& x) const {
    double sum = 0;
    for (const RingFace& r : ring) {
      const auto flat = detail::layFlat(x, p_[r.a], p_[r.b], r.arcAB);
      if (!flat) return std::numeric_limits<double>::infinity();
      sum += stretchEnergy(*flat, r.qa, r.qb, r.area, r.w);
    }
    return sum;
  }

  /// One descent step of v in its tangent plane: gradient and Hessian by central differences
  /// on the scale of v's smallest face, Newton's direction where the Hessian is positive
  /// definite (else the gradient's), then the least energy along it among halvings and
  /// doublings of the step (never at a fold: those cost +infinity, and a step cannot jump
  /// over one, the set where v's faces are positive being convex). False when nothing
  /// lowered the energy.
  bool step(Index v) {
    const Vec3 x = p_[v];
    // reach: the farthest neighbour; near: the smallest height of v over an opposite edge, the
    // scale on which its energy changes (a squeezed face is far smaller than the ring).
    double reach = 0, near = std::numeric_limits<double>::infinity();
    for (const Index f : pm_.facesOf(v)) {
      const Triangle& t = pm_.face(f);
      Index a = t[0], b = t[1];
      if (a == v) a = t[2];
      if (b == v) b = t[2];
      reach = std::max({reach, norm(p_[a] - x), norm(p_[b] - x)});
      const double base = norm(p_[b] - p_[a]);
      if (base > 0) near = std::min(near, norm(cross(p_[a] - x, p_[b] - x)) / base);
    }
    if (!(reach > 0) || !(near > 0) || !std::isfinite(near)) return false;
    const Vec3 helper = std::abs(x[0]) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    const Vec3 e1 = unit(cross(x, helper)), e2 = cross(x, e1);
    const double h = 1e-3 * near;
    ringOf(v, ring_);
    const auto energy = [&](const Vec3& y) { return ringEnergy(ring_, y); };
    const double e0 = energy(x);
    if (!std::isfinite(e0)) return false;
    const auto at = [&](double u, double w) { return energy(unit(x + u * e1 + w * e2)); };
    const double ep0 = at(h, 0), em0 = at(-h, 0), e0p = at(0, h), e0m = at(0, -h), epp = at(h, h), emm = at(-h, -h);
    const double g1 = (ep0 - em0) / (2 * h), g2 = (e0p - e0m) / (2 * h);
    if (!std::isfinite(g1) || !std::isfinite(g2) || !std::isfinite(epp) || !std::isfinite(emm)) return false;
    const double h11 = (ep0 - 2 * e0 + em0) / (h * h), h22 = (e0p - 2 * e0 + e0m) / (h * h);
    const double h12 = (epp - ep0 - e0p + 2 * e0 - em0 - e0m + emm) / (2 * h * h);
    const double g = std::hypot(g1, g2);
    if (!(g > 0)) return false;
    double d1 = -g1 / g, d2 = -g2 / g, length = 0.5 * reach;
    const double detH = h11 * h22 - h12 * h12;
    if (h11 > 0 && detH > 0) {
      const double n1 = -(h22 * g1 - h12 * g2) / detH, n2 = -(h11 * g2 - h12 * g1) / detH;
      const double nl = std::hypot(n1, n2);
      if (nl > 0 && std::isfinite(nl)) {
        d1 = n1 / nl;
        d2 = n2 / nl;
        length = std::min(nl, reach);
      }
    }
    const Vec3 direction = d1 * e1 + d2 * e2;
    double best = e0, bestStep = 0;
    for (double step = length; step > 1e-4 * near; step *= 0.5) {
      const double e = energy(unit(x + step * direction));
      if (e < best) {
        best = e;
        bestStep = step;
      } else if (bestStep > 0) {
        break;
      }
    }
    if (bestStep == length) {
      for (double step = 2 * length; step < reach; step *= 2) {
        const double e = energy(unit(x + step * direction));
        if (!(e < best)) break;
        best = e;
        bestStep = step;
      }
    }
    if (!(bestStep > 0) || !(best < e0 * (1 - 1e-12))) return false;
    p_[v] = unit(x + bestStep * direction);
    return true;
  }

  const SurfaceMesh& mesh_;
  const Progressive& pm_;
  std::vector<Vec3>& p_;
  mutable std::vector<RingFace> ring_;  // energyAt's and step's scratch
  std::vector<RingFace> held_;          // holdRing's
  double inverse_ = 0;
  double toSurface_ = 1;  // 4 pi over the input's area: the sphere scaled to the surface's area
};

// The centre of the kernel of a vertex's ring on the sphere: where it may go with each of its
// faces (it, x, y) positive. Each face asks P . (x cross y) > 0, a half-plane in the tangent
// plane at the ring's centre c (P = c + u e1 + v e2: the gnomonic projection, in which great
// circles are lines); their intersection, clipped to |u|, |v| <= 4, is a convex polygon whose
// area centroid is returned. nullopt when it is empty (or too thin to hold a point).
std::optional<Vec3> kernelCentre(const std::vector<std::pair<Vec3, Vec3>>& edges, std::vector<Vec3>* samples = nullptr) {
  Vec3 c{0, 0, 0};
  for (const auto& [x, y] : edges) c = c + x + y;
  if (!(norm(c) > 0)) return std::nullopt;
  c = unit(c);
  const Vec3 helper = std::abs(c[0]) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  const Vec3 e1 = unit(cross(c, helper)), e2 = cross(c, e1);
  std::vector<std::array<double, 2>> polygon = {{-4, -4}, {4, -4}, {4, 4}, {-4, 4}}, next;
  for (const auto& [x, y] : edges) {
    const Vec3 n = cross(x, y);
    const double a = dot(e1, n), b = dot(e2, n), k = dot(c, n);
    const auto side = [&](const std::array<double, 2>& q) { return a * q[0] + b * q[1] + k; };
    next.clear();
    for (std::size_t i = 0; i < polygon.size(); ++i) {
      const auto& p = polygon[i];
      const auto& q = polygon[(i + 1) % polygon.size()];
      const double sp = side(p), sq = side(q);
      if (sp > 0) next.push_back(p);
      if ((sp > 0) != (sq > 0)) {
        const double t = sp / (sp - sq);
        next.push_back({p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])});
      }
    }
    polygon.swap(next);
    if (polygon.size() < 3) return std::nullopt;
  }
  double area = 0, cu = 0, cv = 0;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const auto& p = polygon[i];
    const auto& q = polygon[(i + 1) % polygon.size()];
    const double w = p[0] * q[1] - q[0] * p[1];
    area += w;
    cu += (p[0] + q[0]) * w;
    cv += (p[1] + q[1]) * w;
  }
  if (!(std::abs(area) > 0)) return std::nullopt;
  const double mu = cu / (3 * area), mv = cv / (3 * area);
  if (samples) {
    samples->clear();
    for (const auto& q : polygon)
      for (const double w : {0.25, 0.5, 0.75}) samples->push_back(unit(c + (mu + w * (q[0] - mu)) * e1 + (mv + w * (q[1] - mv)) * e2));
  }
  return unit(c + mu * e1 + mv * e2);
}

}  // namespace

std::optional<std::vector<Vec3>> stretchMinimizingMap(const SurfaceMesh& mesh, const StretchMapOptions& options) {
  const std::size_t n = mesh.vertices.size();
  if (n < 4) return std::nullopt;
  Progressive pm(mesh);
  if (!simplify(mesh, pm)) return std::nullopt;

  std::vector<Vec3> p(n, Vec3{0, 0, 1});
  // The base: a regular tetrahedron, turned so that its faces are positive on the sphere.
  const std::vector<Index> base = pm.activeVertices();
  const Vec3 corners[4] = {unit(Vec3{1, 1, 1}), unit(Vec3{1, -1, -1}), unit(Vec3{-1, 1, -1}), unit(Vec3{-1, -1, 1})};
  for (std::size_t i = 0; i < 4; ++i) p[base[i]] = corners[i];
  {
    const Triangle& t = pm.face(pm.facesOf(base[0]).front());
    if (!(det(p[t[0]], p[t[1]], p[t[2]]) > 0)) std::swap(p[base[0]], p[base[1]]);
  }

  Optimizer optimizer(mesh, pm, p, options.inverseStretch);
  std::vector<Index> ring, around, kept;  // kept: the neighbours of `to` on the faces it keeps
  std::vector<std::pair<Vec3, Vec3>> edges;
  std::vector<Vec3> samples, toCandidates;
  // The outer edge (x, y) of each face (v, x, y) of v's: the kernel's half-planes.
  const auto ringEdges = [&](Index v) {
    edges.clear();
    for (const Index f : pm.facesOf(v)) {
      const Triangle t = startingAt(pm.face(f), v);
      edges.push_back({p[t[1]], p[t[2]]});
    }
    return edges;
  };
  pm.startRefining();
  std::size_t optimizedAt = 4;
  while (pm.toUndo() > 0) {
    const Collapse& c = pm.split();
    const auto hasFrom = [&](const Triangle& t) { return t[0] == c.from || t[1] == c.from || t[2] == c.from; };
    // Both ends of the edge are placed together. `to` may stay or step towards a vertex of a
    // face it keeps (which moves it away from `from`'s side and opens room there); for each
    // place of `to`, `from` tries the centre of its kernel and points between the centre and
    // the kernel's corners. The pair with the least energy of their faces wins, if every
    // vertex near it still winds once.
    kept.clear();
    for (const Index f : pm.facesOf(c.to)) {
      const Triangle& t = pm.face(f);
      if (hasFrom(t)) continue;
      for (const Index w : t)
        if (w != c.to) kept.push_back(w);
    }
    std::sort(kept.begin(), kept.end());
    kept.erase(std::unique(kept.begin(), kept.end()), kept.end());
    toCandidates.assign(1, p[c.to]);
    for (const Index w : kept)
      for (const double share : {0.1, 0.25, 0.45}) toCandidates.push_back(unit(p[c.to] + share * (p[w] - p[c.to])));
    const auto windsOnceAround = [&] {
      for (const Index v : {c.from, c.to}) {
        if (!optimizer.windsOnce(v)) return false;
        pm.neighbours(v, around);
        for (const Index w : around)
          if (!optimizer.windsOnce(w)) return false;
      }
      return true;
    };
    double best = std::numeric_limits<double>::infinity();
    const Vec3 toWas = p[c.to];
    Vec3 bestTo = toWas, bestFrom = toWas;
    for (const Vec3& candidate : toCandidates) {
      p[c.to] = candidate;
      const auto centre = kernelCentre(ringEdges(c.from), &samples);
      if (!centre) continue;
      samples.push_back(*centre);
      // The faces of `to` without `from` do not move with `from`.
      double toFaces = 0;
      for (const Index f : pm.facesOf(c.to))
        if (!hasFrom(pm.face(f))) toFaces += optimizer.faceEnergyOf(f);
      optimizer.holdRing(c.from);
      for (const Vec3& y : samples) {
        p[c.from] = y;
        const double e = optimizer.heldEnergyAt(y) + toFaces;
        if (e < best && windsOnceAround()) {
          best = e;
          bestTo = candidate;
          bestFrom = y;
        }
      }
    }
    p[c.to] = bestTo;
    p[c.from] = bestFrom;
    if (!std::isfinite(best)) {
      // A kernel thinner than the clipping can hold: `to` stays, and `from` goes a little way
      // from it into the wedge between the two faces on the edge (their outer edges' normals
      // both point into it), as far as is least energy.
      p[c.to] = toWas;
      Vec3 d{0, 0, 0};
      double reach = 0;
      for (const Index f : c.removed) {
        const Triangle t = startingAt(pm.face(f), c.from);
        const Vec3 normal = cross(p[t[1]], p[t[2]]);
        if (norm(normal) > 0) d = d + unit(normal);
        reach = std::max({reach, norm(p[t[1]] - p[c.to]), norm(p[t[2]] - p[c.to])});
      }
      if (!(norm(d) > 0)) return std::nullopt;
      d = unit(d - dot(d, p[c.to]) * p[c.to]);
      for (double t = 0.5; t > 1e-13; t *= 0.5) {
        const Vec3 y = unit(p[c.to] + t * reach * d);
        p[c.from] = y;
        const double e = optimizer.energyAt(c.from, y);
        if (e < best && windsOnceAround()) {
          best = e;
          bestFrom = y;
        } else if (std::isfinite(best)) {
          break;  // past the least
        }
      }
      if (!std::isfinite(best)) return std::nullopt;
      p[c.from] = bestFrom;
    }
    // Then it, its ring (whose faces changed with it), and it again.
    pm.neighbours(c.from, ring);
    optimizer.improve(c.from, options.insertIterations);
    for (const Index w : ring) optimizer.improve(w, 2);
    optimizer.improve(c.from, options.insertIterations);
    if (double(pm.activeCount()) >= options.growth * double(optimizedAt) || pm.toUndo() == 0) {
      optimizedAt = pm.activeCount();
      const std::vector<Index> all = pm.activeVertices();
      const int sweeps = pm.toUndo() == 0 ? options.finalSweeps : options.stageSweeps;
      for (int s = 0; s < sweeps; ++s)
        for (const Index v : all) optimizer.improve(v, 4);
      if (options.progress) options.progress(double(pm.activeCount()) / double(n));
    }
  }
  if (countFolded(mesh.triangles, p) != 0) return std::nullopt;
  if (!(std::abs(measureStretch(mesh, p).degree - 1) <= 1e-6)) return std::nullopt;
  return p;
}

}  // namespace membrane::remesh
