#include "membrane/render/raster_lookup.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>

#include "membrane/geometry/vec3.hpp"
#include "membrane/render/offscreen_context.hpp"

namespace membrane::render {
namespace {

using geometry::Vec3;
using namespace geometry;  // Vec3 arithmetic
constexpr double kPi = std::numbers::pi;
constexpr int kCharts = 2;

// Chart 0 takes the point as it is; chart 1 the rotated point (y, z, x): its poles are +-x,
// on chart 0's equator, and chart 0's poles +-z lie on its equator.
Vec3 rotatedInto(int chart, const Vec3& p) { return chart == 0 ? p : Vec3{p[1], p[2], p[0]}; }

// The chart a node reads first: the one where it is farther from the poles. Chart 0 when
// |z| <= |x|, so |z| <= 1/sqrt(2), at least 45 degrees from chart 0's poles; otherwise
// |x| < 1/sqrt(2), as far from chart 1's.
int preferredChart(const Vec3& unit) { return std::abs(unit[2]) <= std::abs(unit[0]) ? 0 : 1; }

struct ChartPoint {
  double phi = 0;    // atan2(y, x), [-pi, pi]
  double theta = 0;  // acos(z), [0, pi]
};

ChartPoint chartPoint(const Vec3& unit) {
  return {std::atan2(unit[1], unit[0]), std::acos(std::clamp(unit[2], -1.0, 1.0))};
}

double norm(const Vec3& p) { return std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]); }

