#include "membrane/physics/sparse_cholesky.hpp"

#include <Eigen/CholmodSupport>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace membrane::physics {
namespace {

using Matrix = Eigen::SparseMatrix<double>;

// Eigen's supernodal LL' with access to what Eigen keeps to itself: the CHOLMOD factor (to
// tell a failed analysis from a good one and to name the failing column) and the solve's
// status flag (Eigen leaves it set after one failed solve).
class SupernodalFactor : public Eigen::CholmodSupernodalLLT<Matrix, Eigen::Lower> {
 public:
  SupernodalFactor() {
    cholmod().print = 0;  // failures are reported by exceptions, not on stdout
  }
  const cholmod_factor* factor() const { return m_cholmodFactor; }

  // Replaces the factor by a copy of `other`'s (symbolic: an analysis to factor into).
  bool adoptCopyOf(const SupernodalFactor& other) {
    cholmod_factor* copy = cholmod_copy_factor(const_cast<cholmod_factor*>(other.m_cholmodFactor), &cholmod());
    if (copy == nullptr) return false;
    if (m_cholmodFactor) cholmod_free_factor(&m_cholmodFactor, &cholmod());
    m_cholmodFactor = copy;
    m_analysisIsOk = true;
    m_factorizationIsOk = false;
    return true;
  }

  bool solveInto(Eigen::Map<const Eigen::VectorXd> b, Eigen::Map<Eigen::VectorXd> x) const {
    m_info = Eigen::Success;
    x = solve(b);
    return m_info == Eigen::Success;
  }
};

const char* statusName(int status) {
  switch (status) {
    case CHOLMOD_OK: return "ok";
    case CHOLMOD_NOT_INSTALLED: return "method not installed";
    case CHOLMOD_OUT_OF_MEMORY: return "out of memory";
    case CHOLMOD_TOO_LARGE: return "problem too large";
    case CHOLMOD_INVALID: return "invalid input";
    case CHOLMOD_GPU_PROBLEM: return "GPU problem";
    case CHOLMOD_NOT_POSDEF: return "matrix not positive definite";
    case CHOLMOD_DSMALL: return "tiny diagonal entry";
    default: return "unknown status";
  }
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}


}  // namespace

struct SparseCholesky::Impl {
  SupernodalFactor llt;
  // The pattern of the last analysed matrix; an empty outer means "analyse next time".
  std::vector<Matrix::StorageIndex> outer, inner;
  bool factorised = false;

  bool samePattern(const Matrix& A) const {
    const auto n = std::size_t(A.cols());
    const auto nnz = std::size_t(A.nonZeros());
    return outer.size() == n + 1 && inner.size() == nnz &&
           std::equal(outer.begin(), outer.end(), A.outerIndexPtr()) &&
           std::equal(inner.begin(), inner.end(), A.innerIndexPtr());
  }
  void rememberPattern(const Matrix& A) {
    outer.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.cols() + 1);
    inner.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
  }
};

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {}
SparseCholesky::~SparseCholesky() = default;
SparseCholesky::SparseCholesky(SparseCholesky&&) noexcept = default;
SparseCholesky& SparseCholesky::operator=(SparseCholesky&&) noexcept = default;

const Matrix& SparseCholesky::checked(const Matrix& input, Matrix& compressed) const {
  if (input.rows() != input.cols() || input.rows() == 0) {
    throw std::invalid_argument("SparseCholesky::factorize: A must be square and non-empty, got " +
                                std::to_string(input.rows()) + " x " + std::to_string(input.cols()));
  }
  // The pattern check reads the compressed arrays; an uncompressed matrix is compressed here.
  const Matrix* a = &input;
  if (!input.isCompressed()) {
    compressed = input;
    compressed.makeCompressed();
    a = &compressed;
  }
  const Matrix& A = *a;
  for (Eigen::Index k = 0; k < A.outerSize(); ++k) {
    for (Matrix::InnerIterator it(A, k); it; ++it) {
      if (!std::isfinite(it.value())) {
        std::ostringstream message;
        message << "SparseCholesky::factorize: entry at row " << it.row() << ", column " << it.col()
                << " is " << it.value() << " (must be finite)";
        throw std::invalid_argument(message.str());
      }
    }
  }
  return A;
}

