#pragma once
// Options of the implicit route (relax/implicit/implicit.hpp describes the method): the shared
// tolerances and step limits at the top level, one struct per stage — the pseudo-transient load path
// (transient), the lagged Newton outer iteration (lagged), the consistent Newton polish (polish), the
// local patches (patches) — and the rattler policy (rattlers).
#include <cstdint>
#include <functional>
#include <iosfwd>

#include <nlohmann/json.hpp>

#include "explicit/dem.hpp"
#include "friction/friction.hpp"
#include "friction/history_step.hpp"
#include "model/types.hpp"
#include "newton/newton.hpp"

namespace packrelax::implicit {

// One progress report per reference (after the true residual is evaluated): every accepted
// pseudo-transient step, and every outer iteration.
struct ImplicitProgress {
  int load_step = 1, load_steps = 1;  // current step k of K
  int transient_step = -1;            // accepted pseudo-transient steps so far (−1: in the outer loop)
  int outer_iteration = 0;            // total, over all load steps
  int newton_iterations = 0;          // total so far
  double max_force_ratio = 0, max_torque_ratio = 0, mean_force_ratio = 0;
  double target_force_ratio = 0;
  std::size_t n_contacts = 0, n_frozen = 0;
  double elapsed_seconds = 0;
  // Over the last 30 s of reports of the same kind (pseudo-transient steps, or outer iterations):
  // steps or outer iterations per second, and the ETA of a log-linear fit of the ratio to the switch
  // ratio (transient) or the target (outer loop); < 0 unknown (model/progress_rate.hpp).
  double rate_per_second = 0, eta_seconds = -1;
  bool at_target = false;
};

enum class RattlerPolicy : std::uint8_t {
  Error = 0,                   // throw InputError naming the first mobile sphere with no partner in reach
  FreezeUnderconstrained = 1,  // freeze isolated spheres, and unbalanced spheres on ≤ 2 contacts (or 3
                               // sliding ones) once the outer loop is stuck (implicit.hpp, Rattlers)
};
const char* to_string(RattlerPolicy p);

enum class FrictionStage : std::uint8_t {
  Off = 0,
  On = 1,      // run stage 2 when stage 1 converged (else skipped and reported: an unbalanced
               // geometry gives Ipopt nothing to certify and can cost it its whole iteration budget)
  Always = 2,  // run stage 2 whatever stage 1 did
};
const char* to_string(FrictionStage s);

// The consistent Newton polish (contact/static_law.hpp, relax/implicit/polish.hpp).
enum class ConsistentPolish : std::uint8_t {
  Off = 0,   // lagged outer iterations only
  Auto = 1,  // switch to the consistent Newton once the lagged iteration converges slowly (default)
};

// How the consistent polish treats the stick/slip kink of the Coulomb cap. ActiveSet makes each
// step's line search minimise a smooth ‖R‖² (the branches are those of the kernel at the iterate;
// contact::static_pair_force_on), updated after every accepted step. It helps a hybrid start far from
// balance (3e-4 on the shipped cylinder: fewer polish steps) and hurts the one-step path from the
// input (PseudoTransient::Off stalls where Kernel converges); on large beds the slip distance
// |s| ≈ μ k_n ξ / k_t, not the kink, limits the Newton model. Hence not the default.
enum class PolishBranches : std::uint8_t {
  Kernel = 0,     // the kernel decides stick/slip at every evaluation, line-search trials included (default)
  ActiveSet = 1,  // the branch of every pair is fixed during a step and updated after it
};
const char* to_string(PolishBranches b);

// The load path from the input: pseudo-transient continuation before the outer loop, or the outer
// loop straight from the input.
enum class PseudoTransient : std::uint8_t {
  Off = 0,   // the outer loop from the input: one backward-Euler step per load step; no restarts
  On = 1,    // pseudo-transient continuation to switch_ratio, then the outer loop (load_steps = 1)
  Auto = 2,  // with μ > 0 and load_steps == 1: On without a carried-over history, restarts only with
             // one (hybrid); else Off (default)
};
const char* to_string(PseudoTransient t);

// Pseudo-transient continuation: implicit overdamped steps with a per-sphere drag (transient.hpp).
struct TransientOptions {
  PseudoTransient mode = PseudoTransient::Auto;
  double switch_ratio = 1e-4;      // hand over to the outer loop at this true force-or-torque ratio
  int max_steps = 2000;            // attempted steps per pass (accepted + rejected)
  int stall_steps = 400;           // end a pass when the best ratio has not fallen 10 % in this many
  double initial_drag = 1.0;       // σ₀: drag / median translational stiffness at the input
  double max_step = 0.01;          // [d] largest translation of a sphere per step (≤ skin/4)
  double reject_growth = 2.0;      // discard a step that multiplies ‖R‖₂ by more than this (> 1)
  double creep_factor = 0.3;       // drag factor of a sphere whose residual fell by < 10 % (0, 1)
  double krylov_tolerance = 1e-4;  // GMRES on the stale LU: relative residual of a step
  int krylov_iterations = 10;      // GMRES iterations before the Jacobian is refactorised
  int restarts = 2;                // passes resumed when the outer loop stops improving
};

// The lagged Newton outer iteration on the incremental potential (lagged_newton.hpp).
struct LaggedNewtonOptions {
  int max_newton_iterations = 100;        // per outer iteration
  newton::NewtonOptions newton;           // residual_tolerance is set per outer iteration (inexact outer loop)
  double inner_relative_tolerance = 0.1;  // inner tol = max(0.1 target, this × current true residual)
  double relaxation = 0.5;                // starting ω of the Aitken relaxation of the lagged overlaps, (0, 1]
  double relaxation_min = 0.02;           // lower clamp of ω
};

// The consistent Newton polish: Newton on the force-and-torque residual of the static law with its
// exact non-symmetric Jacobian (polish.hpp). Entered when the lagged residual contracts by less than
// `contraction` per outer iteration twice in a row, when it stops improving, or when it is below
// start_ratio; left (for `cooldown` lagged iterations) when a pass fails to halve the residual.
struct PolishOptions {
  ConsistentPolish mode = ConsistentPolish::Auto;
  double contraction = 0.5;
  double start_ratio = 1e-3;
  int max_iterations = 40;         // consistent Newton steps per pass (one pass per outer iteration)
  int cooldown = 4;
  int watchdog_steps = 3;          // full steps tried past a failed line search (0 = none)
  PolishBranches branches = PolishBranches::Kernel;
  int krylov_iterations = 0;       // > 0: GMRES on a stale LU (newton/linear.hpp) before refactorising
  double krylov_tolerance = 1e-4;  // its relative residual (inexact Newton forcing term)
};

// Local patches (with friction; fraction 0 = off): the active spheres whose force or torque ratio
// exceeds fraction × the current max, with every active sphere within `radius` [d] of them, are
// relaxed by a nested implicit solve with everything else held fixed (the history carried in): once
// before the outer loop, and whenever a polish pass stalls (no 10 % gain in 4 steps) or fails; at most
// `rounds` rounds in all (patches.hpp).
struct PatchOptions {
  double fraction = 0;
  double radius = 1.5;
  int rounds = 10;
};

// The history polish (history_polish.hpp): after a carried-over history (the hybrid route), with
// friction, steps that solve for the positions and tangential springs closest to the carried-over
// forces that balance every sphere on ≥ 3 contacts inside its Coulomb cones (Ipopt).
enum class HistoryPolishMode : std::uint8_t {
  Off = 0,
  Auto = 1,  // with friction and a carried-over history (default)
};
const char* to_string(HistoryPolishMode m);

struct HistoryPolishOptions {
  HistoryPolishMode mode = HistoryPolishMode::Auto;
  int max_steps = 10;                // linearised steps; each is kept only if it lowers the max ratio
  double overlap_fraction = 0.1;     // trust region of a step: |δx_k| ≤ this × the sphere's smallest overlap
  // Beds with more polished spheres are not polished (the step is one Ipopt solve of the whole bed:
  // 270 mobile spheres of the polydisperse sample, 1.6 s in all; 1 062, 16-25 s per step and no
  // convergence in six; 2 787, ~1.3 s per Ipopt iteration and 90 iterations without convergence).
  int max_spheres = 600;
  // A polish is a local correction of a state near balance (a DEM's quasi-static stop, ~1e-5): from
  // further away (a carried-over history the load path is still to follow) it is not run.
  double max_start_ratio = 1e-3;
  double wall_fraction = 0.5;        // of ImplicitOptions::max_wall_seconds, when set, at most
  // After a polish that balanced its spheres, the stages that follow (for the spheres it held) may
  // not take the bed above this × the starting ratio (ImplicitOptions::max_ratio_growth's ceiling,
  // tightened); 0 = leave the ceiling as it is.
  double max_ratio_growth = 10;
  friction::HistoryStepOptions step;
};

// The DEM settling (dem_settle.hpp): after a carried-over history whose history polish did not
// balance the spheres on ≥ 3 contacts (a bed above HistoryPolishOptions::max_spheres, a step that
// failed). A first pass moves every active sphere, each one while it is on ≤ 2 contacts under a drag
// (underconstrained_drag_steps), and hands over near balance; the passes after it move the active
// spheres on ≥ 3 contacts, those on fewer fixed, until the static law balances each to
// max(target, polish_ratio), from where the Newton stages go on (a pass can give a sphere a third contact, which the next pass then moves too). Once every sphere
// on ≥ 3 contacts is balanced, the unbalanced ones on ≤ 2 are frozen where they are; if the passes
// do not get there, the bed returns to where they started.
struct SettleOptions {
  int rounds = 3;                     // passes at most (0: off)
  std::int64_t max_steps = 400'000;   // DEM steps per pass, at most
  int check_every = 100;              // DEM steps between balance checks
  int hold_checks = 3;                // successive checks at the pass's goal that end a pass
  // A pass also ends when its max ratio has not fallen 10 % below its best for this many checks: a
  // sphere left creeping on its normal dashpots (on the perturbed cylinder of the tests, at 1.6e-9
  // after 255 000 steps). The window is long because the max ratio of a large bed can stay near its
  // start while its light spheres slide to their places (4 d shell: ~50 000 steps).
  int stall_checks = 1500;
  // > 0: the first pass moves the active spheres on ≤ 2 contacts too, each while it is on ≤ 2
  // contacts under a drag on its translation and rotation of this many DEM steps
  // (dem::DemSystem::set_sphere_drag_time), which vanishes at rest. Fixed, such spheres are pushed
  // into by moving neighbours and end "squeezed" (solver.cpp, settle_passes); free without a drag
  // they roll in their cages and the pass stalls; under a drag they move off their load and stop.
  // 0: they are fixed in every pass.
  double underconstrained_drag_steps = 2000;
  // That first pass hands over: once its best max ratio is below handover_ratio, it ends (stalled)
  // after handover_checks checks without a 10 % gain, and a pass with the spheres on ≤ 2 contacts
  // fixed follows. A sphere that gained a third contact under the drag would otherwise creep at the
  // drag's terminal speed and keep its neighbours unbalanced.
  double handover_ratio = 1e-6;
  int handover_checks = 100;
  // The passes balance the spheres on ≥ 3 contacts to max(polish_ratio, the solve's target), and the
  // Newton stages take the bed from there to the target: near balance, with the spheres on ≤ 2
  // contacts frozen, the consistent Newton step converges in a few iterations where the DEM decays
  // slowly along the bed's soft modes (with `--shell 1.4` on the polydisperse sample, from 1e-7 to
  // 1e-10: 3 Newton iterations in 4 s against ~85 000 DEM steps in ~35 s, to the same state within
  // 1e-9 of the normal forces). Should the Newton
  // stages not converge within polish_outer_iterations outer iterations, the settled state returns
  // and a pass takes it on to the target by the DEM (ImplicitSolver::try_settle_tail). 0: the passes go
  // to the target themselves.
  double polish_ratio = 1e-7;
  int polish_outer_iterations = 3;
  // The DEM's integrator (the hybrid route gives its own; gravity is ImplicitOptions::gravity) and
  // its tangential dashpot, which replaces the integrator's. OffWhileSliding (LIGGGHTS's convention)
  // by default: a sphere on sliding contacts then slides freely to where its cones hold it instead
  // of creeping at its dashpots' terminal speed (docs/routes.md, 'The DEM settling'). The static law
  // is the same with every dashpot convention, so is the state it ends in.
  dem::IntegratorOptions integrator;
  contact::TangentialDashpot tangential_dashpot = contact::TangentialDashpot::OffWhileSliding;
};

struct RattlerOptions {
  RattlerPolicy policy = RattlerPolicy::FreezeUnderconstrained;
  int patience = 40;  // FreezeUnderconstrained: outer iterations of a load step between freeze checks
};

struct ImplicitOptions {
  double target_force_ratio = 1e-10;  // on both force and torque ratios (implicit.hpp)
  // > 0: no stage may leave the bed at a true ratio above max_ratio_growth × the ratio it started
  // from. A stage result above that ceiling is undone: a pseudo-transient step is rejected, a patch
  // round or a polish pass is reverted (and patch rounds end), a lagged outer iteration is reverted
  // and the lagged iteration is not used again (the outer loop goes on with the transient's restarts,
  // then stops as stalled). The hybrid route sets HybridOptions::max_ratio_growth (100): its
  // implicit stage polishes the DEM's state and must not replace it. 0 = off.
  double max_ratio_growth = 0;
  int load_steps = 1;                 // K backward-Euler load steps, gravity ramped g·k/K (≥ 1)
  int max_outer_iterations = 300;     // total over all load steps
  int stall_outer_iterations = 12;    // stop when the true residual has not improved for this many
  double max_wall_seconds = 0;        // wall-time limit of the whole solve (0 = none): checked at every
                                      // pseudo-transient step, outer iteration, Newton and polish step;
                                      // the state reached is returned, not converged, stop_reason
                                      // "wall_time_limit"
  // Polled where the wall-time limit is (a signal handler's flag, a GUI): once it returns true the
  // solve stops as at the limit, stop_reason "interrupted", and the friction stage is not run. It is
  // also given to the friction stage (FrictionOptions::stop_requested) unless that has its own.
  // Not serialised; empty = never.
  std::function<bool()> stop_requested;
  Vec3 gravity = Vec3(0, 0, -9.81);   // [m/s²]
  // Step limits shared by the stages.
  double skin = 0.1;                  // [d] neighbour-search skin; the outer reference is moved when
                                      // any sphere moved skin/4 (pairs cannot form unseen)
  double max_step = 0.02;             // [d] largest translation of a sphere per Newton step
  double max_rotation = 0.05;         // [rad] largest rotation of a sphere per Newton step
  double step_damping = 1.0;          // per-sphere Levenberg–Marquardt damping λ_b = c |g_b| / max_step
                                      // (and |τ_b| / max_rotation) on the diagonal; 0 = pure Newton
  double sliding_tolerance = 1e-6;    // the solver's stick/slip view of a pair, |F_t| ≥ μ F_n (1 − tol),
                                      // for its mechanism checks; the state's `sliding` flag is
                                      // model/slip_threshold.hpp's
  TransientOptions transient;
  LaggedNewtonOptions lagged;
  PolishOptions polish;
  PatchOptions patches;
  HistoryPolishOptions history_polish;
  SettleOptions settle;
  RattlerOptions rattlers;
  FrictionStage friction_stage = FrictionStage::On;
  friction::FrictionOptions friction;
  // Progress: one line per outer iteration on *progress (if set), and/or the callback.
  std::ostream* progress = nullptr;
  std::function<void(const ImplicitProgress&)> on_progress;

  void validate() const;           // throws InputError
  nlohmann::json to_json() const;  // the numeric options (for summary.json), flat keys
};

}  // namespace packrelax::implicit
