#include "relax/implicit/summary.hpp"

#include "newton/sparse_lu.hpp"

namespace packrelax::implicit {

const char* to_string(StopReason r) {
  switch (r) {
    case StopReason::Converged: return "converged";
    case StopReason::MaxOuterIterations: return "max_outer_iterations";
    case StopReason::Stalled: return "stalled";
    case StopReason::NewtonNonFinite: return "newton_failed: non_finite";
    case StopReason::NewtonFactorizationFailed: return "newton_failed: factorization_failed";
    case StopReason::WallTimeLimit: return "wall_time_limit";
    case StopReason::Interrupted: return "interrupted";
  }
  return "?";
}

const char* to_string(Stage s) {
  switch (s) {
    case Stage::Patch: return "patch";
    case Stage::Transient: return "transient";
    case Stage::Lagged: return "lagged";
    case Stage::Polish: return "polish";
    case Stage::HistoryPolish: return "history_polish";
    case Stage::Settle: return "settle";
  }
  return "?";
}

const char* to_string(HistoryPolishEnd e) {
  switch (e) {
    case HistoryPolishEnd::Target: return "target";
    case HistoryPolishEnd::NoGain: return "no_gain";
    case HistoryPolishEnd::StepFailed: return "step_failed";
    case HistoryPolishEnd::MaxSteps: return "max_steps";
    case HistoryPolishEnd::Stopped: return "stopped";
    case HistoryPolishEnd::TooLarge: return "too_large";
    case HistoryPolishEnd::FarFromBalance: return "far_from_balance";
  }
  return "?";
}

const char* to_string(StageEvent e) {
  switch (e) {
    case StageEvent::Start: return "start";
    case StageEvent::Patched: return "patched";
    case StageEvent::TransientSwitch: return "transient_switch";
    case StageEvent::TransientStalled: return "transient_stalled";
    case StageEvent::TransientMaxSteps: return "transient_max_steps";
    case StageEvent::NoActiveSpheres: return "no_active_spheres";
    case StageEvent::BelowStartRatio: return "below_polish_start_ratio";
    case StageEvent::SlowContraction: return "slow_contraction";
    case StageEvent::NotImproving: return "not_improving";
    case StageEvent::PolishStalled: return "polish_stalled";
    case StageEvent::PolishFailed: return "polish_failed";
    case StageEvent::OuterLoopStuck: return "outer_loop_stuck";
    case StageEvent::Froze: return "froze_spheres";
    case StageEvent::LoadStep: return "load_step";
    case StageEvent::Converged: return "converged";
    case StageEvent::MaxOuterIterations: return "max_outer_iterations";
    case StageEvent::Stalled: return "stalled";
    case StageEvent::NewtonFailed: return "newton_failed";
    case StageEvent::WallTimeLimit: return "wall_time_limit";
    case StageEvent::Interrupted: return "interrupted";
    case StageEvent::AboveCeiling: return "above_ceiling";
    case StageEvent::HistoryPolished: return "history_polished";
    case StageEvent::Settled: return "settled";
  }
  return "?";
}

const char* to_string(TransientEnd e) {
  switch (e) {
    case TransientEnd::Switch: return "switch";
    case TransientEnd::Stalled: return "stalled";
    case TransientEnd::MaxSteps: return "max_transient_steps";
    case TransientEnd::NoActiveSpheres: return "no_active_spheres";
    case TransientEnd::WallTimeLimit: return "wall_time_limit";
    case TransientEnd::Interrupted: return "interrupted";
  }
  return "?";
}

const char* to_string(PolishEnd e) {
  switch (e) {
    case PolishEnd::Target: return "target";
    case PolishEnd::MaxIterations: return "max_polish_iterations";
    case PolishEnd::Rebuild: return "rebuild";
    case PolishEnd::Stalled: return "stalled";
    case PolishEnd::LineSearchFailed: return "line_search_failed";
    case PolishEnd::FactorizationFailed: return "factorization_failed";
    case PolishEnd::NonFiniteStep: return "non_finite_step";
    case PolishEnd::NoActiveSpheres: return "no_active_spheres";
    case PolishEnd::WallTimeLimit: return "wall_time_limit";
    case PolishEnd::Interrupted: return "interrupted";
  }
  return "?";
}

std::string OuterStep::termination() const {
  if (stage == Stage::Polish) return std::string("consistent: ") + to_string(polish);
  return newton::to_string(newton);
}

std::string ImplicitSummary::friction_stage_text() const {
  switch (friction_stage) {
    case FrictionStageStatus::Off: return "off";
    case FrictionStageStatus::Run: return "run";
    case FrictionStageStatus::SkippedNotConverged:
      return std::string("skipped: stage 1 did not converge (") + to_string(stop_reason) +
             "); use FrictionStage::Always to force it";
    case FrictionStageStatus::SkippedInterrupted: return "skipped: interrupted";
  }
  return "?";
}

namespace {

nlohmann::json stages_json(const ImplicitSummary& s) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& r : s.stages)
    a.push_back({{"stage", to_string(r.stage)}, {"started", to_string(r.started)}, {"ended", to_string(r.ended)},
                 {"iterations", r.iterations}, {"residual_in", r.residual_in}, {"residual_out", r.residual_out},
                 {"seconds", r.seconds}});
  return a;
}

