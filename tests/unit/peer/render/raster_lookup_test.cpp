#include "membrane/render/raster_lookup.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "membrane/geometry/sphere.hpp"
#include "membrane/geometry/surface.hpp"
#include "membrane/remesh/sphere_lookup.hpp"

namespace membrane::render {
namespace {

using geometry::GridField;
using geometry::Vec3;
constexpr double kPi = std::numbers::pi;

// The smooth "shape" of the trivial parameterisation: a point of the sphere to its 3D place.
Vec3 shape(const Vec3& p) {
  const double s = 1 + 0.3 * p[2];
  return {s * p[0], s * p[1], s * p[2]};
}

double distance(const Vec3& a, const Vec3& b) { return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]); }

Vec3 load(const GridField& field, protocol::GridNode p) {
  const double* q = field.at(p);
  return {q[0], q[1], q[2]};
}

// A rotation about a fixed, generic axis: moves the input's vertices off the chart's poles and seam.
Vec3 rotate(const Vec3& p, double angle) {
  const double n = std::sqrt(14.0);
  const Vec3 k{1 / n, 2 / n, 3 / n};
  const double c = std::cos(angle), s = std::sin(angle);
  const double kp = k[0] * p[0] + k[1] * p[1] + k[2] * p[2];
  const Vec3 kxp{k[1] * p[2] - k[2] * p[1], k[2] * p[0] - k[0] * p[2], k[0] * p[1] - k[1] * p[0]};
  Vec3 out;
  for (std::size_t i = 0; i < 3; ++i) out[i] = p[i] * c + kxp[i] * s + k[i] * kp * (1 - c);
  return out;
}

// A sphere of the tetrahedral grid as a parameterised input: onSphere its unit vertices
// (rotated by `angle`), its 3D positions shape(onSphere).
struct TrivialInput {
  geometry::SurfaceMesh mesh;
  std::vector<Vec3> onSphere;
  double longestEdge = 0;  // chord, on the sphere
};

TrivialInput trivialInput(double angle, int level = 5) {
  TrivialInput in;
  in.mesh = geometry::toSurfaceMesh(geometry::spherePositions(level));
  for (Vec3& v : in.mesh.vertices) {
    v = rotate(v, angle);
    in.onSphere.push_back(v);
    v = shape(v);
  }
  for (const auto& t : in.mesh.triangles) {
    for (std::size_t k = 0; k < 3; ++k) {
      in.longestEdge = std::max(in.longestEdge, distance(in.onSphere[t[k]], in.onSphere[t[(k + 1) % 3]]));
    }
  }
  return in;
}

// Largest |looked-up - shape| over grid nodes, split where a single (theta, phi) chart fails.
struct Errors {
  double nearPoles = 0;  // within 0.2 rad of z = +-1
  double nearSeam = 0;   // within 0.2 rad of phi = +-pi, off the poles
  double elsewhere = 0;
  double all() const { return std::max({nearPoles, nearSeam, elsewhere}); }
};

Errors errors(const GridField& lookedUp, const GridField& grid) {
  Errors e;
  const auto& g = grid.grid();
  for (int r = 0; r <= g.n(); ++r) {
    for (int c = 0; c <= 2 * g.n(); ++c) {
      const Vec3 q = load(grid, {r, c});
      const double error = distance(load(lookedUp, {r, c}), shape(q));
      const double theta = std::acos(std::clamp(q[2], -1.0, 1.0));
      const double phi = std::atan2(q[1], q[0]);
      const bool nearPole = theta < 0.2 || theta > kPi - 0.2;
      double& slot = nearPole ? e.nearPoles : (std::abs(phi) > kPi - 0.2 ? e.nearSeam : e.elsewhere);
      slot = std::max(slot, error);
    }
  }
  return e;
}

double maxDifference(const GridField& a, const GridField& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.values().size(); ++i) {
    worst = std::max(worst, std::abs(a.values()[i] - b.values()[i]));
  }
  return worst;
}

