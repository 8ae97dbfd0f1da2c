#pragma once
// Discrete modes of the membrane: the lowest eigenpairs of the generalised problem
//   (K + F) u = lambda M u,   u' M u = 1,
// by shift-invert subspace iteration with Rayleigh-Ritz: each iteration solves
// (K + F - sigma M) Z = M U with the CHOLMOD factorisation (SparseCholesky), sigma below the
// smallest eigenvalue so the shifted matrix is positive definite. A mode u started at rest
// evolves as a(t) u with a'' + (b/rho) a' + lambda a = 0 (B = (b/rho) M): the exact reference
// the integrators are measured against.

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <span>

namespace membrane::physics {

struct Modes {
  Eigen::VectorXd values;   // lambda, ascending (1/s^2)
  Eigen::MatrixXd vectors;  // one M-orthonormal column per value, its largest component positive
  int iterations = 0;       // block solves done
  // max over the wanted modes of the residual in the shifted pencil the iteration works with,
  //   |(K+F) u - lambda M u|_2 / (|(K+F-sigma M) u|_2 + (lambda - sigma) |M u|_2),
  // i.e. |r| / (|K u| + lambda |M u|) for lambda >> |sigma|, and finite for a zero mode.
  double maxResidual = 0;
};

// Subspace iteration converges for mode i like ((lambda_i - sigma) / (lambda_p - sigma))^k,
// lambda_p the first eigenvalue outside the block of count + guard vectors. Eigenvalues come
// in clusters (the sphere's spherical harmonics: multiplicities 1, 3, 5, 7, ...; the grid
// splits them slightly): a cluster cut by `count` converges slower unless the guard vectors
// take in the rest of it, so keep guard above the size of the cluster `count` may cut, and
// best ask for whole clusters.
struct ModeOptions {
  int count = 10;           // modes wanted, >= 1, < size
  int guard = 8;            // extra vectors in the block (faster, safer convergence); >= 0
  // sigma, finite; must lie below the smallest eigenvalue (K+F is PSD: any sigma < 0).
  // IMPORTANT: |sigma| also sets the scale a zero mode's residual is measured against (see
  // maxResidual): take it of the order of the lowest non-zero eigenvalue, e.g. minus
  // T / (rho R^2) for a sphere of radius R. The default suits T / (rho R^2) ~ 1.
  double shift = -1.0;
  double tolerance = 1e-10; // on maxResidual, in (0, 1)
  int maxIterations = 200;  // >= 1
  unsigned seed = 1;        // of the random start (the same start on every platform)
};

/// stiffness: K + F (distinct nodes, both triangles); mass: M's diagonal. invalid_argument
/// for mismatched sizes, a non-positive or non-finite mass, a non-finite stiffness entry, bad
/// options, or a shift for which K + F - sigma M is not positive definite; runtime_error
/// naming the residual reached when it does not converge within maxIterations.
Modes lowestModes(const Eigen::SparseMatrix<double>& stiffness, std::span<const double> mass,
                  const ModeOptions& options = {});

}  // namespace membrane::physics