// The per-iteration records as the arrays summary.json has always had.
void write_histories(const ImplicitSummary& s, nlohmann::json& j) {
  std::vector<double> ratios, seconds, omegas, newton_residuals;
  std::vector<std::string> terminations;
  for (const auto& p : s.residual_history) {
    ratios.push_back(p.ratio);
    seconds.push_back(p.seconds);
  }
  for (const auto& o : s.outer_steps) {
    omegas.push_back(o.lag_relaxation);
    terminations.push_back(o.termination());
    if (o.stage == Stage::Lagged) newton_residuals.insert(newton_residuals.end(), o.residuals.begin(), o.residuals.end());
  }
  j["residual_history"] = ratios;
  j["residual_seconds"] = seconds;
  j["lag_relaxation_history"] = omegas;
  j["newton_residual_history"] = newton_residuals;
  j["newton_terminations"] = terminations;
}

nlohmann::json polish_json(const ImplicitSummary& s, const ImplicitOptions& o) {
  std::vector<double> residuals;
  std::vector<std::string> terminations;
  for (const auto& step : s.outer_steps) {
    if (step.stage != Stage::Polish) continue;
    residuals.insert(residuals.end(), step.residuals.begin(), step.residuals.end());
    terminations.push_back(to_string(step.polish));
  }
  return {{"passes", s.polish_passes}, {"failed_passes", s.failed_polish_passes},
          {"iterations", s.polish_iterations}, {"factorizations", s.polish_factorizations},
          {"seconds", s.seconds_polish}, {"residual_history", residuals},
          {"terminations", terminations}, {"branches", to_string(o.polish.branches)},
          {"branch_changes", s.polish_branch_changes}, {"krylov_iterations", s.polish_krylov_iterations},
          {"linear_solver", newton::SparseLu::name()}};
}

nlohmann::json transient_json(const ImplicitSummary& s) {
  std::vector<std::string> terminations;
  for (const auto& p : s.transient_passes) terminations.push_back(to_string(p.end));
  return {{"used", s.transient_used}, {"steps", s.transient_steps}, {"rejected_steps", s.transient_rejections},
          {"factorizations", s.transient_factorizations}, {"krylov_iterations", s.transient_krylov_iterations},
          {"restarts", s.transient_restarts}, {"terminations", terminations}, {"seconds", s.seconds_transient}};
}

