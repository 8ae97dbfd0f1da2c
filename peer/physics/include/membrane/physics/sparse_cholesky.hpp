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

  /// The symbolic analysis of A only (its pattern; the values are not read, nothing is
  /// factored), when the pattern differs from the last one: for shareAnalysis() and for the
  /// cost of a factorisation before paying it (factorNonzeros, factorFlops). The same errors as
  /// factorize() for a bad matrix or a failed analysis.
  void analyze(const Eigen::SparseMatrix<double>& A);

  /// Takes a copy of other's analysis (pattern, ordering, supernodes; not its values): the next
  /// factorize() with a matrix of that pattern only refactors, and analyses() does not count
  /// it. Copy an object that only analysed (a factored one's copy would carry its values).
  /// logic_error when other has no analysis; this object's factorisation, if any, is dropped.
  void shareAnalysis(const SparseCholesky& other);

  /// Of the current analysis, from CHOLMOD: the nonzeros of L, and the floating-point
  /// operations of one numeric factorisation. 0 before an analysis.
  double factorNonzeros() const { return factorNonzeros_; }
  double factorFlops() const { return factorFlops_; }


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
  double factorNonzeros_ = 0, factorFlops_ = 0;

  const Eigen::SparseMatrix<double>& checked(const Eigen::SparseMatrix<double>& A, Eigen::SparseMatrix<double>& compressed) const;
  void analyseIfNew(const Eigen::SparseMatrix<double>& A);
};

}  // namespace membrane::physics
