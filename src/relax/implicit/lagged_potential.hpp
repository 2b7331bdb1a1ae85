#pragma once
// Internal to the implicit route, exposed for tests: the lagged incremental potential of one outer
// iteration (relax/implicit/implicit.hpp), in scaled unknowns (u/d, θ) per active sphere (6-blocks):
//   Π(u, θ) = Σ_c (2/5) k_n ξ_c^{5/2}  +  Σ_c ψ_c(s_c(u, θ))  −  Σ_i λ m g·u_i
// with the exact Hertz overlap (PSD-projected Hessian blocks) and the Coulomb-capped Mindlin spring as
// the lagged Huber potential of contact/energy.hpp.
#include <algorithm>
#include <functional>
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
class LaggedPotential final : public newton::Objective {
 public:
  std::vector<PairTerm> terms;
  std::vector<Vec3> weight;  // per block: m g / F0
  double kn = 0, rsum = 1.0;  // scaled Hertz constants
  double mean_force = 1.0;    // ⟨|F_c|⟩ / F0 at the reference
  double lever = 0.5;         // R / d
  double max_u = 0.02, max_theta = 0.05, rebuild_u = 0.025;
  bool project_psd = true;    // PSD-projected Hertz blocks (false only for finite-difference tests)
  double allowed_overlap = 1e-4;  // [d] how far a step may push an open pair into overlap (clip_step)
  double damping = 0.0;       // per-sphere Levenberg–Marquardt factor (0 = exact Hessian; see eval)
  std::function<bool()> out_of_time;  // the route's wall-time limit: ends the Newton solve early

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
  // Per sphere: translation clipped to max_u, rotation to max_theta (independently of the others);
  // then, for every pair open at the reference (no Hessian term knows about it yet), the two
  // spheres' translations are scaled so that the pair closes by at most its gap + allowed_overlap
  // (a continuous-collision filter: otherwise one sphere crossing a gap into a neighbour makes a huge
  // overlap and the line search shrinks everybody's step).
  void clip_step(const newton::Vector&, newton::Vector& dx) override {
    std::vector<double> c(weight.size(), 1.0);
    for (std::size_t b = 0; b < weight.size(); ++b) {
      const double du = dx.segment<3>(6 * b).norm(), dt = dx.segment<3>(6 * b + 3).norm();
      if (du > max_u) c[b] = max_u / du;
      if (dt > max_theta) dx.segment<3>(6 * b + 3) *= max_theta / dt;
    }
    for (const auto& t : terms) {
      if (t.lagged) continue;
      const double r = t.D.norm(), gap = r - rsum;
      if (!(gap >= 0)) continue;
      const Vec3 nrm = t.D / r;
      const double ci = t.dof_i >= 0 ? c[t.dof_i / 6] : 0.0, cj = t.dof_j >= 0 ? c[t.dof_j / 6] : 0.0;
      const double approach = -(ci * seg(dx, t.dof_i) - cj * seg(dx, t.dof_j)).dot(nrm);
      const double allowed = gap + allowed_overlap;
      if (approach > allowed) {
        const double f = allowed / approach;
        if (t.dof_i >= 0) c[t.dof_i / 6] *= f;
        if (t.dof_j >= 0) c[t.dof_j / 6] *= f;
      }
    }
    for (std::size_t b = 0; b < weight.size(); ++b)
      if (c[b] < 1.0) dx.segment<3>(6 * b) *= c[b];
  }
  // Global fallback (used when the clipped direction is not a descent direction): the same limits
  // as one step length α for everybody.
  double max_step(const newton::Vector&, const newton::Vector& dx) override {
    double a = 1.0;
    for (std::size_t b = 0; b < weight.size(); ++b) {
      const double du = dx.segment<3>(6 * b).norm(), dt = dx.segment<3>(6 * b + 3).norm();
      if (du > max_u) a = std::min(a, max_u / du);
      if (dt > max_theta) a = std::min(a, max_theta / dt);
    }
    for (const auto& t : terms) {
      if (t.lagged) continue;
      const double r = t.D.norm(), gap = r - rsum;
      if (!(gap >= 0)) continue;
      const double approach = -(seg(dx, t.dof_i) - seg(dx, t.dof_j)).dot(t.D / r);
      if (approach * a > gap + allowed_overlap) a = (gap + allowed_overlap) / approach;
    }
    return a;
  }
  bool interrupt(const newton::Vector& x) override {
    if (out_of_time && out_of_time()) return true;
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
        if (h) {  // always (zeros when apart): the sparsity pattern depends only on the pair list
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
      if (!t.lagged) {
        if (h) {  // zero block: same pattern whether or not the pair is lagged (symbolic reuse)
          int dofs[12];
          for (int k = 0; k < 6; ++k) {
            dofs[k] = t.dof_i >= 0 ? t.dof_i + k : -1;
            dofs[6 + k] = t.dof_j >= 0 ? t.dof_j + k : -1;
          }
          h->add_block(dofs, 12, contact::Mat12::Zero().eval());
        }
        continue;
      }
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
    // Per-sphere Levenberg–Marquardt damping: λ = |g_b| / trust radius on each sphere's translation
    // (and rotation) block. A nearly free mode (a sphere whose contacts all slide has no Huber
    // curvature along its slip; rolling on one contact) then gets a step of at most ~ the trust
    // radius instead of an enormous one, while λ → 0 with the gradient keeps the local quadratic rate.
    if (h && g && damping > 0) {
      for (std::size_t b = 0; b < weight.size(); ++b) {
        const int k0 = static_cast<int>(6 * b);
        const double lu = damping * g->segment<3>(k0).norm() / max_u;
        const double lt = damping * g->segment<3>(k0 + 3).norm() / max_theta;
        for (int k = 0; k < 3; ++k) {
          h->add(k0 + k, k0 + k, lu);
          h->add(k0 + 3 + k, k0 + 3 + k, lt);
        }
      }
    }
    magnitude_ = mag;
    return f;
  }
};


}  // namespace packrelax::implicit::detail
