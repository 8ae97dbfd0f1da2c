// The CHOLMOD wrapper: solves the implicit methods' M + h^2 (K + F) to rounding on the sphere
// and on a lumpy surface, agrees with Eigen's own SimplicialLDLT, analyses once per pattern,
// and reports bad input and indefinite matrices as documented.
#include "membrane/physics/sparse_cholesky.hpp"

#include <gtest/gtest.h>

#include <Eigen/SparseCholesky>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/sphere.hpp"
#include "test_surfaces.hpp"
#include "membrane/physics/membrane_model.hpp"

namespace membrane::physics {
namespace {

using Matrix = Eigen::SparseMatrix<double>;

using test_surfaces::lumpySurface;

// M + c (K + F), the implicit methods' matrix (c = h^2 for implicit Euler).
Matrix implicitMatrix(const MembraneModel& model, double c) {
  Matrix A = c * model.stiffnessMatrix();
  Matrix M(A.rows(), A.cols());
  std::vector<Eigen::Triplet<double>> diagonal;
  for (std::size_t i = 0; i < model.size(); ++i) diagonal.emplace_back(int(i), int(i), model.mass()[i]);
  M.setFromTriplets(diagonal.begin(), diagonal.end());
  A += M;
  return A;
}

Eigen::VectorXd randomVector(Eigen::Index n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) b[i] = u(rng);
  return b;
}

Eigen::VectorXd solve(const SparseCholesky& cholesky, const Eigen::VectorXd& b) {
  Eigen::VectorXd x(b.size());
  cholesky.solve({b.data(), std::size_t(b.size())}, {x.data(), std::size_t(x.size())});
  return x;
}

double relativeResidual(const Matrix& A, const Eigen::VectorXd& x, const Eigen::VectorXd& b) {
  return (A * x - b).norm() / b.norm();
}

TEST(SparseCholesky, SolvesTheImplicitMatrixAndAgreesWithSimplicialLdlt) {
  const Material material{.tension = 2.0, .density = 1.5, .damping = 0.0, .foundation = 0.5};
  for (const auto& surface : {geometry::spherePositions(5), lumpySurface(5)}) {
    const MembraneModel model(surface, material);
    // h = 1e-3 (nearly M), then steps whose K part dominates and conditions it worse.
    for (const double h : {1e-3, 1e-1, 1.0}) {
      const Matrix A = implicitMatrix(model, h * h);
      SparseCholesky cholesky;
      cholesky.factorize(A);
      ASSERT_EQ(cholesky.size(), model.size());
      const Eigen::VectorXd b = randomVector(A.rows(), 7);
      const Eigen::VectorXd x = solve(cholesky, b);
      EXPECT_LT(relativeResidual(A, x, b), 1e-12) << "h = " << h;

      const Eigen::SimplicialLDLT<Matrix> reference(A);
      ASSERT_EQ(reference.info(), Eigen::Success);
      const Eigen::VectorXd expected = reference.solve(b);
      EXPECT_LT((x - expected).norm(), 1e-11 * expected.norm()) << "h = " << h;
    }
  }
}

TEST(SparseCholesky, RefactorsWithoutReanalysingWhileThePatternStays) {
  const MembraneModel model(lumpySurface(4), Material{});
  SparseCholesky cholesky;
  const Eigen::VectorXd b = randomVector(Eigen::Index(model.size()), 11);
  int calls = 0;
  for (const double h : {1e-3, 3e-3, 1e-2, 0.3, 2.0}) {
    const Matrix A = implicitMatrix(model, h * h);
    cholesky.factorize(A);
    ++calls;
    EXPECT_LT(relativeResidual(A, solve(cholesky, b), b), 1e-12) << "h = " << h;  // the new values, not the old
  }
  EXPECT_EQ(cholesky.analyses(), 1u);
  EXPECT_EQ(cholesky.factorizations(), std::size_t(calls));
  EXPECT_GE(cholesky.analyseSeconds(), 0.0);
  EXPECT_GT(cholesky.factorSeconds(), 0.0);
}

// One analysis for many factorisations (the implicit methods' cache): the analysing object
// factors nothing, the others copy its analysis and factor their own values; each solves to
// rounding and bit for bit as an object that analysed for itself.
TEST(SparseCholesky, SharesOneAnalysisBetweenFactorisations) {
  const MembraneModel model(lumpySurface(4), Material{});
  const Eigen::VectorXd b = randomVector(Eigen::Index(model.size()), 5);
  SparseCholesky analysis;
  EXPECT_EQ(analysis.factorNonzeros(), 0.0);
  analysis.analyze(implicitMatrix(model, 1.0));
  EXPECT_EQ(analysis.analyses(), 1u);
  EXPECT_EQ(analysis.factorizations(), 0u);
  // L holds at least the lower triangle of A; a factorisation costs at least a flop a nonzero.
  const Matrix pattern = implicitMatrix(model, 1.0);
  EXPECT_GE(analysis.factorNonzeros(), double(pattern.nonZeros() + pattern.rows()) / 2);
  EXPECT_GT(analysis.factorFlops(), analysis.factorNonzeros());
  EXPECT_THROW(solve(analysis, b), std::logic_error) << "an analysis alone solves nothing";

  std::vector<SparseCholesky> factors(3);
  const std::vector<double> steps{1e-3, 1e-2, 0.3};
  for (std::size_t k = 0; k < factors.size(); ++k) {
    factors[k].shareAnalysis(analysis);
    EXPECT_EQ(factors[k].factorNonzeros(), analysis.factorNonzeros());
    const Matrix A = implicitMatrix(model, steps[k] * steps[k]);
    factors[k].factorize(A);
    EXPECT_EQ(factors[k].analyses(), 0u) << "shared, not made";
    SparseCholesky own;
    own.factorize(A);
    const Eigen::VectorXd x = solve(factors[k], b);
    EXPECT_LT(relativeResidual(A, x, b), 1e-12) << "h = " << steps[k];
    EXPECT_EQ(x, solve(own, b)) << "h = " << steps[k];
  }
  // Each kept its own values.
  for (std::size_t k = 0; k < factors.size(); ++k) {
    EXPECT_LT(relativeResidual(implicitMatrix(model, steps[k] * steps[k]), solve(factors[k], b), b), 1e-12);
  }
  EXPECT_EQ(analysis.analyses(), 1u);

  SparseCholesky none, other;
  EXPECT_THROW(other.shareAnalysis(none), std::logic_error);
  // A matrix of another pattern after a shared analysis: analysed anew, and counted.
  const MembraneModel bigger(lumpySurface(5), Material{});
  factors[0].factorize(implicitMatrix(bigger, 1e-4));
  EXPECT_EQ(factors[0].analyses(), 1u);
}

TEST(SparseCholesky, ReanalysesWhenThePatternChanges) {
  const MembraneModel model(geometry::spherePositions(4), Material{});
  const Matrix A = implicitMatrix(model, 0.01);
  SparseCholesky cholesky;
  cholesky.factorize(A);
  EXPECT_EQ(cholesky.analyses(), 1u);

  // Same size, other pattern: the diagonal alone.
  const Matrix D = Eigen::SparseMatrix<double>(Eigen::VectorXd(A.diagonal()).asDiagonal());
  cholesky.factorize(D);
  EXPECT_EQ(cholesky.analyses(), 2u);
  const Eigen::VectorXd b = randomVector(A.rows(), 13);
  EXPECT_LT(relativeResidual(D, solve(cholesky, b), b), 1e-14);

  // Back to the first pattern, and an uncompressed copy of it is the same pattern.
  cholesky.factorize(A);
  EXPECT_EQ(cholesky.analyses(), 3u);
  Matrix uncompressed = A;
  uncompressed.uncompress();
  cholesky.factorize(uncompressed);
  EXPECT_EQ(cholesky.analyses(), 3u);

  // Another size.
  const MembraneModel finer(geometry::spherePositions(5), Material{});
  const Matrix B = implicitMatrix(finer, 0.01);
  cholesky.factorize(B);
  EXPECT_EQ(cholesky.analyses(), 4u);
  EXPECT_EQ(cholesky.size(), finer.size());
  const Eigen::VectorXd c = randomVector(B.rows(), 17);
  EXPECT_LT(relativeResidual(B, solve(cholesky, c), c), 1e-12);
  EXPECT_EQ(cholesky.factorizations(), 5u);
}

TEST(SparseCholesky, SolvesInPlaceAndAfterAMove) {
  const MembraneModel model(geometry::spherePositions(3), Material{});
  const Matrix A = implicitMatrix(model, 0.1);
  SparseCholesky first;
  first.factorize(A);
  const SparseCholesky second = std::move(first);
  const Eigen::VectorXd b = randomVector(A.rows(), 19);
  Eigen::VectorXd x = b;
  second.solve({x.data(), std::size_t(x.size())}, {x.data(), std::size_t(x.size())});
  EXPECT_LT(relativeResidual(A, x, b), 1e-12);
  EXPECT_THROW(solve(first, b), std::logic_error);  // NOLINT(bugprone-use-after-move): moved-from is empty
  first.factorize(A);  // and usable again
  EXPECT_LT(relativeResidual(A, solve(first, b), b), 1e-12);
}

TEST(SparseCholesky, RejectsNonFiniteEntriesNamingRowAndColumn) {
  const MembraneModel model(geometry::spherePositions(3), Material{});
  const Matrix A = implicitMatrix(model, 0.1);
  // An off-diagonal entry that exists in the pattern.
  Matrix::InnerIterator it(A, 5);
  while (it && it.row() == 5) ++it;
  ASSERT_TRUE(it);
  const auto row = it.row(), column = it.col();
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    Matrix broken = A;
    broken.coeffRef(row, column) = bad;
    SparseCholesky cholesky;
    try {
      cholesky.factorize(broken);
      FAIL() << "no exception for " << bad;
    } catch (const std::invalid_argument& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("row " + std::to_string(row)), std::string::npos) << message;
      EXPECT_NE(message.find("column " + std::to_string(column)), std::string::npos) << message;
    }
    EXPECT_EQ(cholesky.factorizations(), 0u);
  }
  SparseCholesky cholesky;
  EXPECT_THROW(cholesky.factorize(Matrix(4, 5)), std::invalid_argument);
  EXPECT_THROW(cholesky.factorize(Matrix(0, 0)), std::invalid_argument);
}

