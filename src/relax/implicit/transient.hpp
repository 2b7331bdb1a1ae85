#pragma once
// Internal to the implicit route: the pseudo-transient continuation, the load path from the input.
//
// Implicit steps of an overdamped motion, one consistent Newton step each,
//   (K + D) δ = R,   K = −∂R/∂z at the step start (history committed there, no increment yet),
// D = σ_i k_ref per sphere (a drag: k_ref is the median translational diagonal of K at the input),
// the step limited per sphere (transient.max_step, max_rotation) and by a continuous-collision filter
// for open pairs. The kernel is evaluated at the new geometry and, if ‖R‖₂ did not grow by more than
// transient.reject_growth, the step is COMMITTED (its capped springs become the history, exactly as a
// DEM step stores them); else it is discarded without a trace and the drag of the spheres that got
// worse is raised 4× (everybody's after three rejections in a row). Drag control per sphere:
// switched evolution relaxation σ_i ← σ_i · clamp(r_i'/r_i, 0.1, 4) on the sphere's own residual, and
// σ_i ← creep_factor · σ_i for a sphere whose residual did not fall by 10 %: a sphere that rolls or
// slides towards its next contact accelerates instead of creeping. The linear systems are solved by
// GMRES preconditioned with the LU of an earlier step (newton/linear.hpp), refactorised when that is
// not enough. A pass ends at the switch ratio, after max_steps attempts, or when the best ratio has
// not improved by 10 % for stall_steps steps.
#include <vector>

#include <Eigen/Sparse>

#include "model/progress_rate.hpp"
#include "newton/linear.hpp"
#include "relax/implicit/context.hpp"

namespace packrelax::implicit::detail {

class TransientPath {
 public:
  explicit TransientPath(SolveContext& ctx);

  // One pass from the current state (load factor 1). record_start: the starting reference is not
  // yet in residual_history (after an outer iteration it is). The pass is also appended to
  // summary.transient_passes.
  TransientPass run(double switch_ratio, int max_steps, bool record_start);
  // A damped start again (before a restart).
  void reset_drag();

 private:
  struct Pass;  // the state of one pass
  void report(Pass& p, bool record, bool force_line);
  // Assembles A = K + D and R at the step start.
  void assemble(Pass& p, const ActiveDofs& active, newton::Vector& r, newton::SparseMatrix& A);
  void set_drag_scale(const Pass& p, const ActiveDofs& active, const newton::SparseMatrix& K);
  // Moves the active spheres by the limited step δ from the step start.
  void take_step(const Pass& p, const ActiveDofs& active, newton::Vector& delta);
  void reject(Pass& p, const ActiveDofs& active, bool everybody, const ForceEvaluation* trial);
  void accept(Pass& p, const ActiveDofs& active, const ForceEvaluation& trial);

  SolveContext& ctx_;
  newton::StaleLuGmres solver_;
  // Rate and ETA of the progress lines: a fit of ln(ratio) over the last 30 s of steps, to the switch.
  ProgressRate rate_{30.0};
  double k_ref_ = 0;           // the drag scale, set at the first step
  std::vector<double> drag_;   // σ_i per sphere
};

}  // namespace packrelax::implicit::detail