bool finite(const Vec3& p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

Vec3 unitDirection(const Vec3& p, const char* what, std::size_t index) {
  const double length = norm(p);
  if (!finite(p) || !(length > 0)) {
    throw std::invalid_argument(std::string("raster lookup: ") + what + " " + std::to_string(index) +
                                " is zero or not finite");
  }
  return {p[0] / length, p[1] / length, p[2] / length};
}

// The sine of the angular distance of the pole +z from the great circle through p and q,
// positive when +z is on the left of p -> q.
double poleSide(const Vec3& p, const Vec3& q) {
  const Vec3 n = cross(p, q);
  const double length = norm(n);
  return length > 0 ? n[2] / length : 0.0;
}

// Which pole the spherical triangle (a, b, c) contains, its boundary included: +1 for +z,
// -1 for -z, 0 for neither. A pole is inside when it is on the same side of all three edges'
// great circles (a tiny tolerance counts a pole on an edge or at a vertex as inside).
int containedPole(const Vec3& a, const Vec3& b, const Vec3& c) {
  constexpr double kOnEdge = 1e-12;
  const std::array<double, 3> s{poleSide(a, b), poleSide(b, c), poleSide(c, a)};
  const bool allLeft = s[0] >= -kOnEdge && s[1] >= -kOnEdge && s[2] >= -kOnEdge;
  const bool allRight = s[0] <= kOnEdge && s[1] <= kOnEdge && s[2] <= kOnEdge;
  if (!allLeft && !allRight) return 0;
  return a[2] + b[2] + c[2] >= 0 ? 1 : -1;  // the one on the triangle's side of the sphere
}

// phi moved by a whole turn to within half a turn of reference.
double unwrap(double phi, double reference) {
  if (phi - reference > kPi) return phi - 2 * kPi;
  if (phi - reference < -kPi) return phi + 2 * kPi;
  return phi;
}

// The chart images of the input's triangles, ready for drawTriangles.
struct ChartTriangles {
  std::vector<float> xy;    // (phi, theta) per vertex
  std::vector<float> rgba;  // position - centre, alpha 1 (coverage)
  std::size_t poleFans = 0;
  std::size_t leftOut = 0;
  std::size_t tessellated = 0;  // triangles (and pieces) cut because an edge is too long

  // One triangle whose phi are already in one sheet (within half a turn of each other); drawn
  // again a turn over where it reaches past the seam.
  void add(const std::array<ChartPoint, 3>& p, const std::array<Vec3, 3>& colour) {
    const auto [low, high] = std::minmax({p[0].phi, p[1].phi, p[2].phi});
    const auto emit = [&](double shift) {
      for (std::size_t k = 0; k < 3; ++k) {
        xy.push_back(float(p[k].phi + shift));
        xy.push_back(float(p[k].theta));
        rgba.insert(rgba.end(), {float(colour[k][0]), float(colour[k][1]), float(colour[k][2]), 1.0f});
      }
    };
    emit(0);
    if (high > kPi) emit(-2 * kPi);
    if (low < -kPi) emit(2 * kPi);
  }
};

// A triangle around a pole of the chart has no image in it as three points: the pole is the
// whole line theta = 0 (or pi). It is drawn as a fan from the pole, one piece per edge: the
// quad between the pole line and the edge, (phi_u, pole), u, w, (phi_w, pole), with the
// value at the pole from the barycentric coordinates of the pole in the triangle. An edge
// through (or within 1e-6 rad of) the pole, or ending at it, bounds a piece of no area on the
// sphere whose phi span is ill-defined: it is left out (what it would cover then reads the
// other chart).
void addPoleFan(ChartTriangles& out, int pole, const std::array<Vec3, 3>& corner, const std::array<Vec3, 3>& colour) {
  constexpr double kNearPole = 1e-6;
  const Vec3 axis{0, 0, double(pole)};
  // The ray along the axis meets the triangle's plane at weights proportional to these.
  const std::array<double, 3> w{dot(axis, cross(corner[1], corner[2])), dot(corner[0], cross(axis, corner[2])),
                                dot(corner[0], cross(corner[1], axis))};
  const double sum = w[0] + w[1] + w[2];
  if (!(std::abs(sum) > 0)) return;  // a degenerate triangle: nothing to draw
  Vec3 poleColour{0, 0, 0};
  for (std::size_t k = 0; k < 3; ++k) {
    for (std::size_t i = 0; i < 3; ++i) poleColour[i] += w[k] / sum * colour[k][i];
  }
  const double poleTheta = pole > 0 ? 0.0 : kPi;
  for (std::size_t k = 0; k < 3; ++k) {
    const std::size_t next = (k + 1) % 3;
    if (std::abs(poleSide(corner[k], corner[next])) <= kNearPole) continue;
    const ChartPoint u = chartPoint(corner[k]);
    ChartPoint v = chartPoint(corner[next]);
    v.phi = unwrap(v.phi, u.phi);
    const ChartPoint poleAtU{u.phi, poleTheta};
    const ChartPoint poleAtV{v.phi, poleTheta};
    out.add({poleAtU, u, v}, {poleColour, colour[k], colour[next]});
    out.add({poleAtU, v, poleAtV}, {poleColour, colour[next], poleColour});
  }
}

// One spherical triangle (corners on the unit sphere, in the chart's frame) as chart triangles:
// a fan around the chart's pole if it holds one, else the three chart points.
void addSpherical(ChartTriangles& out, const std::array<Vec3, 3>& corner, const std::array<Vec3, 3>& colour) {
  if (const int pole = containedPole(corner[0], corner[1], corner[2]); pole != 0) {
    addPoleFan(out, pole, corner, colour);
    ++out.poleFans;
    return;
  }
  // IMPORTANT: all three vertices in one sheet of the chart, relative to the first.
  std::array<ChartPoint, 3> p{chartPoint(corner[0]), chartPoint(corner[1]), chartPoint(corner[2])};
  p[1].phi = unwrap(p[1].phi, p[0].phi);
  p[2].phi = unwrap(p[2].phi, p[0].phi);
  const auto [low, high] = std::minmax({p[0].phi, p[1].phi, p[2].phi});
  // A triangle clear of the poles spans less than half a turn; anything else is degenerate
  // (its nodes read the other chart).
  if (high - low >= kPi) {
    ++out.leftOut;
    return;
  }
  out.add(p, colour);
}

// The chart is linear over a triangle only while the triangle is small: a map that spreads a
// face over a long arc of the sphere (a stretch-minimizing map lays some faces as slivers half
// a turn long) would be drawn over its neighbours. So every edge longer than kLongestChartEdge
// is cut at its midpoint on the sphere, and a triangle is cut along with its edges: in two,
// three or four as one, two or three of them are cut, and its pieces again. Whether an edge
// is cut, and where, depends on the edge alone, so the two triangles on it cut it alike and
// the chart has no cracks. Each new corner takes its value where the ray through it meets the
// input's flat triangle, which is how the exact lookup interpolates.
constexpr double kLongestChartEdge = 0.1;  // radians: the chart's error is O(h^2) in it
constexpr int kMaxTessellation = 12;       // levels of cuts (an edge of pi in 2^12 pieces)

// The input triangle a piece is cut from.
struct Parent {
  std::array<Vec3, 3> corner;
  std::array<Vec3, 3> colour;
  Vec3 at(const Vec3& d) const {
    const std::array<double, 3> w{det(d, corner[1], corner[2]), det(corner[0], d, corner[2]), det(corner[0], corner[1], d)};
    const double sum = w[0] + w[1] + w[2];
    return (w[0] / sum) * colour[0] + (w[1] / sum) * colour[1] + (w[2] / sum) * colour[2];
  }
};

bool cutEdge(const Vec3& a, const Vec3& b) {
  static const double chord = 2 * std::sin(0.5 * kLongestChartEdge);
  return norm(b - a) > chord && norm(a + b) > 0;  // antipodal corners: no face of a one-to-one map
}

void addTessellated(ChartTriangles& out, const Parent& parent, const std::array<Vec3, 3>& c,
                    const std::array<Vec3, 3>& colour, int depth) {
  std::array<bool, 3> cut{};
  int cuts = 0;
  if (depth < kMaxTessellation) {
    for (std::size_t k = 0; k < 3; ++k) cuts += (cut[k] = cutEdge(c[k], c[(k + 1) % 3])) ? 1 : 0;
  }
  if (cuts == 0) {
    addSpherical(out, c, colour);
    return;
  }
  ++out.tessellated;
  std::array<Vec3, 3> m, mc;  // the midpoint of edge k (from corner k to k + 1) and its value
  for (std::size_t k = 0; k < 3; ++k) {
    if (!cut[k]) continue;
    m[k] = unit(c[k] + c[(k + 1) % 3]);
    mc[k] = parent.at(m[k]);
  }
  const auto piece = [&](const Vec3& a, const Vec3& b, const Vec3& d, const Vec3& ca, const Vec3& cb, const Vec3& cd) {
    addTessellated(out, parent, {a, b, d}, {ca, cb, cd}, depth + 1);
  };
  if (cuts == 3) {
    piece(c[0], m[0], m[2], colour[0], mc[0], mc[2]);
    piece(m[0], c[1], m[1], mc[0], colour[1], mc[1]);
    piece(m[2], m[1], c[2], mc[2], mc[1], colour[2]);
    piece(m[0], m[1], m[2], mc[0], mc[1], mc[2]);
    return;
  }
  // One or two edges cut: turn the corners so that edge 0 is cut (and, for two, edge 1 too,
  // or edge 2: the one before).
  std::size_t r = 0;
  if (cuts == 1) {
    while (!cut[r]) ++r;
  } else {
    while (!(cut[r] && cut[(r + 1) % 3])) ++r;
  }
  const std::size_t i0 = r, i1 = (r + 1) % 3, i2 = (r + 2) % 3;
  if (cuts == 1) {  // corner 2 to the middle of edge 0
    piece(c[i0], m[i0], c[i2], colour[i0], mc[i0], colour[i2]);
    piece(m[i0], c[i1], c[i2], mc[i0], colour[i1], colour[i2]);
    return;
  }
  // edges 0 and 1 cut: the corner between them gets a triangle of its own, and the rest (a
  // quadrilateral) is split along its shorter diagonal
  piece(m[i0], c[i1], m[i1], mc[i0], colour[i1], mc[i1]);
  if (norm(m[i1] - c[i0]) <= norm(m[i0] - c[i2])) {
    piece(c[i0], m[i0], m[i1], colour[i0], mc[i0], mc[i1]);
    piece(c[i0], m[i1], c[i2], colour[i0], mc[i1], colour[i2]);
  } else {
    piece(c[i0], m[i0], c[i2], colour[i0], mc[i0], colour[i2]);
    piece(m[i0], m[i1], c[i2], mc[i0], mc[i1], colour[i2]);
  }
}

ChartTriangles chartTriangles(int chart, const geometry::SurfaceMesh& input, const std::vector<Vec3>& unitOnSphere,
                              const Vec3& centre) {
  std::vector<Vec3> rotated(unitOnSphere.size());
  for (std::size_t v = 0; v < unitOnSphere.size(); ++v) {
    rotated[v] = rotatedInto(chart, unitOnSphere[v]);
  }
  std::vector<Vec3> colours(input.vertices.size());
  for (std::size_t v = 0; v < input.vertices.size(); ++v) {
    const Vec3& p = input.vertices[v];
    colours[v] = {p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]};
  }

  ChartTriangles out;
  out.xy.reserve(input.triangles.size() * 6 + 64);
  out.rgba.reserve(input.triangles.size() * 12 + 128);
  for (const auto& t : input.triangles) {
    const Parent parent{{rotated[t[0]], rotated[t[1]], rotated[t[2]]}, {colours[t[0]], colours[t[1]], colours[t[2]]}};
    addTessellated(out, parent, parent.corner, parent.colour, 0);
  }
  return out;
}

