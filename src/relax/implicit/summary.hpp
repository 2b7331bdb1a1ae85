#pragma once
// What the implicit route reports: how the solve ended, the stages it went through and why each
// handed over, one record per reference, outer iteration and pseudo-transient pass, and the result.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "friction/friction.hpp"
#include "model/static_state.hpp"
#include "newton/newton.hpp"
#include "relax/implicit/options.hpp"

namespace packrelax::implicit {

// Tangential springs ξ_t per pair (i < j), spring of i's contact point relative to j's [m], in the
// tangent plane; the same quantity as contact::ContactHistory::spring. Carries the DEM history into
// the implicit stage (hybrid) and is returned at the end.
struct TangentialHistory {
  std::map<std::pair<Index, Index>, Vec3> springs;
};

// How stage 1 ended.
enum class StopReason : std::uint8_t {
  Converged = 0,
  MaxOuterIterations = 1,
  Stalled = 2,                    // the true residual stopped improving (stall_outer_iterations)
  NewtonNonFinite = 3,            // the lagged Newton met a non-finite value
  NewtonFactorizationFailed = 4,  // the lagged Newton could not factorise its Hessian
  WallTimeLimit = 5,              // max_wall_seconds
  Interrupted = 6,                // stop_requested
};
const char* to_string(StopReason r);  // "converged", "max_outer_iterations", "stalled", "newton_failed: ...", ...

// What happened to stage 2 (Ipopt).
enum class FrictionStageStatus : std::uint8_t {
  Off = 0,
  Run = 1,
  SkippedNotConverged = 2,  // FrictionStage::On and stage 1 did not converge
  SkippedInterrupted = 3,   // a stop was requested
};

// The stages of stage 1 (implicit.hpp): what the solver was doing over a stretch of the solve.
enum class Stage : std::uint8_t {
  Patch = 0,      // a local patch round (a nested solve of the spheres holding the residual)
  Transient = 1,  // a pseudo-transient pass
  Lagged = 2,     // lagged Newton outer iterations
  Polish = 3,     // consistent Newton polish passes
  HistoryPolish = 4,  // the history polish (history_polish.hpp)
  Settle = 5,         // a DEM settling pass (dem_settle.hpp)
};
const char* to_string(Stage s);

// Why a stage started or ended. A stage ends with the event that starts the next one.
enum class StageEvent : std::uint8_t {
  Start = 0,                // the solve begins
  Patched = 1,              // a patch round was adopted
  TransientSwitch = 2,      // the transient reached its switch ratio
  TransientStalled = 3,     // the transient's best ratio stopped falling
  TransientMaxSteps = 4,    // the transient used its steps
  NoActiveSpheres = 5,      // nothing left to move
  BelowStartRatio = 6,      // lagged → polish: the residual is below polish.start_ratio
  SlowContraction = 7,      // lagged → polish: two outer iterations contracted by less than polish.contraction
  NotImproving = 8,         // lagged → polish: the residual stopped improving
  PolishStalled = 9,        // a polish pass gained < 10 % in 4 steps (→ a patch round)
  PolishFailed = 10,        // a polish pass did not halve the residual (→ a patch round, or lagged)
  OuterLoopStuck = 11,      // the outer loop stopped improving (→ a transient restart)
  Froze = 12,               // unbalanced spheres on few contacts were frozen
  LoadStep = 13,            // a load step ended, the next begins
  Converged = 14,           // the solve ends (these mirror StopReason)
  MaxOuterIterations = 15,
  Stalled = 16,
  NewtonFailed = 17,
  WallTimeLimit = 18,
  Interrupted = 19,
  AboveCeiling = 20,        // a lagged iteration left the bed above ImplicitOptions::max_ratio_growth (undone)
  HistoryPolished = 21,     // the history polish ended
  Settled = 22,             // a DEM settling pass ended
};
const char* to_string(StageEvent e);

// One stretch of the solve in one stage.
struct StageRecord {
  Stage stage = Stage::Lagged;
  StageEvent started = StageEvent::Start, ended = StageEvent::Start;
  int iterations = 0;       // patch: the nested solve's outer iterations; transient: accepted steps;
                            // lagged: outer iterations; polish: consistent Newton steps
  double residual_in = 0;   // true max force-or-torque ratio where the stage began
  double residual_out = 0;  // ... where it ended (where the next stage began)
  double seconds = 0;
};

// How a pseudo-transient pass ended.
enum class TransientEnd : std::uint8_t { Switch, Stalled, MaxSteps, NoActiveSpheres, WallTimeLimit, Interrupted };
const char* to_string(TransientEnd e);  // "switch", "stalled", "max_transient_steps", ...

// How a consistent polish pass ended.
enum class PolishEnd : std::uint8_t {
  Target,               // the pass reached the target
  MaxIterations,        // polish.max_iterations steps
  Rebuild,              // a sphere moved skin/4: the pair list is rebuilt by the next outer iteration
  Stalled,              // with patches: no 10 % gain in 4 steps
  LineSearchFailed,
  FactorizationFailed,
  NonFiniteStep,
  NoActiveSpheres,
  WallTimeLimit,
  Interrupted,
};
const char* to_string(PolishEnd e);  // "target", "max_polish_iterations", "rebuild", ...

// One reference at which the true residual was evaluated (every accepted pseudo-transient step and
// every outer iteration, with the start).
struct ResidualPoint {
  double ratio = 0;    // true max force-or-torque ratio
  double seconds = 0;  // elapsed wall time
};

// One outer iteration that took a step: a lagged Newton solve or a consistent polish pass.
struct OuterStep {
  Stage stage = Stage::Lagged;  // Lagged or Polish
  double lag_relaxation = 0;    // ω of the lagged overlaps (0: a polish pass)
  newton::Termination newton = newton::Termination::Converged;  // lagged: how the inner Newton ended
  PolishEnd polish = PolishEnd::Target;                         // polish: how the pass ended
  std::vector<double> residuals;  // lagged: the inner Newton's residuals; polish: the true ratio after
                                  // every accepted step
  std::string termination() const;  // newton's, or "consistent: <polish end>"
};

struct TransientPass {
  TransientEnd end = TransientEnd::MaxSteps;
  int steps = 0, rejections = 0;
  double residual_in = 0, residual_out = 0;
};

// How the history polish ended (HistoryPolishOptions).
enum class HistoryPolishEnd : std::uint8_t {
  Target = 0,      // the polished spheres are at the target ratio
  NoGain = 1,      // a step did not lower their max ratio (undone)
  StepFailed = 2,  // Ipopt did not solve a step
  MaxSteps = 3,    // max_steps steps, not at the target
  Stopped = 4,     // a stop request or the wall-time limit
  TooLarge = 5,    // more polished spheres than HistoryPolishOptions::max_spheres: not run
  FarFromBalance = 6,  // their max ratio above HistoryPolishOptions::max_start_ratio: not run
};
const char* to_string(HistoryPolishEnd e);

// The history polish (relax/implicit/history_polish.hpp), when it ran.
struct HistoryPolishSummary {
  bool ran = false;
  int runs = 0;                                    // 2 when it ran again after a DEM settling
  HistoryPolishEnd end = HistoryPolishEnd::MaxSteps;
  int steps = 0, solver_iterations = 0;            // steps kept; solver iterations of every step tried
  std::vector<std::string> step_status;            // the solver's status of each step tried
  double seconds = 0;
  std::size_t polished = 0, held = 0;              // mobile spheres polished / held (history_polish.hpp)
  double ratio_in = 0, ratio_out = 0;              // max force-or-torque ratio over the polished spheres
  std::size_t contacts_in = 0, contacts_out = 0, contacts_common = 0;
  double max_displacement = 0;                     // [d]
  double mean_normal_change = 0;                   // Σ|ΔF_n| / Σ F_n over the common contacts
  double mean_tangential_change = 0;               // Σ|ΔF_t| / Σ F_n over the common contacts
};

// The DEM settling (SettleOptions, dem_settle.hpp), when it ran.
struct SettleSummary {
  bool ran = false;
  bool balanced = false;          // every active sphere on ≥ 3 contacts at goal_ratio, none squeezed
  std::string end;                // how the last pass ended (dem_settle.hpp)
  int passes = 0;
  bool free_pass = false;         // the first pass moved the spheres on ≤ 2 contacts too
  std::int64_t steps = 0;         // DEM steps of all passes
  std::size_t spheres = 0;        // moved in the first pass
  std::size_t frozen = 0;         // unbalanced spheres on ≤ 2 contacts frozen after the passes
  std::size_t squeezed = 0;       // spheres on ≤ 2 contacts above the tightened ceiling after the last pass
  double ratio_in = 0, ratio_out = 0;  // max force-or-torque ratio over the active spheres on ≥ 3 contacts
  double goal_ratio = 0;          // what the passes balanced to: max(target, SettleOptions::polish_ratio)
  bool tail = false;              // the Newton stages did not finish, and a pass took the bed to the target
  std::int64_t tail_steps = 0;
  double max_displacement = 0;    // [d], over all passes
  // The contact network before the passes and after them (and the history polish after them):
  // contacts, those in both, and Σ|ΔF_n| / Σ F_n over those in both.
  std::size_t contacts_in = 0, contacts_out = 0, contacts_common = 0;
  double mean_normal_change = 0;
  double seconds = 0;
};

struct ImplicitSummary {
  bool converged = false;
  StopReason stop_reason = StopReason::MaxOuterIterations;
  std::string message;
  int outer_iterations = 0, newton_iterations = 0, factorizations = 0, symbolic_analyses = 0;
  int shifted_factorizations = 0, neighbor_rebuilds = 0, load_steps = 1;
  std::vector<int> outer_iterations_per_load_step;
  std::vector<StageRecord> stages;            // the stages in the order they ran
  std::vector<ResidualPoint> residual_history;
  std::vector<OuterStep> outer_steps;
  double max_force_ratio = 0, mean_force_ratio = 0, max_torque_ratio = 0;
  std::size_t n_mobile = 0, n_fixed = 0, n_contacts = 0, n_sliding = 0;
  double z_mean = 0, sliding_fraction = 0;
  std::vector<Index> frozen_rattlers;         // frozen at the end (isolated: no partner in reach)
  std::vector<Index> frozen_few_contacts;     // frozen: unbalanced on ≤ 2 contacts (FreezeUnderconstrained)
  std::vector<Index> underconstrained;        // active mobile spheres with < 2 contacts at the end
  double seconds_stage1 = 0, seconds_stage2 = 0, seconds_newton = 0, seconds_neighbors = 0, seconds_total = 0;
  double seconds_factorize = 0, seconds_residual = 0;
  // Consistent polish.
  int polish_passes = 0, polish_iterations = 0, polish_factorizations = 0, failed_polish_passes = 0;
  int polish_branch_changes = 0;              // ActiveSet: pairs whose stick/slip branch changed between steps
  int polish_krylov_iterations = 0;           // GMRES iterations of the polish (polish.krylov_iterations > 0)
  double seconds_polish = 0;
  // Local patches.
  int patch_rounds = 0, patch_spheres = 0;    // patches solved, and their mobile spheres in all
  double seconds_patches = 0;
  HistoryPolishSummary history_polish;
  SettleSummary settle;
  // ImplicitOptions::max_ratio_growth: the ceiling, and the stages undone for leaving the bed above it
  // (patch rounds, polish passes, lagged outer iterations; rejected pseudo-transient steps are
  // counted with the other rejections).
  double ratio_ceiling = 0;                   // 0: off
  int reverted_stages = 0;
  // Pseudo-transient continuation (every accepted step is also in residual_history).
  bool transient_used = false;
  int transient_steps = 0, transient_rejections = 0, transient_factorizations = 0, transient_krylov_iterations = 0;
  int transient_restarts = 0;                 // passes resumed after the outer loop stalled
  std::vector<TransientPass> transient_passes;
  double seconds_transient = 0;
  // Where the final residual sits: the active mobile spheres with the largest imbalance (≤ 5).
  struct ResidualSphere {
    Index index = 0;
    std::int64_t id = 0;
    double force_ratio = 0, torque_ratio = 0;
    int contacts = 0, sliding = 0;
  };
  std::vector<ResidualSphere> worst_spheres;
  double force_scale = 0, length_scale = 0;   // F0 = m g [N], d [m]
  FrictionStageStatus friction_stage = FrictionStageStatus::Off;
  // "off", "run", "skipped: <why>" (summary.json's friction_stage.status).
  std::string friction_stage_text() const;
};

struct ImplicitResult {
  StaticState state;
  ImplicitSummary summary;
  TangentialHistory history;
  std::optional<friction::FrictionResult> friction;  // stage 2, when run
  ImplicitOptions options;                            // as used (progress sinks not serialised)
  // route, converged, stop_reason, message, iterations{...}, residual{...}, residual_history,
  // residual_seconds, stages, n_mobile, n_fixed, n_contacts, z_mean, sliding_fraction (Newton,
  // = q_newton), q {newton, ipopt}, rattlers{...}, seconds{...}, scales, options, material,
  // friction_stage{...}, and the per-stage blocks.
  nlohmann::json summary_json() const;
};

}  // namespace packrelax::implicit
