#include "relax/implicit/lagged_newton.hpp"

#include <algorithm>
#include <cmath>

namespace packrelax::implicit::detail {

LaggedNewton::LaggedNewton(SolveContext& ctx) : ctx_(ctx), omega_(ctx.opt.lagged.relaxation) {}

void LaggedNewton::reset() {
  xibar_.clear();
  lag_residual_prev_.clear();
  omega_ = ctx_.opt.lagged.relaxation;
}

double LaggedNewton::relax_lag(const ForceEvaluation& reference) {
  const LaggedNewtonOptions& lo = ctx_.opt.lagged;
  const double d = ctx_.bed.scales.d;
  std::map<Key, double> res_now;
  for (const auto& c : reference.contacts) {
    const auto it = xibar_.find(c.key);
    if (it != xibar_.end()) res_now[c.key] = (c.force.overlap - it->second) / d;
  }
  if (!lag_residual_prev_.empty()) {
    double num = 0, den = 0;
    for (const auto& [k, r1] : res_now) {
      const auto it = lag_residual_prev_.find(k);
      if (it == lag_residual_prev_.end()) continue;
      const double dr = r1 - it->second;
      num += it->second * dr;
      den += dr * dr;
    }
    if (den > 0) omega_ = std::clamp(-omega_ * num / den, lo.relaxation_min, 1.0);
  }
  std::map<Key, double> next;
  for (const auto& c : reference.contacts) {
    const auto it = xibar_.find(c.key);
    next[c.key] = it == xibar_.end() ? c.force.overlap : it->second + omega_ * (c.force.overlap - it->second);
  }
  xibar_.swap(next);
  lag_residual_prev_.swap(res_now);
  return omega_;
}

LaggedPotential LaggedNewton::build_potential(double lambda, const ForceEvaluation& reference,
                                              const ActiveDofs& active) const {
  const ImplicitOptions& opt = ctx_.opt;
  const BedState& bed = ctx_.bed;
  const Scales& s = bed.scales;
  const double d = s.d, F0 = s.F0;
  LaggedPotential obj;
  obj.weight.assign(active.blocks(), lambda * s.mg / F0);
  obj.kn = s.pp.kn * std::pow(d, 1.5) / F0;
  obj.rsum = 1.0;
  obj.lever = s.R / d;
  obj.mean_force = reference.mean_contact_force / F0;
  obj.max_theta = opt.max_rotation;
  obj.rebuild_u = 0.25 * opt.skin;
  obj.max_u = std::min(opt.max_step, obj.rebuild_u);
  obj.damping = opt.step_damping;
  // A step may push an open pair to twice the overlap of a typical contact (F = ⟨|F_c|⟩).
  obj.allowed_overlap = 2.0 * std::pow(obj.mean_force / obj.kn, 2.0 / 3.0);
  for (const auto& p : bed.pairs) {
    PairTerm t;
    t.i = p.i;
    t.j = p.j;
    t.dof_i = active.dof[p.i];
    t.dof_j = active.dof[p.j];
    if (t.dof_i < 0 && t.dof_j < 0) continue;
    t.D = (bed.centres[p.i] - bed.centres[p.j]) / d;
    Vec3 trial;
    if (contact::static_pair_force(s.pp_trial, bed.pair_input(p), trial).in_contact) {  // lag at the reference, uncapped trial spring
      t.lagged = true;
      t.lag = contact::lag_from_contact(s.pp, bed.centres[p.i], bed.centres[p.j], trial);
      if (const auto it = xibar_.find({p.i, p.j}); it != xibar_.end() && it->second > 0) {
        const double sq = std::sqrt(it->second);
        t.lag.stiffness = s.pp.kt * sq;
        t.lag.normal_force = s.pp.kn * it->second * sq;
      }
      t.lag.lever_i /= d;
      t.lag.lever_j /= d;
      t.lag.stiffness *= d / F0;
      t.lag.normal_force /= F0;
      t.lag.spring0 /= d;
    }
    obj.terms.push_back(t);
  }
  return obj;
}

newton::NewtonSummary LaggedNewton::iterate(double lambda, const ForceEvaluation& reference, double r_true,
                                            OuterStep& record) {
  const ImplicitOptions& opt = ctx_.opt;
  ImplicitSummary& S = ctx_.summary;
  BedState& bed = ctx_.bed;
  const ActiveDofs active = bed.active_dofs();
  record.stage = Stage::Lagged;
  record.lag_relaxation = relax_lag(reference);
  LaggedPotential obj = build_potential(lambda, reference, active);

  newton::NewtonOptions no = opt.lagged.newton;
  no.max_iterations = opt.lagged.max_newton_iterations;
  no.residual_tolerance = std::max(0.1 * opt.target_force_ratio, opt.lagged.inner_relative_tolerance * r_true);
  newton::Vector x = newton::Vector::Zero(obj.size());
  const auto t0 = Clock::now();
  if (opt.max_wall_seconds > 0 || opt.stop_requested) obj.out_of_time = [this] { return ctx_.out_of_time(); };
  const newton::NewtonSummary ns = newton::minimize(obj, x, no, &workspace_);
  S.seconds_newton += since(t0);
  S.seconds_factorize += ns.seconds_factorize;
  S.newton_iterations += ns.iterations;
  S.factorizations += ns.factorizations;
  S.symbolic_analyses += ns.symbolic_analyses;
  S.shifted_factorizations += ns.shifted_factorizations;
  record.newton = ns.termination;
  record.residuals = ns.residual_history;
  if (failed(ns)) return ns;
  // Move the reference (the history stays that of the load-step start).
  const double d = bed.scales.d;
  for (std::size_t b = 0; b < active.blocks(); ++b) {
    bed.centres[active.sphere_of[b]] += d * Vec3(x.segment<3>(6 * b));
    bed.rotations[active.sphere_of[b]] += Vec3(x.segment<3>(6 * b + 3));
  }
  return ns;
}

}  // namespace packrelax::implicit::detail