// The bound on |looked-up - shape| for an input whose longest edge is h (chord, about the arc)
// rasterised with pixels of delta radians:
// - the raster holds the linear interpolant, in the chart, of shape o chart^-1. Nodes are read
//   at least 45 degrees from their chart's poles, where in arc-length coordinates the second
//   derivatives of chart^-1 are at most 1 (along theta), 1/sin(theta) <= sqrt(2) (along phi)
//   and cot(theta) <= 1 (mixed); with |shape'| <= 1.6 and |shape''| <= 0.6 those of
//   shape o chart^-1 stay below M = 3.9. Linear interpolation over a near-equilateral triangle
//   of side h (circumradius h / sqrt(3)) errs by at most M R^2 / 2 = M h^2 / 6 < 0.65 h^2;
// - bilinear sampling reproduces a linear function; where its 2 x 2 stencil straddles an edge,
//   the interpolant's gradient jumps by at most M h, over at most a pixel diagonal sqrt(2) delta:
//   at most sqrt(2) M h delta < 6 h delta;
// - float32 colours: 1e-7, negligible.
double errorBound(double h, double delta) { return 0.65 * h * h + 6 * h * delta; }

double pixelSize(const RasterLookupOptions& options) {
  return std::max(2 * kPi / options.width, kPi / options.height);
}

double seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string number(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", x);
  return text;
}

// The trivial parameterisation (the level-5 sphere, level-6 grid), once aligned with the chart
// (input vertices on both poles and on the seam, grid nodes too) and once rotated off it.
TEST(RasterLookup, ApproachesTheShapeAsTheRasterGrowsWithPolesAndSeamHandled) {
  const GridField grid = geometry::spherePositions(6);
  for (const double angle : {0.0, 0.7}) {
    SCOPED_TRACE("input rotated by " + number(angle));
    const TrivialInput in = trivialInput(angle);
    const std::string tag = angle == 0 ? "aligned" : "rotated";
    std::vector<GridField> results;
    std::vector<double> deltas;
    for (const int height : {128, 256, 512, 1024}) {
      const RasterLookupOptions options{2 * height, height};
      RasterLookup lookup(options);
      const auto start = std::chrono::steady_clock::now();
      GridField got = lookup(in.mesh, in.onSphere, grid);
      const double took = seconds(start);
      const Errors e = errors(got, grid);
      const double bound = errorBound(in.longestEdge, pixelSize(options));
      const std::string size = std::to_string(options.width) + "x" + std::to_string(options.height);
      EXPECT_LE(e.elsewhere, bound) << size;
      EXPECT_LE(e.nearPoles, bound) << size;
      EXPECT_LE(e.nearSeam, bound) << size;
      EXPECT_EQ(got.maxDuplicateMismatch(), 0.0) << size;
      // Small triangles: every node fully covered in the chart it prefers, two passes; the
      // triangles around each chart's two poles drawn as fans (at least one per pole).
      const RasterLookupStats& stats = lookup.stats();
      EXPECT_EQ(stats.passes, 2);
      EXPECT_EQ(stats.fallbacks, 0u);
      EXPECT_EQ(stats.partiallyCovered, 0u);
      EXPECT_EQ(stats.leftOut, 0u);
      EXPECT_GE(stats.poleFans, 4u);
      EXPECT_EQ(stats.nodesFromChart[0] + stats.nodesFromChart[1], grid.grid().distinctNodeCount());
      RecordProperty(tag + "_" + size + "_seconds", number(took));
      RecordProperty(tag + "_" + size + "_max_error", number(e.all()));
      results.push_back(std::move(got));
      deltas.push_back(pixelSize(options));
    }
    // Against the finest raster the difference falls with the pixel, to first order: it is
    // the sampling term alone (the interpolant itself does not depend on the raster).
    std::vector<double> toFinest;
    for (std::size_t i = 0; i + 1 < results.size(); ++i) {
      toFinest.push_back(maxDifference(results[i], results.back()));
      EXPECT_LE(toFinest[i], 6 * in.longestEdge * (deltas[i] + deltas.back()));
      RecordProperty(tag + "_difference_to_finest_" + std::to_string(i), number(toFinest[i]));
      if (i > 0) {
        EXPECT_LT(toFinest[i], toFinest[i - 1] / 1.5) << "raster " << i;
      }
    }
  }
}

