#include "route_runner.hpp"

#include <iostream>

namespace packrelax::cli {

namespace {

// The law's switches, named on the command line as contact::to_string names them.
constexpr contact::TangentialDashpot kDashpots[] = {contact::TangentialDashpot::OutsideCap,
                                                    contact::TangentialDashpot::OffWhileSliding,
                                                    contact::TangentialDashpot::InsideCap};
constexpr contact::CapNormalForce kCaps[] = {contact::CapNormalForce::Elastic, contact::CapNormalForce::Total};
constexpr contact::DampingModel kDampings[] = {contact::DampingModel::CriticalRatio, contact::DampingModel::Restitution};

template <class E, std::size_t N>
std::vector<std::string> names_of(const E (&values)[N]) {
  std::vector<std::string> names;
  for (const E v : values) names.emplace_back(contact::to_string(v));
  return names;
}

// The value named `name` (the option's check has accepted the name).
template <class E, std::size_t N>
E by_name(const std::string& name, const E (&values)[N]) {
  for (const E v : values)
    if (name == contact::to_string(v)) return v;
  throw InputError("unknown contact-law value '" + name + "'");
}

// The contact law's variants (contact::LawOptions; docs/routes.md, "Variants of the law").
void add_law_options(CLI::App& cmd, RouteCliOptions& o) {
  cmd.add_option("--law", o.law,
                 "Explicit: contact law preset (paper: the paper's law; liggghts: LIGGGHTS 3.8 hertz + tangential "
                 "history; lammps: pair granular hertz/material + mindlin). The switches below override it one by one")
      ->check(CLI::IsMember({"paper", "liggghts", "lammps"}))
      ->capture_default_str();
  cmd.add_option("--tangential-dashpot", o.tangential_dashpot,
                 "Explicit: the tangential dashpot with the Coulomb cap (outside-cap: paper; off-while-sliding: "
                 "LIGGGHTS; inside-cap: LAMMPS)")
      ->check(CLI::IsMember(names_of(kDashpots)));
  cmd.add_option("--cap-normal-force", o.cap_normal_force,
                 "Explicit: the normal force of the Coulomb cap (elastic: k_n xi^1.5, paper; total: with the dashpot)")
      ->check(CLI::IsMember(names_of(kCaps)));
  cmd.add_option("--damping-model", o.damping_model,
                 "Explicit: dashpots relative to critical damping (critical-ratio, paper) or from a restitution "
                 "coefficient as LIGGGHTS's Hertz model (restitution)")
      ->check(CLI::IsMember(names_of(kDampings)));
  cmd.add_option("--restitution", o.restitution, "Explicit: restitution coefficient e of --damping-model restitution")
      ->check(CLI::Range(0.0, 1.0));
  cmd.add_option("--limit-normal-force", o.limit_normal_force,
                 "Explicit: clamp the normal force at F_n >= 0 (true: paper; false: the dashpot may pull, as the peers' "
                 "defaults)");
  cmd.add_option("--dashpot-limiter", o.dashpot_limiter,
                 "Explicit: cap the dashpots per contact at KAPPA m*/dt (tangential KAPPA (2/7) m*/dt) for the "
                 "stability of the explicit scheme, whatever --law (default 0.15; 0: none, as in LIGGGHTS and "
                 "LAMMPS)")
      ->check(CLI::Range(0.0, 1.0));
}

contact::LawOptions law_options(const RouteCliOptions& a) {
  contact::LawOptions law = contact::LawOptions::preset(a.law, a.restitution.value_or(0.5));
  if (a.tangential_dashpot) law.tangential_dashpot = by_name(*a.tangential_dashpot, kDashpots);
  if (a.cap_normal_force) law.cap_normal_force = by_name(*a.cap_normal_force, kCaps);
  if (a.damping_model) law.damping_model = by_name(*a.damping_model, kDampings);
  if (a.limit_normal_force) law.limit_normal_force = *a.limit_normal_force;
  if (a.restitution && law.damping_model != contact::DampingModel::Restitution)
    throw InputError("--restitution is used by the restitution damping model only (--damping-model restitution or "
                     "--law liggghts|lammps)");
  law.validate();
  return law;
}

}  // namespace

void add_route_options(CLI::App& cmd, RouteCliOptions& o) {
  cmd.add_option("--mode", o.mode, "Relaxation route")->check(CLI::IsMember({"explicit", "implicit", "hybrid"}))
      ->capture_default_str();
  cmd.add_option("--dt", o.dt, "Explicit: time step [s] (default: --dt-fraction of the Rayleigh time)");
  cmd.add_option("--dt-fraction", o.dt_fraction, "Explicit: time step as a fraction of the Rayleigh time")
      ->capture_default_str();
  cmd.add_option("--max-steps", o.max_steps, "Explicit: step limit (reaching it = not converged)")
      ->capture_default_str();
  cmd.add_option("--stall-steps", o.stall_steps,
                 "Explicit: end the run, not converged (stop_reason stalled), when its worst criterion has not "
                 "fallen by 10 % in this many steps (0: off; converging runs have plateaus of up to ~1e6 steps)")
      ->capture_default_str();
  cmd.add_option("--settle-drag-steps", o.settle_drag_steps,
                 "Explicit: once the force criteria hold and only E_kin/E_el does not, a drag on the rotations "
                 "with this time constant in steps removes the spin the contacts cannot dissipate (0: off)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--settle-after-steps", o.settle_after_steps,
                 "Explicit: the settling drag waits until the force criteria have held this many steps")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--max-force-ratio", o.max_force_ratio,
                 "Stop criterion max|F_i + m_i g| / <|F_c|> (default: explicit 1e-4, implicit 1e-10)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--threads", o.threads, "Explicit: OpenMP threads of the force loop")->capture_default_str();
  cmd.add_option("--mass-scaling", o.mass_scaling, "Explicit: mass scaling factor (1 = off; reported)")
      ->capture_default_str();
  cmd.add_option("--gravity", o.gravity, "Gravity vector [m/s^2]")->expected(3)->capture_default_str();
  cmd.add_option("--checkpoint-every", o.checkpoint_every, "Explicit: checkpoint every N steps (0 = off)")
      ->capture_default_str();
  cmd.add_option("--progress-every", o.progress_every, "Seconds between progress lines on stderr (<= 0: none)")
      ->capture_default_str();
  cmd.add_option("--progress-every-checks", o.progress_every_checks,
                 "A progress line every N DEM residual checks and every N Ipopt iterations, instead of "
                 "--progress-every seconds (0: off)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  add_law_options(cmd, o);
  cmd.add_option("--resume", o.resume, "Explicit: continue from a run directory's checkpoint");
  cmd.add_option("--friction-stage", o.friction_stage,
                 "Implicit/hybrid: Ipopt friction-constrained force stage (on: after a converged stage 1)")
      ->check(CLI::IsMember({"off", "on", "always"}))
      ->capture_default_str();
  cmd.add_option("--friction-start", o.friction_start,
                 "Implicit/hybrid: where Ipopt starts (auto: from the stage-1 forces unless they carry a "
                 "self-stress above 100 bead weights per contact; warm: from them; cold: uniform)")
      ->check(CLI::IsMember({"auto", "warm", "cold"}))
      ->capture_default_str();
  cmd.add_option("--friction-ordering", o.friction_ordering,
                 "Implicit/hybrid: fill-reducing ordering of Ipopt's KKT factorisation (MUMPS)")
      ->check(CLI::IsMember({"scotch", "amd"}))
      ->capture_default_str();
  cmd.add_option("--friction-curvature", o.friction_curvature,
                 "Implicit/hybrid: the Coulomb cones' curvature in Ipopt's Hessian (convex: only multipliers "
                 "of the solution's sign, positive semi-definite at every iterate; exact: as Ipopt estimates them)")
      ->check(CLI::IsMember({"convex", "exact"}))
      ->capture_default_str();
  cmd.add_option("--friction-seconds", o.friction_seconds,
                 "Implicit/hybrid: Ipopt CPU cap per stage-2 solve [s] (0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--hybrid-switch-ratio", o.hybrid_switch_ratio,
                 "Hybrid: run the DEM until this max force ratio (or --max-steps), then the implicit stages")
      ->capture_default_str();
  cmd.add_option("--hybrid-switch-hold", o.hybrid_switch_hold,
                 "Hybrid: the switch ratio must hold at this many successive DEM residual checks")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd.add_option("--hybrid-patch-fraction", o.hybrid_patch_fraction,
                 "Hybrid: relax the spheres above this fraction of the max force ratio, with their neighbours, "
                 "before and between polish passes (0: off)")
      ->capture_default_str();
  cmd.add_option("--hybrid-transient-restarts", o.hybrid_transient_restarts,
                 "Hybrid: pseudo-transient restarts of the implicit stage when its Newton stages are stuck (each "
                 "an overdamped path of its own, ended after 160 000 / n_mobile steps, 20 to 400, without a 10 % gain); 0: none")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--hybrid-max-growth", o.hybrid_max_growth,
                 "Hybrid: no implicit stage may take the max force ratio above this factor times the DEM's (a "
                 "stage that does is undone); 0: off")
      ->capture_default_str();
  cmd.add_option("--hybrid-history-polish", o.hybrid_history_polish,
                 "Hybrid: first solve for the positions and tangential springs closest to the DEM's forces that "
                 "balance every sphere on >= 3 contacts inside its Coulomb cones (docs/routes.md)")
      ->check(CLI::IsMember({"auto", "off"}))
      ->capture_default_str();
  cmd.add_option("--hybrid-history-polish-max", o.hybrid_history_polish_max,
                 "Hybrid: the history polish runs only on beds with at most this many spheres on >= 3 contacts "
                 "(each of its steps is one solve of the whole bed)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--hybrid-history-step", o.hybrid_history_step,
                 "Hybrid: how each history-polish step is solved: dual (Newton on the dual with CHOLMOD) or ipopt "
                 "(interior point with MUMPS)")
      ->check(CLI::IsMember({"dual", "ipopt"}))
      ->capture_default_str();
  cmd.add_option("--hybrid-settle-rounds", o.hybrid_settle_rounds,
                 "Hybrid: where the history polish does not balance the spheres on >= 3 contacts (beds above "
                 "--hybrid-history-polish-max), at most N DEM passes settle them without tangential dashpots on "
                 "sliding contacts: the first moves every sphere, the others fix those on <= 2 contacts; 0: off "
                 "(docs/routes.md)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--hybrid-settle-steps", o.hybrid_settle_steps, "Hybrid: DEM steps per settling pass, at most")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd.add_option("--hybrid-settle-handover", o.hybrid_settle_handover,
                 "Hybrid: the first settling pass, once its best max ratio is below this, ends after 100 checks "
                 "without a 10 % gain")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--hybrid-settle-polish", o.hybrid_settle_polish,
                 "Hybrid: the settling passes balance to this ratio and the Newton stages take the bed on to the "
                 "target (a last pass does if they do not within 3 outer iterations); 0: the passes go to the target")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--hybrid-settle-free-drag", o.hybrid_settle_free_drag,
                 "Hybrid: the drag, in DEM steps, on each sphere of the first settling pass while it is on <= 2 "
                 "contacts; 0: those spheres are fixed in every pass")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd.add_option("--hybrid-implicit-budget", o.hybrid_implicit_budget,
                 "Hybrid: the implicit stage's wall time at most this factor times the DEM's to the switch (at "
                 "least 10 s); when it runs out the DEM runs on as when the stage stalls; 0: no budget")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

