#pragma once
// Internal to the implicit route: one pass of the consistent Newton polish.
//
// Newton on the residual of the static law R(u, θ) = Σ kernel forces/torques + λ m g over the active
// mobile spheres (static_system.hpp), with the exact non-symmetric Jacobian of
// contact::static_pair_jacobian, factorised by newton::SparseLu (or solved by GMRES on a stale LU,
// polish.krylov_iterations > 0). Scaled: rows force/F0 and torque/(F0 R), unknowns u/d and θ.
// Per-sphere Levenberg–Marquardt damping as in the lagged Newton (vanishing with the residual, so the
// local rate stays quadratic) plus a 1e-12 relative diagonal floor for exactly free modes; per-sphere
// step limits; backtracking Armijo line search on ½‖R‖², with a watchdog of polish.watchdog_steps full
// steps past a failed line search (kinks of the law: stick/slip, contact onset). A pass ends at the
// target, after polish.max_iterations steps, when a sphere has moved skin/4 (the caller rebuilds the
// pair list), when the line search fails, or (with patches) when 4 steps have not gained 10 %.
#include <vector>

#include "contact/static_law.hpp"
#include "newton/linear.hpp"
#include "newton/sparse_lu.hpp"
#include "relax/implicit/context.hpp"

namespace packrelax::implicit::detail {

struct PolishOutcome {
  int iterations = 0, factorizations = 0, branch_changes = 0;
  double r_start = 0, r_end = 0;
  PolishEnd end = PolishEnd::MaxIterations;
  // Progress enough to go on polishing: the residual halved, the target, or a rebuild with a gain.
  bool progressed() const {
    return r_end <= 0.5 * r_start || end == PolishEnd::Target || (end == PolishEnd::Rebuild && r_end < r_start);
  }
};

class PolishStage {
 public:
  // stall_exit: end a pass that gains < 10 % in 4 steps (for a patch round to take over).
  PolishStage(SolveContext& ctx, bool stall_exit) : ctx_(ctx), stall_exit_(stall_exit) {}

  // One pass at load factor lambda from the true ratio r_start; the true ratio after every accepted
  // step is appended to `residuals`.
  PolishOutcome pass(double lambda, double target, double r_start, std::vector<double>& residuals);

 private:
  struct Pass;  // the state of one pass
  // The stick/slip branch of every pair at the iterate (PolishBranches::ActiveSet); returns how many changed.
  int classify(Pass& p) const;
  void evaluate(const Pass& p, newton::Vector& r, std::vector<Eigen::Triplet<double>>* jacobian) const;
  // K + damping at the iterate, and the residual r there.
  newton::SparseMatrix damped_jacobian(Pass& p, newton::Vector& r) const;
  // Solves K δ = r; false (with p.out.end set) when that fails.
  bool solve(Pass& p, const newton::SparseMatrix& K, const newton::Vector& r, newton::Vector& delta);
  // Backtracking line search from the step start, then the watchdog; false: no step taken.
  bool line_search(Pass& p, const newton::Vector& r, const newton::Vector& delta);
  // Whether the pass ends after an accepted step (target, stall, rebuild).
  bool ends_after_step(Pass& p, double target);

  SolveContext& ctx_;
  const bool stall_exit_;
  newton::StaleLuGmres krylov_;  // used when polish.krylov_iterations > 0; kept across passes
};

}  // namespace packrelax::implicit::detail
