#include "membrane/remesh/shapes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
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
