#include "membrane/physics/modes.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "membrane/physics/sparse_cholesky.hpp"

namespace membrane::physics {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

void checkInput(const Eigen::SparseMatrix<double>& stiffness, std::span<const double> mass, const ModeOptions& o) {
  if (stiffness.rows() != stiffness.cols()) {
    throw std::invalid_argument("lowestModes: the stiffness must be square, got " + std::to_string(stiffness.rows()) +
                                " x " + std::to_string(stiffness.cols()));
  }
  const auto n = std::size_t(stiffness.rows());
  if (mass.size() != n) {
    throw std::invalid_argument("lowestModes: " + std::to_string(mass.size()) + " masses for a " + std::to_string(n) +
                                " x " + std::to_string(n) + " stiffness");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!(mass[i] > 0) || !std::isfinite(mass[i])) {
      std::ostringstream message;
      message << "lowestModes: the mass of node " << i << " is " << mass[i] << " (must be positive and finite)";
      throw std::invalid_argument(message.str());
    }
  }
  std::ostringstream bad;
  if (o.count < 1 || std::size_t(o.count) >= n) {
    bad << "count = " << o.count << " (must be in 1.." << (n > 0 ? n - 1 : 0) << ")";
  } else if (o.guard < 0) {
    bad << "guard = " << o.guard << " (must be >= 0)";
  } else if (!std::isfinite(o.shift)) {
    bad << "shift = " << o.shift << " (must be finite)";
  } else if (!(o.tolerance > 0) || !(o.tolerance < 1)) {
    bad << "tolerance = " << o.tolerance << " (must be in (0, 1))";
  } else if (o.maxIterations < 1) {
    bad << "maxIterations = " << o.maxIterations << " (must be >= 1)";
  }
  if (!bad.str().empty()) throw std::invalid_argument("lowestModes: bad option " + bad.str());
}

// Deterministic on every standard library (std's distributions are not): uniform in [-1, 1).
MatrixXd randomBlock(Index rows, Index cols, unsigned seed) {
  std::mt19937_64 rng(seed);
  MatrixXd U(rows, cols);
  for (Index j = 0; j < cols; ++j) {
    for (Index i = 0; i < rows; ++i) U(i, j) = double(rng() >> 11) * 0x1.0p-52 - 1.0;
  }
  return U;
}

}  // namespace

Modes lowestModes(const Eigen::SparseMatrix<double>& stiffness, std::span<const double> mass,
                  const ModeOptions& options) {
  checkInput(stiffness, mass, options);
  const Index n = stiffness.rows();
  const Index p = std::min<Index>(Index(options.count) + options.guard, n);  // the block
  const Index count = options.count;
  const double sigma = options.shift;
  const Eigen::Map<const VectorXd> m(mass.data(), n);
  const VectorXd sqrtM = m.cwiseSqrt();
  const VectorXd inverseSqrtM = sqrtM.cwiseInverse();

  // A = K + F - sigma M, factored once.
  std::vector<Eigen::Triplet<double>> diagonal;
  diagonal.reserve(std::size_t(n));
  for (Index i = 0; i < n; ++i) diagonal.emplace_back(i, i, -sigma * m[i]);
  Eigen::SparseMatrix<double> shifted(n, n);
  shifted.setFromTriplets(diagonal.begin(), diagonal.end());
  shifted += stiffness;
  SparseCholesky A;
  try {
    A.factorize(shifted);
  } catch (const std::runtime_error& e) {
    std::ostringstream message;
    message << "lowestModes: K + F - sigma M is not positive definite for shift sigma = " << sigma
            << ": sigma must lie below the smallest eigenvalue, and K + F must be positive semidefinite (" << e.what()
            << ")";
    throw std::invalid_argument(message.str());
  }

  MatrixXd U = randomBlock(n, p, options.seed);
  MatrixXd Z(n, p), MU(n, p), KZ(n, p);
  Modes modes;
  for (int iteration = 1; iteration <= options.maxIterations; ++iteration) {
    // Z = A^-1 M U: one step of the inverse iteration for every column.
    MU = m.asDiagonal() * U;
    for (Index j = 0; j < p; ++j) {
      A.solve({MU.col(j).data(), std::size_t(n)}, {Z.col(j).data(), std::size_t(n)});
    }
    // M-orthonormalise: Z = M^-1/2 Q with Q R = M^1/2 Z (Householder, so Q is orthonormal
    // even where the columns of Z have all but converged onto the same few modes).
    const Eigen::HouseholderQR<MatrixXd> qr(sqrtM.asDiagonal() * Z);
    Z = inverseSqrtM.asDiagonal() * (qr.householderQ() * MatrixXd::Identity(n, p));

    // Rayleigh-Ritz on span(Z): (Z'KZ) c = theta (Z'MZ) c, Z'MZ = I up to rounding.
    KZ = stiffness * Z;
    MatrixXd Kp = Z.transpose() * KZ;
    Kp = (0.5 * (Kp + Kp.transpose())).eval();
    MatrixXd Mp = Z.transpose() * (m.asDiagonal() * Z);
    Mp = (0.5 * (Mp + Mp.transpose())).eval();
    const Eigen::GeneralizedSelfAdjointEigenSolver<MatrixXd> ritz(Kp, Mp);
    if (ritz.info() != Eigen::Success) {
      throw std::runtime_error("lowestModes: the dense Rayleigh-Ritz eigensolve failed at iteration " +
                               std::to_string(iteration));
    }
    const VectorXd& theta = ritz.eigenvalues();
    U = Z * ritz.eigenvectors();
    const MatrixXd KU = KZ * ritz.eigenvectors();
    MU = m.asDiagonal() * U;

    // The residual of each wanted pair, relative to the shifted pencil A u = (theta - sigma) M u
    // the iteration works with (finite for a zero mode, unlike the unshifted one).
    double worst = 0;
    for (Index j = 0; j < count; ++j) {
      const double residual = (KU.col(j) - theta[j] * MU.col(j)).norm();
      const double scale = (KU.col(j) - sigma * MU.col(j)).norm() + std::abs(theta[j] - sigma) * MU.col(j).norm();
      worst = std::max(worst, residual / scale);
    }
    modes.iterations = iteration;
    modes.maxResidual = worst;
    if (worst <= options.tolerance) {
      modes.values = theta.head(count);
      modes.vectors = U.leftCols(count);
      // A fixed sign: the largest component of each vector is positive.
      for (Index j = 0; j < count; ++j) {
        Index largest = 0;
        modes.vectors.col(j).cwiseAbs().maxCoeff(&largest);
        if (modes.vectors(largest, j) < 0) modes.vectors.col(j) *= -1.0;
      }
      return modes;
    }
  }
  std::ostringstream message;
  message << "lowestModes: not converged after " << options.maxIterations << " iterations: residual "
          << modes.maxResidual << " > tolerance " << options.tolerance
          << " (more guard vectors, a shift closer to the wanted eigenvalues, or a looser tolerance)";
  throw std::runtime_error(message.str());
}

}  // namespace membrane::physics