struct Sample {
  Vec3 value{};       // relative to the centre
  double coverage = 0;  // sum of the bilinear weights of covered pixels: 1 when all are
  int chart = 0;
};

// Bilinear weights sum to 1 up to rounding.
constexpr double kFullyCovered = 1 - 1e-9;

// Bilinear read of the chart buffer at q, over covered pixels only (alpha 1), wrapping in phi.
Sample sampleChart(std::span<const float> pixels, int width, int height, const ChartPoint& q) {
  const double u = (q.phi + kPi) / (2 * kPi) * width - 0.5;
  const double v = q.theta / kPi * height - 0.5;
  const double u0 = std::floor(u);
  const double v0 = std::floor(v);
  const double fu = u - u0;
  const double fv = v - v0;
  const long i0 = long(u0);
  const long j0 = long(v0);
  const auto column = [width](long i) { return std::size_t(((i % width) + width) % width); };
  const auto row = [height](long j) { return std::size_t(std::clamp(j, 0L, long(height) - 1)); };
  const std::array<std::size_t, 2> columns{column(i0), column(i0 + 1)};
  const std::array<std::size_t, 2> rows{row(j0), row(j0 + 1)};
  const std::array<double, 2> wu{1 - fu, fu};
  const std::array<double, 2> wv{1 - fv, fv};

  Sample s;
  Vec3 sum{0, 0, 0};
  for (std::size_t b = 0; b < 2; ++b) {
    for (std::size_t a = 0; a < 2; ++a) {
      const float* px = pixels.data() + 4 * (rows[b] * std::size_t(width) + columns[a]);
      if (!(px[3] > 0.5f)) continue;
      const double w = wu[a] * wv[b];
      for (std::size_t k = 0; k < 3; ++k) sum[k] += w * double(px[k]);
      s.coverage += w;
    }
  }
  if (s.coverage > 0) {
    for (std::size_t k = 0; k < 3; ++k) s.value[k] = sum[k] / s.coverage;
  }
  return s;
}