TEST(RasterLookup, AgreesWithTheExactLookup) {
  const GridField grid = geometry::spherePositions(6);
  for (const double angle : {0.0, 0.7}) {
    SCOPED_TRACE("input rotated by " + number(angle));
    const TrivialInput in = trivialInput(angle);
    auto start = std::chrono::steady_clock::now();
    const GridField raster = lookupRaster(in.mesh, in.onSphere, grid);
    const double rasterSeconds = seconds(start);
    start = std::chrono::steady_clock::now();
    const GridField exact = remesh::lookupExact(in.mesh, in.onSphere, grid);
    const double exactSeconds = seconds(start);
    // Both interpolate the same vertex values over the same triangles, linearly in different
    // coordinates (chart, plane of the triangle); each is within the bound of the shape.
    const double difference = maxDifference(raster, exact);
    EXPECT_LE(difference, errorBound(in.longestEdge, pixelSize({})));
    const std::string tag = angle == 0 ? "aligned" : "rotated";
    RecordProperty(tag + "_raster_minus_exact", number(difference));
    RecordProperty(tag + "_raster_seconds", number(rasterSeconds));
    RecordProperty(tag + "_exact_seconds", number(exactSeconds));
  }
}

// Coarse inputs: triangles around a chart's pole reach far past the 45 degrees where the other
// chart takes over, so nodes read the fans drawn around the poles.
TEST(RasterLookup, CoarseInputsStayWithinTheBound) {
  for (int level = 1; level <= 4; ++level) {
    SCOPED_TRACE("input level " + std::to_string(level));
    for (const double angle : {0.0, 0.7}) {
      const TrivialInput in = trivialInput(angle, level);
      const GridField grid = geometry::spherePositions(5);
      const GridField raster = lookupRaster(in.mesh, in.onSphere, grid, {1024, 512});
      const GridField exact = remesh::lookupExact(in.mesh, in.onSphere, grid);
      const double difference = maxDifference(raster, exact);
      const std::string tag = "level" + std::to_string(level) + (angle == 0 ? "_aligned" : "_rotated");
      RecordProperty(tag + "_raster_minus_exact", number(difference));
      EXPECT_LE(difference, errorBound(in.longestEdge, kPi / 512));
    }
  }
}

