// The butterfly's row passes, both builds (butterfly_kernels.hpp, private to peer/geometry):
// the AVX2 build fuses its products by powers of two (FMA) and must still give the baseline's
// bits, for every component count, row width and store path.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "butterfly_kernels.hpp"
#include "membrane/geometry/cpu.hpp"

namespace membrane::geometry {
namespace {

// Rows of random values over twenty orders of magnitude and both signs, with their ghost border.
std::vector<double> randomRow(std::mt19937_64& rng, int n, int k) {
  std::uniform_real_distribution<double> mantissa(-1, 1);
  std::uniform_int_distribution<int> exponent(-10, 10);
  std::vector<double> row(std::size_t(2 * n + 3) * std::size_t(k));
  for (double& x : row) x = std::ldexp(mantissa(rng), exponent(rng));
  return row;
}

bool sameBits(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::bit_cast<std::uint64_t>(a[i]) != std::bit_cast<std::uint64_t>(b[i])) return false;
  }
  return true;
}

TEST(ButterflyKernels, BothBuildsGiveTheSameBits) {
  if (!cpuHasAvx2() || !cpuHasFma()) GTEST_SKIP() << "this CPU has no AVX2 and FMA: only the baseline build runs";
  std::mt19937_64 rng(16);
  for (int k = 1; k <= 4; ++k) {
    for (const int n : {1, 2, 3, 63, 64, 65, 200}) {  // chunks of 128 columns: short, whole and split
      std::vector<std::vector<double>> rows;
      for (int q = 0; q < 4; ++q) rows.push_back(randomRow(rng, n, k));
      const auto at = [&](int q) { return rows[std::size_t(q)].data() + k; };  // column 0
      for (const bool stream : {false, true}) {
        const std::size_t evenSize = std::size_t(4 * n + 1) * std::size_t(k);
        std::vector<double> evenA(evenSize), evenB(evenSize), oddA(evenSize), oddB(evenSize);
        baseline::butterflyEvenRow(k, at(2), at(1), at(0), evenA.data(), n, stream);
        avx2::butterflyEvenRow(k, at(2), at(1), at(0), evenB.data(), n, stream);
        baseline::butterflyOddRow(k, at(0), at(1), at(2), at(3), oddA.data(), n, stream);
        avx2::butterflyOddRow(k, at(0), at(1), at(2), at(3), oddB.data(), n, stream);
        EXPECT_TRUE(sameBits(evenA, evenB)) << "even row, " << k << " components, n " << n << (stream ? ", streaming" : "");
        EXPECT_TRUE(sameBits(oddA, oddB)) << "odd row, " << k << " components, n " << n << (stream ? ", streaming" : "");
        // And the mask itself, at one midpoint, against the formula.
        const double* mid = at(1);
        const double* up = at(2);
        const double* down = at(0);
        const double a = mid[0] + mid[k], b = up[0] + down[k], w = up[-k] + up[k] + down[0] + down[2 * k];
        EXPECT_EQ(evenA[std::size_t(k)], 0.5 * a + 0.125 * b - 0.0625 * w);
      }
    }
  }
}

}  // namespace
}  // namespace membrane::geometry
