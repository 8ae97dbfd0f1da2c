#pragma once
// The one CHOLMOD wrapper (SuiteSparse, through Eigen's CholmodSupport): a sparse Cholesky
// factorisation of the symmetric positive definite matrices the implicit methods and the
// shift-invert mode solver need, A = M + c1 B + c2 (K + F) (diagonal plus K, so every A has
// K's pattern). The symbolic analysis (fill-reducing ordering, supernodes) is done once per
// pattern; factorize() with a matrix of the same pattern only refactors the values.

#include <Eigen/SparseCore>

#include <cstddef>
#include <memory>
#include <span>

namespace membrane::physics {

class SparseCholesky {
 public:
  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(SparseCholesky&&) noexcept;
  SparseCholesky& operator=(SparseCholesky&&) noexcept;

  /// Factors A (symmetric; both triangles stored, as Eigen's assembly gives). Analyses the
  /// pattern when it differs from the last one (or on the first call), else refactors only.
  /// IMPORTANT: only the lower triangle is read; symmetry is not checked.
  /// invalid_argument for an empty or non-square matrix or a non-finite entry (naming row and
  /// column); runtime_error when A is not positive definite (CHOLMOD's status, the failing
  /// column) or CHOLMOD fails otherwise. A rejected input leaves the object as it was; after
  /// a failed factorisation solve() throws until a factorize() succeeds, and the analysis is
  /// kept, so a retry with the same pattern only refactors.
  void factorize(const Eigen::SparseMatrix<double>& A);

  /// x = A^-1 b for the last factorised A (b and x may be the same); logic_error before any
  /// successful factorize(), invalid_argument unless both have size() entries.
  /// IMPORTANT: not safe to call concurrently on one object (CHOLMOD's workspace is shared).
  void solve(std::span<const double> b, std::span<double> x) const;

  std::size_t size() const { return size_; }                  // of the last factorised A; 0 before
  std::size_t analyses() const { return analyses_; }          // symbolic analyses so far
  std::size_t factorizations() const { return factorizations_; }  // numeric ones, failed included
  double analyseSeconds() const { return analyseSeconds_; }   // totals, wall clock
  double factorSeconds() const { return factorSeconds_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t size_ = 0, analyses_ = 0, factorizations_ = 0;
  double analyseSeconds_ = 0, factorSeconds_ = 0;
};

}  // namespace membrane::physics