// The octahedron has its six vertices on the two charts' poles; tilted by 1e-7 rad, the edges
// at +-z pass just beside chart 0's pole, where its fans leave gaps, so nodes fall back to chart 1.
TEST(RasterLookup, AnOctahedronOnThePolesOrJustBesideThem) {
  const std::vector<Vec3> corners{{1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  geometry::SurfaceMesh octahedron;
  for (protocol::DistinctId k = 0; k < 4; ++k) {
    const protocol::DistinctId next = (k + 1) % 4;
    octahedron.triangles.push_back({k, next, 4});
    octahedron.triangles.push_back({next, k, 5});
  }
  const GridField grid = geometry::spherePositions(5);
  for (const double tilt : {0.0, 1e-7, 1e-3}) {
    SCOPED_TRACE("tilted by " + number(tilt));
    TrivialInput in;
    in.mesh = octahedron;
    for (const Vec3& c : corners) {
      const Vec3 p{c[0], c[1] * std::cos(tilt) - c[2] * std::sin(tilt), c[1] * std::sin(tilt) + c[2] * std::cos(tilt)};
      in.onSphere.push_back(p);
      in.mesh.vertices.push_back(shape(p));
    }
    RasterLookup lookup({1024, 512});
    const GridField raster = lookup(in.mesh, in.onSphere, grid);
    const GridField exact = remesh::lookupExact(in.mesh, in.onSphere, grid);
    const RasterLookupStats& stats = lookup.stats();
    // Triangles of 90 degrees are cut into pieces of at most 0.05 rad (five levels of four),
    // each piece that holds a pole drawn as a fan; every node is covered in its chart.
    EXPECT_GT(stats.tessellated, 0u);
    EXPECT_GE(stats.poleFans, 4u);
    EXPECT_EQ(stats.fallbacks, 0u);
    EXPECT_EQ(stats.partiallyCovered, 0u);
    EXPECT_EQ(raster.maxDuplicateMismatch(), 0.0);
    // The pieces interpolate as the exact lookup does, so the raster is within the bound of
    // pieces of twice their size (h = 0.1: next to the poles the chart bends fastest), not of
    // the octahedron's (h = sqrt(2), which is what bounded it before the cuts). Measured:
    // 0.0078 at tilts 0 and 1e-7, 0.0065 at 1e-3, against 0.0102.
    const double difference = maxDifference(raster, exact);
    EXPECT_LE(difference, errorBound(0.1, kPi / 512));
    RecordProperty("octahedron_tilt_" + number(tilt) + "_raster_minus_exact", number(difference));
    RecordProperty("octahedron_tilt_" + number(tilt) + "_tessellated", std::to_string(stats.tessellated));
  }
}

TEST(RasterLookup, TheStatefulLookupGivesTheSameResultAgain) {
  const TrivialInput in = trivialInput(0.7);
  const GridField grid = geometry::spherePositions(6);
  RasterLookup lookup;
  auto start = std::chrono::steady_clock::now();
  const GridField first = lookup(in.mesh, in.onSphere, grid);
  const double firstSeconds = seconds(start);
  start = std::chrono::steady_clock::now();
  const GridField second = lookup(in.mesh, in.onSphere, grid);
  const double secondSeconds = seconds(start);
  EXPECT_EQ(maxDifference(first, second), 0.0);
  EXPECT_EQ(maxDifference(first, lookupRaster(in.mesh, in.onSphere, grid)), 0.0);
  const remesh::LookupFunction asFunction = rasterLookupFunction();
  EXPECT_EQ(maxDifference(first, asFunction(in.mesh, in.onSphere, grid)), 0.0);
  RecordProperty("first_lookup_seconds_2048x1024", number(firstSeconds));
  RecordProperty("reused_lookup_seconds_2048x1024", number(secondSeconds));
}

TEST(RasterLookup, MistakesAndHolesAreReported) {
  const TrivialInput in = trivialInput(0);
  const GridField grid = geometry::spherePositions(3);
  const RasterLookupOptions small{256, 128};
  EXPECT_THROW(RasterLookup({2, 1}), std::invalid_argument);
  EXPECT_THROW(lookupRaster(in.mesh, in.onSphere, GridField(3, 1), small), std::invalid_argument);
  std::vector<Vec3> fewer(in.onSphere.begin(), in.onSphere.end() - 1);
  EXPECT_THROW(lookupRaster(in.mesh, fewer, grid, small), std::invalid_argument);
  std::vector<Vec3> zero = in.onSphere;
  zero[3] = {0, 0, 0};
  EXPECT_THROW(lookupRaster(in.mesh, zero, grid, small), std::invalid_argument);
  geometry::SurfaceMesh badIndex = in.mesh;
  badIndex.triangles[5][1] = protocol::DistinctId(in.mesh.vertices.size());
  EXPECT_THROW(lookupRaster(badIndex, in.onSphere, grid, small), std::invalid_argument);
  geometry::SurfaceMesh notFinite = in.mesh;
  notFinite.vertices[7][2] = std::nan("");
  EXPECT_THROW(lookupRaster(notFinite, in.onSphere, grid, small), std::invalid_argument);

  // A hole of 0.3 rad around a grid node: no chart covers it.
  const Vec3 centre = load(grid, {3, 5});
  geometry::SurfaceMesh holed = in.mesh;
  std::erase_if(holed.triangles, [&](const protocol::Triangle& t) {
    return std::any_of(t.begin(), t.end(),
                       [&](protocol::DistinctId v) { return distance(in.onSphere[v], centre) < 0.3; });
  });
  ASSERT_LT(holed.triangles.size(), in.mesh.triangles.size());
  EXPECT_THROW(lookupRaster(holed, in.onSphere, grid, small), std::runtime_error);
}

}  // namespace
}  // namespace membrane::render
