#include "route_runner.hpp"

#include <iostream>
#include <sstream>

#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "relax/implicit/implicit.hpp"
#include "relax/explicit/explicit_relax.hpp"
#include "relax/hybrid/hybrid.hpp"
#include "relax/run_dir.hpp"

namespace packrelax::cli {
namespace {

void write_residual_history(const std::filesystem::path& path, const implicit::ImplicitSummary& s) {
  write_file_atomically(path, [&](std::ostream& os) {
    CsvWriter w(os, {"outer_iteration", "max_force_or_torque_ratio"});
    for (std::size_t k = 0; k < s.residual_history.size(); ++k) {
      w << static_cast<std::int64_t>(k) << s.residual_history[k].ratio;
      w.end_row();
    }
  });
}

}  // namespace

Route parse_route(const std::string& name) {
  if (name == "explicit") return Route::Explicit;
  if (name == "implicit") return Route::Implicit;
  if (name == "hybrid") return Route::Hybrid;
  throw InputError("unknown mode '" + name + "' (explicit, implicit, hybrid)");
}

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
}

namespace {

relax::ExplicitOptions explicit_options(const RouteCliOptions& a, const Vec3& gravity, const std::filesystem::path& out) {
  relax::ExplicitOptions o;
  if (a.dt) o.integrator.dt = *a.dt;
  o.integrator.dt_fraction = a.dt_fraction;
  o.integrator.threads = a.threads;
  o.integrator.mass_scaling = a.mass_scaling;
  o.integrator.gravity = gravity;
  o.stop.max_steps = a.max_steps;
  o.stop.stall_steps = a.stall_steps;
  if (a.max_force_ratio > 0) o.stop.max_force_ratio = a.max_force_ratio;
  o.checkpoint_path = out / "checkpoint.bin";
  o.checkpoint_every_steps = a.checkpoint_every;
  o.progress_every_seconds = a.progress_every;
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
  if (a.progress_every > 0) {
    o.progress = &std::cerr;
    o.friction.progress = &std::cerr;  // stage 2 can take minutes on large beds
    o.friction.progress_every_seconds = a.progress_every;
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

namespace {

// A stage 2 ended by a signal: the run did not finish what it was asked to (exit 3), even though
// stage 1 converged.
bool stage2_interrupted(const std::optional<friction::FrictionResult>& f) {
  return f && f->summary.status == friction::FrictionStatus::Interrupted;
}

// One line on stage 2 for the terminal (summary.json has the full report).
std::string friction_stage_line(const std::optional<friction::FrictionResult>& f) {
  if (!f) return "";
  const auto& s = f->summary;
  double fn = 0;
  for (const auto& c : f->forces) fn += c.normal;
  std::ostringstream os;
  os << "\nfriction stage (Ipopt): " << friction::to_string(s.status) << ": " << s.message;
  // Forces of a network Ipopt did not certify (a failed or capped solve) are not a result: no numbers.
  if (f->ok())
    os << "; " << s.n_sliding << " of " << s.n_contacts << " contacts sliding; mean normal force "
       << (f->forces.empty() ? 0.0 : fn / static_cast<double>(f->forces.size()))
       << " N (the history-free network: no trapped stress)";
  return os.str();
}

}  // namespace

RelaxOutcome relax_to_directory(const Packing& p, const Material& material, const RouteCliOptions& a,
                                const std::filesystem::path& out) {
  const Route route = parse_route(a.mode);
  const Vec3 gravity(a.gravity.at(0), a.gravity.at(1), a.gravity.at(2));
  std::filesystem::create_directories(out);
  RelaxOutcome outcome;
  relax::ProgressSink sink;

  if (route == Route::Explicit) {
    relax::ExplicitOptions o = explicit_options(a, gravity, out);
    o.validate();
    relax::ExplicitResult result = relax::relax_explicit(p, material, o, &sink);
    relax::write_explicit_run(out, result);
    outcome.converged = result.summary.converged;
    outcome.message = result.summary.message;
    outcome.summary = result.summary.to_json();
    for (const auto& row : result.traces) {
      outcome.barycentre_trace_time.push_back(row.time);
      outcome.barycentre_trace_height.push_back(row.barycentre_height);
    }
    outcome.state = std::move(result.state);
    return outcome;
  }

  implicit::ImplicitOptions io = implicit_options(a, gravity);
  io.validate();
  // SIGINT/SIGTERM end the implicit stages where they are, as the wall-time limit does, and the
  // state reached is written (not converged, exit 3) instead of the process dying mid-solve.
  relax::StopSignals signals(true);
  io.stop_requested = [] { return relax::interrupt_flag().load() != 0; };
  if (route == Route::Implicit) {
    // Measured (README, Known limitations): with friction, the implicit route from the input
    // converges on the 155- and 334-mobile beds of the tests and not on the 2 836- and 6 980-mobile
    // samples (above 1e-2 after 180 s). Say so before a user waits for it.
    constexpr std::size_t kLargeBed = 1000;
    std::size_t n_mobile = 0;
    for (const Mobility m : p.mobility) n_mobile += m == Mobility::Mobile;
    if (material.friction > 0 && n_mobile > kLargeBed)
      std::cerr << "implicit: note: " << n_mobile
                << " mobile spheres with friction. The implicit route from the input has converged on beds of up to"
                   " 334 mobile spheres, not on the 2 836-mobile sample (still above a force ratio of 1e-2 after"
                   " 180 s); --mode hybrid is the route for large beds (README, Known limitations).\n";
    implicit::ImplicitResult result = implicit::relax_implicit(p, material, io);
    const nlohmann::json summary = result.summary_json();
    relax::write_run_directory(out, result.state, summary);
    write_residual_history(out / "traces.csv", result.summary);
    outcome.converged = result.summary.converged && !stage2_interrupted(result.friction);
    outcome.message = std::string(implicit::to_string(result.summary.stop_reason)) + ": " + result.summary.message +
                      friction_stage_line(result.friction);
    outcome.summary = summary;
    outcome.state = std::move(result.state);
    return outcome;
  }

  relax::HybridOptions ho;
  ho.dem = explicit_options(a, gravity, out);
  ho.implicit = io;
  ho.switch_ratio = a.hybrid_switch_ratio;
  ho.switch_hold_checks = a.hybrid_switch_hold;
  ho.patch_fraction = a.hybrid_patch_fraction;
  ho.validate();
  relax::HybridResult result = relax::relax_hybrid(p, material, ho, &sink);
  outcome.converged = result.converged && !stage2_interrupted(result.implicit.friction);
  outcome.message = result.message + friction_stage_line(result.implicit.friction);
  outcome.summary = result.summary_json();
  if (result.dem_failed) {
    relax::write_explicit_run(out, result.dem);
    outcome.state = std::move(result.dem.state);
    return outcome;
  }
  relax::write_run_directory(out, result.implicit.state, outcome.summary);
  relax::write_traces_csv(out / "traces.csv", result.dem.traces);
  outcome.state = std::move(result.implicit.state);
  return outcome;
}

}  // namespace packrelax::cli
