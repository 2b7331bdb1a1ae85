#pragma once
// Column ordering for Eigen::SparseLU on the implicit route's Jacobians (newton/linear.hpp).
//
// The Jacobian of a contact network is structurally symmetric (a pair couples both spheres both
// ways) and almost numerically symmetric, so the fill of its LU with partial pivoting is governed by
// a symmetric fill-reducing ordering of the pattern of A + Aᵀ: CHOLMOD's nested dissection (NESDIS,
// METIS-based), with its AMD when that is unavailable, and Eigen's COLAMD when CHOLMOD fails.
// Why not COLAMD (Eigen's default for SparseLU): it orders for AᵀA, blind to the symmetric structure;
// on contact networks of thousands of spheres the nested dissection of A + Aᵀ factorises several
// times faster and halves the cost of the triangular solves (README, Performance).
#include <Eigen/Core>
#include <Eigen/OrderingMethods>
#include <Eigen/Sparse>

namespace packrelax::newton {

enum class FillOrdering : int { NestedDissection = 0, Amd = 1, Colamd = 2 };

// perm_new_of_old[k] = the new position of column k; returns the ordering actually used.
FillOrdering symmetric_fill_ordering(const Eigen::SparseMatrix<double>& A, Eigen::VectorXi& perm_new_of_old);

// The functor Eigen::SparseLU expects: operator()(matrix, permutation).
template <typename StorageIndex>
struct SymmetricFillOrdering {
  using PermutationType = Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, StorageIndex>;
  template <typename MatrixType>
  void operator()(const MatrixType& mat, PermutationType& perm) {
    Eigen::VectorXi p;
    used = symmetric_fill_ordering(mat.template cast<double>(), p);
    if (used == FillOrdering::Colamd) {
      Eigen::COLAMDOrdering<StorageIndex>()(mat, perm);
      return;
    }
    perm.resize(static_cast<Eigen::Index>(p.size()));
    for (Eigen::Index k = 0; k < p.size(); ++k) perm.indices()(k) = static_cast<StorageIndex>(p[k]);
  }
  FillOrdering used = FillOrdering::NestedDissection;
};

}  // namespace packrelax::newton
