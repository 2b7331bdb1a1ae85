#pragma once
// The implicit route: stage 1 (pseudo-transient continuation from the input with friction, then the
// lagged sparse Newton on the incremental potential and the consistent Newton polish) + stage 2 (Ipopt
// friction-constrained forces at the stage-1 geometry).
//
// Stage 1 is a sequence of backward-Euler LOAD STEPS (ImplicitOptions::load_steps; gravity is
// ramped linearly, g·k/K, k = 1..K; K = 1 by default: the whole load, including the unbalance of the
// initial overlaps, in one step). Within load step k the tangential history is frozen at its
// step-start value ξ_t^(k−1) (at the step-start geometry X^(k−1)); the force law at any trial
// geometry X is the DEM kernel itself, contact::hertz_mindlin_step with dt = 1 and "velocities" =
// the displacements and rotations since the step start (times the fraction of the step during
// which the pair was in contact, for a pair that closes during the step: its history starts at
// touch). That is exactly one implicit DEM step of the quasi-static loading path: the spring is
// projected into the current tangent plane, incremented by the tangential relative displacement
// of the contact points, and capped at μ k_n ξ^{3/2}. The history is COMMITTED only at the
// converged end of the step. (The previous version committed capped springs at every unconverged
// outer reference, which made the result depend on the lagging path: contacts slipped at a wrong
// N̄, then unloaded into stick. Now the iteration path leaves no trace in the result.)
//
// Solving one load step. Unknowns per active mobile sphere: translation u and rotation vector θ
// from the current outer reference X_ref, scaled (u by d; energy by F0 d with F0 = m g; gradients
// are forces in units of m g and torques in units of m g d). One outer (lagging) iteration
// minimises
//
//   Π(u, θ) = Σ_c (2/5) k_n ξ_c^{5/2}  +  Σ_c ψ_c(s_c(u, θ))  −  Σ_i λ_k m g·u_i
//
// with the exact (nonlinear) Hertz overlap, and the Coulomb-capped Mindlin spring as the lagged
// Huber potential of src/contact: N̄ = k_n ξ̄^{3/2}, k̄_t = k_t ξ̄^{1/2}, n̄ and lever arms taken at
// X_ref, and s̄₀ = the UNCAPPED trial spring of the kernel at X_ref (history of the step start plus
// the tangential displacement since). ∇ψ at u = θ = 0 is then exactly the kernel's capped force, so
// the outer iteration is a Picard–Newton fixed point on (N̄, k̄_t, n̄): each inner Newton solve is
// inexact (tolerance inner_relative_tolerance × the true residual), the lag is refreshed after it,
// and at the fixed point the kernel's forces are balanced. Hertz blocks are PSD-projected, Huber
// blocks are PSD by construction; every pair of the candidate list contributes a (possibly zero)
// block, so the sparsity pattern — and CHOLMOD's symbolic analysis (newton::Workspace) — is reused
// until the candidate list changes. Convergence is decided on the TRUE residual, the kernel's
// forces at X_ref:
//
//   max_i |Σ_c F_c + m g| / ⟨|F_c|⟩  ≤  target_force_ratio   and   max_i |Σ_c τ_c| / (R ⟨|F_c|⟩) ≤ target.
//
// Consistent Newton polish (ImplicitOptions::polish, default Auto). With friction the lagged
// iteration converges only linearly and stalls: at a sliding contact the lagged Huber force is
// μN̄ ŝ with N̄ of the previous outer iteration, and the fixed point couples through ∂N/∂ξ, which the
// symmetric Hessian of a potential cannot carry (Coulomb friction is non-associated). Once the
// lagged residual contracts by less than polish_contraction per outer iteration twice in a row,
// stops improving, or is below polish_start_ratio (1e-3: a hybrid start goes straight to it), each
// outer iteration is instead a pass of Newton's method on the residual of the static law itself,
//   R(u, θ) = Σ_c kernel force/torque (contact::static_pair_force, the convergence check's law) + λ m g,
// with its exact non-symmetric Jacobian (contact::static_pair_jacobian: Hertz, the spring re-projected
// on the current tangent plane, the Coulomb cap μ k_n ξ^{3/2} with its dependence on the current
// overlap and on the spring direction, frac of closing pairs), factorised by UMFPACK (Eigen::SparseLU
// when UMFPACK is not found). Scaled rows (force/F0, torque/(F0 R)) and unknowns (u/d, θ); the same
// per-sphere Levenberg–Marquardt damping as the lagged Newton (vanishing with the residual, so the
// local rate stays quadratic) plus a 1e-12 relative diagonal floor for exactly free modes; the same
// per-sphere step limits; backtracking Armijo line search on ½‖R‖², with a watchdog of
// polish_watchdog_steps full steps past a failed line search (kinks of the law: stick/slip, onset).
// A pass ends at the target, after max_polish_iterations steps, when a sphere has moved skin/4 (the
// pair list is rebuilt by the next outer iteration), or when the line search fails; a pass that does
// not halve the residual hands back to the lagged iteration (which makes the large moves robustly)
// for polish_cooldown outer iterations, with fresh lagged overlaps.
//
// Load path from the input: pseudo-transient continuation (ImplicitOptions::pseudo_transient; Auto =
// on with friction when no history is carried over and load_steps = 1). With friction the one-step
// path above (the whole relaxation as ONE backward-Euler step, history frozen at the input) is a bad
// problem: the tangential displacement since the input (~10⁻³ d) is ~10³ times the Coulomb slip
// distance μN/k_t (~10⁻⁶ d at gravity-level forces), so about half the contacts of its solution slide
// (the DEM ends with < 1 %), every sphere whose contacts slide is a near-mechanism (no tangential
// stiffness along the slip, μN/|s| across it), and the iteration cycles through stick/slip flips and
// contact changes without converging (measured: 6.6e-4 on the shipped tomography bed, 2.8e-2 on the
// relax suite's case, and 4e-12 on the test cylinder only after freezing 5 spheres that were left
// unbalanced at 1.5e-3). Instead the route first follows an overdamped quasi-static path, as the DEM
// does but with implicit steps: each step is one consistent Newton step on the static law with a
// per-sphere drag, (K + D) δ = R (K = −∂R/∂z from contact::static_pair_jacobian, history committed at
// the step start), then the kernel is evaluated at the new geometry and its capped springs are
// COMMITTED exactly as a DEM step stores them — the history is measured from the starting geometry
// along this path. A step that makes ‖R‖₂ grow more than transient_reject_growth is discarded without a
// trace. The drag of each sphere follows its own residual (switched evolution relaxation), and drops
// faster (transient_creep_factor) while the sphere's residual does not fall — a sphere rolling or sliding
// towards its next contact accelerates instead of creeping under the drag. The linear systems are solved
// by GMRES preconditioned with the LU of an earlier step (newton/linear.hpp), refactorised when that
// is not enough. At transient_switch_ratio (1e-4, where the hybrid route hands over from the DEM) the
// outer loop below takes over with the history frozen there, and its consistent polish converges
// quadratically; if the outer loop stops improving, the transient resumes from where it is
// (transient_restarts) before any sphere is frozen — with friction also after a carried-over history
// (hybrid), whose outer loop used to freeze the few spheres it could not balance. Measured (2-core machine, μ = 0.28): the shipped
// tomography bed (155 mobile, 460 contacts) 7e-12 in ~1.5 s, the suite case (334 mobile) 8e-12 in
// ~5 s, every mobile sphere balanced, none frozen. The path is not monotone (a Newton step from below
// overshoots the convex Hertz law and comes back, unloading springs into stick), so closed forms of a
// monotone loading path (tests/relax/test_implicit.cpp) are checked with PseudoTransient::Off.
//
// Local patches (ImplicitOptions::patch_fraction; on in the hybrid route). Near balance the residual
// of a large bed sits on a few spheres, mostly on ≤ 3 contacts or sliding ones (10 000-sphere sample
// at the DEM's 1.1e-4: 24 of 2 836 above 1e-6, the bulk below 1e-7). For them the Newton model holds
// only over lengths of the Coulomb slip distance |s| ≈ μ k_n ξ / k_t (or the overlap of a weakly
// loaded contact), ~1e-6 d, while their Newton steps are 1e-3–1e-2 d: a global step must be cut to
// α ~ 1e-4 and the polish makes no progress. A patch round relaxes those spheres (above
// patch_fraction × the current max), with every active sphere within patch_radius, by a nested
// relax_implicit with everything else fixed and the committed history carried in; their positions
// and the springs of their pairs are adopted, and the polish resumes on the whole bed. Rounds run
// before the outer loop and whenever a polish pass stalls (no 10 % gain in 4 steps) or fails, at most
// patch_rounds, never on more than half of the active spheres. The patch's neighbours end up less
// balanced than before (5e-4 after the first patch on that bed), but the polish now converges from
// there: 1.7e-11 after 2 patches and 13 polish steps. From an earlier DEM switch (≥ 3e-4) the patch
// covers 700 spheres and leaves the bed at 1e-1: the patches do not replace the DEM's transient.
//
// Round-off floor: overlaps are differences of O(d) centre distances, so ξ carries an absolute error
// ≈ ε · |x|; the relative force error is ≈ (3/2) ε |x| / ξ. Positions are therefore handled relative
// to the centroid of the packing. For acrylic beads at 1 g (ξ/d ~ 1e-5) the floor is ~1e-11·(|x|/d):
// 1e-10 is reachable, the DESIGN.md "1e-12" is not, in general, representable in double precision.
//
// Rattlers.
//  * A mobile sphere without any partner within 2R + skin is frozen for that outer iteration (it
//    would otherwise fall for ever), excluded from the residual, and reported (frozen_rattlers).
//  * RattlerPolicy::FreezeUnderconstrained (default) additionally freezes, once the residual has
//    stopped improving (or after rattler_patience outer iterations without convergence), every
//    mobile sphere with at most two force-carrying contacts, or with three that all slide, whose
//    own imbalance is above target: a sphere on one or two contacts that cannot be balanced there
//    (it rolls off, slowly, through a cage), or on three sliding ones (a mechanism: its tangential
//    forces are fixed at μN along the slip, it keeps sliding until its contact set changes), would
//    otherwise dominate the residual and the iteration count. "Stopped improving" = no 0.1 % gain
//    for stall_outer_iterations/2 outer iterations, or no 10 % gain for as many. Frozen spheres keep
//    their position, are excluded from the residual (like the fixed spheres, they may carry a net
//    force) and are listed in frozen_few_contacts. Nothing is frozen silently.
//  * Spheres with fewer than two force-carrying contacts at the end are listed (underconstrained).
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "friction/friction.hpp"
#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/static_state.hpp"
#include "newton/newton.hpp"