namespace {

relax::ExplicitOptions explicit_options(const RouteCliOptions& a, const Vec3& gravity, const std::filesystem::path& out) {
  relax::ExplicitOptions o;
  if (a.dt) o.integrator.dt = *a.dt;
  o.integrator.dt_fraction = a.dt_fraction;
  if (a.dashpot_limiter) o.integrator.dashpot_stability = *a.dashpot_limiter;
  o.integrator.threads = a.threads;
  o.integrator.mass_scaling = a.mass_scaling;
  o.integrator.gravity = gravity;
  o.stop.max_steps = a.max_steps;
  o.stop.stall_steps = a.stall_steps;
  o.stop.settle_drag_steps = a.settle_drag_steps;
  o.stop.settle_after_steps = a.settle_after_steps;
  if (a.max_force_ratio > 0) o.stop.max_force_ratio = a.max_force_ratio;
  o.checkpoint_path = out / "checkpoint.bin";
  o.checkpoint_every_steps = a.checkpoint_every;
  o.progress_every_seconds = a.progress_every;
  o.progress_every_checks = a.progress_every_checks;
  o.integrator.law = law_options(a);
  if (!a.resume.empty()) {
    const std::filesystem::path r = a.resume;
    o.resume_from = std::filesystem::is_directory(r) ? r / "checkpoint.bin" : r;
  }
  return o;
}

implicit::ImplicitOptions implicit_options(const RouteCliOptions& a, const Vec3& gravity) {
  implicit::ImplicitOptions o;
  o.gravity = gravity;
  if (a.max_force_ratio > 0) o.target_force_ratio = a.max_force_ratio;
  if (a.progress_every > 0 || a.progress_every_checks > 0) {
    o.progress = &std::cerr;
    o.friction.progress = &std::cerr;  // stage 2 can take minutes on large beds
    o.friction.progress_every_seconds = a.progress_every;
    o.friction.progress_every_iterations = a.progress_every_checks;
  }
  o.friction_stage = a.friction_stage == "always" ? implicit::FrictionStage::Always
                     : a.friction_stage == "on"   ? implicit::FrictionStage::On
                                                  : implicit::FrictionStage::Off;
  o.friction.warm_start = a.friction_start == "warm"   ? friction::WarmStart::Primal
                          : a.friction_start == "cold" ? friction::WarmStart::None
                                                       : friction::WarmStart::Auto;
  o.friction.max_seconds = a.friction_seconds;
  o.friction.ordering = a.friction_ordering == "amd" ? friction::KktOrdering::Amd : friction::KktOrdering::Scotch;
  o.friction.cone_curvature =
      a.friction_curvature == "exact" ? friction::ConeCurvature::Exact : friction::ConeCurvature::Convex;
  return o;
}

}  // namespace

