#include "relax/implicit/options.hpp"

#include <cmath>
#include <string>

#include "model/types.hpp"

namespace packrelax::implicit {

const char* to_string(RattlerPolicy p) {
  switch (p) {
    case RattlerPolicy::Error: return "error";
    case RattlerPolicy::FreezeUnderconstrained: return "freeze_underconstrained";
  }
  return "?";
}

const char* to_string(FrictionStage s) {
  switch (s) {
    case FrictionStage::Off: return "off";
    case FrictionStage::On: return "on";
    case FrictionStage::Always: return "always";
  }
  return "?";
}

const char* to_string(PolishBranches b) {
  switch (b) {
    case PolishBranches::Kernel: return "kernel";
    case PolishBranches::ActiveSet: return "active_set";
  }
  return "?";
}

const char* to_string(PseudoTransient t) {
  switch (t) {
    case PseudoTransient::Off: return "off";
    case PseudoTransient::On: return "on";
    case PseudoTransient::Auto: return "auto";
  }
  return "?";
}

const char* to_string(HistoryPolishMode m) {
  switch (m) {
    case HistoryPolishMode::Off: return "off";
    case HistoryPolishMode::Auto: return "auto";
  }
  return "?";
}

namespace {

[[noreturn]] void fail(const std::string& m) { throw InputError("implicit options: " + m); }

void positive(double v, const char* name) {
  if (!(std::isfinite(v) && v > 0)) fail(std::string(name) + " must be > 0 and finite");
}

void validate_transient(const TransientOptions& t, int load_steps) {
  if (t.mode != PseudoTransient::Off && t.mode != PseudoTransient::On && t.mode != PseudoTransient::Auto)
    fail("unknown pseudo_transient mode");
  if (t.mode == PseudoTransient::On && load_steps != 1)
    fail("pseudo_transient On is a load path of its own: it needs load_steps = 1");
  if (!(t.switch_ratio > 0 && std::isfinite(t.switch_ratio))) fail("transient_switch_ratio must be > 0");
  if (t.max_steps < 0) fail("max_transient_steps must be >= 0");
  if (t.stall_steps < 1) fail("transient_stall_steps must be >= 1");
  positive(t.initial_drag, "transient_initial_drag");
  positive(t.max_step, "transient_max_step");
  if (!(t.reject_growth > 1 && std::isfinite(t.reject_growth))) fail("transient_reject_growth must be > 1");
  if (!(t.creep_factor > 0 && t.creep_factor < 1)) fail("transient_creep_factor must lie in (0, 1)");
  positive(t.krylov_tolerance, "transient_krylov_tolerance");
  if (t.krylov_iterations < 0) fail("transient_krylov_iterations must be >= 0");
  if (t.restarts < 0) fail("transient_restarts must be >= 0");
}

void validate_lagged(const LaggedNewtonOptions& l) {
  positive(l.inner_relative_tolerance, "inner_relative_tolerance");
  if (!(l.relaxation > 0 && l.relaxation <= 1)) fail("lag_relaxation must lie in (0, 1]");
  if (!(l.relaxation_min > 0 && l.relaxation_min <= l.relaxation))
    fail("lag_relaxation_min must lie in (0, lag_relaxation]");
  if (l.max_newton_iterations < 1) fail("max_newton_iterations must be >= 1");
  l.newton.validate();
}

void validate_polish(const PolishOptions& p) {
  if (p.mode != ConsistentPolish::Off && p.mode != ConsistentPolish::Auto) fail("unknown polish mode");
  if (!(p.contraction > 0 && p.contraction <= 1)) fail("polish_contraction must lie in (0, 1]");
  if (!(p.start_ratio >= 0 && std::isfinite(p.start_ratio))) fail("polish_start_ratio must be >= 0");
  if (p.max_iterations < 1) fail("max_polish_iterations must be >= 1");
  if (p.cooldown < 0) fail("polish_cooldown must be >= 0");
  if (p.watchdog_steps < 0) fail("polish_watchdog_steps must be >= 0");
  if (p.krylov_iterations < 0) fail("polish_krylov_iterations must be >= 0");
  positive(p.krylov_tolerance, "polish_krylov_tolerance");
  if (p.branches != PolishBranches::Kernel && p.branches != PolishBranches::ActiveSet)
    fail("unknown polish_branches mode");
}

void validate_patches(const PatchOptions& p) {
  if (!(p.fraction >= 0 && p.fraction < 1)) fail("patch_fraction must lie in [0, 1)");
  positive(p.radius, "patch_radius");
  if (p.rounds < 0) fail("patch_rounds must be >= 0");
}

void validate_rattlers(const RattlerOptions& r) {
  if (r.patience < 1) fail("rattler_patience must be >= 1");
  if (r.policy != RattlerPolicy::Error && r.policy != RattlerPolicy::FreezeUnderconstrained)
    fail("unknown rattler policy");
}

}  // namespace

void ImplicitOptions::validate() const {
  positive(target_force_ratio, "target_force_ratio");
  if (!(std::isfinite(max_ratio_growth) && (max_ratio_growth == 0 || max_ratio_growth > 1)))
    fail("max_ratio_growth must be 0 (off) or > 1");
  positive(skin, "skin");
  positive(max_step, "max_step");
  positive(max_rotation, "max_rotation");
  positive(sliding_tolerance, "sliding_tolerance");
  if (!(step_damping >= 0 && std::isfinite(step_damping))) fail("step_damping must be >= 0");
  if (skin > 1.0) fail("skin must be <= 1 (in units of d)");
  if (max_outer_iterations < 0) fail("max_outer_iterations must be >= 0");
  if (!(std::isfinite(max_wall_seconds) && max_wall_seconds >= 0)) fail("max_wall_seconds must be finite and >= 0");
  if (stall_outer_iterations < 1) fail("stall_outer_iterations must be >= 1");
  if (load_steps < 1) fail("load_steps must be >= 1");
  if (!gravity.allFinite()) fail("gravity must be finite");
  validate_transient(transient, load_steps);
  validate_lagged(lagged);
  validate_polish(polish);
  validate_patches(patches);
  validate_rattlers(rattlers);
  if (history_polish.mode != HistoryPolishMode::Off && history_polish.mode != HistoryPolishMode::Auto)
    fail("unknown history_polish mode");
  if (history_polish.max_steps < 1) fail("history_polish_max_steps must be >= 1");
  positive(history_polish.overlap_fraction, "history_polish_overlap_fraction");
  positive(history_polish.max_start_ratio, "history_polish_max_start_ratio");
  if (!(std::isfinite(history_polish.max_ratio_growth) &&
        (history_polish.max_ratio_growth == 0 || history_polish.max_ratio_growth > 1)))
    fail("history_polish_max_ratio_growth must be 0 (off) or > 1");
  if (history_polish.max_spheres < 0) fail("history_polish_max_spheres must be >= 0");
  if (settle.rounds < 0 || settle.max_steps < 0) fail("settle_rounds and settle_max_steps must be >= 0");
  if (settle.check_every < 1 || settle.hold_checks < 1 || settle.stall_checks < 1)
    fail("settle_check_every, settle_hold_checks and settle_stall_checks must be >= 1");
  if (!(std::isfinite(settle.handover_ratio) && settle.handover_ratio >= 0) || settle.handover_checks < 1)
    fail("settle_handover_ratio must be >= 0 and settle_handover_checks >= 1");
  if (!(std::isfinite(settle.polish_ratio) && settle.polish_ratio >= 0) || settle.polish_outer_iterations < 1)
    fail("settle_polish_ratio must be >= 0 and settle_polish_outer_iterations >= 1");
  if (!(std::isfinite(settle.underconstrained_drag_steps) && settle.underconstrained_drag_steps >= 0))
    fail("settle_underconstrained_drag_steps must be >= 0 (0: the spheres on <= 2 contacts are fixed)");
  settle.integrator.validate();
  if (!(history_polish.wall_fraction > 0 && history_polish.wall_fraction <= 1))
    fail("history_polish_wall_fraction must lie in (0, 1]");
  history_polish.step.validate();
  friction.validate();
}

nlohmann::json ImplicitOptions::to_json() const {
  nlohmann::json j;
  j["target_force_ratio"] = target_force_ratio;
  j["max_ratio_growth"] = max_ratio_growth;
  j["load_steps"] = load_steps;
  j["max_outer_iterations"] = max_outer_iterations;
  j["max_wall_seconds"] = max_wall_seconds;
  j["stall_outer_iterations"] = stall_outer_iterations;
  j["gravity_m_s2"] = {gravity.x(), gravity.y(), gravity.z()};
  j["skin_d"] = skin;
  j["max_step_d"] = max_step;
  j["max_rotation_rad"] = max_rotation;
  j["step_damping"] = step_damping;
  j["sliding_tolerance"] = sliding_tolerance;
  j["max_newton_iterations"] = lagged.max_newton_iterations;
  j["inner_relative_tolerance"] = lagged.inner_relative_tolerance;
  j["lag_relaxation"] = lagged.relaxation;
  j["lag_relaxation_min"] = lagged.relaxation_min;
  j["linear_solver"] = lagged.newton.linear_solver == newton::LinearSolver::CholmodSupernodal ? "cholmod_supernodal_llt"
                                                                                              : "eigen_simplicial_ldlt";
  j["rattlers"] = to_string(rattlers.policy);
  j["rattler_patience"] = rattlers.patience;
  j["polish"] = polish.mode == ConsistentPolish::Off ? "off" : "auto";
  j["polish_contraction"] = polish.contraction;
  j["polish_start_ratio"] = polish.start_ratio;
  j["max_polish_iterations"] = polish.max_iterations;
  j["polish_cooldown"] = polish.cooldown;
  j["polish_watchdog_steps"] = polish.watchdog_steps;
  j["polish_branches"] = to_string(polish.branches);
  j["polish_krylov_iterations"] = polish.krylov_iterations;
  j["polish_krylov_tolerance"] = polish.krylov_tolerance;
  j["patch_fraction"] = patches.fraction;
  j["patch_radius_d"] = patches.radius;
  j["patch_rounds"] = patches.rounds;
  j["history_polish"] = to_string(history_polish.mode);
  j["history_polish_max_steps"] = history_polish.max_steps;
  j["history_polish_overlap_fraction"] = history_polish.overlap_fraction;
  j["history_polish_max_spheres"] = history_polish.max_spheres;
  j["history_polish_max_start_ratio"] = history_polish.max_start_ratio;
  j["history_polish_wall_fraction"] = history_polish.wall_fraction;
  j["history_polish_max_ratio_growth"] = history_polish.max_ratio_growth;
  j["history_polish_displacement_weight"] = history_polish.step.displacement_weight;
  j["history_polish_step_method"] = friction::to_string(history_polish.step.method);
  j["settle_rounds"] = settle.rounds;
  j["settle_max_steps"] = settle.max_steps;
  j["settle_check_every"] = settle.check_every;
  j["settle_hold_checks"] = settle.hold_checks;
  j["settle_stall_checks"] = settle.stall_checks;
  j["settle_handover_ratio"] = settle.handover_ratio;
  j["settle_handover_checks"] = settle.handover_checks;
  j["settle_polish_ratio"] = settle.polish_ratio;
  j["settle_polish_outer_iterations"] = settle.polish_outer_iterations;
  j["settle_underconstrained_drag_steps"] = settle.underconstrained_drag_steps;
  j["settle_tangential_dashpot"] = contact::to_string(settle.tangential_dashpot);
  j["pseudo_transient"] = to_string(transient.mode);
  j["transient_switch_ratio"] = transient.switch_ratio;
  j["max_transient_steps"] = transient.max_steps;
  j["transient_stall_steps"] = transient.stall_steps;
  j["transient_initial_drag"] = transient.initial_drag;
  j["transient_max_step_d"] = transient.max_step;
  j["transient_reject_growth"] = transient.reject_growth;
  j["transient_creep_factor"] = transient.creep_factor;
  j["transient_krylov_tolerance"] = transient.krylov_tolerance;
  j["transient_krylov_iterations"] = transient.krylov_iterations;
  j["transient_restarts"] = transient.restarts;
  j["friction_stage"] = to_string(friction_stage);
  j["friction"] = {{"tolerance", friction.tolerance}, {"constraint_tolerance", friction.constraint_tolerance},
                   {"feasibility_threshold", friction.feasibility_threshold}, {"max_iterations", friction.max_iterations},
                   {"mobilisation_tolerance", friction.mobilisation_tolerance},
                   {"slip_ratio_threshold", friction.slip_ratio_threshold},
                   {"progress_every_seconds", friction.progress_every_seconds},
                   {"progress_every_iterations", friction.progress_every_iterations}};
  return j;
}

}  // namespace packrelax::implicit
