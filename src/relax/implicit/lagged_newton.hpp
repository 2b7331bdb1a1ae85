#pragma once
// Internal to the implicit route: one lagged Newton outer iteration. The potential of
// lagged_potential.hpp is built at the reference (the bed's current geometry) with the lag
// (N̄, k̄_t, n̄, lever arms, trial spring) taken there, minimised inexactly by the sparse Newton of
// newton/newton.hpp (tolerance inner_relative_tolerance × the true residual), and the reference is
// moved to its minimiser. The lagged overlap ξ̄ follows the geometry between outer iterations,
// ξ̄ ← ξ̄ + ω (ξ − ξ̄), with ω adapted by Aitken's Δ² (Irons–Tuck) on the vector of residuals ξ − ξ̄
// (plain Picard oscillates on packings: Coulomb friction is non-associated).
#include <map>

#include "newton/newton.hpp"
#include "relax/implicit/context.hpp"
#include "relax/implicit/lagged_potential.hpp"

namespace packrelax::implicit::detail {

class LaggedNewton {
 public:
  explicit LaggedNewton(SolveContext& ctx);

  // Forgets the lagged overlaps (a new load step, a transient restart, the end of a polish pass).
  void reset();
  // One outer iteration at the reference whose kernel forces are `reference` (true ratio r_true).
  // Fills `record`; moves the reference unless the inner Newton failed (non-finite, factorisation).
  newton::NewtonSummary iterate(double lambda, const ForceEvaluation& reference, double r_true, OuterStep& record);
  static bool failed(const newton::NewtonSummary& ns) {
    return ns.termination == newton::Termination::NonFinite || ns.termination == newton::Termination::FactorizationFailed;
  }

 private:
  // Relaxes ξ̄ towards the overlaps of `reference`; returns ω.
  double relax_lag(const ForceEvaluation& reference);
  LaggedPotential build_potential(double lambda, const ForceEvaluation& reference, const ActiveDofs& active) const;

  SolveContext& ctx_;
  std::map<Key, double> xibar_, lag_residual_prev_;
  double omega_ = 0;
  newton::Workspace workspace_;  // the Hessian pattern and CHOLMOD's symbolic analysis, reused
};

}  // namespace packrelax::implicit::detail