void SparseCholesky::analyseIfNew(const Matrix& A) {
  if (!impl_) impl_ = std::make_unique<Impl>();
  Impl& impl = *impl_;
  if (impl.samePattern(A)) return;
  impl.outer.clear();
  impl.inner.clear();
  impl.factorised = false;
  const auto start = std::chrono::steady_clock::now();
  impl.llt.analyzePattern(A);
  analyseSeconds_ += secondsSince(start);
  ++analyses_;
  const int status = impl.llt.cholmod().status;
  if (impl.llt.factor() == nullptr || status < CHOLMOD_OK) {
    throw std::runtime_error(std::string("SparseCholesky::factorize: CHOLMOD's analysis of a ") +
                             std::to_string(A.rows()) + " x " + std::to_string(A.cols()) + " matrix with " +
                             std::to_string(A.nonZeros()) + " entries failed: " + statusName(status));
  }
  factorNonzeros_ = impl.llt.cholmod().lnz;
  factorFlops_ = impl.llt.cholmod().fl;
  impl.rememberPattern(A);
}

void SparseCholesky::analyze(const Eigen::SparseMatrix<double>& input) {
  Matrix compressed;
  analyseIfNew(checked(input, compressed));
}

void SparseCholesky::shareAnalysis(const SparseCholesky& other) {
  if (!other.impl_ || other.impl_->outer.empty()) {
    throw std::logic_error("SparseCholesky::shareAnalysis: the other object has no analysis (call analyze() on it first)");
  }
  if (!impl_) impl_ = std::make_unique<Impl>();
  Impl& impl = *impl_;
  impl.factorised = false;
  impl.outer.clear();
  impl.inner.clear();
  if (!impl.llt.adoptCopyOf(other.impl_->llt)) {
    throw std::runtime_error(std::string("SparseCholesky::shareAnalysis: CHOLMOD could not copy the analysis: ") +
                             statusName(impl.llt.cholmod().status));
  }
  impl.outer = other.impl_->outer;
  impl.inner = other.impl_->inner;
  factorNonzeros_ = other.factorNonzeros_;
  factorFlops_ = other.factorFlops_;
}

void SparseCholesky::factorize(const Eigen::SparseMatrix<double>& input) {
  Matrix compressed;
  const Matrix& A = checked(input, compressed);
  analyseIfNew(A);
  Impl& impl = *impl_;
  impl.factorised = false;

  const auto start = std::chrono::steady_clock::now();
  impl.llt.factorize(A);
  factorSeconds_ += secondsSince(start);
  ++factorizations_;
  const int status = impl.llt.cholmod().status;
  if (impl.llt.info() != Eigen::Success || status < CHOLMOD_OK || status == CHOLMOD_NOT_POSDEF) {
    std::ostringstream message;
    message << "SparseCholesky::factorize: CHOLMOD's factorisation failed: " << statusName(status);
    const cholmod_factor* L = impl.llt.factor();
    if (L->minor < L->n) {
      // minor is a column of L, in the fill-reducing order; Perm maps it back to A's.
      const auto* perm = static_cast<const int*>(L->Perm);
      const auto column = perm ? perm[L->minor] : int(L->minor);
      message << ": the pivot of column " << column << " (" << L->minor + 1 << "th of " << L->n
              << " in the elimination order) is not positive";
    }
    throw std::runtime_error(message.str());
  }
  impl.factorised = true;
  size_ = std::size_t(A.rows());
}


void SparseCholesky::solve(std::span<const double> b, std::span<double> x) const {
  if (!impl_ || !impl_->factorised) {
    throw std::logic_error("SparseCholesky::solve: no factorisation (call factorize() first; the last one may have failed)");
  }
  if (b.size() != size_ || x.size() != size_) {
    throw std::invalid_argument("SparseCholesky::solve: b and x must have " + std::to_string(size_) +
                                " entries, got " + std::to_string(b.size()) + " and " + std::to_string(x.size()));
  }
  const auto n = Eigen::Index(size_);
  if (!impl_->llt.solveInto(Eigen::Map<const Eigen::VectorXd>(b.data(), n), Eigen::Map<Eigen::VectorXd>(x.data(), n))) {
    throw std::runtime_error(std::string("SparseCholesky::solve: CHOLMOD's solve failed: ") +
                             statusName(impl_->llt.cholmod().status));
  }
}

}  // namespace membrane::physics
