#include "newton/ordering.hpp"

#include <cholmod.h>

namespace packrelax::newton {

FillOrdering symmetric_fill_ordering(const Eigen::SparseMatrix<double>& A, Eigen::VectorXi& perm_new_of_old) {
  const Eigen::Index n = A.rows();
  perm_new_of_old.resize(n);
  if (n == 0 || A.cols() != n) return FillOrdering::Colamd;
  // The upper triangle of the pattern of A + Aᵀ (values are not used: CHOLMOD_PATTERN).
  Eigen::SparseMatrix<double, Eigen::ColMajor, int> S = A.cwiseAbs();
  S = Eigen::SparseMatrix<double, Eigen::ColMajor, int>(S + Eigen::SparseMatrix<double, Eigen::ColMajor, int>(S.transpose()));
  Eigen::SparseMatrix<double, Eigen::ColMajor, int> U = S.triangularView<Eigen::Upper>();
  U.makeCompressed();
  cholmod_sparse cs{};
  cs.nrow = cs.ncol = static_cast<std::size_t>(n);
  cs.nzmax = static_cast<std::size_t>(U.nonZeros());
  cs.p = U.outerIndexPtr();
  cs.i = U.innerIndexPtr();
  cs.x = U.valuePtr();
  cs.stype = 1;
  cs.itype = CHOLMOD_INT;
  cs.xtype = CHOLMOD_PATTERN;
  cs.dtype = CHOLMOD_DOUBLE;
  cs.sorted = 1;
  cs.packed = 1;
  for (const FillOrdering which : {FillOrdering::NestedDissection, FillOrdering::Amd}) {
    cholmod_common c;
    cholmod_start(&c);
    c.print = 0;
    c.error_handler = nullptr;
    c.nmethods = 1;
    c.method[0].ordering = which == FillOrdering::NestedDissection ? CHOLMOD_NESDIS : CHOLMOD_AMD;
    c.postorder = 1;
    cholmod_factor* L = cholmod_analyze(&cs, &c);
    const bool ok = L != nullptr && c.status == CHOLMOD_OK && L->Perm != nullptr;
    if (ok) {
      const int* p = static_cast<const int*>(L->Perm);  // p[k] = the old index placed k-th
      for (Eigen::Index k = 0; k < n; ++k) perm_new_of_old[p[k]] = static_cast<int>(k);
    }
    if (L) cholmod_free_factor(&L, &c);
    cholmod_finish(&c);
    if (ok) return which;
  }
  return FillOrdering::Colamd;
}

}  // namespace packrelax::newton
