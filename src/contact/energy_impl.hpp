#pragma once
// Template definitions for contact/energy.hpp (do not include directly).
#include <Eigen/Eigenvalues>

namespace packrelax::contact {

template <int N>
Eigen::Matrix<double, N, N> project_psd(const Eigen::Matrix<double, N, N>& h, double floor) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(h);
  Eigen::Matrix<double, N, 1> lam = es.eigenvalues();
  bool changed = false;
  for (int k = 0; k < lam.size(); ++k) {
    if (lam[k] < floor) {
      lam[k] = floor;
      changed = true;
    }
  }
  if (!changed) return h;
  const auto& v = es.eigenvectors();
  Eigen::Matrix<double, N, N> out = v * lam.asDiagonal() * v.transpose();
  return 0.5 * (out + out.transpose());
}

}  // namespace packrelax::contact
