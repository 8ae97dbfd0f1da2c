// The membrane's K and M: the stencil against the general sparse assembly, the null space,
// symmetry, and the l = 1 mode of the sphere.
#include "membrane/physics/membrane_operator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/sphere.hpp"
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
