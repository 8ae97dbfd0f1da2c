// The membrane's K and M: the stencil against the general sparse assembly, the null space,
// symmetry, and the l = 1 mode of the sphere.
#include "membrane/physics/membrane_operator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <span>
#include <utility>
#include <vector>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/cpu.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/physics/membrane_model.hpp"
#include "sweep_kernels.hpp"  // peer/physics/src: the kernels of both builds
#include "test_surfaces.hpp"

namespace membrane::physics {
namespace {

using test_surfaces::lumpySurface;

TEST(StiffnessStencil, AgreesWithTheSparseAssembly) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int level = 2; level <= 7; ++level) {
    for (const auto& surface : {geometry::spherePositions(level), lumpySurface(std::max(level, 3))}) {
      const double tension = 2.5;
      const StiffnessStencil stencil(surface, tension);
      const Eigen::SparseMatrix<double> K = assembleStiffness(surface, tension);
      Eigen::VectorXd x(Eigen::Index(stencil.size()));
      for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = u(rng);
      std::vector<double> y(stencil.size());
      stencil.apply({x.data(), std::size_t(x.size())}, y);
      const Eigen::VectorXd reference = K * x;
      const double scale = reference.lpNorm<Eigen::Infinity>();
      for (Eigen::Index i = 0; i < x.size(); ++i) ASSERT_NEAR(y[std::size_t(i)], reference[i], 1e-12 * scale) << "level " << level;
    }
  }
}

TEST(StiffnessStencil, SymmetricWithConstantsInTheNullSpace) {
  const geometry::GridField surface = lumpySurface(5);
  const Eigen::SparseMatrix<double> K = assembleStiffness(surface, 1.0);
  const Eigen::SparseMatrix<double> Kt = K.transpose();
  EXPECT_LE((K - Kt).norm(), 1e-14 * K.norm());
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(K.rows());
  EXPECT_LE((K * ones).lpNorm<Eigen::Infinity>(), 1e-12 * K.norm());
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::VectorXd x(K.rows());
    for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = g(rng);
    EXPECT_GE(x.dot(K * x), 0.0);  // a Dirichlet energy
  }
}

// The sweep's runs and weight columns, and both builds of its kernel, give each node's
// acceleration as the ring-by-id row does, to the last bit: on the whole surface and on a
// partitioned peer's ranges, with and without loads and foundation.
TEST(StiffnessStencil, TheSweepsRunsMatchTheRowsBitForBit) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int level = 2; level <= 7; ++level) {
    const geometry::GridField surface = level % 2 == 0 ? geometry::spherePositions(level) : lumpySurface(level);
    const MembraneModel model(surface, Material{2.5, 1.5, 0.3, 0.7});
    const StiffnessStencil& K = model.stiffness();
    const std::size_t n = K.size();
    std::size_t covered = 0;
    for (const StencilRun& run : K.runs()) {
      ASSERT_EQ(run.begin, covered) << "level " << level;
      ASSERT_LT(run.begin, run.end);
      for (std::size_t i = run.begin; i < run.end; ++i) {
        for (std::size_t k = 0; k < 6; ++k) ASSERT_EQ(std::int64_t(K.rings()[i].ids[k]), std::int64_t(i) + run.offsets[k]);
      }
      covered = run.end;
    }
    ASSERT_EQ(covered, n);
    if (level >= 6) {
      EXPECT_LT(K.runs().size(), n / 8) << "level " << level << ": rows should give long runs";
    }

    std::vector<double> x(n), v(n), f(n);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = u(rng);
      v[i] = u(rng);
      f[i] = u(rng);
    }
    const double cb = 0.3 / 1.5, cf = 0.7 / 1.5;
    auto expected = [&](std::size_t i, bool loaded) {
      const double Kx = K.row(i, x.data());
      const double inverseMass = 1.0 / model.mass()[i];
      return loaded ? inverseMass * (f[i] - Kx) - cb * v[i] - cf * x[i] : -inverseMass * Kx - cb * v[i] - cf * x[i];
    };
    for (const bool loaded : {false, true}) {
      std::vector<double> a(n, 0.0), b(n, 0.0);
      model.acceleration(x, v, loaded ? std::span<const double>(f) : std::span<const double>(), a);
      for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(a[i], expected(i, loaded)) << "level " << level << " node " << i;
      // The energy comes out of the same pass, summed as MembraneModel::energy sums it.
      double energy = 0;
      model.acceleration(x, v, loaded ? std::span<const double>(f) : std::span<const double>(), b, &energy);
      EXPECT_EQ(energy, model.energy(x, v));
      ASSERT_EQ(a, b);

      std::vector<double> inverseMass(n);
      for (std::size_t i = 0; i < n; ++i) inverseMass[i] = 1.0 / model.mass()[i];
      // Ranges that start and end inside runs and across them.
      std::vector<std::pair<std::size_t, std::size_t>> ranges;
      for (std::size_t begin = 0; begin < n;) {
        const std::size_t end = std::min(n, begin + 1 + std::size_t(rng() % 40));
        ranges.emplace_back(begin, end);
        begin = end + std::size_t(rng() % 5);
      }
      for (const bool wide : {false, true}) {
        if (wide && !geometry::cpuHasAvx2()) continue;
        std::vector<double> b(n, 42.0);
        std::vector<double> foundation(n);
        for (std::size_t i = 0; i < n; ++i) foundation[i] = 0.7 / 1.5 * model.mass()[i];
        const AccelerationTerms terms{x.data(),          v.data(), loaded ? f.data() : nullptr, inverseMass.data(), cb, cf,
                                      b.data(),          model.mass().data(), foundation.data()};
        double e = 0, expectedEnergy = 0;
        for (const auto& [begin, end] : ranges) {
          e = (wide ? avx2::accelerate : baseline::accelerate)(K, terms, begin, end, e);
          for (std::size_t i = begin; i < end; ++i) {
            expectedEnergy += model.mass()[i] * v[i] * v[i] + x[i] * (K.row(i, x.data()) + foundation[i] * x[i]);
          }
        }
        EXPECT_EQ(e, expectedEnergy) << (wide ? "avx2" : "baseline");
        std::size_t next = 0;
        for (const auto& [begin, end] : ranges) {
          for (; next < begin; ++next) ASSERT_EQ(b[next], 42.0) << "node " << next << " is outside every range";
          for (; next < end; ++next) ASSERT_EQ(b[next], expected(next, loaded)) << (wide ? "avx2" : "baseline") << " node " << next;
        }
      }
    }
  }
}

