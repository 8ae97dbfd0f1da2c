// Domain to sphere: the spring embedder's areas, folds and the fidelity trade-off.
#include "membrane/remesh/domain_embedding.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "membrane/geometry/sphere.hpp"

namespace membrane::remesh {

using namespace geometry;

namespace {

double sphericalAreaOf(const GridField& f, const protocol::Triangle& t) {
  const double* a = f.at(t[0]);
  const double* b = f.at(t[1]);
  const double* c = f.at(t[2]);
  const double d = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
  return 2 * std::atan2(d, 1 + (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) + (b[0] * c[0] + b[1] * c[1] + b[2] * c[2]) +
                               (c[0] * a[0] + c[1] * a[1] + c[2] * a[2]));
}

double uniformityOf(const GridField& f) {
  double sum = 0, sum2 = 0;
  const auto tris = f.grid().triangles();
  for (const auto& t : tris) {
    const double a = sphericalAreaOf(f, t);
    EXPECT_GT(a, 0);
    sum += a;
    sum2 += a * a;
  }
  const double mean = sum / double(tris.size());
  EXPECT_NEAR(sum, 4 * M_PI, 1e-9);  // covers the sphere once
  return std::sqrt(sum2 / double(tris.size()) - mean * mean) / mean;
}

TEST(DomainEmbedding, AreasMoreUniformThanCentralProjection) {
  for (int level = 3; level <= 7; ++level) {
    DomainEmbeddingReport report;
    const GridField g = embedDomain(level, {}, {}, &report);
    EXPECT_EQ(g.maxDuplicateMismatch(), 0.0);
    EXPECT_EQ(report.foldedTriangles, 0u);
    for (std::size_t i = 0; i < g.values().size(); i += 3) {
      const double* p = g.values().data() + i;
      ASSERT_NEAR(p[0] * p[0] + p[1] * p[1] + p[2] * p[2], 1.0, 1e-12);
    }
    const double projected = uniformityOf(spherePositions(level));
    const double embedded = uniformityOf(g);
    EXPECT_NEAR(embedded, report.areaUniformity, 1e-9);
    std::printf("level %d: area uniformity (std/mean) %.4f projected, %.4f embedded, %d sweeps, target error max %.3g rms %.3g\n",
                level, projected, embedded, report.iterations, report.targetError, report.targetRms);
    EXPECT_LT(embedded, 0.5 * projected) << "level " << level;
  }
}

TEST(DomainEmbedding, FidelityFollowsTheInputDensity) {
  // Input surface per solid angle rising smoothly from 1 at the south pole to 4 at the north
  // pole: the more fidelity, the smaller the northern grid triangles against the southern.
  auto density = [](const Vec3& p) { return 1.0 + 1.5 * (1.0 + p[2]); };
  double previousRatio = 0;
  for (const double fidelity : {0.0, 0.5, 1.0}) {
    DomainEmbeddingOptions options;
    options.fidelity = fidelity;
    DomainEmbeddingReport report;
    const GridField g = embedDomain(5, options, density, &report);
    EXPECT_EQ(report.foldedTriangles, 0u);
    double north = 0, south = 0;
    std::size_t nn = 0, ns = 0;
    for (const auto& t : g.grid().triangles()) {
      const double z = g.at(t[0])[2] + g.at(t[1])[2] + g.at(t[2])[2];
      (z > 0 ? north : south) += sphericalAreaOf(g, t);
      ++(z > 0 ? nn : ns);
    }
    const double ratio = (south / double(ns)) / (north / double(nn));
    std::printf("fidelity %.1f: mean south / north triangle area %.3f, uniformity %.3f\n", fidelity, ratio, report.areaUniformity);
    EXPECT_GT(ratio, previousRatio);
    previousRatio = ratio;
  }
  // Areas inversely proportional to the density would give 3.25 / 1.75 = 1.86 (the mean
  // densities of the two hemispheres); the springs get most of the way.
  EXPECT_GT(previousRatio, 1.0 + 0.5 * (3.25 / 1.75 - 1.0));
}

TEST(DomainEmbedding, RejectsBadOptions) {
  DomainEmbeddingOptions options;
  options.fidelity = 1.5;
  EXPECT_THROW(embedDomain(3, options), std::invalid_argument);
  options.fidelity = 0.5;
  EXPECT_THROW(embedDomain(3, options), std::invalid_argument);  // no density given
}

}  // namespace
}  // namespace membrane::remesh
