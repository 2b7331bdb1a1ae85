#pragma once
// The hybrid route: the DEM (explicit route) carries the packing through the transient — contacts
// made and lost, slip — until its unbalanced-force ratio reaches `switch_ratio`; the implicit
// stages then start from the DEM geometry with the DEM's Mindlin springs as the tangential history
// and take the state to the implicit target (round-off floor). This is the "polish after DEM" use
// of the implicit route.
//
// The switch defaults to the explicit route's own quasi-static stop (1e-4). The implicit stage's
// consistent Newton polish (contact/static_law.hpp) also converges from earlier switches (1e-3 and
// 3e-4 on the perturbed shipped cylinder), but far more slowly: the later switch is the cheaper and
// the better tested one.
#include <cstdint>

#include <nlohmann/json.hpp>

#include "relax/implicit/implicit.hpp"
#include "relax/explicit/explicit_relax.hpp"

namespace packrelax::relax {

struct HybridOptions {
  ExplicitOptions dem;                 // dem.stop.max_force_ratio is replaced by switch_ratio
  implicit::ImplicitOptions implicit;
  double switch_ratio = 1e-4;          // DEM until max|F_i + m g| / ⟨|F_c|⟩ ≤ this (or its step limit)
  int switch_hold_checks = 10;         // ... at this many successive DEM checks (dem.stop.check_every
                                       // steps apart): a single check below the switch can be a balanced
                                       // instant of a bed still moving, whose velocities the implicit
                                       // stage does not see
  double patch_fraction = 0.01;        // the implicit stage's local patches (implicit.patches.fraction,
                                       // which this replaces; 0 = off): the few spheres holding the DEM's
                                       // residual are relaxed in their neighbourhood before the polish
  int polish_krylov_iterations = 20;   // the implicit stage's polish: GMRES on a stale LU
                                       // (implicit.polish.krylov_iterations, which this replaces; 0 = an LU
                                       // every step): on large beds a few Krylov iterations replace most
                                       // factorisations of the polish
  // The implicit stage's ImplicitOptions::max_ratio_growth: no stage of it may take the bed above
  // this × the DEM's ratio (a stage that does is undone), so that it polishes the DEM's state and
  // does not replace it. The pseudo-transient path of a bed it converges on climbs too: to 149× on
  // the perturbed Voro++ cylinder of the tests (converged within 100× as well); the stages that
  // replace the state go far higher (390× on a 270-mobile crop of the polydisperse sample, 1.2e3×
  // and 1e4× on the whole sample). 0 = off.
  double max_ratio_growth = 100;
  // The implicit stage's pseudo-transient restarts, when its Newton stages are stuck
  // (implicit.transient.restarts, which this replaces), and the work after which a restart ends
  // when it has not brought the ratio 10 % below the best so far: transient_stall_work mobile-
  // sphere steps, i.e. implicit.transient.stall_steps = clamp(transient_stall_work / n_mobile, 20,
  // implicit.transient.stall_steps). A restart is an overdamped path of its own, at a cost per step
  // that grows with the bed: the 155-mobile cylinder of the tests converges after 645 steps (keeps
  // the 400-step window), while on the polydisperse sample (4 d shell, 2 843 mobile: a 56-step
  // window) a restart takes the DEM's 8.4e-5 to 1e-3–7e-3 for hundreds of steps at ~1 step/s and
  // changes a fifth of the sliding contacts. A restart that gives up hands over to finish_with_dem.
  int transient_restarts = 2;
  double transient_stall_work = 160'000;
  // When the implicit stage ends neither converged nor at half the DEM's static-law ratio and
  // within dem.stop.max_force_ratio, the
  // DEM resumes from its switch (the same path: its checkpoint) and runs to the explicit route's own
  // stop (dem.stop: the static-law criteria and E_kin/E_el), and that state is returned
  // (HybridFinalState::DemFinished) — never one less balanced than the explicit route's. Not after
  // a stop request or with max_wall_seconds (the DEM's run on has no wall-time bound). false: the
  // DEM's state at the switch is returned as it is (HybridFinalState::Dem).
  bool finish_with_dem = true;
  // The implicit stage's wall time is at most implicit_budget × the DEM's wall time to the switch
  // (and at least implicit_budget_floor_seconds): a polish that costs more than the DEM it polishes
  // has failed to polish. When the budget runs out the route goes on as when the implicit stage
  // stalls (the DEM runs on, or its state at the switch is returned). On the polydisperse sample
  // the DEM settling balances the DEM's state in 1.2 (4 d shell) and 2.4 (1.4 d shell) times the
  // DEM's time to the switch; where Newton converges (the monodisperse 10 000-sphere bed) it takes
  // a third of it. 0 = no budget.
  double implicit_budget = 3.0;
  double implicit_budget_floor_seconds = 10.0;
  double max_wall_seconds = 0;         // whole route (0 = none): the implicit stage gets what the DEM
                                       // left (implicit.max_wall_seconds, if set, is not exceeded)
  void validate() const;               // throws InputError
};

// Which state the route returns. An implicit stage that does not converge can end further from
// balance than the DEM left the bed (on polydisperse beds it does); the route then returns the
// DEM's state, run on to the explicit route's stop (HybridOptions::finish_with_dem), never a worse
// one, and says so.
enum class HybridFinalState : std::uint8_t {
  Implicit = 0,     // the implicit stage's state (converged, or not converged but closer to balance)
  Dem = 1,          // the DEM's state at the switch: the implicit stage did not converge nor halve
                    // the DEM's static-law ratio
  DemFinished = 2,  // the same, and the DEM then ran on from the switch to the explicit route's stop
};
const char* to_string(HybridFinalState s);

struct HybridResult {
  ExplicitResult dem;                     // the transient (its traces feed traces.csv); with
                                          // DemFinished, the whole DEM path to the explicit stop
  ExplicitSummary dem_switch;             // the DEM's summary at the switch
  implicit::ImplicitResult implicit;   // its state is the final one: route "hybrid", displacements from
                                       // the input (the DEM's state when final_state is Dem)
  HybridFinalState final_state = HybridFinalState::Implicit;
  double implicit_end_force_ratio = 0; // max force ratio the implicit stage itself ended at
  double implicit_budget_seconds = 0;  // the implicit stage's budget (HybridOptions::implicit_budget; 0: none)
  bool implicit_budget_spent = false;  // the implicit stage ended at that budget
  bool converged = false;
  bool dem_failed = false;             // the DEM diverged or was interrupted: no implicit stage ran
  std::string message;
  nlohmann::json summary_json() const; // implicit summary + "dem_transient"
};

HybridResult relax_hybrid(const Packing& packing, const Material& material, const HybridOptions& options,
                          ProgressSink* sink = nullptr);

}  // namespace packrelax::relax
