// The embedded pairs' stage loops (stage_kernels.hpp): both builds on the same inputs give the
// same bits, and the formulas node by node.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "membrane/geometry/cpu.hpp"
#include "stage_kernels.hpp"

namespace membrane::physics {
namespace {

TEST(StageKernels, BothBuildsAgreeBitForBitAndWithTheFormulas) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const std::size_t n = 1037, begin = 5, end = 1030;
  auto random = [&] {
    std::vector<double> w(n);
    for (double& x : w) x = u(rng);
    return w;
  };
  const std::vector<double> x = random(), v = random(), xo = random(), vo = random();
  std::vector<std::vector<double>> stages;
  std::vector<const double*> A;
  for (int j = 0; j < 7; ++j) stages.push_back(random());
  for (const auto& s : stages) A.push_back(s.data());
  const std::vector<double> a = random(), aa = random(), b = random(), bA = random(), e = random(), eA = random();
  const double h = 1e-3, h2 = h * h, hc = 0.37 * h;
  struct Outputs {
    std::vector<std::vector<double>> X, V;
    std::vector<double> xo, vo;
    std::vector<double> sums;
  };
  auto run = [&](const StageKernels& k) {
    Outputs o;
    for (std::size_t i = 1; i <= 5; ++i) {
      o.X.emplace_back(n, 42.0);
      o.V.emplace_back(n, 42.0);
      k.combine[i](x.data(), v.data(), A.data(), a.data(), aa.data(), hc, h, h2, o.X.back().data(), o.V.back().data(), begin, end);
    }
    o.xo.assign(n, 42.0);
    o.vo.assign(n, 42.0);
    k.propagate[6](x.data(), v.data(), A.data(), b.data(), bA.data(), h, h2, o.xo.data(), o.vo.data(), begin, end);
    for (const std::size_t S : {6, 7}) {
      std::vector<double> r(n);
      o.sums.push_back(k.errorSum[S](x.data(), v.data(), xo.data(), vo.data(), A.data(), e.data(), eA.data(), h, h2, 1e-6,
                                     1e-6, r.data(), begin, end));
    }
    return o;
  };
  const Outputs base = run(baseline::stageKernels());
  if (geometry::cpuHasAvx2()) {
    const Outputs wide = run(avx2::stageKernels());
    EXPECT_EQ(wide.X, base.X);
    EXPECT_EQ(wide.V, base.V);
    EXPECT_EQ(wide.xo, base.xo);
    EXPECT_EQ(wide.vo, base.vo);
    EXPECT_EQ(wide.sums, base.sums);
  }
  for (std::size_t i = 1; i <= 5; ++i) {
    for (std::size_t k = 0; k < n; ++k) {
      if (k < begin || k >= end) {
        ASSERT_EQ(base.X[i - 1][k], 42.0) << "outside the range";
        continue;
      }
      double sa = 0, saa = 0;
      for (std::size_t j = 0; j < i; ++j) sa += a[j] * A[j][k], saa += aa[j] * A[j][k];
      ASSERT_NEAR(base.X[i - 1][k], x[k] + hc * v[k] + h2 * saa, 1e-15) << i << " " << k;
      ASSERT_NEAR(base.V[i - 1][k], v[k] + h * sa, 1e-15) << i << " " << k;
    }
  }
  for (const std::size_t S : {6, 7}) {
    double expected = 0;
    for (std::size_t k = begin; k < end; ++k) {
      double se = 0, seA = 0;
      for (std::size_t j = 0; j < S; ++j) se += e[j] * A[j][k], seA += eA[j] * A[j][k];
      const double sx = 1e-6 + 1e-6 * std::max(std::abs(x[k]), std::abs(xo[k]));
      const double sv = 1e-6 + 1e-6 * std::max(std::abs(v[k]), std::abs(vo[k]));
      expected += (h2 * seA / sx) * (h2 * seA / sx) + (h * se / sv) * (h * se / sv);
    }
    EXPECT_NEAR(base.sums[S - 6], expected, 1e-12 * expected) << S;
  }
}

}  // namespace
}  // namespace membrane::physics