namespace packrelax::implicit {

// Tangential springs ξ_t per pair (i < j), spring of i's contact point relative to j's [m], in the
// tangent plane; the same quantity as contact::ContactHistory::spring. Used to carry the DEM
// history into the implicit stage (hybrid) and returned at the end.
struct TangentialHistory {
  std::map<std::pair<Index, Index>, Vec3> springs;
};

enum class RattlerPolicy : std::uint8_t {
  FreezeIsolated = 0,          // freeze mobile spheres with no partner in reach; report them
  Error = 1,                   // throw InputError naming the first such sphere
  FreezeUnderconstrained = 2,  // FreezeIsolated + freeze unbalanced spheres on ≤ 2 contacts (header)
};
const char* to_string(RattlerPolicy p);

// One progress report per outer iteration (after the true residual is evaluated).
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

enum class FrictionStage : std::uint8_t {
  Off = 0,
  On = 1,      // run stage 2 when stage 1 converged (else skipped and reported: an unbalanced
               // geometry gives Ipopt nothing to certify and can cost it its whole iteration budget)
  Always = 2,  // run stage 2 whatever stage 1 did
};

// How the lagged overlap ξ̄ (hence N̄, k̄_t) follows the geometry between outer iterations.
enum class LagRelaxation : std::uint8_t {
  None = 0,    // ξ̄ = ξ(X_ref): plain Picard (oscillates on packings: Coulomb is non-associated)
  Fixed = 1,   // ξ̄ ← ξ̄ + ω (ξ − ξ̄), ω = lag_relaxation
  Aitken = 2,  // ω adapted by Aitken's Δ² (Irons–Tuck) on the residual vector ξ − ξ̄ (default)
};

// The consistent Newton polish (see contact/static_law.hpp and the header comment of implicit.cpp).
enum class ConsistentPolish : std::uint8_t {
  Off = 0,   // lagged outer iterations only
  Auto = 1,  // switch to the consistent Newton once the lagged iteration converges slowly (default)
};

// How the consistent polish treats the stick/slip kink of the Coulomb cap (see implicit.cpp).
// ActiveSet makes each step's line search minimise a smooth ‖R‖² (the branches are those of the
// kernel at the iterate; contact::static_pair_force_on), updated after every accepted step. Measured
// (tests/relax/test_frictional_bed.cpp, disabled cases included): the hybrid switching at 3e-4 on
// the shipped cylinder 28 polish steps instead of 126; every other converging case unchanged; the
// one-step path (PseudoTransient::Off) from the input on the same bed stalls at 1.3e-3 where Kernel
// converges. On the 10 000-sphere bed neither makes progress (README, Performance): not the kink but
// the slip distance |s| ≈ μ k_n ξ / k_t limits the Newton model there. Hence not the default.
enum class PolishBranches : std::uint8_t {
  Kernel = 0,     // the kernel decides stick/slip at every evaluation, line-search trials included (default)
  ActiveSet = 1,  // the branch of every pair is fixed during a step and updated after it
};
const char* to_string(PolishBranches b);

// The load path from the input (see the header comment): pseudo-transient continuation before the
// outer loop, or the outer loop straight from the input.
enum class PseudoTransient : std::uint8_t {
  Off = 0,   // the outer loop from the input: one backward-Euler step per load step; no restarts
  On = 1,    // pseudo-transient continuation to transient_switch_ratio, then the outer loop (load_steps = 1)
  Auto = 2,  // with μ > 0 and load_steps == 1: On without a carried-over history, restarts only with
             // one (hybrid); else Off (default)
};

struct ImplicitOptions {
  double target_force_ratio = 1e-10;  // on both force and torque ratios (see header)
  int load_steps = 1;                 // K backward-Euler load steps, gravity ramped g·k/K (≥ 1)
  double load_step_tolerance = 0;     // force ratio ending an intermediate load step (0 = target)
  int max_outer_iterations = 300;     // total over all load steps
  double max_wall_seconds = 0;        // wall-time limit of the whole solve (0 = none): checked at every
                                      // pseudo-transient step, outer iteration, Newton and polish step;
                                      // the state reached is returned, not converged, stop_reason
                                      // "wall_time_limit"
  // Polled where the wall-time limit is (a signal handler's flag, a GUI): once it returns true the
  // solve stops as at the limit, stop_reason "interrupted", and the friction stage is not run. It is
  // also given to the friction stage (FrictionOptions::stop_requested) unless that has its own.
  // Not serialised; empty = never.
  std::function<bool()> stop_requested;
  int max_newton_iterations = 100;    // per outer iteration
  newton::NewtonOptions newton;       // residual_tolerance is set per outer iteration (inexact outer loop)
  double inner_relative_tolerance = 0.1;  // inner tol = max(0.1 target, this × current true residual)
  double skin = 0.1;                  // [d] neighbour-search skin; the outer reference is moved when
                                      // any sphere moved skin/4 (pairs cannot form unseen)
  double max_step = 0.02;             // [d] largest translation of a sphere per Newton step
  double max_rotation = 0.05;         // [rad] largest rotation of a sphere per Newton step
  LagRelaxation lag_relaxation_mode = LagRelaxation::Aitken;
  double lag_relaxation = 0.5;        // ω (Fixed), and the starting ω (Aitken); in (0, 1]
  double lag_relaxation_min = 0.02;   // Aitken: lower clamp of ω
  double step_damping = 1.0;          // per-sphere Levenberg–Marquardt damping λ_b = c |g_b| / max_step
                                      // (and |τ_b| / max_rotation) on the diagonal; 0 = pure Newton
  int stall_outer_iterations = 12;    // stop when the true residual has not improved for this many
  Vec3 gravity = Vec3(0, 0, -9.81);   // [m/s²]
  RattlerPolicy rattlers = RattlerPolicy::FreezeUnderconstrained;
  int rattler_patience = 40;          // FreezeUnderconstrained: outer iterations before freezing
  // Consistent Newton polish: Newton on the force-and-torque residual of the static law (the kernel),
  // with its exact non-symmetric Jacobian (sparse LU), a backtracking line search on ‖R‖² and the
  // same per-sphere step limits. Entered when the lagged residual contracts by less than
  // polish_contraction per outer iteration twice in a row, when it stops improving, or when it is
  // below polish_start_ratio; left (for polish_cooldown lagged iterations) when a polish pass fails
  // to halve the residual.
  ConsistentPolish polish = ConsistentPolish::Auto;
  double polish_contraction = 0.5;
  double polish_start_ratio = 1e-3;
  int max_polish_iterations = 40;     // consistent Newton steps per outer iteration
  int polish_cooldown = 4;
  int polish_watchdog_steps = 3;      // full steps tried past a failed line search (0 = none)
  double polish_max_ratio = 1e300;    // never polish above this residual (default: no limit)
  PolishBranches polish_branches = PolishBranches::Kernel;
  int polish_krylov_iterations = 0;      // > 0: GMRES on a stale LU (newton/linear.hpp) before refactorising
  double polish_krylov_tolerance = 1e-4;  // its relative residual (inexact Newton forcing term)
  // Local patches (with friction; 0 = off): the active spheres whose force or torque ratio exceeds
  // patch_fraction × the current max, with every active sphere within patch_radius [d] of them, are
  // relaxed by a nested implicit solve with everything else held fixed (the history carried in):
  // once before the outer loop, and whenever a polish pass stalls (no 10 % gain in 4 steps) or
  // fails; at most patch_rounds rounds in all.
  double patch_fraction = 0;
  double patch_radius = 1.5;
  int patch_rounds = 10;
  // Pseudo-transient continuation (the load path from the input, see the header comment).
  PseudoTransient pseudo_transient = PseudoTransient::Auto;
  double transient_switch_ratio = 1e-4;  // hand over to the outer loop at this true force-or-torque ratio
  int max_transient_steps = 2000;        // attempted steps per transient pass (accepted + rejected)
  int transient_stall_steps = 400;       // end a pass when the best ratio has not fallen 10 % in this many
  double transient_initial_drag = 1.0;   // σ₀: drag / median translational stiffness at the input
  double transient_max_step = 0.01;      // [d] largest translation of a sphere per step (≤ skin/4)
  double transient_reject_growth = 2.0;  // discard a step that multiplies ‖R‖₂ by more than this (> 1)
  double transient_creep_factor = 0.3;   // drag factor of a sphere whose residual fell by < 10 % (0, 1)
  double transient_krylov_tolerance = 1e-4;  // GMRES on the stale LU: relative residual of a step
  int transient_krylov_iterations = 10;      // GMRES iterations before the Jacobian is refactorised
  double transient_overshoot = 0;        // discard a step after which a sphere's net force points back
                                         // against its previous one by more than this fraction (0 = off)
  int transient_restarts = 2;            // transient passes resumed when the outer loop stops improving
  FrictionStage friction_stage = FrictionStage::On;
  friction::FrictionOptions friction;
  double sliding_tolerance = 1e-6;    // Newton sliding flag: |F_t| ≥ μ F_n (1 − tol)
  // Progress: one line per outer iteration on *progress (if set), and/or the callback.
  std::ostream* progress = nullptr;
  std::function<void(const ImplicitProgress&)> on_progress;