TEST(LumpedMass, AddsUpToTheAreaAndTheSphereApproachesFourPi) {
  double previous = INFINITY;
  for (int level = 2; level <= 8; ++level) {
    const auto m = lumpedMass(geometry::spherePositions(level), 2.0);
    double total = 0;
    for (const double x : m) {
      ASSERT_GT(x, 0);
      total += x;
    }
    const double error = std::abs(total / 2.0 - 4 * std::numbers::pi);
    EXPECT_LT(error, previous);
    previous = error;
  }
  EXPECT_LT(previous, 1e-3);
}

TEST(MembraneOperator, SecondHarmonicOfTheSphereApproachesItsEigenvalue) {
  // On the unit sphere Y_20 is 3 z^2 - 1 with eigenvalue T l (l+1) / R^2 = 6 T; the Rayleigh
  // quotient f'Kf / f'Mf of the discrete operators approaches it as the level rises. (For
  // l = 1 the coordinate functions give exactly 2 at every level of an inscribed polyhedron,
  // an identity of the cotangent operator, so they would test nothing.)
  double previous = INFINITY;
  for (int level = 3; level <= 8; ++level) {
    const geometry::GridField sphere = geometry::spherePositions(level);
    const StiffnessStencil K(sphere, 1.0);
    const auto M = lumpedMass(sphere, 1.0);
    std::vector<double> f(K.size()), Kf(K.size());
    double mean = 0, mass = 0;
    for (protocol::DistinctId i = 0; i < f.size(); ++i) {
      const double z = sphere.at(i)[2];
      f[i] = 3 * z * z - 1;
      mean += M[i] * f[i];
      mass += M[i];
    }
    for (double& x : f) x -= mean / mass;  // orthogonal to the constants, K's null space
    K.apply(f, Kf);
    double num = 0, den = 0;
    for (std::size_t i = 0; i < f.size(); ++i) {
      num += f[i] * Kf[i];
      den += f[i] * M[i] * f[i];
    }
    const double error = std::abs(num / den - 6.0);
    std::printf("level %d: Rayleigh quotient of Y_20 = %.6f (exact 6), error %.2e\n", level, num / den, error);
    EXPECT_LT(error, previous) << "level " << level;
    // Second order in the mesh size: each level halves h and quarters the error.
    if (level >= 5) {
      EXPECT_NEAR(std::log2(previous / error), 2.0, 0.3) << "level " << level;
    }
    previous = error;
  }
  EXPECT_LT(previous, 1e-2);
}

TEST(MembraneOperator, RejectsBadInput) {
  EXPECT_THROW(StiffnessStencil(geometry::GridField(3, 1), 1.0), std::invalid_argument);
  EXPECT_THROW(StiffnessStencil(geometry::GridField(3, 3), 1.0), std::runtime_error);  // every node at the origin
  const StiffnessStencil K(geometry::spherePositions(2), 1.0);
  std::vector<double> x(K.size() + 1), y(K.size());
  EXPECT_THROW(K.apply(x, y), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::physics
