#pragma once
// Internal to the implicit route: the history polish (HistoryPolishOptions), the first stage after
// a carried-over history (hybrid route).
//
// A DEM's quasi-static stop is balanced up to what its dashpots still carry: on the spheres that
// hold the residual the tangential forces sit on or near their Coulomb cones, and balancing them
// asks for normal forces that differ by up to a few times their value (docs/routes.md). A Newton
// step in which the springs follow the displacements has to go through the slide, which is the
// path the DEM was still on. The springs, however, are the memory of a dissipative loading path,
// not a measured quantity: any geometry with springs inside their cones that balances every sphere
// in the static law is a static state of the DEM (started there at rest, nothing moves). The polish
// therefore solves for the springs: each step (friction/history_step.hpp, by default through its
// dual) finds the displacements of the spheres on ≥ 3 contacts and the contact forces, inside
// their cones and on the Hertz law to first order, that balance them and are closest to the
// current forces (each step starts from the last); the springs are set to give those tangential
// forces at the new geometry.
// Spheres on ≤ 2 contacts are held: a sphere on two contacts is balanced only at a finite swing
// about the line through them (gravity's moment about that line), which is no polish. The solver
// (solver.cpp) leaves them to the stages after the polish, and freezes them in the polished state
// where those stages do not balance them. Where the polish does not balance the others (a bed
// above max_spheres, a step that failed), the DEM settling (dem_settle.hpp) comes next.
//
// A step is kept only if it lowers the max ratio over the polished spheres. The contact network is
// kept (the displacements are ~1e-6 d) and the stage reports how far it moved the forces.
#include "friction/history_step.hpp"
#include "relax/implicit/context.hpp"

namespace packrelax::implicit::detail {

class HistoryPolish {
 public:
  explicit HistoryPolish(SolveContext& ctx) : ctx_(ctx) {}
  // Runs the polish on the bed's current state (its springs committed); fills
  // ctx.summary.history_polish and leaves the bed at the last kept step, committed.
  void run();

 private:
  struct Origin;
  friction::HistoryStepProblem step_problem(const ForceEvaluation& f, const std::vector<bool>& balanced) const;
  void apply(const ForceEvaluation& f, const std::vector<bool>& balanced, const friction::HistoryStepResult& step);
  double balanced_ratio(const ForceEvaluation& f, const std::vector<bool>& balanced) const;
  void record_changes(const ForceEvaluation& f, const Origin& origin);
  bool cap_step_time(friction::HistoryStepOptions& so) const;
  void report(int step, double r_in, double r_out, const friction::HistoryStepResult& res) const;

  SolveContext& ctx_;
};

}  // namespace packrelax::implicit::detail