nlohmann::json friction_json(const friction::FrictionResult& fr, const ImplicitOptions& options, const StaticState& state) {
  const auto& f = fr.summary;
  nlohmann::json fj;
  fj["status"] = friction::to_string(f.status);
  fj["ipopt_status"] = f.ipopt_status_name;
  fj["message"] = f.message;
  fj["iterations"] = f.iterations;
  fj["seconds"] = f.seconds;
  fj["warm_started"] = f.warm_started;
  fj["warm_start"] = friction::to_string(options.friction.warm_start);
  fj["start_choice"] = f.start_choice;
  fj["initial_force_scale_F0"] = f.initial_force_scale;
  fj["attempts"] = f.attempts;
  fj["kkt_ordering"] = friction::to_string(options.friction.ordering);
  fj["cone_curvature"] = friction::to_string(options.friction.cone_curvature);
  fj["cone_smoothing_F0"] = options.friction.cone_smoothing;
  fj["dependent_balance_rows"] = f.dependent_rows;
  {
    nlohmann::json ids = nlohmann::json::array();
    for (const Index i : f.reduced_spheres)
      ids.push_back(static_cast<std::size_t>(i) < state.ids.size() ? state.ids[i] : static_cast<std::int64_t>(i));
    fj["spheres_with_dependent_rows"] = ids;
  }
  if (f.attempts > 1) fj["first_attempt"] = {{"ipopt_status", f.first_attempt_status}, {"iterations", f.first_attempt_iterations}};
  nlohmann::json log = nlohmann::json::array();
  for (const auto& at : f.attempt_log)
    log.push_back({{"start", at.start},
                   {"ipopt_status", at.ipopt_status},
                   {"iterations", at.iterations},
                   {"seconds", at.seconds},
                   {"hessian_evaluations", at.hessian_evaluations},
                   {"hessians_with_positive_cone_multipliers", at.positive_multiplier_hessians}});
  fj["attempt_log"] = log;
  fj["force_scale_N"] = f.force_scale;
  fj["complementary_energy_J"] = f.complementary_energy;
  {  // the history-free network carries no trapped (self-)stress: compare with the stage-1 forces
    double fn = 0;
    for (const auto& c : fr.forces) fn += c.normal;
    fj["mean_normal_force_N"] = fr.forces.empty() ? 0.0 : fn / static_cast<double>(fr.forces.size());
  }
  fj["max_imbalance_ratio"] = f.max_imbalance_ratio;
  fj["n_sliding"] = f.n_sliding;
  fj["sliding_fraction"] = f.n_contacts ? static_cast<double>(f.n_sliding) / static_cast<double>(f.n_contacts) : 0.0;
  nlohmann::json mob = nlohmann::json::array(), slip = nlohmann::json::array();
  for (const auto& t : f.sliding_by_mobilisation) mob.push_back({{"tolerance", t.threshold}, {"count", t.count}});
  for (const auto& t : f.sliding_by_slip_ratio) slip.push_back({{"threshold", t.threshold}, {"count", t.count}});
  fj["sliding_by_mobilisation"] = mob;
  fj["sliding_by_slip_ratio"] = slip;
  if (f.diagnosed) fj["least_imbalance_ratio"] = f.least_imbalance_ratio;
  return fj;
}

nlohmann::json history_polish_json(const HistoryPolishSummary& h, const ImplicitOptions& o) {
  nlohmann::json j = {{"mode", to_string(o.history_polish.mode)}, {"ran", h.ran}};
  if (!h.ran) return j;
  j.update({{"end", to_string(h.end)}, {"runs", h.runs}, {"steps", h.steps}, {"method", friction::to_string(o.history_polish.step.method)}, {"solver_iterations", h.solver_iterations},
            {"step_status", h.step_status}, {"seconds", h.seconds}, {"polished_spheres", h.polished},
            {"held_spheres", h.held}, {"ratio_in", h.ratio_in}, {"ratio_out", h.ratio_out},
            {"contacts_in", h.contacts_in}, {"contacts_out", h.contacts_out}, {"contacts_common", h.contacts_common},
            {"max_displacement_d", h.max_displacement}, {"mean_normal_change", h.mean_normal_change},
            {"mean_tangential_change", h.mean_tangential_change}});
  return j;
}

nlohmann::json settle_json(const SettleSummary& s, const ImplicitOptions& o) {
  nlohmann::json j = {{"rounds", o.settle.rounds}, {"ran", s.ran}};
  if (!s.ran) return j;
  j.update({{"balanced", s.balanced}, {"end", s.end}, {"passes", s.passes}, {"free_pass", s.free_pass},
            {"underconstrained_drag_steps", o.settle.underconstrained_drag_steps}, {"steps", s.steps}, {"spheres", s.spheres},
            {"frozen", s.frozen}, {"squeezed", s.squeezed}, {"ratio_in", s.ratio_in}, {"ratio_out", s.ratio_out},
            {"max_displacement_d", s.max_displacement}, {"goal_ratio", s.goal_ratio}, {"tail", s.tail},
            {"tail_steps", s.tail_steps}, {"contacts_in", s.contacts_in},
            {"contacts_out", s.contacts_out}, {"contacts_common", s.contacts_common},
            {"mean_normal_change", s.mean_normal_change}, {"seconds", s.seconds},
            {"tangential_dashpot", contact::to_string(o.settle.tangential_dashpot)}});
  return j;
}

}  // namespace

