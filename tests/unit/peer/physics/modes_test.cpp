// The shift-invert mode solver: against a dense generalised eigensolver (values and, cluster by
// cluster, subspaces), the sphere's spherical-harmonic eigenvalues T l (l+1) / (rho R^2), the
// shift k / rho of a foundation, and its input checks.
#include "membrane/physics/modes.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/sphere.hpp"
#include "test_surfaces.hpp"
#include "membrane/physics/membrane_model.hpp"

namespace membrane::physics {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

using test_surfaces::lumpySurface;

Modes modesOf(const MembraneModel& model, const ModeOptions& options) {
  return lowestModes(model.stiffnessMatrix(), model.mass(), options);
}

// max |V' M V - I|
double orthonormalityError(const MatrixXd& V, const std::vector<double>& mass) {
  const Eigen::Map<const VectorXd> m(mass.data(), Index(mass.size()));
  const MatrixXd G = V.transpose() * m.asDiagonal() * V;
  return (G - MatrixXd::Identity(G.rows(), G.cols())).cwiseAbs().maxCoeff();
}

TEST(LowestModes, AgreeWithADenseSolverValueByValueAndClusterByCluster) {
  struct Case {
    const char* name;
    geometry::GridField surface;
    Material material;
    int count;  // whole clusters
  };
  const Case cases[] = {
      {"sphere, level 3", geometry::spherePositions(3), Material{}, 9},  // l = 0, 1, 2
      {"lumpy, level 3", lumpySurface(3), Material{.tension = 2.0, .density = 0.5, .damping = 0, .foundation = 0.3}, 12},
  };
  for (const Case& c : cases) {
    const MembraneModel model(c.surface, c.material);
    const Index n = Index(model.size());
    const Eigen::Map<const VectorXd> m(model.mass().data(), n);
    const Eigen::GeneralizedSelfAdjointEigenSolver<MatrixXd> dense(MatrixXd(model.stiffnessMatrix()),
                                                                   MatrixXd(m.asDiagonal()));
    ASSERT_EQ(dense.info(), Eigen::Success);
    const VectorXd& reference = dense.eigenvalues();
    ASSERT_GT(reference[c.count] - reference[c.count - 1], 0.1) << c.name << ": count cuts a cluster";

    ModeOptions options;
    options.count = c.count;
    options.tolerance = 1e-12;
    const Modes modes = modesOf(model, options);
    std::printf("%s: %d modes in %d iterations, residual %.1e\n", c.name, c.count, modes.iterations,
                modes.maxResidual);
    ASSERT_EQ(modes.values.size(), c.count);
    ASSERT_EQ(modes.vectors.cols(), c.count);
    EXPECT_LE(modes.maxResidual, options.tolerance);
    EXPECT_LT(orthonormalityError(modes.vectors, model.mass()), 1e-12) << c.name;
    for (int i = 0; i < c.count; ++i) {
      EXPECT_NEAR(modes.values[i], reference[i], 1e-8 * std::max(1.0, reference[i])) << c.name << ", mode " << i;
    }
    // Subspaces cluster by cluster (eigenvalues equal to rounding, by symmetry): the part of
    // each computed vector outside the reference cluster's span, |V - U U'M V| in the M-norm.
    for (int begin = 0; begin < c.count;) {
      int end = begin + 1;
      while (end < c.count && reference[end] - reference[end - 1] < 1e-9 * std::max(1.0, reference[end])) ++end;
      const MatrixXd U = dense.eigenvectors().middleCols(begin, end - begin);  // M-orthonormal
      const MatrixXd V = modes.vectors.middleCols(begin, end - begin);
      const MatrixXd outside = V - U * (U.transpose() * m.asDiagonal() * V);
      const double sine = std::sqrt((outside.transpose() * m.asDiagonal() * outside).diagonal().maxCoeff());
      EXPECT_LT(sine, 1e-8) << c.name << ", cluster of modes " << begin << ".." << end - 1;
      begin = end;
    }
  }
}

TEST(LowestModes, SphereClustersApproachTheSphericalHarmonics) {
  // T = rho = R = 1: lambda_l = l (l + 1) with multiplicity 2 l + 1; l = 0 is the constants.
  double previousError = INFINITY;
  for (const int level : {5, 6}) {
    const MembraneModel model(geometry::spherePositions(level), Material{});
    ModeOptions options;
    options.count = 9;  // l = 0, 1, 2
    const Modes modes = modesOf(model, options);
    std::printf("level %d: %d iterations, residual %.1e; l=0: %.2e, l=1: %.8f..%.8f, l=2: %.6f..%.6f\n", level,
                modes.iterations, modes.maxResidual, modes.values[0], modes.values[1], modes.values[3],
                modes.values[4], modes.values[8]);
    EXPECT_LT(orthonormalityError(modes.vectors, model.mass()), 1e-12);
    EXPECT_NEAR(modes.values[0], 0.0, 1e-10);
    // l = 1 from below: the coordinates (M-orthogonal to the constants) have Rayleigh quotient
    // exactly 2 on an inscribed polyhedron, so by Courant-Fischer lambda_1..3 <= 2.
    double error1 = 0;
    for (int i = 1; i <= 3; ++i) {
      EXPECT_LE(modes.values[i], 2.0 + 1e-12) << "level " << level << ", mode " << i;
      error1 = std::max(error1, std::abs(modes.values[i] - 2.0));
    }
    EXPECT_LT(error1, 1e-4) << "level " << level;
    double error = 0;
    for (int i = 4; i <= 8; ++i) error = std::max(error, std::abs(modes.values[i] - 6.0));
    EXPECT_LT(error, 0.05) << "level " << level;
    EXPECT_LT(error, 0.5 * previousError) << "level " << level;  // second order: about a quarter
    previousError = error;
    EXPECT_GT(modes.values[8], modes.values[3] + 3.0);  // the clusters stay apart
  }
}

TEST(LowestModes, AFoundationShiftsEveryEigenvalueByKOverRho) {
  const Material bare{.tension = 1.5, .density = 2.0, .damping = 0, .foundation = 0};
  Material founded = bare;
  founded.foundation = 3.0;
  ModeOptions options;
  options.count = 9;
  const Modes without = modesOf(MembraneModel(geometry::spherePositions(4), bare), options);
  const Modes with = modesOf(MembraneModel(geometry::spherePositions(4), founded), options);
  for (int i = 0; i < options.count; ++i) {
    EXPECT_NEAR(with.values[i] - without.values[i], founded.foundation / founded.density, 1e-9) << "mode " << i;
  }
}

TEST(LowestModes, AClusterCutByCountStillConvergesThroughTheGuard) {
  // count = 3 takes the constant and two of the l = 1 triple; the guard vectors hold the third.
  const MembraneModel model(geometry::spherePositions(4), Material{});
  ModeOptions options;
  options.count = 3;
  const Modes modes = modesOf(model, options);
  EXPECT_NEAR(modes.values[1], 2.0, 1e-2);
  EXPECT_NEAR(modes.values[2], 2.0, 1e-2);
  EXPECT_LE(modes.maxResidual, options.tolerance);
}

TEST(LowestModes, TheSameSeedGivesTheSameModesAndAnotherSeedTheSameValues) {
  const MembraneModel model(lumpySurface(3), Material{});
  ModeOptions options;
  options.count = 6;
  const Modes a = modesOf(model, options), b = modesOf(model, options);
  EXPECT_EQ(a.values, b.values);
  EXPECT_EQ(a.vectors, b.vectors);
  options.seed = 99;
  const Modes c = modesOf(model, options);
  EXPECT_LT((a.values - c.values).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(LowestModes, RejectsBadOptionsAndInput) {
  const MembraneModel model(geometry::spherePositions(2), Material{});
  const auto& K = model.stiffnessMatrix();
  const auto& M = model.mass();
  const int n = int(model.size());
  const auto bad = [&](auto change) {
    ModeOptions options;
    options.count = 4;
    change(options);
    return options;
  };
  EXPECT_THROW(lowestModes(K, M, bad([](ModeOptions& o) { o.count = 0; })), std::invalid_argument);
  EXPECT_THROW(lowestModes(K, M, bad([n](ModeOptions& o) { o.count = n; })), std::invalid_argument);
  EXPECT_THROW(lowestModes(K, M, bad([](ModeOptions& o) { o.guard = -1; })), std::invalid_argument);
  EXPECT_THROW(lowestModes(K, M, bad([](ModeOptions& o) { o.shift = std::numeric_limits<double>::quiet_NaN(); })),
               std::invalid_argument);
  EXPECT_THROW(lowestModes(K, M, bad([](ModeOptions& o) { o.tolerance = 0; })), std::invalid_argument);
  EXPECT_THROW(lowestModes(K, M, bad([](ModeOptions& o) { o.maxIterations = 0; })), std::invalid_argument);
  // A shift above the lowest eigenvalues (0 and 2) makes K - sigma M indefinite.
  EXPECT_THROW(lowestModes(K, M, bad([](ModeOptions& o) { o.shift = 3.0; })), std::invalid_argument);

  std::vector<double> shortMass(M.begin(), M.end() - 1), negativeMass = M;
  negativeMass[3] = -1;
  EXPECT_THROW(lowestModes(K, shortMass, bad([](ModeOptions&) {})), std::invalid_argument);
  EXPECT_THROW(lowestModes(K, negativeMass, bad([](ModeOptions&) {})), std::invalid_argument);
  EXPECT_THROW(lowestModes(Eigen::SparseMatrix<double>(n, n + 1), M, bad([](ModeOptions&) {})),
               std::invalid_argument);

  // Not converged: one iteration cannot reach 1e-14.
  EXPECT_THROW(lowestModes(K, M, bad([](ModeOptions& o) {
                 o.maxIterations = 1;
                 o.tolerance = 1e-14;
               })),
               std::runtime_error);
  // More guard vectors than the grid has nodes: the block is the whole space.
  const Modes all = lowestModes(K, M, bad([n](ModeOptions& o) { o.guard = n; }));
  EXPECT_EQ(all.iterations, 1);
}

}  // namespace
}  // namespace membrane::physics
