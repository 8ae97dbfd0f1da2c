#include "membrane/render/surface_renderer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <vector>

#include "membrane/geometry/sphere.hpp"
#include "membrane/render/jpeg.hpp"
#include "membrane/render/offscreen_context.hpp"

namespace membrane::render {
namespace {

constexpr double kPi = 3.14159265358979323846;

protocol::View frontView(int width, int height, double distance = 3) {
  protocol::View v;
  v.width = width;
  v.height = height;
  v.camera = {0, 0, distance, 40};  // on the +z axis looking at the origin, y up
  return v;
}

RendererOptions fixedAt(int level) {
  RendererOptions o;
  o.fixedLevel = level;
  return o;
}

RendererOptions screenLevels(double edgePixels, int maxLevel) {
  RendererOptions o;
  o.edgePixels = edgePixels;
  o.maxLevel = maxLevel;
  return o;
}

struct Rgb {
  double r, g, b;
};

// Pixel (column i, row j counted from the top) of the last frame, in [0, 1].
Rgb pixel(const SurfaceRenderer& renderer, int i, int j) {
  const auto bytes = renderer.lastPixels();
  const std::size_t row = std::size_t(renderer.lastHeight() - 1 - j);  // GL rows are bottom to top
  const std::uint8_t* p = bytes.data() + row * renderer.lastStrideBytes() + 4 * std::size_t(i);
  return {p[0] / 255.0, p[1] / 255.0, p[2] / 255.0};
}

bool isBackground(const Rgb& c) { return std::abs(c.r - 0.11) < 0.01 && std::abs(c.g - 0.12) < 0.01 && std::abs(c.b - 0.14) < 0.01; }

// The ray through the centre of pixel (i, j from the top) of a front view, and where it meets the
// unit sphere (nullopt: it misses), independently of the renderer's code.
std::optional<std::array<double, 3>> sphereHit(const protocol::View& v, int i, int j) {
  const double t = std::tan(0.5 * v.camera.fovDegrees * kPi / 180);
  const double aspect = double(v.width) / v.height;
  double d[3] = {(2 * (i + 0.5) / v.width - 1) * t * aspect, (1 - 2 * (j + 0.5) / v.height) * t, -1};
  const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  for (double& x : d) x /= len;
  const double e = v.camera.distance;  // eye (0, 0, e)
  // |eye + s d|^2 = 1: s^2 + 2 s e d_z + e^2 - 1 = 0
  const double b = e * d[2];
  const double disc = b * b - (e * e - 1);
  if (disc < 0) return std::nullopt;
  const double s = -b - std::sqrt(disc);
  return std::array<double, 3>{s * d[0], s * d[1], e + s * d[2]};
}

TEST(SurfaceRenderer, MakesNoContextUntilItRenders) {
  const std::uint64_t before = OffscreenContext::contextsCreated();
  SurfaceRenderer renderer(boundsOf(geometry::spherePositions(3)));
  EXPECT_FALSE(renderer.hasContext());
  EXPECT_EQ(OffscreenContext::contextsCreated(), before);
  // A view outside the limits is refused before anything is made.
  protocol::View tooWide = frontView(4000, 100);
  EXPECT_THROW(renderer.render(geometry::spherePositions(3), tooWide), std::invalid_argument);
  EXPECT_FALSE(renderer.hasContext());
  renderer.render(geometry::spherePositions(3), frontView(64, 48));
  EXPECT_TRUE(renderer.hasContext());
  EXPECT_EQ(OffscreenContext::contextsCreated(), before + 1);
  // Smaller and equal views reuse the context; only a larger one grows it.
  renderer.render(geometry::spherePositions(3), frontView(32, 32));
  EXPECT_EQ(OffscreenContext::contextsCreated(), before + 1);
}

TEST(SurfaceRenderer, SilhouetteIsThePerspectiveDiscOfTheSphere) {
  const geometry::GridField sphere = geometry::spherePositions(6);
  SurfaceRenderer renderer(boundsOf(sphere), fixedAt(6));
  const protocol::View view = frontView(320, 240);
  renderer.render(sphere, view);
  int covered = 0, expected = 0, disagree = 0;
  for (int j = 0; j < view.height; ++j) {
    for (int i = 0; i < view.width; ++i) {
      const bool drawn = !isBackground(pixel(renderer, i, j));
      const bool hit = sphereHit(view, i, j).has_value();
      covered += drawn;
      expected += hit;
      disagree += drawn != hit;
    }
  }
  // Only pixels along the outline may differ (the polygon of level 6 against the circle).
  const double outline = 2 * kPi * std::sqrt(expected / kPi);
  EXPECT_GT(expected, 10000);
  EXPECT_LT(disagree, 0.5 * outline) << covered << " drawn, " << expected << " expected";
}

TEST(SurfaceRenderer, ShadingIsPhongWithOutwardNormals) {
  const geometry::GridField sphere = geometry::spherePositions(6);
  SurfaceRenderer renderer(boundsOf(sphere), fixedAt(6));
  const protocol::View view = frontView(200, 200);
  renderer.render(sphere, view);
  // The renderer's light and material (surface_renderer.cpp), evaluated at the exact sphere.
  const double lx = -0.4, ly = 0.6, lz = 0.7, ll = std::sqrt(lx * lx + ly * ly + lz * lz);
  const double l[3] = {lx / ll, ly / ll, lz / ll};
  const double base[3] = {0.80, 0.62, 0.55};
  double worst = 0;
  int checked = 0;
  double brightest = 0;
  for (int j = 0; j < view.height; j += 3) {
    for (int i = 0; i < view.width; i += 3) {
      const auto p = sphereHit(view, i, j);
      if (!p) continue;
      const double* n = p->data();  // the unit sphere's normal is its point
      double v[3] = {-(*p)[0], -(*p)[1], view.camera.distance - (*p)[2]};
      const double vl = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
      for (double& x : v) x /= vl;
      if (n[0] * v[0] + n[1] * v[1] + n[2] * v[2] < 0.3) continue;  // away from the outline
      double h[3] = {l[0] + v[0], l[1] + v[1], l[2] + v[2]};
      const double hl = std::sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
      for (double& x : h) x /= hl;
      const double diffuse = std::max(0.0, n[0] * l[0] + n[1] * l[1] + n[2] * l[2]);
      const double highlight = std::pow(std::max(0.0, n[0] * h[0] + n[1] * h[1] + n[2] * h[2]), 40.0);
      const Rgb got = pixel(renderer, i, j);
      const double want[3] = {std::min(1.0, base[0] * (0.22 + 0.78 * diffuse) + 0.30 * highlight),
                              std::min(1.0, base[1] * (0.22 + 0.78 * diffuse) + 0.30 * highlight),
                              std::min(1.0, base[2] * (0.22 + 0.78 * diffuse) + 0.30 * highlight)};
      worst = std::max({worst, std::abs(got.r - want[0]), std::abs(got.g - want[1]), std::abs(got.b - want[2])});
      brightest = std::max(brightest, got.g);
      ++checked;
    }
  }
  EXPECT_GT(checked, 2000);
  EXPECT_LT(worst, 6.0 / 255) << "over " << checked << " pixels";
  EXPECT_GT(brightest, 0.85);  // the highlight is there
}

TEST(SurfaceRenderer, TintShowsEachOwnerInItsColour) {
  const geometry::GridField sphere = geometry::spherePositions(5);
  SurfaceRenderer renderer(boundsOf(sphere), fixedAt(6));
  // Owner 1 for the first block of columns (0..N), owner 2 for the rest, on the level-4 grid.
  const protocol::TetraGrid coarse(4);
  std::vector<std::uint16_t> owner(coarse.gridNodeCount());
  for (std::size_t i = 0; i < owner.size(); ++i) owner[i] = coarse.node(i).c < coarse.n() ? 1 : 2;
  protocol::View view = frontView(160, 120);
  view.camera.azimuth = 0.5;
  const std::set<int> plain = [&] {
    view.tint = false;
    renderer.render(sphere, view);
    std::set<int> found;
    for (int j = 0; j < view.height; ++j) {
      for (int i = 0; i < view.width; ++i) {
        const Rgb c = pixel(renderer, i, j);
        if (!isBackground(c)) found.insert(c.b > c.r ? 1 : 0);
      }
    }
    return found;
  }();
  EXPECT_EQ(plain, std::set<int>{0});  // the untinted surface is warm everywhere
  view.tint = true;
  renderer.render(sphere, view, Tint{4, owner});
  int blue = 0, orange = 0;
  const auto one = ownerColour(1), two = ownerColour(2);
  EXPECT_GT(one[2], one[0]);  // owner 1: blue
  EXPECT_GT(two[0], two[2]);  // owner 2: orange
  for (int j = 0; j < view.height; ++j) {
    for (int i = 0; i < view.width; ++i) {
      const Rgb c = pixel(renderer, i, j);
      if (isBackground(c)) continue;
      blue += c.b > c.r + 0.05;
      orange += c.r > c.b + 0.15;
    }
  }
  EXPECT_GT(blue, 500);
  EXPECT_GT(orange, 500);
  // A tint of a level above the surface's is refused.
  std::vector<std::uint16_t> fine(protocol::TetraGrid(6).gridNodeCount(), 1);
  EXPECT_THROW(renderer.render(sphere, view, Tint{6, fine}), std::invalid_argument);
}

TEST(SurfaceRenderer, LevelFollowsTheScreenWithinTheCap) {
  const geometry::GridField sphere = geometry::spherePositions(5);
  SurfaceRenderer renderer(boundsOf(sphere), screenLevels(4, 8));
  int previous = 0;
  for (const int height : {60, 120, 240, 480, 1080}) {
    const int level = renderer.chooseLevel(frontView(std::min(1920, height * 4 / 3), height), 5);
    EXPECT_GE(level, previous);
    EXPECT_LE(level, 8);
    previous = level;
  }
  EXPECT_EQ(previous, 8);
  // Farther away, coarser.
  EXPECT_LE(renderer.chooseLevel(frontView(640, 480, 20), 5), renderer.chooseLevel(frontView(640, 480, 2), 5));
  // The chosen level's edges span at most edgePixels on screen, the level below's more.
  const protocol::View view = frontView(320, 240);
  const int level = renderer.chooseLevel(view, 5);
  EXPECT_LT(level, 8);  // not the cap
  const double pixelsPerUnit = 120 / std::tan(20 * kPi / 180) / 2.5;
  const double edge = boundsOf(sphere).edgeScale / std::ldexp(1.0, level) * pixelsPerUnit;
  EXPECT_LE(edge, 4.0);
  EXPECT_GT(2 * edge, 4.0);
}

TEST(SurfaceRenderer, PickFindsThePointUnderThePixel) {
  const geometry::GridField sphere = geometry::spherePositions(6);
  SurfaceRenderer renderer(boundsOf(sphere), fixedAt(6));
  const protocol::View view = frontView(320, 240);
  const protocol::TetraGrid g(6);
  for (const auto& [i, j] : std::vector<std::pair<int, int>>{{160, 120}, {200, 90}, {120, 170}}) {
    const auto hit = renderer.pick(sphere, view, i + 0.5, j + 0.5);
    ASSERT_TRUE(hit) << i << ", " << j;
    EXPECT_EQ(hit->level, 6);
    const auto want = sphereHit(view, i, j);
    ASSERT_TRUE(want);
    const auto nodes = g.faceNodes(hit->face);
    double point[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      const double* p = sphere.at(nodes[std::size_t(k)]);
      for (int d = 0; d < 3; ++d) point[d] += hit->barycentric[std::size_t(k)] * p[d];
    }
    // On the chord of a level-6 triangle: within its sagitta of the sphere's point.
    const double dist = std::hypot(point[0] - (*want)[0], point[1] - (*want)[1], point[2] - (*want)[2]);
    EXPECT_LT(dist, 2e-3) << i << ", " << j;
    EXPECT_NEAR(hit->barycentric[0] + hit->barycentric[1] + hit->barycentric[2], 1, 1e-12);
  }
  EXPECT_FALSE(renderer.pick(sphere, view, 2, 2));  // a corner: the background
  EXPECT_THROW(renderer.pick(sphere, view, 320, 10), std::invalid_argument);
  EXPECT_THROW(renderer.pick(sphere, view, -1, 10), std::invalid_argument);
  EXPECT_FALSE(renderer.hasContext());  // picking draws nothing
}

TEST(SurfaceRenderer, JpegDecodesToTheDrawnPixels) {
  const geometry::GridField sphere = geometry::spherePositions(5);
  SurfaceRenderer renderer(boundsOf(sphere));
  protocol::View view = frontView(320, 200);
  for (const int quality : {50, 90}) {
    view.quality = quality;
    const Frame frame = renderer.render(sphere, view);
    ASSERT_GT(frame.jpeg.size(), 100u);
    EXPECT_EQ(frame.triangles, protocol::TetraGrid(frame.levelDrawn).triangleCount());
    const RgbPicture decoded = decodeJpeg(frame.jpeg);
    EXPECT_EQ(decoded.width, 320);
    EXPECT_EQ(decoded.height, 200);
    const RgbPicture drawn = toRgb(RgbaImage{renderer.lastPixels(), 320, 200, renderer.lastStrideBytes(), true});
    EXPECT_GT(psnr(decoded, drawn), quality == 90 ? 38 : 32) << "quality " << quality;
  }
  EXPECT_THROW(decodeJpeg(std::vector<std::byte>(10, std::byte{0})), std::runtime_error);
}

}  // namespace
}  // namespace membrane::render
