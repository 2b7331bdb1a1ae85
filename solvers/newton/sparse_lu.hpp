#pragma once
// Sparse LU of a general (non-symmetric) square matrix: UMFPACK when the build found it
// (PACKRELAX_HAVE_UMFPACK, set in solvers/newton/CMakeLists.txt), Eigen::SparseLU with COLAMD
// otherwise. Each compute() analyses and factorises the matrix afresh.
#include <memory>

#include "newton/newton.hpp"

namespace packrelax::newton {

class SparseLu {
 public:
  SparseLu();
  ~SparseLu();
  SparseLu(const SparseLu&) = delete;
  SparseLu& operator=(const SparseLu&) = delete;

  bool compute(const SparseMatrix& a);  // false when the factorisation failed
  Vector solve(const Vector& b) const;  // after a successful compute()
  static const char* name();            // "umfpack_lu" or "eigen_sparse_lu" (summary.json)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace packrelax::newton