struct Node {
  std::size_t index = 0;  // grid index
  Vec3 unit{};
  int preferred = 0;
  int tries = 0;
  bool done = false;
  Sample best;
};

}  // namespace

RasterLookup::RasterLookup(RasterLookupOptions options) : options_(options) {
  if (options.width < 4 || options.height < 2) {
    throw std::invalid_argument("raster lookup: the raster needs at least 4 x 2 pixels, not " +
                                std::to_string(options.width) + " x " + std::to_string(options.height));
  }
}

RasterLookup::~RasterLookup() = default;
RasterLookup::RasterLookup(RasterLookup&&) noexcept = default;
RasterLookup& RasterLookup::operator=(RasterLookup&&) noexcept = default;

geometry::GridField RasterLookup::operator()(const geometry::SurfaceMesh& input, const std::vector<Vec3>& onSphere,
                                             const geometry::GridField& gridOnSphere) {
  const RasterLookupOptions& options = options_;
  if (gridOnSphere.components() != 3) {
    throw std::invalid_argument("raster lookup: grid positions need 3 components, not " +
                                std::to_string(gridOnSphere.components()));
  }
  if (input.vertices.empty() || input.triangles.empty()) {
    throw std::invalid_argument("raster lookup: the input mesh is empty");
  }
  if (onSphere.size() != input.vertices.size()) {
    throw std::invalid_argument("raster lookup: " + std::to_string(onSphere.size()) + " sphere positions for " +
                                std::to_string(input.vertices.size()) + " input vertices");
  }
  for (std::size_t f = 0; f < input.triangles.size(); ++f) {
    for (const auto v : input.triangles[f]) {
      if (v >= input.vertices.size()) {
        throw std::invalid_argument("raster lookup: triangle " + std::to_string(f) + " names vertex " +
                                    std::to_string(v) + " of " + std::to_string(input.vertices.size()));
      }
    }
  }
  std::vector<Vec3> unitOnSphere(onSphere.size());
  for (std::size_t v = 0; v < onSphere.size(); ++v) unitOnSphere[v] = unitDirection(onSphere[v], "sphere vertex", v);

  // Colours relative to the bounding box's centre: float precision relative to its size.
  Vec3 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
          std::numeric_limits<double>::infinity()};
  Vec3 hi{-lo[0], -lo[1], -lo[2]};
  for (std::size_t v = 0; v < input.vertices.size(); ++v) {
    const Vec3& p = input.vertices[v];
    if (!finite(p)) {
      throw std::invalid_argument("raster lookup: input vertex " + std::to_string(v) + " is not finite");
    }
    for (std::size_t k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  }
  const Vec3 centre{0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};

  const auto& grid = gridOnSphere.grid();
  std::vector<Node> nodes;
  nodes.reserve(grid.distinctNodeCount());
  for (std::size_t i = 0; i < grid.gridNodeCount(); ++i) {
    const protocol::GridNode p = grid.node(i);
    if (!grid.isCanonical(p)) continue;
    const double* q = gridOnSphere.at(p);
    Node node;
    node.index = i;
    node.unit = unitDirection({q[0], q[1], q[2]}, "grid node", i);
    node.preferred = preferredChart(node.unit);
    nodes.push_back(node);
  }

  // Each node tries its preferred chart, then the other: chart 0, chart 1, and chart 0 again
  // only for nodes that chart 1 did not fully cover.
  if (!context_) context_ = std::make_unique<OffscreenContext>(options.width, options.height, PixelFormat::RgbaFloat32);
  OffscreenContext& context = *context_;
  const Window2D window{-kPi, kPi, 0, kPi};
  constexpr std::array<int, 3> kPasses{0, 1, 0};
  stats_ = {};
  for (const int chart : kPasses) {
    const auto wants = [chart](const Node& n) {
      return !n.done && n.tries < kCharts && (n.tries == 0 ? n.preferred : 1 - n.preferred) == chart;
    };
    if (std::none_of(nodes.begin(), nodes.end(), wants)) continue;
    const ChartTriangles triangles = chartTriangles(chart, input, unitOnSphere, centre);
    ++stats_.passes;
    stats_.poleFans += triangles.poleFans;
    stats_.leftOut += triangles.leftOut;
    stats_.tessellated += triangles.tessellated;
    context.clear({0, 0, 0, 0});
    context.drawTriangles(window, triangles.xy, triangles.rgba);
    context.finish();
    const std::span<const float> pixels = context.floatPixels();
    for (Node& n : nodes) {
      if (!wants(n)) continue;
      ++n.tries;
      Sample s = sampleChart(pixels, options.width, options.height, chartPoint(rotatedInto(chart, n.unit)));
      s.chart = chart;
      if (s.coverage > n.best.coverage) n.best = s;
      n.done = s.coverage >= kFullyCovered;
    }
  }

  geometry::GridField positions(gridOnSphere.level(), 3);
  for (const Node& n : nodes) {
    if (!(n.best.coverage > 0)) {
      const protocol::GridNode p = grid.node(n.index);
      throw std::runtime_error("raster lookup: grid node (" + std::to_string(p.r) + ", " + std::to_string(p.c) +
                               ") is covered by no input triangle in either chart (holes or folds on the sphere, "
                               "or triangles too large for the chart)");
    }
    if (n.tries > 1) ++stats_.fallbacks;
    if (n.best.coverage < kFullyCovered) ++stats_.partiallyCovered;
    ++stats_.nodesFromChart[std::size_t(n.best.chart)];
    double* out = positions.at(grid.node(n.index));
    for (std::size_t k = 0; k < 3; ++k) out[k] = centre[k] + n.best.value[k];
  }
  positions.syncDuplicates();
  return positions;
}

geometry::GridField lookupRaster(const geometry::SurfaceMesh& input, const std::vector<Vec3>& onSphere,
                                 const geometry::GridField& gridOnSphere, const RasterLookupOptions& options) {
  return RasterLookup(options)(input, onSphere, gridOnSphere);
}

geometry::GridField lookupRaster(const geometry::SurfaceMesh& input, const std::vector<Vec3>& onSphere,
                                 const geometry::GridField& gridOnSphere) {
  return RasterLookup()(input, onSphere, gridOnSphere);
}

remesh::LookupFunction rasterLookupFunction(RasterLookupOptions options) {
  // std::function needs a copyable target: the copies share the one lookup (and context).
  auto lookup = std::make_shared<RasterLookup>(options);
  return [lookup](const geometry::SurfaceMesh& input, const std::vector<Vec3>& onSphere,
                  const geometry::GridField& gridOnSphere) { return (*lookup)(input, onSphere, gridOnSphere); };
}

}  // namespace membrane::render
