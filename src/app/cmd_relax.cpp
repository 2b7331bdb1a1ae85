// `packrelax relax`: the virtual-packing protocol (paper §IV) — nominal diameter, mobile/fixed
// selection, relaxation to a static state by the chosen route — and the run directory.
//   --mode explicit : Hertz–Mindlin DEM, event-driven, to a quasi-static stop (src/relax)
//   --mode implicit : sparse Newton (CHOLMOD) + Ipopt friction stage (solvers/newton, friction)
#include <filesystem>
#include <iostream>

#include "cli_common.hpp"
#include "commands.hpp"
#include "io/csv.hpp"
#include "io/atomic_file.hpp"
#include "newton/implicit.hpp"
#include "relax/explicit_relax.hpp"
#include "relax/run_dir.hpp"

namespace packrelax::cli {
namespace {

enum class Mode { Explicit, Implicit };

struct RelaxArgs {
  PackingInputOptions input;
  MaterialCliOptions material;
  RegionCliOptions region;
  std::string mode = "explicit";
  std::optional<double> dt;
  double dt_fraction = 0.15;
  std::int64_t max_steps = 20'000'000;
  double max_force_ratio = -1;  // < 0: the route's default
  int threads = 1;
  std::string resume;
  std::int64_t checkpoint_every = 0;
  double mass_scaling = 1.0;
  double progress_every = 2.0;
  std::vector<double> gravity = {0, 0, -9.81};
  std::string out;
};

void write_residual_history(const std::filesystem::path& path, const implicit::ImplicitSummary& s) {
  write_file_atomically(path, [&](std::ostream& os) {
    CsvWriter w(os, {"outer_iteration", "max_force_or_torque_ratio"});
    for (std::size_t k = 0; k < s.residual_history.size(); ++k) {
      w << static_cast<std::int64_t>(k) << s.residual_history[k];
      w.end_row();
    }
  });
}

int run_relax(const RelaxArgs& a) {
  const Mode mode = a.mode == "implicit" ? Mode::Implicit : Mode::Explicit;
  const Material material = make_material(a.material);
  LoadedPacking lp = load_packing(a.input, material, 2);
  Packing& p = lp.packing;
  const ContainerFit fit = fit_container(p, make_container_options(a.region));
  const RegionSummary region = select_region(p, fit, make_region_options(a.region));
  std::cerr << "relax: " << p.size() << " spheres, d = " << p.nominal_diameter << " m (" << lp.diameter_source
            << ")\n"
            << region.describe() << "\n";
  const Vec3 gravity(a.gravity[0], a.gravity[1], a.gravity[2]);
  std::filesystem::create_directories(a.out);

  if (mode == Mode::Explicit) {
    relax::ExplicitOptions o;
    if (a.dt) o.integrator.dt = *a.dt;
    o.integrator.dt_fraction = a.dt_fraction;
    o.integrator.threads = a.threads;
    o.integrator.mass_scaling = a.mass_scaling;
    o.integrator.gravity = gravity;
    o.stop.max_steps = a.max_steps;
    if (a.max_force_ratio > 0) o.stop.max_force_ratio = a.max_force_ratio;
    o.checkpoint_path = std::filesystem::path(a.out) / "checkpoint.bin";
    o.checkpoint_every_steps = a.checkpoint_every;
    o.progress_every_seconds = a.progress_every;
    if (!a.resume.empty()) {
      std::filesystem::path r = a.resume;
      o.resume_from = std::filesystem::is_directory(r) ? r / "checkpoint.bin" : r;
    }
    o.validate();
    relax::ProgressSink sink;
    relax::RelaxResult result = relax::relax_explicit(p, material, o, &sink);
    relax::write_explicit_run(a.out, result);
    std::cerr << "relax: " << result.summary.message << "\nrelax: wrote " << a.out << "\n";
    return result.summary.converged ? 0 : 3;
  }

  implicit::ImplicitOptions o;
  o.gravity = gravity;
  if (a.max_force_ratio > 0) o.target_force_ratio = a.max_force_ratio;
  o.validate();
  implicit::ImplicitResult result = implicit::relax_implicit(p, material, o);
  relax::write_run_directory(a.out, result.state, result.summary_json());
  write_residual_history(std::filesystem::path(a.out) / "traces.csv", result.summary);
  std::cerr << "relax: " << result.summary.stop_reason << ": " << result.summary.message << "\nrelax: wrote "
            << a.out << "\n";
  return result.summary.converged ? 0 : 3;
}

}  // namespace

Command add_relax_command(CLI::App& app) {
  auto args = std::make_shared<RelaxArgs>();
  CLI::App* cmd = app.add_subcommand("relax", "Relax the mobile spheres to a static state (explicit DEM or implicit)");
  add_packing_options(*cmd, args->input);
  add_material_options(*cmd, args->material);
  add_region_options(*cmd, args->region);
  cmd->add_option("--mode", args->mode, "Relaxation route")->check(CLI::IsMember({"explicit", "implicit"}))
      ->capture_default_str();
  cmd->add_option("--dt", args->dt, "Explicit: time step [s] (default: --dt-fraction of the Rayleigh time)");
  cmd->add_option("--dt-fraction", args->dt_fraction, "Explicit: time step as a fraction of the Rayleigh time")
      ->capture_default_str();
  cmd->add_option("--max-steps", args->max_steps, "Explicit: step limit (reaching it = not converged)")
      ->capture_default_str();
  cmd->add_option("--max-force-ratio", args->max_force_ratio,
                  "Stop criterion max|F_i + m_i g| / <|F_c|> (default: explicit 1e-4, implicit 1e-10)");
  cmd->add_option("--threads", args->threads, "Explicit: OpenMP threads of the force loop")->capture_default_str();
  cmd->add_option("--mass-scaling", args->mass_scaling, "Explicit: mass scaling factor (1 = off; reported)")
      ->capture_default_str();
  cmd->add_option("--gravity", args->gravity, "Gravity vector [m/s^2]")->expected(3)->capture_default_str();
  cmd->add_option("--checkpoint-every", args->checkpoint_every, "Explicit: checkpoint every N steps (0 = off)")
      ->capture_default_str();
  cmd->add_option("--progress-every", args->progress_every, "Seconds between progress lines on stderr (<= 0: none)")
      ->capture_default_str();
  cmd->add_option("--resume", args->resume, "Explicit: continue from a run directory's checkpoint");
  cmd->add_option("-o,--out", args->out, "Run directory")->required();
  return [args] { return run_relax(*args); };
}

}  // namespace packrelax::cli