TEST(SparseCholesky, ReportsAnIndefiniteMatrixAndRecoversOnTheSamePattern) {
  const MembraneModel model(lumpySurface(4), Material{});
  const Eigen::Index n = Eigen::Index(model.size());
  // K - M: K's constant null space makes it indefinite (u = 1 gives -1' M 1 < 0).
  const Matrix indefinite = implicitMatrix(model, -1.0) * -1.0;
  SparseCholesky cholesky;
  try {
    cholesky.factorize(indefinite);
    FAIL() << "no exception for an indefinite matrix";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not positive definite"), std::string::npos) << e.what();
  }
  const Eigen::VectorXd b = randomVector(n, 23);
  EXPECT_THROW(solve(cholesky, b), std::logic_error);

  const Matrix A = implicitMatrix(model, 0.05);  // same pattern, positive definite
  cholesky.factorize(A);
  EXPECT_EQ(cholesky.analyses(), 1u);
  EXPECT_EQ(cholesky.factorizations(), 2u);
  EXPECT_LT(relativeResidual(A, solve(cholesky, b), b), 1e-12);
}

TEST(SparseCholesky, SolveNeedsAFactorisationOfTheRightSize) {
  SparseCholesky cholesky;
  std::vector<double> b(10), x(10);
  EXPECT_THROW(cholesky.solve(b, x), std::logic_error);
  const MembraneModel model(geometry::spherePositions(2), Material{});
  cholesky.factorize(implicitMatrix(model, 0.1));
  std::vector<double> right(model.size()), wrong(model.size() + 1);
  EXPECT_THROW(cholesky.solve(wrong, right), std::invalid_argument);
  EXPECT_THROW(cholesky.solve(right, wrong), std::invalid_argument);
  EXPECT_NO_THROW(cholesky.solve(right, right));
}

}  // namespace
}  // namespace membrane::physics
