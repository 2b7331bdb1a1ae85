#include "relax/implicit/polish.hpp"

#include <algorithm>
#include <cmath>

#include "relax/implicit/static_system.hpp"

namespace packrelax::implicit::detail {

struct PolishStage::Pass {
  double lambda = 1.0;
  ActiveDofs active;
  // PolishBranches::ActiveSet: each pair's stick/slip branch is the kernel's choice at the iterate
  // and stays fixed through the step's Jacobian and line search, so the line search minimises a
  // smooth ‖R‖²; it is updated after every accepted step (a primal–dual active-set iteration: at
  // convergence every pair is on the branch the kernel itself takes, so the residual is the true one).
  bool active_set = false;
  std::vector<contact::SlipBranch> branch;
  std::vector<Vec3> centres_at_start;  // a sphere that moved skin/4 from here ends the pass
  double rebuild = 0, max_u = 0, max_t = 0;
  newton::SparseLu lu;
  std::vector<Eigen::Triplet<double>> trip;
  PolishOutcome out;
  double best_in_pass = 0;
  int flat_steps = 0;
  std::vector<double>* residuals = nullptr;
  // Watchdog (Chamberlain et al.): where it started.
  bool watchdog = false;
  int wd_count = 0;
  double wd_merit = 0;
  std::vector<Vec3> wd_centres, wd_rotations;
};

namespace {

double merit(const newton::Vector& r) { return 0.5 * r.squaredNorm(); }

PolishEnd end_of(StopReason stop) {
  return stop == StopReason::Interrupted ? PolishEnd::Interrupted : PolishEnd::WallTimeLimit;
}

}  // namespace

PolishOutcome PolishStage::pass(double lambda, double target, double r_start, std::vector<double>& residuals) {
  const ImplicitOptions& opt = ctx_.opt;
  BedState& bed = ctx_.bed;
  Pass p;
  p.lambda = lambda;
  p.out.r_start = p.out.r_end = r_start;
  p.active = bed.active_dofs();
  if (p.active.size() == 0) {
    p.out.end = PolishEnd::NoActiveSpheres;
    return p.out;
  }
  p.active_set = opt.polish.branches == PolishBranches::ActiveSet && bed.scales.pp.mu > 0;
  classify(p);
  p.centres_at_start = bed.centres;
  p.rebuild = 0.25 * opt.skin * bed.scales.d;
  p.max_u = std::min(opt.max_step, 0.25 * opt.skin);
  p.max_t = opt.max_rotation;
  p.best_in_pass = r_start;
  p.residuals = &residuals;
  p.out.end = PolishEnd::MaxIterations;
  newton::Vector r, delta;
  for (int it = 0; it < opt.polish.max_iterations; ++it) {
    if (ctx_.out_of_time()) {
      p.out.end = end_of(*ctx_.stop);
      break;
    }
    const newton::SparseMatrix K = damped_jacobian(p, r);
    if (!solve(p, K, r, delta)) break;
    if (!delta.allFinite()) {
      p.out.end = PolishEnd::NonFiniteStep;
      break;
    }
    for (std::size_t b = 0; b < p.active.blocks(); ++b) {  // per-sphere step limits
      const double du = delta.segment<3>(6 * b).norm(), dt = delta.segment<3>(6 * b + 3).norm();
      if (du > p.max_u) delta.segment<3>(6 * b) *= p.max_u / du;
      if (dt > p.max_t) delta.segment<3>(6 * b + 3) *= p.max_t / dt;
    }
    if (!line_search(p, r, delta)) {
      p.out.end = PolishEnd::LineSearchFailed;
      break;
    }
    ++p.out.iterations;
    p.out.branch_changes += classify(p);
    if (ends_after_step(p, target)) break;
  }
  // However the pass ends (but at the target), the watchdog's full steps are kept only if they paid
  // off: a pass that stalls or runs out of time in the middle of them would otherwise hand on a bed
  // far worse than it started from.
  if (p.watchdog && p.out.end != PolishEnd::Target) {
    evaluate(p, r, nullptr);
    if (merit(r) > p.wd_merit) {  // back to where the watchdog started
      bed.centres = p.wd_centres;
      bed.rotations = p.wd_rotations;
      p.out.r_end = bed.forces(lambda).ratio();
    }
  }
  return p.out;
}

int PolishStage::classify(Pass& p) const {
  int changed = 0;
  if (!p.active_set) return changed;
  const BedState& bed = ctx_.bed;
  p.branch.resize(bed.pairs.size(), contact::SlipBranch::Kernel);
  for (std::size_t k = 0; k < bed.pairs.size(); ++k) {
    Vec3 spring;
    bool slip = false;
    contact::static_pair_force_on(bed.scales.pp, bed.pair_input(bed.pairs[k]), contact::SlipBranch::Kernel, spring, &slip);
    const contact::SlipBranch b = slip ? contact::SlipBranch::Slip : contact::SlipBranch::Stick;
    changed += p.branch[k] != contact::SlipBranch::Kernel && p.branch[k] != b;
    p.branch[k] = b;
  }
  return changed;
}

void PolishStage::evaluate(const Pass& p, newton::Vector& r, std::vector<Eigen::Triplet<double>>* jacobian) const {
  assemble_static_system(ctx_.bed, p.lambda, p.active, r, jacobian, p.active_set ? &p.branch : nullptr);
}

newton::SparseMatrix PolishStage::damped_jacobian(Pass& p, newton::Vector& r) const {
  std::vector<Eigen::Triplet<double>>& trip = p.trip;
  trip.clear();
  evaluate(p, r, &trip);
  const Eigen::Index N = p.active.size();
  newton::SparseMatrix K(N, N);
  K.setFromTriplets(trip.begin(), trip.end());
  double dmax = 0;
  for (Eigen::Index k = 0; k < N; ++k) dmax = std::max(dmax, std::abs(K.coeff(k, k)));
  const double floor = 1e-12 * (dmax > 0 ? dmax : 1.0);
  std::vector<Eigen::Triplet<double>> diag;
  const double damping = ctx_.opt.step_damping;
  for (std::size_t b = 0; b < p.active.blocks(); ++b) {
    const int k0 = static_cast<int>(6 * b);
    const double lu = damping * r.segment<3>(k0).norm() / p.max_u + floor;
    const double lt = damping * r.segment<3>(k0 + 3).norm() / p.max_t + floor;
    for (int k = 0; k < 3; ++k) {
      diag.emplace_back(k0 + k, k0 + k, lu);
      diag.emplace_back(k0 + 3 + k, k0 + 3 + k, lt);
    }
  }
  newton::SparseMatrix D(N, N);
  D.setFromTriplets(diag.begin(), diag.end());
  K += D;
  K.makeCompressed();
  return K;
}

bool PolishStage::solve(Pass& p, const newton::SparseMatrix& K, const newton::Vector& r, newton::Vector& delta) {
  const PolishOptions& po = ctx_.opt.polish;
  ImplicitSummary& S = ctx_.summary;
  const auto tf = Clock::now();
  if (po.krylov_iterations > 0) {
    // Inexact Newton: GMRES on the LU of an earlier polish step (refactorised when that is not
    // enough); near balance the Jacobian changes only where a contact changed branch.
    const int f0 = krylov_.stats.factorizations, k0 = krylov_.stats.krylov_iterations;
    const bool ok = krylov_.solve(K, r, delta, po.krylov_tolerance, po.krylov_iterations);
    S.seconds_factorize += since(tf);
    p.out.factorizations += krylov_.stats.factorizations - f0;
    S.polish_krylov_iterations += krylov_.stats.krylov_iterations - k0;
    if (!ok) p.out.end = PolishEnd::FactorizationFailed;
    return ok;
  }
  const bool ok = p.lu.compute(K);
  S.seconds_factorize += since(tf);
  ++p.out.factorizations;
  if (!ok) {
    p.out.end = PolishEnd::FactorizationFailed;
    return false;
  }
  delta = p.lu.solve(r);
  return true;
}

bool PolishStage::line_search(Pass& p, const newton::Vector& r, const newton::Vector& delta) {
  BedState& bed = ctx_.bed;
  const int watchdog_steps = ctx_.opt.polish.watchdog_steps;
  const double d = bed.scales.d;
  const double m0 = merit(r);
  const std::vector<Vec3> x0 = bed.centres, th0 = bed.rotations;
  auto apply = [&](double a) {
    for (std::size_t b = 0; b < p.active.blocks(); ++b) {
      const Index i = p.active.sphere_of[b];
      bed.centres[i] = x0[i] + a * d * Vec3(delta.segment<3>(6 * b));
      bed.rotations[i] = th0[i] + a * Vec3(delta.segment<3>(6 * b + 3));
    }
  };
  newton::Vector r_trial;
  bool accepted = false;
  double alpha = 1.0;
  for (int ls = 0; ls < 30; ++ls, alpha *= 0.5) {
    apply(alpha);
    evaluate(p, r_trial, nullptr);
    if (merit(r_trial) <= (1.0 - 1e-4 * alpha) * m0) {
      accepted = true;
      break;
    }
  }
  // Watchdog: at a kink of the law (stick/slip, contact onset) the exact Newton step may raise ‖R‖
  // although the iteration is in the basin of quadratic convergence; take up to watchdog_steps full
  // steps and keep them only if ‖R‖² then falls below the value where the watchdog started.
  if (accepted && p.watchdog) {
    if (merit(r_trial) <= (1.0 - 1e-4) * p.wd_merit) {
      p.watchdog = false;
    } else if (++p.wd_count >= watchdog_steps) {
      accepted = false;
    }
  } else if (!accepted && watchdog_steps > 0) {
    if (!p.watchdog) {
      p.watchdog = true;
      p.wd_count = 0;
      p.wd_centres = x0;
      p.wd_rotations = th0;
      p.wd_merit = m0;
      apply(1.0);
      accepted = true;
    } else if (++p.wd_count < watchdog_steps) {
      apply(1.0);
      accepted = true;
    }
  }
  if (!accepted) {
    bed.centres = p.watchdog ? p.wd_centres : x0;
    bed.rotations = p.watchdog ? p.wd_rotations : th0;
    if (p.watchdog) p.residuals->push_back(bed.forces(p.lambda).ratio());
  }
  return accepted;
}

bool PolishStage::ends_after_step(Pass& p, double target) {
  const BedState& bed = ctx_.bed;
  p.out.r_end = bed.forces(p.lambda).ratio();
  p.residuals->push_back(p.out.r_end);
  if (p.out.r_end <= target) {
    p.out.end = PolishEnd::Target;
    return true;
  }
  // With local patches: a pass that has not gained 10 % in 4 steps hands over to a patch round.
  if (stall_exit_) {
    if (p.out.r_end < 0.9 * p.best_in_pass) {
      p.best_in_pass = p.out.r_end;
      p.flat_steps = 0;
    } else if (++p.flat_steps >= 4) {
      p.out.end = PolishEnd::Stalled;
      return true;
    }
  }
  bool moved = false;
  for (const Index i : p.active.sphere_of) moved = moved || (bed.centres[i] - p.centres_at_start[i]).norm() > p.rebuild;
  if (moved) {
    p.out.end = PolishEnd::Rebuild;
    return true;
  }
  return false;
}

}  // namespace packrelax::implicit::detail
