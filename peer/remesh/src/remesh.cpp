#include "membrane/remesh/remesh.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <optional>
#include <cmath>
#include <stdexcept>
#include <string>

#include "membrane/geometry/vec3.hpp"
#include "membrane/remesh/import.hpp"

namespace membrane::remesh {

using namespace geometry;  // grid fields, meshes and Vec3 arithmetic

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

}  // namespace

RemeshResult remesh(const SurfaceMesh& input, const RemeshOptions& options) {
  if (options.level < protocol::kMinLevel || options.level > protocol::kMaxLevel) {
    throw std::invalid_argument("re-meshing level " + std::to_string(options.level) + " is out of range " +
                                std::to_string(protocol::kMinLevel) + ".." + std::to_string(protocol::kMaxLevel));
  }
  if (const auto fault = closedGenusZeroFault(input)) throw std::invalid_argument("cannot re-mesh: " + *fault);
  auto progress = [&](std::string_view stage, double fraction) {
    if (options.progress) options.progress(stage, fraction);
  };

  RemeshResult result{GridField(options.level, 3), GridField(options.level, 3), {}, {}, {}};
  progress("mesh to sphere", 0.0);
  auto start = Clock::now();
  SphereMapOptions sphere = options.sphere;
  if (options.progress && !sphere.progress) sphere.progress = [&](double fraction) { progress("mesh to sphere", 0.3 * fraction); };
  result.sphereMap = mapToSphere(input, sphere);
  result.seconds.meshToSphere = secondsSince(start);

  progress("domain to sphere", 0.3);
  start = Clock::now();
  std::function<double(const Vec3&)> density;
  std::optional<SphericalTriangleIndex> index;
  std::vector<double> ratio;  // input area per solid angle, per input triangle
  if (options.domain.fidelity > 0) {
    index.emplace(result.sphereMap.points, input.triangles);
    ratio.resize(input.triangles.size());
    for (std::size_t t = 0; t < input.triangles.size(); ++t) {
      const auto& tri = input.triangles[t];
      const Vec3 &a = input.vertices[tri[0]], &b = input.vertices[tri[1]], &c = input.vertices[tri[2]];
      const auto& s = result.sphereMap.points;
      const double solid = sphericalArea(s[tri[0]], s[tri[1]], s[tri[2]]);
      ratio[t] = solid > 0 ? 0.5 * norm(cross(b - a, c - a)) / solid : 0.0;
    }
    density = [&](const Vec3& p) {
      const auto h = index->locate(p);
      return h ? ratio[h->triangle] : 0.0;
    };
  }
  result.gridOnSphere = embedDomain(options.level, options.domain, density, &result.domain);
  result.seconds.domainToSphere = secondsSince(start);

  progress("lookup", 0.7);
  start = Clock::now();
  result.positions = options.lookup(input, result.sphereMap.points, result.gridOnSphere);
  result.seconds.lookup = secondsSince(start);
  progress("done", 1.0);
  return result;
}

double areaUniformity(const GridField& positions) {
  const auto& grid = positions.grid();
  double sum = 0, sum2 = 0;
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    const auto t = grid.triangle(f);
    const double* a = positions.at(t[0]);
    const double* b = positions.at(t[1]);
    const double* c = positions.at(t[2]);
    const Vec3 pa{a[0], a[1], a[2]}, pb{b[0], b[1], b[2]}, pc{c[0], c[1], c[2]};
    const double area = 0.5 * norm(cross(pb - pa, pc - pa));
    sum += area;
    sum2 += area * area;
  }
  const double n = double(grid.triangleCount());
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean)) / mean;
}

double shortestEdge(const GridField& positions) {
  const auto& grid = positions.grid();
  double shortest = std::numeric_limits<double>::infinity();
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    const auto t = grid.triangle(f);
    for (std::size_t k = 0; k < 3; ++k) {
      const double* a = positions.at(t[k]);
      const double* b = positions.at(t[(k + 1) % 3]);
      shortest = std::min(shortest, norm(Vec3{b[0] - a[0], b[1] - a[1], b[2] - a[2]}));
    }
  }
  return shortest;
}

}  // namespace membrane::remesh