  void validate() const;  // throws InputError
  nlohmann::json to_json() const;  // the numeric options (for summary.json)
};

struct ImplicitSummary {
  bool converged = false;
  std::string stop_reason;  // "converged", "max_outer_iterations", "stalled", "newton_failed: ..."
  std::string message;
  int outer_iterations = 0, newton_iterations = 0, factorizations = 0, symbolic_analyses = 0;
  int shifted_factorizations = 0, neighbor_rebuilds = 0, load_steps = 1;
  std::vector<int> outer_iterations_per_load_step;
  std::vector<double> residual_history;         // true max force-or-torque ratio at every reference
  std::vector<double> newton_residual_history;  // all inner residuals, concatenated
  std::vector<std::string> newton_terminations; // per outer iteration
  double max_force_ratio = 0, mean_force_ratio = 0, max_torque_ratio = 0;
  std::size_t n_mobile = 0, n_fixed = 0, n_contacts = 0, n_sliding = 0;
  double z_mean = 0, sliding_fraction = 0;
  std::vector<Index> frozen_rattlers;           // frozen at the end (isolated: no partner in reach)
  std::vector<Index> frozen_few_contacts;       // frozen: unbalanced on ≤ 2 contacts (FreezeUnderconstrained)
  std::vector<Index> underconstrained;          // active mobile spheres with < 2 contacts at the end
  double seconds_stage1 = 0, seconds_stage2 = 0, seconds_newton = 0, seconds_neighbors = 0, seconds_total = 0;
  double seconds_factorize = 0, seconds_residual = 0;
  std::vector<double> residual_seconds;         // elapsed wall time at every residual_history entry
  std::vector<double> lag_relaxation_history;   // ω used at every outer iteration (0: consistent polish)
  int polish_passes = 0, polish_iterations = 0, polish_factorizations = 0, failed_polish_passes = 0;
  int polish_branch_changes = 0;
  int polish_krylov_iterations = 0;             // GMRES iterations of the polish (polish_krylov_iterations > 0)
  int patch_rounds = 0, patch_spheres = 0;      // local patches solved, and their mobile spheres in all
  double seconds_patches = 0;                // ActiveSet: pairs whose stick/slip branch changed between steps
  std::vector<double> polish_residual_history;  // true ratio after every accepted consistent step
  std::vector<std::string> polish_terminations; // per polish pass
  double seconds_polish = 0;
  // Pseudo-transient continuation (every accepted step is also in residual_history).
  bool transient_used = false;
  int transient_steps = 0, transient_rejections = 0, transient_factorizations = 0, transient_krylov_iterations = 0;
  int transient_restarts = 0;                   // passes resumed after the outer loop stalled
  int transient_overshoots = 0;                 // of the rejected steps: discarded as overshoots
  std::vector<std::string> transient_terminations;  // per pass: "switch", "stalled", "max_transient_steps"
  double seconds_transient = 0;
  // Where the final residual sits: the active mobile spheres with the largest imbalance (≤ 5).
  struct ResidualSphere {
    Index index = 0;
    std::int64_t id = 0;
    double force_ratio = 0, torque_ratio = 0;
    int contacts = 0, sliding = 0;
  };
  std::vector<ResidualSphere> worst_spheres;
  double force_scale = 0, length_scale = 0;     // F0 = m g [N], d [m]
  std::string friction_stage;                   // "off", "run", or "skipped: <why>"
};

struct ImplicitResult {
  StaticState state;
  ImplicitSummary summary;
  TangentialHistory history;
  std::optional<friction::FrictionResult> friction;  // stage 2, when run
  ImplicitOptions options;                            // as used (progress sinks not serialised)
  // Everything above with the names of issues 3/4: route, converged, stop_reason, message,
  // iterations{...}, residual{max_force_ratio, mean_force_ratio, max_torque_ratio}, residual_history,
  // residual_seconds, n_mobile, n_fixed, n_contacts, z_mean, sliding_fraction (Newton, = q_newton),
  // q {newton, ipopt}, rattlers{...}, seconds{...}, scales, options, material, friction_stage{...}.
  nlohmann::json summary_json() const;
};

// Stage 2's problem at a finished state (a route's result, or a run directory read back): the program
// the routes solve after stage 1 — centres relative to their centroid (round-off), torque length d,
// mobile spheres balanced in force and torque, the state's contacts with their recorded forces as the
// warm start. Throws InputError when a listed contact does not overlap at the state's geometry.
friction::FrictionProblem friction_problem_at(const StaticState& state);

// Runs stage 1 (and stage 2 when enabled) from the packing's centres; every sphere gets the
// nominal diameter (packing.nominal_diameter, or material.bead_diameter when 0). The packing must
// have its mobility selected. Throws InputError for invalid input/options; solver outcomes are
// reported in the summary (never an unconverged state marked converged).
ImplicitResult relax_implicit(const Packing& packing, const Material& material, const ImplicitOptions& options = {},
                              const TangentialHistory* carry_over = nullptr);

}  // namespace packrelax::implicit