nlohmann::json ImplicitResult::summary_json() const {
  const auto& s = summary;
  nlohmann::json j;
  j["route"] = "implicit";
  j["converged"] = s.converged;
  j["stop_reason"] = to_string(s.stop_reason);
  j["message"] = s.message;
  j["iterations"] = {{"outer", s.outer_iterations}, {"newton", s.newton_iterations},
                     {"load_steps", s.load_steps}, {"outer_per_load_step", s.outer_iterations_per_load_step},
                     {"factorizations", s.factorizations}, {"symbolic_analyses", s.symbolic_analyses},
                     {"shifted_factorizations", s.shifted_factorizations}, {"neighbor_rebuilds", s.neighbor_rebuilds}};
  j["residual"] = {{"max_force_ratio", s.max_force_ratio}, {"mean_force_ratio", s.mean_force_ratio},
                   {"max_torque_ratio", s.max_torque_ratio}, {"target_force_ratio", options.target_force_ratio}};
  j["stages"] = stages_json(s);
  write_histories(s, j);
  j["consistent_polish"] = polish_json(s, options);
  j["local_patches"] = {{"fraction", options.patches.fraction}, {"radius_d", options.patches.radius},
                        {"rounds", s.patch_rounds}, {"spheres", s.patch_spheres}, {"seconds", s.seconds_patches}};
  j["history_polish"] = history_polish_json(s.history_polish, options);
  j["settle"] = settle_json(s.settle, options);
  j["ratio_ceiling"] = {{"max_ratio_growth", options.max_ratio_growth},
                        {"ceiling", s.ratio_ceiling > 0 ? nlohmann::json(s.ratio_ceiling) : nlohmann::json(nullptr)},
                        {"reverted_stages", s.reverted_stages}};
  j["pseudo_transient"] = transient_json(s);
  {
    nlohmann::json w = nlohmann::json::array();
    for (const auto& q : s.worst_spheres)
      w.push_back({{"index", q.index}, {"id", q.id}, {"force_ratio", q.force_ratio}, {"torque_ratio", q.torque_ratio},
                   {"contacts", q.contacts}, {"sliding", q.sliding}});
    j["worst_spheres"] = w;
  }
  j["n_mobile"] = s.n_mobile;
  j["n_fixed"] = s.n_fixed;
  j["n_contacts"] = s.n_contacts;
  j["z_mean"] = s.z_mean;
  j["sliding_fraction"] = s.sliding_fraction;  // Newton: |F_t| at the cap
  j["n_sliding"] = s.n_sliding;
  j["q"] = {{"newton", s.sliding_fraction}, {"ipopt", nullptr}};
  if (friction && friction->ok() && friction->summary.n_contacts)
    j["q"]["ipopt"] = static_cast<double>(friction->summary.n_sliding) / static_cast<double>(friction->summary.n_contacts);
  j["rattlers"] = {{"policy", to_string(options.rattlers.policy)},
                   {"frozen", s.frozen_rattlers},
                   {"frozen_few_contacts", s.frozen_few_contacts},
                   {"fewer_than_two_contacts", s.underconstrained}};
  j["seconds"] = {{"total", s.seconds_total}, {"stage1", s.seconds_stage1}, {"stage2", s.seconds_stage2},
                  {"transient", s.seconds_transient},
                  {"newton", s.seconds_newton}, {"factorize", s.seconds_factorize}, {"residual", s.seconds_residual},
                  {"neighbors", s.seconds_neighbors}};
  j["scales"] = {{"force_N", s.force_scale}, {"length_m", s.length_scale}};
  j["options"] = options.to_json();
  const Material& m = state.material;
  j["material"] = {{"name", m.name}, {"youngs_modulus_Pa", m.youngs_modulus}, {"poisson_ratio", m.poisson_ratio},
                   {"density_kg_m3", m.density}, {"friction", m.friction}, {"bead_diameter_m", state.diameter}};
  j["friction_stage"] = friction ? friction_json(*friction, options, state) : nlohmann::json{{"status", s.friction_stage_text()}};
  return j;
}

}  // namespace packrelax::implicit