relax::RouteOptions route_options(const RouteCliOptions& a, const std::filesystem::path& out) {
  relax::RouteOptions o;
  o.route = relax::parse_route(a.mode);
  const Vec3 gravity(a.gravity.at(0), a.gravity.at(1), a.gravity.at(2));
  o.dem = explicit_options(a, gravity, out);
  o.implicit = implicit_options(a, gravity);
  o.hybrid.dem = o.dem;
  o.hybrid.dem.checkpoint_route = "hybrid";  // a hybrid's DEM checkpoint resumes only a hybrid run
  o.hybrid.implicit = o.implicit;
  o.hybrid.implicit.history_polish.mode =
      a.hybrid_history_polish == "off" ? implicit::HistoryPolishMode::Off : implicit::HistoryPolishMode::Auto;
  o.hybrid.implicit.history_polish.max_spheres = a.hybrid_history_polish_max;
  o.hybrid.implicit.settle.rounds = a.hybrid_settle_rounds;
  o.hybrid.implicit.settle.max_steps = a.hybrid_settle_steps;
  o.hybrid.implicit.settle.underconstrained_drag_steps = a.hybrid_settle_free_drag;
  o.hybrid.implicit.settle.handover_ratio = a.hybrid_settle_handover;
  o.hybrid.implicit.settle.polish_ratio = a.hybrid_settle_polish;
  o.hybrid.implicit.history_polish.step.method =
      a.hybrid_history_step == "ipopt" ? friction::HistoryStepMethod::Ipopt : friction::HistoryStepMethod::DualNewton;
  o.hybrid.switch_ratio = a.hybrid_switch_ratio;
  o.hybrid.switch_hold_checks = a.hybrid_switch_hold;
  o.hybrid.patch_fraction = a.hybrid_patch_fraction;
  o.hybrid.max_ratio_growth = a.hybrid_max_growth;
  o.hybrid.transient_restarts = a.hybrid_transient_restarts;
  o.hybrid.implicit_budget = a.hybrid_implicit_budget;
  return o;
}

int exit_code(relax::Status status) { return status == relax::Status::Converged ? 0 : 3; }

}  // namespace packrelax::cli
