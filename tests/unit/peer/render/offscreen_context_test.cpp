#include "membrane/render/offscreen_context.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <vector>

namespace membrane::render {
namespace {

// One affine colour over the plane: colour k = a[k] + b[k] x + c[k] y.
struct AffineColour {
  std::array<double, 4> a, b, c;
  double at(int k, double x, double y) const {
    const auto i = std::size_t(k);
    return a[i] + b[i] * x + c[i] * y;
  }
};

// Two triangles covering the window [0, w] x [0, h] with their vertex colours from `colour`.
void drawQuad(OffscreenContext& context, const AffineColour& colour) {
  const float w = float(context.width());
  const float h = float(context.height());
  const std::vector<float> xy{0, 0, w, 0, w, h, 0, 0, w, h, 0, h};
  std::vector<float> rgba;
  for (std::size_t v = 0; v < 6; ++v) {
    for (int k = 0; k < 4; ++k) rgba.push_back(float(colour.at(k, xy[2 * v], xy[2 * v + 1])));
  }
  context.drawTriangles({0, double(context.width()), 0, double(context.height())}, xy, rgba);
}

TEST(OffscreenContext, ClearedFloatBufferReadsBackTheClearColourBitForBit) {
  OffscreenContext context(64, 32, PixelFormat::RgbaFloat32);
  EXPECT_EQ(context.width(), 64);
  EXPECT_EQ(context.height(), 32);
  EXPECT_EQ(context.format(), PixelFormat::RgbaFloat32);
  const std::array<float, 4> colour{-3.25f, 1234.5f, 0.1f, 2.0f};
  context.clear(colour);
  context.finish();
  const auto pixels = context.floatPixels();
  ASSERT_EQ(pixels.size(), std::size_t(4 * 64 * 32));
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    ASSERT_EQ(std::bit_cast<std::uint32_t>(pixels[i]), std::bit_cast<std::uint32_t>(colour[i % 4])) << "value " << i;
  }
}

TEST(OffscreenContext, ClearedByteBufferReadsBackTheClearColour) {
  OffscreenContext context(16, 8, PixelFormat::Rgba8);
  context.clear({1.0f, 0.0f, 0.5f, 2.0f});  // clamped to [0, 1] in a fixed-point buffer
  context.finish();
  const auto pixels = context.bytePixels();
  ASSERT_EQ(pixels.size(), std::size_t(4 * 16 * 8));
  for (std::size_t i = 0; i < pixels.size(); i += 4) {
    ASSERT_EQ(pixels[i], 255);
    ASSERT_EQ(pixels[i + 1], 0);
    ASSERT_NEAR(pixels[i + 2], 127.5, 0.5);
    ASSERT_EQ(pixels[i + 3], 255);
  }
}

// Positions as colours: values far outside [0, 1], interpolated, must come back unclamped and
// at float32 precision (a half-float or 8-bit buffer would miss by 1e-3 or more).
TEST(OffscreenContext, FloatColoursOutsideTheUnitIntervalComeBackAtFloatPrecision) {
  OffscreenContext context(256, 128, PixelFormat::RgbaFloat32);
  context.clear({0, 0, 0, 0});
  const AffineColour colour{{-5.0, 100.0, 0.3, 1.0}, {0.0123456789, 0.0, 1e-3, 0.0}, {0.0, -0.0137, -2e-3, 0.0}};
  drawQuad(context, colour);
  context.finish();
  const auto pixels = context.floatPixels();

  double largest = 0;  // largest |vertex colour| per channel sets the float scale
  for (int k = 0; k < 4; ++k) {
    for (const auto& [x, y] : {std::pair{0.0, 0.0}, {256.0, 0.0}, {0.0, 128.0}, {256.0, 128.0}}) {
      largest = std::max(largest, std::abs(colour.at(k, x, y)));
    }
  }
  double worst = 0;
  for (int j = 0; j < 128; ++j) {
    for (int i = 0; i < 256; ++i) {
      for (int k = 0; k < 4; ++k) {
        const double expected = colour.at(k, i + 0.5, j + 0.5);  // GL samples pixel centres
        const double got = pixels[4 * (std::size_t(j) * 256 + std::size_t(i)) + std::size_t(k)];
        worst = std::max(worst, std::abs(got - expected));
      }
    }
  }
  EXPECT_LT(pixels[0], -4.9) << "vertex colours were clamped";
  EXPECT_GT(pixels[1], 99.0) << "vertex colours were clamped";
  // A few float32 roundings of values of size `largest` (the plane's set-up and evaluation).
  const double ulp = largest * std::numeric_limits<float>::epsilon();
  EXPECT_LE(worst, 8 * ulp);
  char text[128];
  std::snprintf(text, sizeof text, "%.3g (%.3g float32 ulps of the largest value, %.3g)", worst, worst / ulp, largest);
  RecordProperty("float_interpolation_max_error", text);
}

TEST(OffscreenContext, RowsRunBottomToTopAndPixelCentresDecideCoverage) {
  OffscreenContext context(8, 4, PixelFormat::RgbaFloat32);
  context.clear({0, 0, 0, 0});
  // Covers the centre (0.5, 0.5) of pixel (0, 0) but not (1.5, 1.5) of pixel (1, 1).
  const std::vector<float> xy{0, 0, 2, 0, 0, 2};
  const std::vector<float> rgba{7, 7, 7, 1, 7, 7, 7, 1, 7, 7, 7, 1};
  context.drawTriangles({0, 8, 0, 4}, xy, rgba);
  context.finish();
  const auto pixels = context.floatPixels();
  const auto alpha = [&](int i, int j) { return pixels[4 * (std::size_t(j) * 8 + std::size_t(i)) + 3]; };
  EXPECT_EQ(alpha(0, 0), 1.0f);
  EXPECT_EQ(pixels[0], 7.0f);
  EXPECT_EQ(alpha(1, 1), 0.0f);
  EXPECT_EQ(alpha(7, 3), 0.0f);
}

TEST(OffscreenContext, CountsTheContextsItCreates) {
  const std::uint64_t before = OffscreenContext::contextsCreated();
  { OffscreenContext a(4, 4, PixelFormat::Rgba8); }
  OffscreenContext b(2, 2, PixelFormat::RgbaFloat32);
  EXPECT_EQ(OffscreenContext::contextsCreated(), before + 2);
  EXPECT_THROW(OffscreenContext(0, 4, PixelFormat::Rgba8), std::invalid_argument);
  EXPECT_EQ(OffscreenContext::contextsCreated(), before + 2) << "a refused size creates none";
}

TEST(OffscreenContext, TwoContextsKeepTheirOwnBuffers) {
  OffscreenContext a(8, 8, PixelFormat::RgbaFloat32);
  OffscreenContext b(4, 4, PixelFormat::RgbaFloat32);
  a.clear({1, 2, 3, 4});
  b.clear({-1, -2, -3, -4});
  a.finish();
  b.finish();
  OffscreenContext moved = std::move(a);  // the buffer moves with the context
  moved.clear({5, 6, 7, 8});
  moved.finish();
  EXPECT_EQ(moved.floatPixels()[0], 5.0f);
  EXPECT_EQ(b.floatPixels()[0], -1.0f);
  EXPECT_EQ(b.floatPixels()[4 * 16 - 1], -4.0f);
}

TEST(OffscreenContext, MistakesAndImpossibleSizesAreReported) {
  EXPECT_THROW(OffscreenContext(0, 4, PixelFormat::RgbaFloat32), std::invalid_argument);
  EXPECT_THROW(OffscreenContext(4, -1, PixelFormat::Rgba8), std::invalid_argument);
  ASSERT_GT(OffscreenContext::maxSize(), 1024);
  EXPECT_THROW(OffscreenContext(OffscreenContext::maxSize() + 1, 1, PixelFormat::RgbaFloat32), std::runtime_error);

  OffscreenContext bytes(4, 4, PixelFormat::Rgba8);
  EXPECT_THROW((void)bytes.floatPixels(), std::logic_error);
  OffscreenContext floats(4, 4, PixelFormat::RgbaFloat32);
  EXPECT_THROW((void)floats.bytePixels(), std::logic_error);
  const std::vector<float> xy{0, 0, 1, 0, 0, 1};
  const std::vector<float> rgba{1, 1, 1, 1};
  EXPECT_THROW(floats.drawTriangles({0, 1, 0, 1}, xy, rgba), std::invalid_argument);
  EXPECT_THROW(floats.drawTriangles({0, 0, 0, 1}, {}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::render
