#include "relax/implicit/solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <ostream>

#include "relax/implicit/dem_settle.hpp"
#include "relax/implicit/history_polish.hpp"
#include "relax/implicit/result.hpp"

namespace packrelax::implicit::detail {

namespace {

StageEvent event_of(TransientEnd e) {
  switch (e) {
    case TransientEnd::Switch: return StageEvent::TransientSwitch;
    case TransientEnd::Stalled: return StageEvent::TransientStalled;
    case TransientEnd::MaxSteps: return StageEvent::TransientMaxSteps;
    case TransientEnd::NoActiveSpheres: return StageEvent::NoActiveSpheres;
    case TransientEnd::WallTimeLimit: return StageEvent::WallTimeLimit;
    case TransientEnd::Interrupted: return StageEvent::Interrupted;
  }
  return StageEvent::TransientMaxSteps;
}

StageEvent event_of(StopReason r) {
  switch (r) {
    case StopReason::Converged: return StageEvent::Converged;
    case StopReason::MaxOuterIterations: return StageEvent::MaxOuterIterations;
    case StopReason::Stalled: return StageEvent::Stalled;
    case StopReason::NewtonNonFinite:
    case StopReason::NewtonFactorizationFailed: return StageEvent::NewtonFailed;
    case StopReason::WallTimeLimit: return StageEvent::WallTimeLimit;
    case StopReason::Interrupted: return StageEvent::Interrupted;
  }
  return StageEvent::Stalled;
}

}  // namespace

void StallTracker::update(double r) {
  if (r < best * (1.0 - 1e-3)) {
    best = r;
    no_improve = 0;
  } else {
    ++no_improve;
  }
  if (r < 0.9 * best_progress) {
    best_progress = r;
    no_progress = 0;
  } else {
    ++no_progress;
  }
}

ImplicitSolver::ImplicitSolver(const Packing& packing, const Material& material, const ImplicitOptions& options,
                               const TangentialHistory* carry_over)
    : opt_(options),
      bed_(packing, material, options, carry_over),
      ctx_(options, res_.summary, bed_),
      log_(res_.summary.stages),
      transient_(ctx_),
      lagged_(ctx_),
      polish_(ctx_, options.patches.fraction > 0 && bed_.scales.pp.mu > 0),
      patches_(ctx_, material),
      load_steps_(options.load_steps) {
  res_.options = options;
  res_.options.progress = nullptr;
  res_.options.on_progress = nullptr;
  res_.options.friction.progress = nullptr;
  ImplicitSummary& S = res_.summary;
  S.force_scale = bed_.scales.F0;
  S.length_scale = bed_.scales.d;
  S.load_steps = load_steps_;
  for (std::size_t i = 0; i < bed_.n; ++i) (bed_.fixed[i] ? S.n_fixed : S.n_mobile)++;
  // Auto: the transient with friction from the input (no carried-over history); its restarts also
  // after a carried-over history (hybrid: instead of freezing what the outer loop cannot balance,
  // the transient resumes from there).
  const PseudoTransient mode = options.transient.mode;
  const bool frictional_single_step = bed_.scales.pp.mu > 0 && load_steps_ == 1;
  history_polish_ = options.history_polish.mode == HistoryPolishMode::Auto && carry_over && bed_.scales.pp.mu > 0;
  use_transient_ = mode == PseudoTransient::On || (mode == PseudoTransient::Auto && frictional_single_step && !carry_over);
  S.transient_used = use_transient_;
  restarts_left_ = mode == PseudoTransient::On || (mode == PseudoTransient::Auto && frictional_single_step)
                       ? options.transient.restarts
                       : 0;
}

ImplicitResult ImplicitSolver::solve() {
  run_stage1();
  return_to_polished_state();
  ImplicitSummary& S = res_.summary;
  S.message = msg_.str();
  build_stage1_result(bed_, reference_, res_);
  S.seconds_stage1 = ctx_.elapsed();
  run_friction_stage(bed_, reference_, opt_, res_);
  S.seconds_total = ctx_.elapsed();
  return std::move(res_);
}

// The driver: every stage, and why each hands over to the next.
void ImplicitSolver::run_stage1() {
  set_ceiling();
  // After a carried-over history (hybrid): the history polish, then a local patch round of the
  // spheres holding the residual. From the input: the pseudo-transient continuation (with
  // friction) to its switch.
  if (history_polish_) {
    run_history_polish();
    if (res_.summary.history_polish.end != HistoryPolishEnd::Target) run_settle();
  }
  const bool patch_round = patches_.round_available();
  if (patch_round) try_patch_round(StageEvent::Start);
  if (patch_round && res_.summary.settle.balanced && res_.summary.settle.free_pass) freeze_settled();
  if (polished_) tighten_ceiling();
  if (use_transient_) run_transient(opt_.transient.switch_ratio, true);
  // The outer loop, one reference per iteration.
  for (outer_ = 0;; ++outer_, ++outer_in_step_) {
    const double lambda = static_cast<double>(step_) / load_steps_;
    const double r = evaluate_reference(lambda);
    if (r <= opt_.target_force_ratio) {
      res_.summary.outer_iterations_per_load_step.push_back(outer_in_step_);
      if (step_ == load_steps_) return finish(StopReason::Converged);
      next_load_step();
      continue;
    }
    if (ctx_.out_of_time()) return finish(*ctx_.stop);
    stall_.update(r);
    // Stuck: no 0.1 % gain (near balance also no 10 % gain) for stall_outer_iterations/2, or
    // rattlers.patience outer iterations of this load step gone by.
    const bool near_balance = r <= opt_.polish.start_ratio;
    const int flat = near_balance ? std::max(stall_.no_improve, stall_.no_progress) : stall_.no_improve;
    const bool stuck = flat >= std::max(2, opt_.stall_outer_iterations / 2) ||
                       (outer_in_step_ > 0 && outer_in_step_ % opt_.rattlers.patience == 0);
    // After a settling that stopped at its polish ratio: the DEM takes the settled state on to the
    // target when the Newton stages are stuck or have had polish_outer_iterations.
    if ((stuck || outer_ >= opt_.settle.polish_outer_iterations) && try_settle_tail()) continue;
    // Stuck, first fallback: the pseudo-transient resumes from here (the state reached is a point
    // of the path: its springs are committed). Not an outer iteration.
    if (stuck && restarts_left_ > 0 && step_ == load_steps_) {
      restart_transient();
      --outer_;
      continue;
    }
    // Stuck, second fallback: freeze the unbalanced spheres on few contacts, re-evaluate without them.
    if (stuck && opt_.rattlers.policy == RattlerPolicy::FreezeUnderconstrained && freeze(near_balance)) {
      --outer_;
      continue;
    }
    if (stall_.no_improve >= opt_.stall_outer_iterations && !try_settle_tail()) return finish(StopReason::Stalled);
    if (outer_ >= opt_.max_outer_iterations && !try_settle_tail()) return finish(StopReason::MaxOuterIterations);
    // The lagged Newton until it converges slowly, then the consistent polish; a polish pass that
    // stalls or fails hands over to a patch round (the polish resumes after it), or else back to the
    // lagged Newton for polish.cooldown iterations.
    if (polish_due(r)) {
      polish_pass(lambda, r);
      continue;
    }
    // Above the ceiling the lagged iteration is not used again: the transient resumes while it can.
    if (lagged_blocked_) {
      if (try_settle_tail()) continue;
      if (restarts_left_ > 0) {
        restart_transient();
        --outer_;
        continue;
      }
      return finish(StopReason::Stalled);
    }
    if (!lagged_iteration(lambda, r)) {
      if (try_settle_tail()) continue;
      const bool non_finite = newton_failure_.termination == newton::Termination::NonFinite;
      return finish(non_finite ? StopReason::NewtonNonFinite : StopReason::NewtonFactorizationFailed);
    }
  }
}

// The history polish. The spheres it holds (on ≤ 2 contacts) are left to the stages after it: a
// patch round swings them to balance where it can. When the polish balanced the others, its state
// is kept for return_to_polished_state.
void ImplicitSolver::run_history_polish() {
  if (!(start_ratio_ > 0)) {
    bed_.rebuild_pairs();
    start_ratio_ = bed_.forces(1.0).ratio();
  }
  HistoryPolish(ctx_).run();
  const HistoryPolishSummary& h = res_.summary.history_polish;
  log_.add(Stage::HistoryPolish, h.ratio_in, std::numeric_limits<double>::quiet_NaN(), h.steps, h.seconds,
           StageEvent::HistoryPolished);
  if (h.end == HistoryPolishEnd::Target) {
    polished_ = bed_.snapshot();
    polished_frozen_ = bed_.frozen_few;
  }
}

// When the history polish did not balance the spheres on ≥ 3 contacts: DEM settling passes
// (SettleOptions, dem_settle.hpp), until every active sphere on ≥ 3 contacts is at the goal,
// max(target, polish_ratio) (a pass that ends balanced is followed by another while one has gained
// a third contact), then the history polish again where a pass stalled. Once they are balanced,
// the state is kept as a polished one: the stages after it work on the spheres on ≤ 2 contacts
// under the tightened ceiling, and those they do not balance are frozen (return_to_polished_state)
// — at once when the bed is already above that ceiling. A settled state that is not balanced is kept only if the whole
// bed is below the ratio the passes started from. The ceiling does not apply to the passes: it
// guards the DEM's state against the Newton stages, and the passes are the DEM.
void ImplicitSolver::run_settle() {
  if (opt_.settle.rounds == 0) return;
  SettleSummary& S = res_.summary.settle;
  S.ran = true;
  const auto t0 = Clock::now();
  const BedSnapshot start = bed_.snapshot();
  const std::vector<bool> frozen_start = bed_.frozen_few;
  bed_.rebuild_pairs();
  const ForceEvaluation f_start = bed_.forces(1.0);
  const double r_start = f_start.ratio();
  const double goal = std::max(opt_.target_force_ratio, opt_.settle.polish_ratio);
  S.goal_ratio = goal;
  const DemSettleEnd last = settle_passes(goal);
  if (!S.balanced && S.squeezed == 0 && last != DemSettleEnd::Stopped) {
    run_history_polish();  // near balance now: the polish's linearised steps may reach the target
    S.balanced = res_.summary.history_polish.end == HistoryPolishEnd::Target;
  }
  S.seconds = since(t0);
  bed_.rebuild_pairs();
  const ForceEvaluation f = bed_.forces(1.0);
  const NetworkChange change = network_change(f_start, f);
  S.contacts_in = f_start.contacts.size();
  S.contacts_out = f.contacts.size();
  S.contacts_common = change.common;
  S.mean_normal_change = change.mean_normal_change;
  if (S.balanced) {
    polished_ = bed_.snapshot();
    polished_frozen_ = bed_.frozen_few;
    tail_pending_ = goal > opt_.target_force_ratio && S.ratio_out > opt_.target_force_ratio;
    const double g = opt_.history_polish.max_ratio_growth;
    if (g > 0 && f.ratio() > g * start_ratio_) S.frozen = bed_.freeze_underconstrained(f, false);
    return;
  }
  if (f.ratio() < r_start) return;
  bed_.restore(start);
  bed_.frozen_few = frozen_start;
  bed_.rebuild_pairs();
}

// The passes of run_settle; fills its summary. Balanced: every active sphere on ≥ 3 contacts at
// `goal`, and none on ≤ 2 above the tightened ceiling. Such a "squeezed" sphere was fixed during a
// pass while a neighbour moved onto it: it would be frozen as a rigid support carrying that
// neighbour's load (on the 4 d shell of the polydisperse sample, 8 spheres, one at 6.5 ⟨F_c⟩).
// Moved by a further pass they roll in their cages and the pass stalls (measured: 7 left after
// 200 000 steps), so no pass follows one that squeezed a sphere. Returns how the last pass ended.
DemSettleEnd ImplicitSolver::settle_passes(double goal) {
  SettleSummary& S = res_.summary.settle;
  DemSettleEnd last = DemSettleEnd::NoMobileSphere;
  const bool free_first = opt_.settle.underconstrained_drag_steps > 0;
  for (int pass = 0;; ++pass) {
    const SettleCheck c = settle_check(goal);
    if (pass == 0) S.ratio_in = c.ratio;
    const bool after_free = pass == 1 && free_first && last != DemSettleEnd::Stopped;
    const bool more = pass == 0 || (c.squeezed == 0 && (last == DemSettleEnd::Balanced || after_free));
    if (S.balanced || !more || pass == opt_.settle.rounds || ctx_.out_of_time()) return last;
    // The first pass moves the spheres on ≤ 2 contacts too (under their drag), when asked.
    const bool free = pass == 0 && free_first;
    const std::vector<bool> mobile = free ? std::vector<bool>(bed_.n, true) : c.moved;
    const DemSettleOutcome o = settle_by_dem(ctx_, mobile, free, c.mean_force, goal);
    record_settle_pass(c.ratio, o);
    last = o.end;
    S.free_pass = S.free_pass || free;
    S.end = to_string(o.end);
    if (pass == 0) S.spheres = o.mobile;
    S.max_displacement = std::max(S.max_displacement, o.max_displacement);
  }
}

// One settling pass in the stage log and the summary's pass and step counts.
void ImplicitSolver::record_settle_pass(double ratio_in, const DemSettleOutcome& o) {
  log_.add(Stage::Settle, ratio_in, o.ratio_out, static_cast<int>(std::min<std::int64_t>(o.steps, std::numeric_limits<int>::max())),
           o.seconds, StageEvent::Settled);
  ++res_.summary.settle.passes;
  res_.summary.settle.steps += o.steps;
}

// The balance of the settled state (rebuilds the pair list); fills the summary's ratio_out,
// squeezed and balanced.
ImplicitSolver::SettleCheck ImplicitSolver::settle_check(double goal) {
  SettleSummary& S = res_.summary.settle;
  const double g = opt_.history_polish.max_ratio_growth;
  const double squeeze = g > 0 ? g * start_ratio_ : std::numeric_limits<double>::infinity();
  bed_.rebuild_pairs();
  const ForceEvaluation f = bed_.forces(1.0);
  SettleCheck c;
  c.mean_force = f.mean_contact_force;
  c.moved = bed_.well_connected(f);
  for (std::size_t i = 0; i < bed_.n; ++i) {
    if (bed_.inactive(i)) continue;
    const double ri = bed_.sphere_ratio(f, i);
    if (c.moved[i]) c.ratio = std::max(c.ratio, ri);
    else c.squeezed += ri > squeeze;
  }
  c.balanced = c.ratio <= goal && c.squeezed == 0;
  S.ratio_out = c.ratio;
  S.squeezed = c.squeezed;
  S.balanced = c.balanced;
  return c;
}

// After DEM settling passes that balanced the spheres on ≥ 3 contacts and whose first pass moved
// those on fewer too, and the patch round after them (with patches off the stages after them try,
// and return_to_polished_state freezes): the spheres on ≤ 2 contacts still unbalanced are frozen at
// once. They have had their pass, and the Newton stages, which balance such spheres
// on small beds through the patch round, spend the whole budget on them on large ones (the 4 d
// shell of the polydisperse sample: 29 s for none).
void ImplicitSolver::freeze_settled() {
  bed_.rebuild_pairs();
  res_.summary.settle.frozen += bed_.freeze_underconstrained(bed_.forces(1.0), false);
}

// The settling's fallback when it stopped at SettleOptions::polish_ratio and the Newton stages have
// not taken the bed on to the target: the settled state returns, a pass moves its spheres on ≥ 3
// contacts (those on fewer fixed) until the static law balances them to the target, and the
// unbalanced spheres on ≤ 2 contacts are frozen as after the passes. Once per solve; false when it
// does not apply or there is no time left for it.
bool ImplicitSolver::try_settle_tail() {
  if (!tail_pending_ || !polished_ || ctx_.out_of_time()) return false;
  tail_pending_ = false;
  SettleSummary& S = res_.summary.settle;
  const auto t0 = Clock::now();
  bed_.restore(*polished_);
  bed_.frozen_few = polished_frozen_;
  const SettleCheck c = settle_check(opt_.target_force_ratio);
  const DemSettleOutcome o = settle_by_dem(ctx_, c.moved, false, c.mean_force, opt_.target_force_ratio);
  record_settle_pass(c.ratio, o);
  S.tail = true;
  S.tail_steps = o.steps;
  if (settle_check(opt_.target_force_ratio).balanced) {
    polished_ = bed_.snapshot();
    polished_frozen_ = bed_.frozen_few;
    if (opt_.patches.fraction > 0 && S.free_pass) freeze_settled();  // as after the passes (run_stage1)
  }
  S.seconds += since(t0);
  stall_.reset();
  lagged_.reset();
  return true;
}

// After a history polish that balanced its spheres: the stages after it (which deal with the spheres
// it held) may take the bed to at most HistoryPolishOptions::max_ratio_growth × the ratio the solve
// started from, so that none replaces the polished state (return_to_polished_state is the fallback).
void ImplicitSolver::tighten_ceiling() {
  const double g = opt_.history_polish.max_ratio_growth;
  if (!(g > 0)) return;
  ctx_.ceiling = std::min(ctx_.ceiling, g * start_ratio_);
  res_.summary.ratio_ceiling = ctx_.ceiling;
}

// When the stages after a history polish that balanced its spheres end unconverged: the polished
// state, with the unbalanced spheres on ≤ 2 contacts frozen (RattlerPolicy::FreezeUnderconstrained),
// if that meets the target; else the stages' end state stays.
void ImplicitSolver::return_to_polished_state() {
  ImplicitSummary& S = res_.summary;
  if (!polished_ || S.converged || ctx_.interrupted() || opt_.rattlers.policy != RattlerPolicy::FreezeUnderconstrained)
    return;
  const BedSnapshot end = bed_.snapshot();
  const std::vector<bool> frozen_end = bed_.frozen_few;
  bed_.restore(*polished_);
  bed_.frozen_few = polished_frozen_;  // the spheres the stages froze after the polish are free again
  bed_.rebuild_pairs();
  const std::size_t frozen = bed_.freeze_underconstrained(bed_.forces(1.0), false);
  reference_ = bed_.forces(1.0);
  if (reference_.ratio() > opt_.target_force_ratio) {
    bed_.restore(end);
    bed_.frozen_few = frozen_end;
    bed_.rebuild_pairs();
    reference_ = bed_.forces(1.0);
    return;
  }
  r_ref_ = reference_.ratio();
  ctx_.record_reference(r_ref_);
  report_outer(r_ref_);
  log_.add(Stage::HistoryPolish, r_ref_, r_ref_, 0, 0.0, StageEvent::Converged);
  const std::string stages_end = msg_.str();
  msg_.str("");
  msg_ << "force and torque ratios " << reference_.max_force_ratio << ", " << reference_.max_torque_ratio
       << " <= target " << opt_.target_force_ratio << " in the history polish's state (" << S.history_polish.steps
       << " steps), " << frozen << " unbalanced sphere" << (frozen == 1 ? "" : "s")
       << " on <= 2 contacts frozen; the stages after it ended: " << stages_end;
  S.stop_reason = StopReason::Converged;
  S.converged = true;
}

bool ImplicitSolver::try_patch_round(StageEvent why) {
  const auto sel = patches_.select();
  if (!sel) return false;
  log_.hand_over(why);
  const PatchStage::Outcome o = patches_.relax(*sel);
  log_.add(Stage::Patch, sel->r_before, std::numeric_limits<double>::quiet_NaN(), o.nested_outer_iterations, o.seconds,
           StageEvent::Patched);
  return true;
}

void ImplicitSolver::run_transient(double switch_ratio, bool record_start) {
  const auto t0 = Clock::now();
  const TransientPass tp = transient_.run(switch_ratio, opt_.transient.max_steps, record_start);
  log_.add(Stage::Transient, tp.residual_in, tp.residual_out, tp.steps, since(t0), event_of(tp.end));
}

void ImplicitSolver::restart_transient() {
  ImplicitSummary& S = res_.summary;
  --restarts_left_;
  ++S.transient_restarts;
  S.transient_used = true;
  log_.hand_over(StageEvent::OuterLoopStuck);
  bed_.commit(reference_);
  transient_.reset_drag();
  run_transient(std::min(opt_.transient.switch_ratio, 0.1 * stall_.best), false);
  schedule_.reset();
  lagged_.reset();
  stall_.reset();
}

bool ImplicitSolver::freeze(bool near_balance) {
  // Near balance a few local culprits are what is left: there the freeze also takes the
  // three-sliding-contact mechanisms.
  if (bed_.freeze_underconstrained(reference_, near_balance) == 0) return false;
  log_.hand_over(StageEvent::Froze);
  stall_.reset();
  res_.summary.residual_history.pop_back();  // the reference is evaluated again without them
  return true;
}

// PolishOptions: the polish starts (after its cooldown) below start_ratio, after two slow
// contractions, or when the residual stops improving.
bool ImplicitSolver::polish_due(double r) {
  PolishSchedule& s = schedule_;
  if (opt_.polish.mode == ConsistentPolish::Auto) {
    const bool slow = s.prev_r > 0 && r > opt_.polish.contraction * s.prev_r;
    s.slow_count = slow ? s.slow_count + 1 : 0;
    if (s.cooldown > 0) --s.cooldown;
    // A non-finite residual is left to the lagged Newton, which reports it.
    if (!s.polishing && s.cooldown == 0 && std::isfinite(r) &&
        (r <= opt_.polish.start_ratio || s.slow_count >= 2 || stall_.no_improve >= 2)) {
      s.polishing = true;
      log_.hand_over(r <= opt_.polish.start_ratio ? StageEvent::BelowStartRatio
                     : s.slow_count >= 2          ? StageEvent::SlowContraction
                                                  : StageEvent::NotImproving);
    }
  }
  s.prev_r = r;
  return s.polishing;
}

void ImplicitSolver::set_ceiling() {
  if (!(opt_.max_ratio_growth > 0)) return;
  bed_.rebuild_pairs();
  start_ratio_ = bed_.forces(1.0).ratio();
  ctx_.ceiling = opt_.max_ratio_growth * start_ratio_;
  res_.summary.ratio_ceiling = ctx_.ceiling;
}

// A stage that left the bed above the ceiling is undone (true when it was).
bool ImplicitSolver::revert_above_ceiling(const BedSnapshot& before, double lambda) {
  return ctx_.has_ceiling() && ctx_.undo_above_ceiling(before, bed_.forces(lambda).ratio());
}

void ImplicitSolver::polish_pass(double lambda, double r) {
  ImplicitSummary& S = res_.summary;
  log_.enter(Stage::Polish, r);
  const auto t0 = Clock::now();
  OuterStep rec;
  rec.stage = Stage::Polish;
  rec.lag_relaxation = 0.0;
  const BedSnapshot before = ctx_.snapshot_for_ceiling();
  PolishOutcome po = polish_.pass(lambda, opt_.target_force_ratio, r, rec.residuals);
  if (revert_above_ceiling(before, lambda)) {
    po.r_end = r;
    po.end = PolishEnd::Stalled;
  }
  S.seconds_polish += since(t0);
  ++S.polish_passes;
  S.polish_iterations += po.iterations;
  S.polish_branch_changes += po.branch_changes;
  S.polish_factorizations += po.factorizations;
  S.factorizations += po.factorizations;
  S.newton_iterations += po.iterations;
  rec.polish = po.end;
  S.outer_steps.push_back(std::move(rec));
  log_.count(po.iterations);
  const bool progressed = po.progressed();
  // Where the polish stalls, the few spheres holding the residual are relaxed in their
  // neighbourhood and the polish resumes.
  const bool stalled = po.end == PolishEnd::Stalled;
  if ((stalled || !progressed) && patches_.round_available() &&
      try_patch_round(stalled ? StageEvent::PolishStalled : StageEvent::PolishFailed))
    return;
  if (!progressed) {  // back to the lagged iteration for a while, from the current overlaps
    ++S.failed_polish_passes;
    schedule_.polishing = false;
    schedule_.cooldown = opt_.polish.cooldown;
    schedule_.slow_count = 0;
    lagged_.reset();
    log_.hand_over(StageEvent::PolishFailed);
  }
}

bool ImplicitSolver::lagged_iteration(double lambda, double r) {
  log_.enter(Stage::Lagged, r);
  log_.count(1);
  OuterStep rec;
  const BedSnapshot before = ctx_.snapshot_for_ceiling();
  newton_failure_ = lagged_.iterate(lambda, reference_, r, rec);
  res_.summary.outer_steps.push_back(std::move(rec));
  if (LaggedNewton::failed(newton_failure_)) return false;
  if (revert_above_ceiling(before, lambda)) {
    lagged_blocked_ = true;
    lagged_.reset();
    log_.hand_over(StageEvent::AboveCeiling);
  }
  return true;
}

// The true residual at the reference: the DEM kernel (contact candidates and isolated rattlers first).
double ImplicitSolver::evaluate_reference(double lambda) {
  ImplicitSummary& S = res_.summary;
  auto t0 = Clock::now();
  bed_.rebuild_pairs();
  S.seconds_neighbors += since(t0);
  t0 = Clock::now();
  reference_ = bed_.forces(lambda);
  S.seconds_residual += since(t0);
  r_ref_ = reference_.ratio();
  ctx_.record_reference(r_ref_);
  S.outer_iterations = outer_;
  report_outer(r_ref_);
  return r_ref_;
}

void ImplicitSolver::report_outer(double r) {
  if (!(opt_.progress || opt_.on_progress)) return;
  ImplicitProgress pr = ctx_.progress_at(reference_);
  pr.load_step = step_;
  pr.load_steps = load_steps_;
  pr.outer_iteration = outer_;
  outer_rate_.add(pr.elapsed_seconds, outer_, r);
  const ProgressEstimate est = outer_rate_.estimate(opt_.target_force_ratio);
  pr.rate_per_second = est.rate_per_second;
  pr.eta_seconds = est.eta_seconds;
  pr.at_target = est.at_target;
  if (opt_.on_progress) opt_.on_progress(pr);
  if (opt_.progress) {
    char line[256];
    std::snprintf(line, sizeof line,
                  "implicit: step %d/%d outer %4d newton %5d | force %.3e torque %.3e mean %.3e (target %.1e) | "
                  "contacts %zu frozen %zu | %.2f outer/s, ETA %s | %.2f s\n",
                  step_, load_steps_, outer_, res_.summary.newton_iterations, pr.max_force_ratio, pr.max_torque_ratio,
                  pr.mean_force_ratio, opt_.target_force_ratio, pr.n_contacts, pr.n_frozen, pr.rate_per_second,
                  format_eta(est).c_str(), pr.elapsed_seconds);
    *opt_.progress << line << std::flush;
  }
}

// The load step is committed: the capped springs become the history, the geometry the start.
void ImplicitSolver::next_load_step() {
  log_.hand_over(StageEvent::LoadStep);
  bed_.commit(reference_);
  lagged_.reset();
  schedule_.reset();
  ++step_;
  outer_in_step_ = -1;
  stall_.reset();
}

void ImplicitSolver::finish(StopReason why) {
  ImplicitSummary& S = res_.summary;
  S.stop_reason = why;
  S.converged = why == StopReason::Converged;
  const int K = load_steps_;
  switch (why) {
    case StopReason::Converged:
      msg_ << "force and torque ratios " << reference_.max_force_ratio << ", " << reference_.max_torque_ratio
           << " <= target " << opt_.target_force_ratio << " after ";
      if (S.transient_used)
        msg_ << S.transient_steps << " pseudo-transient steps (" << S.transient_rejections << " rejected) and ";
      msg_ << outer_ << " outer iterations (" << K << " load step" << (K > 1 ? "s" : "") << ")";
      if (S.patch_rounds > 0) msg_ << ", " << S.patch_rounds << " local patch" << (S.patch_rounds > 1 ? "es" : "");
      if (S.settle.balanced) {
        msg_ << ", " << S.settle.passes << " DEM settling pass" << (S.settle.passes == 1 ? "" : "es") << " ("
             << S.settle.steps << " steps)";
        if (S.settle.frozen > 0)
          msg_ << " and " << S.settle.frozen << " unbalanced sphere" << (S.settle.frozen == 1 ? "" : "s")
               << " on <= 2 contacts frozen";
      }
      break;
    case StopReason::WallTimeLimit:
    case StopReason::Interrupted:
      if (why == StopReason::Interrupted) msg_ << "stop requested";
      else msg_ << "reached max_wall_seconds = " << opt_.max_wall_seconds;
      msg_ << " with residual " << r_ref_ << " after " << S.transient_steps << " pseudo-transient steps and " << outer_
           << " outer iterations";
      break;
    case StopReason::Stalled:
      msg_ << "true residual stuck at " << stall_.best << " (target " << opt_.target_force_ratio << ") for "
           << opt_.stall_outer_iterations << " outer iterations (load step " << step_ << "/" << K << ")";
      break;
    case StopReason::MaxOuterIterations:
      msg_ << "reached max_outer_iterations = " << opt_.max_outer_iterations << " with residual " << r_ref_
           << " (load step " << step_ << "/" << K << ")";
      break;
    case StopReason::NewtonNonFinite:
    case StopReason::NewtonFactorizationFailed:
      msg_ << "inner Newton failed at outer iteration " << outer_ << ": " << newton_failure_.message;
      break;
  }
  log_.finish(event_of(why), r_ref_);
}

}  // namespace packrelax::implicit::detail
