#pragma once
// Internal to the implicit route, exposed for tests: the stage-1 lagged potential of one outer
// iteration in scaled unknowns (u/d, θ) per active sphere (6-blocks), see newton/implicit.hpp.
#include <algorithm>
#include <cmath>
#include <vector>

#include "contact/energy.hpp"
#include "newton/newton.hpp"

namespace packrelax::implicit::detail {

struct PairTerm {
  Index i = 0, j = 0;
  int dof_i = -1, dof_j = -1;  // first dof of the sphere's 6-block, −1 when it does not move
  Vec3 D = Vec3::Zero();       // scaled reference pair vector x̂_i − x̂_j
  bool lagged = false;
  contact::TangentialLag lag;  // scaled
};

// One outer iteration's potential, in scaled unknowns (u/d, θ) per active sphere.
class Stage1 final : public newton::Objective {
 public:
  std::vector<PairTerm> terms;
  std::vector<Vec3> weight;  // per block: m g / F0
  double kn = 0, rsum = 1.0;  // scaled Hertz constants
  double mean_force = 1.0;    // ⟨|F_c|⟩ / F0 at the reference
  double lever = 0.5;         // R / d
  double max_u = 0.02, max_theta = 0.05, rebuild_u = 0.025;
  bool project_psd = true;    // PSD-projected Hertz blocks (false only for finite-difference tests)

  Eigen::Index size() const override { return 6 * static_cast<Eigen::Index>(weight.size()); }

  double value(const newton::Vector& x) override { return eval(x, nullptr, nullptr); }
  double evaluate(const newton::Vector& x, newton::Vector& g, newton::SparseAssembler* h) override {
    return eval(x, &g, h);
  }
  double energy_magnitude(const newton::Vector&, double) override { return magnitude_; }

  double residual(const newton::Vector&, const newton::Vector& g) override {
    double r = 0;
    for (std::size_t b = 0; b < weight.size(); ++b) {
      r = std::max(r, g.segment<3>(6 * b).norm() / mean_force);
      r = std::max(r, g.segment<3>(6 * b + 3).norm() / (lever * mean_force));
    }
    return r;
  }
  double max_step(const newton::Vector&, const newton::Vector& dx) override {
    double a = 1.0;
    for (std::size_t b = 0; b < weight.size(); ++b) {
      const double du = dx.segment<3>(6 * b).norm(), dt = dx.segment<3>(6 * b + 3).norm();
      if (du > max_u) a = std::min(a, max_u / du);
      if (dt > max_theta) a = std::min(a, max_theta / dt);
    }
    return a;
  }
  bool interrupt(const newton::Vector& x) override {
    for (std::size_t b = 0; b < weight.size(); ++b)
      if (x.segment<3>(6 * b).norm() > rebuild_u) return true;
    return false;
  }

  static Vec3 seg(const newton::Vector& x, int dof) { return dof >= 0 ? Vec3(x.segment<3>(dof)) : Vec3::Zero(); }
  static contact::Vec12 q_of(const newton::Vector& x, const PairTerm& t) {
    contact::Vec12 q;
    q << seg(x, t.dof_i), seg(x, t.dof_i >= 0 ? t.dof_i + 3 : -1), seg(x, t.dof_j), seg(x, t.dof_j >= 0 ? t.dof_j + 3 : -1);
    return q;
  }

 private:
  double magnitude_ = 0;

  double eval(const newton::Vector& x, newton::Vector* g, newton::SparseAssembler* h) {
    double f = 0, mag = 0;
    if (g) g->setZero(size());
    for (std::size_t b = 0; b < weight.size(); ++b) {
      const double e = -weight[b].dot(x.segment<3>(6 * b));
      f += e;
      mag += std::abs(e);
      if (g) g->segment<3>(6 * b) -= weight[b];
    }
    for (const auto& t : terms) {
      const Vec3 ui = seg(x, t.dof_i), uj = seg(x, t.dof_j);
      const Vec3 xi = t.D + (ui - uj);
      if (!g && !h) {
        f += contact::hertz_energy(kn, rsum, xi, Vec3::Zero());
      } else {
        const auto e = contact::hertz_energy_derivatives(kn, rsum, xi, Vec3::Zero(), project_psd);
        f += e.value;
        if (g) {
          if (t.dof_i >= 0) g->segment<3>(t.dof_i) += e.gradient.head<3>();
          if (t.dof_j >= 0) g->segment<3>(t.dof_j) += e.gradient.tail<3>();
        }
        if (h && e.value > 0) {
          int dofs[6];
          for (int k = 0; k < 3; ++k) {
            dofs[k] = t.dof_i >= 0 ? t.dof_i + k : -1;
            dofs[3 + k] = t.dof_j >= 0 ? t.dof_j + k : -1;
          }
          h->add_block(dofs, 6, e.hessian);
        }
      }
      {
        // Round-off of a Hertz energy: ξ = rsum − |D| loses log10(|D|/ξ) digits, and E ∝ ξ^{5/2}.
        const double r = xi.norm(), ov = rsum - r;
        if (ov > 0) mag += contact::hertz_energy(kn, rsum, xi, Vec3::Zero()) * 2.5 * r / ov;
      }
      if (!t.lagged) continue;
      const contact::Vec12 q = q_of(x, t);
      if (!g && !h) {
        const double v = contact::huber_value(t.lag, contact::tangential_displacement(t.lag, q));
        f += v;
        mag += v;
        continue;
      }
      const auto e = contact::tangential_energy(t.lag, q);
      f += e.value;
      mag += e.value;
      int dofs[12];
      for (int k = 0; k < 6; ++k) {
        dofs[k] = t.dof_i >= 0 ? t.dof_i + k : -1;
        dofs[6 + k] = t.dof_j >= 0 ? t.dof_j + k : -1;
      }
      if (g)
        for (int k = 0; k < 12; ++k)
          if (dofs[k] >= 0) (*g)[dofs[k]] += e.gradient[k];
      if (h) h->add_block(dofs, 12, e.hessian);
    }
    magnitude_ = mag;
    return f;
  }
};


}  // namespace packrelax::implicit::detail
