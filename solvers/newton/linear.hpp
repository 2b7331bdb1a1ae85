#pragma once
// Non-symmetric sparse solves for a sequence of slowly changing matrices (the consistent Jacobians of
// the implicit route's pseudo-transient steps and polish, relax/implicit).
//
// StaleLuGmres::solve(A, b, x) solves A x = b by GMRES (no restart, modified Gram–Schmidt, Givens
// rotations), right-preconditioned by the sparse LU of an EARLIER matrix of the same size; when there
// is none, or GMRES does not reach ‖A x − b‖ ≤ tol ‖b‖ within max_iterations, A itself is factorised
// (Eigen::SparseLU with a symmetric fill-reducing ordering, newton/ordering.hpp) and solved directly,
// and that LU becomes the preconditioner of the next solves. Matrices of a 3-D contact network fill
// in badly (the factorisation of a 2 000 × 2 000 Jacobian costs ~100× one of its triangular solves),
// so while the matrix drifts slowly a few Krylov iterations replace most factorisations.
// Eigen::SparseLU rather than UMFPACK: with that ordering it factorises as fast as UMFPACK with
// METIS and its triangular solves, which GMRES repeats, are an order of magnitude faster.
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <Eigen/SparseLU>
#include <cmath>

#include "newton/ordering.hpp"
#include <vector>

namespace packrelax::newton {

class StaleLuGmres {
 public:
  using Matrix = Eigen::SparseMatrix<double>;
  using Vec = Eigen::VectorXd;

  struct Stats {
    int factorizations = 0;     // LU factorisations (each also one direct solve)
    int failed_factorizations = 0;
    int krylov_solves = 0;      // solves that ended in GMRES with the stale preconditioner
    int krylov_iterations = 0;  // total GMRES iterations
  };

  // Returns false when A could not be factorised (x untouched then) or the result is not finite.
  bool solve(const Matrix& A, const Vec& b, Vec& x, double tol = 1e-8, int max_iterations = 20) {
    const double bn = b.norm();
    if (bn == 0) {
      x.setZero(b.size());
      return true;
    }
    if (valid_ && size_ == A.rows() && max_iterations > 0) {
      int its = 0;
      if (gmres(A, b, x, tol * bn, max_iterations, its) && x.allFinite()) {
        ++stats.krylov_solves;
        stats.krylov_iterations += its;
        return true;
      }
      stats.krylov_iterations += its;
    }
    if (!factorize(A)) return false;
    x = lu_.solve(b);
    return x.allFinite();
  }

  // Forgets the preconditioner (the next solve factorises).
  void reset() { valid_ = false; }
  bool factorize(const Matrix& A) {
    lu_.analyzePattern(A);
    lu_.factorize(A);
    ++stats.factorizations;
    valid_ = lu_.info() == Eigen::Success;
    if (!valid_) ++stats.failed_factorizations;
    size_ = A.rows();
    return valid_;
  }

  Stats stats;

 private:
  // Right-preconditioned GMRES from x = 0: minimises ‖b − A M⁻¹ y‖ over the Krylov space, x = M⁻¹ y.
  bool gmres(const Matrix& A, const Vec& b, Vec& x, double abs_tol, int m, int& its) {
    const Eigen::Index n = b.size();
    std::vector<Vec> V;
    V.reserve(m + 1);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m + 1, m);
    Vec cs = Vec::Zero(m), sn = Vec::Zero(m), g = Vec::Zero(m + 1);
    const double beta = b.norm();
    V.push_back(b / beta);
    g[0] = beta;
    int k = 0;
    double res = beta;
    for (; k < m && res > abs_tol; ++k) {
      Vec w = A * Vec(lu_.solve(V[k]));
      for (int i = 0; i <= k; ++i) {
        H(i, k) = w.dot(V[i]);
        w -= H(i, k) * V[i];
      }
      H(k + 1, k) = w.norm();
      for (int i = 0; i < k; ++i) {  // previous rotations
        const double t = cs[i] * H(i, k) + sn[i] * H(i + 1, k);
        H(i + 1, k) = -sn[i] * H(i, k) + cs[i] * H(i + 1, k);
        H(i, k) = t;
      }
      const double den = std::hypot(H(k, k), H(k + 1, k));
      if (!(den > 0) || !std::isfinite(den)) break;
      cs[k] = H(k, k) / den;
      sn[k] = H(k + 1, k) / den;
      H(k, k) = den;
      H(k + 1, k) = 0;
      g[k + 1] = -sn[k] * g[k];
      g[k] = cs[k] * g[k];
      res = std::abs(g[k + 1]);
      const double hn = w.norm();
      if (hn > 0 && std::isfinite(hn)) V.push_back(w / hn);
      else {
        ++k;
        break;  // happy breakdown: the Krylov space is invariant, the solution is exact
      }
    }
    its = k;
    if (k == 0) return false;
    Vec y = H.topLeftCorner(k, k).triangularView<Eigen::Upper>().solve(g.head(k));
    Vec z = Vec::Zero(n);
    for (int i = 0; i < k; ++i) z += y[i] * V[i];
    x = lu_.solve(z);
    // The true residual decides (the recurrence can drift in round-off).
    return (A * x - b).norm() <= abs_tol;
  }

  Eigen::SparseLU<Matrix, SymmetricFillOrdering<int>> lu_;
  Eigen::Index size_ = -1;
  bool valid_ = false;
};

}  // namespace packrelax::newton
