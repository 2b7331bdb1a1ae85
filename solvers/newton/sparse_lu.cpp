#include "newton/sparse_lu.hpp"

#include <Eigen/SparseLU>
#ifdef PACKRELAX_HAVE_UMFPACK
#include <Eigen/UmfPackSupport>
#endif

namespace packrelax::newton {

struct SparseLu::Impl {
#ifdef PACKRELAX_HAVE_UMFPACK
  Eigen::UmfPackLU<SparseMatrix> lu;
#else
  Eigen::SparseLU<SparseMatrix, Eigen::COLAMDOrdering<int>> lu;
#endif
};

SparseLu::SparseLu() : impl_(std::make_unique<Impl>()) {}
SparseLu::~SparseLu() = default;

bool SparseLu::compute(const SparseMatrix& a) {
  impl_->lu.compute(a);
  return impl_->lu.info() == Eigen::Success;
}

Vector SparseLu::solve(const Vector& b) const { return impl_->lu.solve(b); }

const char* SparseLu::name() {
#ifdef PACKRELAX_HAVE_UMFPACK
  return "umfpack_lu";
#else
  return "eigen_sparse_lu";
#endif
}

}  // namespace packrelax::newton
