#include "membrane/remesh/shapes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include "membrane/remesh/import.hpp"

#include "membrane/geometry/vec3.hpp"

namespace membrane::remesh {

using namespace geometry;  // grid fields, meshes and Vec3 arithmetic

namespace {

using protocol::Triangle;
using Index = protocol::DistinctId;


// Twice the area of t, along its normal.
Vec3 areaVector(const std::vector<Vec3>& p, const Triangle& t) { return cross(p[t[1]] - p[t[0]], p[t[2]] - p[t[0]]); }

double enclosedVolume(const SurfaceMesh& mesh) {
  double volume = 0;
  for (const Triangle& t : mesh.triangles) volume += dot(mesh.vertices[t[0]], cross(mesh.vertices[t[1]], mesh.vertices[t[2]]));
  return volume / 6.0;
}

void flipAll(SurfaceMesh& mesh) {
  for (Triangle& t : mesh.triangles) std::swap(t[1], t[2]);
}

// Uniform doubles from mt19937's raw output: the engine's sequence is fixed by the standard,
// the distributions of <random> are not, and shapes must be the same on every platform.
class Random {
 public:
  explicit Random(std::uint32_t seed) : engine_(seed) {}
  double uniform() { return double(engine_()) / 4294967296.0; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

 private:
  std::mt19937 engine_;
};

void checkLevel(int level, const char* shape) {
  if (level < 0 || level > 10) {
    throw std::invalid_argument(std::string(shape) + ": level must be 0..10 (20 * 4^level faces), got " + std::to_string(level));
  }
}

// The regular icosahedron on the unit sphere, faces turned outward.
SurfaceMesh icosahedron() {
  const double p = (1 + std::sqrt(5.0)) / 2;
  SurfaceMesh mesh;
  mesh.vertices = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                   {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  for (Vec3& v : mesh.vertices) v = unit(v);
  mesh.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                    {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                    {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (Triangle& t : mesh.triangles) {
    const Vec3 centre = mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]];
    if (dot(areaVector(mesh.vertices, t), centre) < 0) std::swap(t[1], t[2]);
  }
  return mesh;
}

// Each triangle into four, the new vertex of an edge shared by both triangles beside it and
// pushed out onto the unit sphere. Orientation is kept.
SurfaceMesh subdivideOnSphere(const SurfaceMesh& in) {
  SurfaceMesh out;
  out.vertices = in.vertices;
  out.vertices.reserve(in.vertices.size() + in.triangles.size() * 3 / 2);
  out.triangles.reserve(in.triangles.size() * 4);
  std::unordered_map<std::uint64_t, Index> midpoints;
  midpoints.reserve(in.triangles.size() * 3 / 2);
  const auto midpoint = [&](Index a, Index b) {
    const std::uint64_t key = (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b);
    const auto [it, inserted] = midpoints.try_emplace(key, Index(out.vertices.size()));
    if (inserted) out.vertices.push_back(unit(in.vertices[a] + in.vertices[b]));
    return it->second;
  };
  for (const Triangle& t : in.triangles) {
    const Index ab = midpoint(t[0], t[1]);
    const Index bc = midpoint(t[1], t[2]);
    const Index ca = midpoint(t[2], t[0]);
    out.triangles.push_back({t[0], ab, ca});
    out.triangles.push_back({ab, t[1], bc});
    out.triangles.push_back({ca, bc, t[2]});
    out.triangles.push_back({ab, bc, ca});
  }
  return out;
}

SurfaceMesh geodesicSphere(int level) {
  SurfaceMesh mesh = icosahedron();
  for (int i = 0; i < level; ++i) mesh = subdivideOnSphere(mesh);
  return mesh;
}

// A smooth field on the unit sphere: Gaussian bumps and dents in the chordal distance
// |u - c|^2 = 2 (1 - u.c), which unlike the angle is smooth everywhere, antipodes included.
struct Bump {
  Vec3 centre;
  double height;
  double width;
};

std::vector<Bump> randomBumps(std::uint32_t seed) {
  Random random(seed);
  std::vector<Bump> bumps(7);
  for (std::size_t k = 0; k < bumps.size(); ++k) {
    const double z = random.uniform(-1, 1);
    const double phi = random.uniform(0, 2 * std::numbers::pi);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    bumps[k].centre = {r * std::cos(phi), r * std::sin(phi), z};
    bumps[k].height = (k % 2 == 0 ? 1.0 : -1.0) * random.uniform(0.5, 1.0);
    bumps[k].width = random.uniform(0.35, 0.7);
  }
  return bumps;
}

double bumpField(const std::vector<Bump>& bumps, const Vec3& u) {
  double sum = 0;
  for (const Bump& b : bumps) {
    const Vec3 d = u - b.centre;
    sum += b.height * std::exp(-dot(d, d) / (2 * b.width * b.width));
  }
  return sum;
}

// The triangles of a tube closed at both ends whose vertices are laid out as a pole, rings of
// `sides` vertices each, and the other pole: a fan at each pole, two triangles per quad between
// rings, all turned outward at once (the bands are consistent by construction).
void stitchRings(SurfaceMesh& mesh, int sides) {
  const Index rings = Index((mesh.vertices.size() - 2) / std::size_t(sides));
  const Index endPole = Index(mesh.vertices.size() - 1);
  const auto at = [&](Index ring, int k) { return Index(1 + ring * Index(sides) + Index(k % sides)); };
  for (int k = 0; k < sides; ++k) mesh.triangles.push_back({0, at(0, k + 1), at(0, k)});
  for (Index ring = 0; ring + 1 < rings; ++ring) {
    for (int k = 0; k < sides; ++k) {
      const Index a = at(ring, k), b = at(ring, k + 1), c = at(ring + 1, k + 1), d = at(ring + 1, k);
      mesh.triangles.push_back({a, b, c});
      mesh.triangles.push_back({a, c, d});
    }
  }
  for (int k = 0; k < sides; ++k) mesh.triangles.push_back({at(rings - 1, k), at(rings - 1, k + 1), endPole});
  if (enclosedVolume(mesh) < 0) flipAll(mesh);
}

}  // namespace

SurfaceMesh ellipsoid(double a, double b, double c, int level) {
  if (!(a > 0 && b > 0 && c > 0) || !std::isfinite(a) || !std::isfinite(b) || !std::isfinite(c)) {
    throw std::invalid_argument("ellipsoid: semi-axes must be finite and positive, got (" + std::to_string(a) + ", " +
                                std::to_string(b) + ", " + std::to_string(c) + ")");
  }
  checkLevel(level, "ellipsoid");
  SurfaceMesh mesh = geodesicSphere(level);
  // A positive diagonal scaling keeps every triangle's orientation.
  for (Vec3& v : mesh.vertices) v = {a * v[0], b * v[1], c * v[2]};
  return mesh;
}

SurfaceMesh starBlob(double depth, int level, std::uint32_t seed) {
  if (!(depth >= 0 && depth <= 0.9)) {
    throw std::invalid_argument("starBlob: depth must be in [0, 0.9] so the radius stays positive, got " + std::to_string(depth));
  }
  checkLevel(level, "starBlob");
  const std::vector<Bump> bumps = randomBumps(seed);
  // Normalise the field to [-1, 1] on a fixed dense sample (a Fibonacci sphere), so the shape
  // does not depend on the level it is meshed at.
  constexpr int kSamples = 4096;
  const double goldenAngle = std::numbers::pi * (3 - std::sqrt(5.0));
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  for (int i = 0; i < kSamples; ++i) {
    const double z = 1 - (2 * i + 1) / double(kSamples);
    const double r = std::sqrt(1 - z * z);
    const double value = bumpField(bumps, {r * std::cos(goldenAngle * i), r * std::sin(goldenAngle * i), z});
    lo = std::min(lo, value);
    hi = std::max(hi, value);
  }
  SurfaceMesh mesh = geodesicSphere(level);
  // IMPORTANT: a radial graph over the geodesic sphere stays star-shaped about the origin and
  // outward: each triangle's vertices keep their directions, only their radii change.
  for (Vec3& v : mesh.vertices) {
    const double f = 2 * (bumpField(bumps, v) - lo) / (hi - lo) - 1;
    v = (1 + depth * f) * v;
  }
  return mesh;
}

SurfaceMesh bentTube(int segments, int sides) {
  if (segments < 3 || sides < 3 || segments > 100000 || sides > 100000) {
    throw std::invalid_argument("bentTube: segments and sides must be 3..100000, got " + std::to_string(segments) + " and " +
                                std::to_string(sides));
  }
  constexpr double kBend = 1.0;   // radius of the spine's circle
  constexpr double kTube = 0.25;  // radius of the tube
  constexpr double kStart = std::numbers::pi / 4;
  constexpr double kSpan = 1.5 * std::numbers::pi;  // three quarters of the circle: the gap faces +x
  const int capRings = std::max(2, sides / 4);      // latitude steps of each hemispherical cap

  // The spine's frame at angle theta: centre, tangent, and the normal plane (radial, z).
  const auto centre = [&](double theta) { return Vec3{kBend * std::cos(theta), kBend * std::sin(theta), 0}; };
  const auto tangent = [](double theta) { return Vec3{-std::sin(theta), std::cos(theta), 0}; };
  // A ring of the surface: around the spine point at theta, at latitude alpha towards `outward`
  // (alpha = 0 on the tube, pi/2 at a cap's pole).
  SurfaceMesh mesh;
  const auto addRing = [&](double theta, double alpha, const Vec3& outward) {
    const Vec3 radial{std::cos(theta), std::sin(theta), 0};
    for (int k = 0; k < sides; ++k) {
      const double phi = 2 * std::numbers::pi * k / sides;
      const Vec3 around = std::cos(phi) * radial + Vec3{0, 0, std::sin(phi)};
      mesh.vertices.push_back(centre(theta) + kTube * (std::cos(alpha) * around + std::sin(alpha) * outward));
    }
  };
  const double kEnd = kStart + kSpan;
  const Vec3 startOut = -1.0 * tangent(kStart);
  const Vec3 endOut = tangent(kEnd);
  const double step = (std::numbers::pi / 2) / capRings;

  mesh.vertices.push_back(centre(kStart) + kTube * startOut);  // start pole, index 0
  for (int j = capRings - 1; j >= 1; --j) addRing(kStart, j * step, startOut);
  for (int i = 0; i <= segments; ++i) addRing(kStart + kSpan * i / segments, 0, startOut);
  for (int j = 1; j <= capRings - 1; ++j) addRing(kEnd, j * step, endOut);
  mesh.vertices.push_back(centre(kEnd) + kTube * endOut);  // end pole
  stitchRings(mesh, sides);
  return mesh;
}

SurfaceMesh dumbbell(double barLength, double barRadius, int rings, int sides) {
  if (!(barLength > 0 && barLength <= 1000) || !(barRadius > 0 && barRadius < 1)) {
    throw std::invalid_argument("dumbbell: the bar's length must be in (0, 1000] and its radius in (0, 1), got " +
                                std::to_string(barLength) + " and " + std::to_string(barRadius));
  }
  if (rings < 4 || sides < 3 || rings > 100000 || sides > 100000) {
    throw std::invalid_argument("dumbbell: rings must be 4..100000 and sides 3..100000, got " + std::to_string(rings) + " and " +
                                std::to_string(sides));
  }
  constexpr double kBall = 1.0;
  const double centre = barLength / 2 + kBall;  // the balls' centres at z = +-centre
  const double top = centre + kBall;
  const auto radius = [&](double z) {
    const double d = std::abs(z) - centre;
    const double ball = std::sqrt(std::max(0.0, kBall * kBall - d * d));
    const double bar = std::abs(z) <= centre ? barRadius : 0.0;
    return std::pow(std::pow(ball, 8) + std::pow(bar, 8), 1.0 / 8);
  };
  // The profile (z, r(z)) densely, then `rings` steps of equal arc length along it.
  constexpr int kDense = 200000;
  std::vector<double> zs(kDense + 1), length(kDense + 1, 0.0);
  for (int i = 0; i <= kDense; ++i) {
    // Denser near the poles, where r changes fastest: z = -top cos(pi u) would be; plain here,
    // the arc length takes care of it.
    zs[std::size_t(i)] = -top + 2 * top * i / kDense;
    if (i > 0) {
      const double dz = zs[std::size_t(i)] - zs[std::size_t(i - 1)];
      const double dr = radius(zs[std::size_t(i)]) - radius(zs[std::size_t(i - 1)]);
      length[std::size_t(i)] = length[std::size_t(i - 1)] + std::hypot(dz, dr);
    }
  }
  SurfaceMesh mesh;
  mesh.vertices.push_back({0, 0, -top});
  std::size_t at = 0;
  for (int ring = 1; ring < rings; ++ring) {
    const double want = length.back() * ring / rings;
    while (length[at + 1] < want) ++at;
    const double t = (want - length[at]) / (length[at + 1] - length[at]);
    const double z = zs[at] + t * (zs[at + 1] - zs[at]);
    const double r = radius(z);
    for (int k = 0; k < sides; ++k) {
      const double phi = 2 * std::numbers::pi * k / sides;
      mesh.vertices.push_back({r * std::cos(phi), r * std::sin(phi), z});
    }
  }
  mesh.vertices.push_back({0, 0, top});
  stitchRings(mesh, sides);
  return mesh;
}

SurfaceMesh implicitSurface(const std::function<double(const Vec3&)>& f, const Vec3& low, const Vec3& high, int cells) {
  if (cells < 4 || cells > 1024) throw std::invalid_argument("implicitSurface: cells must be 4..1024, got " + std::to_string(cells));
  if (!(high[0] > low[0] && high[1] > low[1] && high[2] > low[2])) throw std::invalid_argument("implicitSurface: the box is empty");
  const std::size_t n = std::size_t(cells) + 1;  // grid points per axis
  const Vec3 step{(high[0] - low[0]) / cells, (high[1] - low[1]) / cells, (high[2] - low[2]) / cells};
  const double nudge = 1e-3 * std::min({step[0], step[1], step[2]});
  const auto point = [&](std::size_t i, std::size_t j, std::size_t k) {
    return Vec3{low[0] + double(i) * step[0], low[1] + double(j) * step[1], low[2] + double(k) * step[2]};
  };
  const auto id = [&](std::size_t i, std::size_t j, std::size_t k) { return (k * n + j) * n + i; };
  std::vector<double> value(n * n * n);
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t j = 0; j < n; ++j)
      for (std::size_t i = 0; i < n; ++i) {
        double v = f(point(i, j, k));
        if (!std::isfinite(v)) throw std::invalid_argument("implicitSurface: f is not finite at a grid point");
        if (std::abs(v) < nudge) v = v < 0 ? -nudge : nudge;
        const bool boundary = i == 0 || j == 0 || k == 0 || i + 1 == n || j + 1 == n || k + 1 == n;
        if (boundary && v < 0) throw std::invalid_argument("implicitSurface: the surface reaches the box's boundary");
        value[id(i, j, k)] = v;
      }
  SurfaceMesh mesh;
  std::unordered_map<std::uint64_t, Index> onEdge;  // grid edge (smaller, larger point) -> vertex
  const auto crossing = [&](std::size_t a, std::size_t b, const Vec3& pa, const Vec3& pb) {
    const std::uint64_t key = (std::uint64_t(std::min(a, b)) << 32) | std::uint64_t(std::max(a, b));
    const auto [it, added] = onEdge.try_emplace(key, Index(mesh.vertices.size()));
    if (added) {
      const double t = value[a] / (value[a] - value[b]);
      mesh.vertices.push_back(pa + t * (pb - pa));
    }
    return it->second;
  };
  // The cube's corners by their offsets, and the six tetrahedra of paths from corner 0 to 6.
  constexpr std::array<std::array<int, 3>, 8> kCorner = {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}};
  constexpr std::array<std::array<int, 4>, 6> kTets = {{{0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6}, {0, 7, 4, 6}, {0, 4, 5, 6}, {0, 5, 1, 6}}};
  const auto emit = [&](Index a, Index b, Index c, const Vec3& inside, const Vec3& outside) {
    const Vec3 normal = cross(mesh.vertices[b] - mesh.vertices[a], mesh.vertices[c] - mesh.vertices[a]);
    if (dot(normal, outside - inside) < 0) std::swap(b, c);
    mesh.triangles.push_back({a, b, c});
  };
  for (std::size_t k = 0; k + 1 < n; ++k)
    for (std::size_t j = 0; j + 1 < n; ++j)
      for (std::size_t i = 0; i + 1 < n; ++i) {
        std::array<std::size_t, 8> ids;
        std::array<Vec3, 8> ps;
        for (std::size_t c = 0; c < 8; ++c) {
          const std::size_t ci = i + std::size_t(kCorner[c][0]), cj = j + std::size_t(kCorner[c][1]), ck = k + std::size_t(kCorner[c][2]);
          ids[c] = id(ci, cj, ck);
          ps[c] = point(ci, cj, ck);
        }
        for (const auto& tet : kTets) {
          std::array<int, 4> in{}, out{};
          int ins = 0, outs = 0;
          for (const int c : tet) (value[ids[std::size_t(c)]] < 0 ? in[std::size_t(ins++)] : out[std::size_t(outs++)]) = c;
          if (ins == 0 || outs == 0) continue;
          const auto cut = [&](int a, int b) { return crossing(ids[std::size_t(a)], ids[std::size_t(b)], ps[std::size_t(a)], ps[std::size_t(b)]); };
          const Vec3 inside = ps[std::size_t(in[0])], outside = ps[std::size_t(out[0])];
          if (ins == 1 || outs == 1) {
            // One corner apart from the other three: the triangle across its three edges.
            const bool lone = ins == 1;
            const int apex = lone ? in[0] : out[0];
            const auto& others = lone ? out : in;
            emit(cut(apex, others[0]), cut(apex, others[1]), cut(apex, others[2]), inside, outside);
          } else {
            // Two and two: the quad across the four edges between them, as two triangles.
            const Index a = cut(in[0], out[0]), b = cut(in[0], out[1]), c = cut(in[1], out[1]), d = cut(in[1], out[0]);
            emit(a, b, c, inside, outside);
            emit(a, c, d, inside, outside);
          }
        }
      }
  return mesh;
}

namespace {

// The signed distance to a capsule (segment a-b, radius r), and a smooth minimum of distances.
double capsule(const Vec3& p, const Vec3& a, const Vec3& b, double r) {
  const Vec3 ab = b - a;
  const double t = std::clamp(dot(p - a, ab) / dot(ab, ab), 0.0, 1.0);
  return norm(p - (a + t * ab)) - r;
}
double smoothMin(const std::vector<double>& d, double k) {
  const double least = *std::min_element(d.begin(), d.end());
  double sum = 0;
  for (const double x : d) sum += std::exp(-(x - least) / k);
  return least - k * std::log(sum);
}

}  // namespace

SurfaceMesh armedStar(int arms, int cells) {
  if (arms < 1 || arms > 12) throw std::invalid_argument("armedStar: arms must be 1..12, got " + std::to_string(arms));
  std::vector<Vec3> directions;
  if (arms == 8) {
    for (const double x : {-1.0, 1.0})
      for (const double y : {-1.0, 1.0})
        for (const double z : {-1.0, 1.0}) directions.push_back(unit(Vec3{x, y, z}));
  } else {  // a Fibonacci spiral
    for (int i = 0; i < arms; ++i) {
      const double z = 1 - (2 * i + 1.0) / arms, r = std::sqrt(1 - z * z), phi = i * std::numbers::pi * (3 - std::sqrt(5.0));
      directions.push_back({r * std::cos(phi), r * std::sin(phi), z});
    }
  }
  const auto f = [&](const Vec3& p) {
    std::vector<double> d{norm(p) - 0.5};
    for (const Vec3& u : directions) d.push_back(capsule(p, Vec3{0, 0, 0}, 2.0 * u, 0.12));
    return smoothMin(d, 0.05);
  };
  SurfaceMesh mesh = implicitSurface(f, Vec3{-2.4, -2.4, -2.4}, Vec3{2.4, 2.4, 2.4}, cells);
  if (const auto fault = closedGenusZeroFault(mesh)) throw std::runtime_error("armedStar: " + *fault + " (more cells?)");
  return mesh;
}

SurfaceMesh hand(int cells) {
  struct Finger {
    Vec3 base, tip;
    double radius;
  };
  const std::vector<Finger> fingers = {
      {{-0.6, 0.8, 0}, {-0.75, 2.0, 0}, 0.1},   // little
      {{-0.2, 0.9, 0}, {-0.25, 2.35, 0}, 0.11},  // ring
      {{0.2, 0.9, 0}, {0.25, 2.45, 0}, 0.12},    // middle
      {{0.6, 0.8, 0}, {0.75, 2.25, 0}, 0.11},    // index
      {{0.8, -0.2, 0}, {1.7, 0.6, 0}, 0.12},     // thumb
  };
  const auto f = [&](const Vec3& p) {
    const Vec3 q{p[0] / 0.9, p[1] / 1.0, p[2] / 0.3};
    std::vector<double> d{(norm(q) - 1) * 0.3};  // the palm: a distance-like value, exact on its flat sides
    for (const Finger& g : fingers) d.push_back(capsule(p, g.base, g.tip, g.radius));
    return smoothMin(d, 0.04);
  };
  SurfaceMesh mesh = implicitSurface(f, Vec3{-1.3, -1.4, -0.6}, Vec3{2.1, 2.8, 0.6}, cells);
  if (const auto fault = closedGenusZeroFault(mesh)) throw std::runtime_error("hand: " + *fault + " (more cells?)");
  return mesh;
}

SurfaceMesh uneven(const SurfaceMesh& input, double amount, std::uint32_t seed) {
  if (!(amount >= 0 && amount < 1)) throw std::invalid_argument("uneven: amount must be in [0, 1), got " + std::to_string(amount));
  if (const auto fault = closedGenusZeroFault(input)) {
    throw std::invalid_argument("uneven: the input must be a closed genus-0 surface: " + *fault);
  }
  SurfaceMesh mesh;
  mesh.vertices = input.vertices;
  mesh.triangles = input.triangles;
  const std::size_t vertexCount = mesh.vertices.size();
  Random random(seed);

  // Jitter. Faces around each vertex (CSR), the area-weighted normal and the shortest edge.
  std::vector<std::size_t> first(vertexCount + 1, 0);
  for (const Triangle& t : mesh.triangles)
    for (const Index v : t) ++first[v + 1];
  for (std::size_t v = 0; v < vertexCount; ++v) first[v + 1] += first[v];
  std::vector<std::size_t> faces(first.back());
  {
    std::vector<std::size_t> fill(first.begin(), first.end() - 1);
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f)
      for (const Index v : mesh.triangles[f]) faces[fill[v]++] = f;
  }
  std::vector<Vec3> original(mesh.triangles.size());
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) original[f] = areaVector(mesh.vertices, mesh.triangles[f]);
  for (std::size_t v = 0; v < vertexCount; ++v) {
    // Draw the same four numbers per vertex whatever happens, so one vertex's fate does not
    // shift the others' random numbers.
    const Vec3 draw{random.uniform(-1, 1), random.uniform(-1, 1), random.uniform(-1, 1)};
    const double fraction = random.uniform();
    Vec3 normal{0, 0, 0};
    double shortest = std::numeric_limits<double>::infinity();
    for (std::size_t i = first[v]; i < first[v + 1]; ++i) {
      const Triangle& t = mesh.triangles[faces[i]];
      normal = normal + original[faces[i]];
      for (const Index u : t)
        if (u != v) shortest = std::min(shortest, norm(mesh.vertices[u] - mesh.vertices[v]));
    }
    const double normalLength = norm(normal);
    if (!(normalLength > 0)) continue;
    normal = (1 / normalLength) * normal;
    Vec3 direction = draw - dot(draw, normal) * normal;  // tangential
    const double directionLength = norm(direction);
    if (!(directionLength > 1e-6)) continue;
    direction = (1 / directionLength) * direction;
    const Vec3 home = mesh.vertices[v];
    double distance = amount * shortest * fraction;
    // Keep every face around v facing the way it did with at least a fifth of its area;
    // otherwise move less, or not at all.
    bool placed = false;
    for (int attempt = 0; attempt < 4 && !placed; ++attempt, distance /= 2) {
      mesh.vertices[v] = home + distance * direction;
      placed = true;
      for (std::size_t i = first[v]; i < first[v + 1] && placed; ++i) {
        const Vec3& before = original[faces[i]];
        placed = dot(areaVector(mesh.vertices, mesh.triangles[faces[i]]), before) > 0.2 * dot(before, before);
      }
    }
    if (!placed) mesh.vertices[v] = home;
  }

  // Splits: a random share of the triangles into three at a random interior point, a few
  // rounds, so small triangles sit beside large ones. Barycentric weights skewed by a cube so
  // one corner often takes most of the weight, kept off the edges so no piece has zero area.
  constexpr int kRounds = 3;
  constexpr double kShare = 0.3;
  for (int round = 0; round < kRounds; ++round) {
    const std::size_t count = mesh.triangles.size();
    for (std::size_t f = 0; f < count; ++f) {
      if (random.uniform() >= kShare) continue;
      const Triangle t = mesh.triangles[f];
      std::array<double, 3> w{};
      double sum = 0;
      for (double& x : w) {
        const double u = random.uniform();
        x = 0.02 + u * u * u;
        sum += x;
      }
      Vec3 p{0, 0, 0};
      for (int k = 0; k < 3; ++k) p = p + (w[std::size_t(k)] / sum) * mesh.vertices[t[std::size_t(k)]];
      const Index q = Index(mesh.vertices.size());
      mesh.vertices.push_back(p);
      mesh.triangles[f] = {t[0], t[1], q};
      mesh.triangles.push_back({t[1], t[2], q});
      mesh.triangles.push_back({t[2], t[0], q});
    }
  }
  return mesh;
}

}  // namespace membrane::remesh
