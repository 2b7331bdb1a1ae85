// `packrelax generate`: a seeded DEM pour into a vertical cylinder with a floor (generate/pour.hpp),
// written as a CSV (id,x,y,z,r; r is each bead's own radius) in units of d (default) or metres, with
// a JSON sidecar (OUT.json) that records every parameter and how the pour ended. Exit 3, and nothing written, if it did not settle.
#include <cstdio>
#include <iostream>

#include "cli_common.hpp"
#include "commands.hpp"
#include "generate/pour.hpp"
#include "io/json_io.hpp"
#include "io/packing_writer.hpp"
#include "output_dir.hpp"

namespace packrelax::cli {
namespace {

struct GenerateArgs {
  generate::PourOptions pour;
  MaterialCliOptions material;
  std::optional<double> bead_diameter;
  std::string unit = "d";
  std::string out;
  bool overwrite = false;
};

int run_generate(GenerateArgs& a) {
  a.pour.material = make_material(a.material);
  if (a.bead_diameter) a.pour.material.bead_diameter = *a.bead_diameter;
  a.pour.validate();
  // The output location is checked (and with --overwrite cleared) before the pour, which can take minutes.
  prepare_output_files({a.out, a.out + ".json"}, a.overwrite);
  const double d = a.pour.material.bead_diameter;
  std::fprintf(stderr,
               "generate: pouring %zu spheres (d = %.4g m, polydispersity %.3g, %s, pour friction %.3g) into a "
               "cylinder of %.4g d, seed %llu\n",
               a.pour.n_spheres, d, a.pour.polydispersity, a.pour.material.name.c_str(), a.pour.material.friction,
               a.pour.container_diameter, static_cast<unsigned long long>(a.pour.seed));
  auto progress = [](const generate::PourProgress& p) {
    char eta[48] = "? (settling)";
    if (p.eta_seconds >= 0) std::snprintf(eta, sizeof eta, "~%.0fs (fall-time estimate)", p.eta_seconds);
    std::fprintf(stderr, "[generate] step %lld  t = %.4f s  <E_kin>/mgd = %.2e  max|F|/<Fc> = %.2e  %.0f steps/s  ETA %s\n",
                 static_cast<long long>(p.step), p.simulated_time, p.kinetic_per_sphere, p.max_force_ratio,
                 p.steps_per_second, eta);
  };
  generate::PourResult r = generate::pour_cylinder(a.pour, progress);
  const generate::PourSummary& s = r.summary;
  std::fprintf(stderr, "generate: %s after %lld steps (%.4f s simulated, %.1f s wall); bed height %.2f d, z = %.2f, max overlap %.2e d\n",
               s.settled() ? "settled" : "NOT settled", static_cast<long long>(s.steps), s.simulated_time, s.wall_seconds,
               s.bed_height, s.z_mean, s.max_overlap);
  if (a.pour.polydispersity > 0)
    std::fprintf(stderr, "generate: diameters mean %.5f d, sd/mean %.5f, range [%.5f, %.5f] d\n", s.diameters.mean,
                 s.diameters.sd_over_mean, s.diameters.min, s.diameters.max);
  if (!s.settled()) {
    std::cerr << "generate: " << s.message << "; nothing written (raise --max-steps or loosen --settle-*)\n";
    return 3;
  }
  Packing out = r.packing;
  if (a.unit == "d") {
    for (Vec3& c : out.centres) c /= d;
    for (double& x : out.radii) x /= d;
    out.nominal_diameter = 1.0;
  }
  nlohmann::json j = s.to_json(a.pour);
  j["length_unit"] = a.unit;
  j["file"] = a.out;
  j["read_with"] = a.unit == "d" ? "--length-unit d --diameter 1" : "--length-unit m";
  write_packing_csv(a.out, out);
  write_json(a.out + ".json", j);
  std::cerr << "wrote " << a.out << " and " << a.out << ".json\n";
  return 0;
}

}  // namespace

Command add_generate_command(CLI::App& app) {
  auto a = std::make_shared<GenerateArgs>();
  CLI::App* cmd = app.add_subcommand("generate", "Pour a packing (DEM) into a vertical cylinder with a floor, reproducibly for a seed");
  cmd->add_option("-n,--spheres", a->pour.n_spheres, "Number of spheres N")->capture_default_str();
  cmd->add_option("--polydispersity", a->pour.polydispersity,
                  "Spread S of the bead diameters, sd/mean (0 = equal beads): normal with mean d, truncated at "
                  "d (1 +- 3S) by redrawing, scaled so that the truncated distribution has sd/mean exactly S; "
                  "every bead pours with its own radius, which the r column records")
      ->capture_default_str();
  cmd->add_option("--container-diameter", a->pour.container_diameter, "Inner diameter of the cylinder, in d")
      ->capture_default_str();
  add_material_options(*cmd, a->material);  // --friction is the pour friction
  cmd->add_option("--bead-diameter", a->bead_diameter, "Bead diameter d [m] (default: the material preset's)");
  cmd->add_option("--stiffness-scale", a->pour.stiffness_scale, "Young's modulus during the pour, as a fraction of the material's")
      ->capture_default_str();
  cmd->add_option("--initial-packing-fraction", a->pour.initial_packing_fraction, "Packing fraction of the loose deposit")
      ->capture_default_str();
  cmd->add_option("--drag-time", a->pour.drag_time, "Drag time constant of the settling phase, in sqrt(d/g)")
      ->capture_default_str();
  cmd->add_option("--seed", a->pour.seed, "Random seed")->capture_default_str();
  cmd->add_option("--threads", a->pour.threads, "OpenMP threads (results do not depend on it)")->capture_default_str();
  cmd->add_option("--max-steps", a->pour.max_steps, "Step limit (exit 3 if not settled by then)")->capture_default_str();
  cmd->add_option("--settle-force-ratio", a->pour.settle_force_ratio, "Settled when max|F_i|/<|F_c|> is below this")
      ->capture_default_str();
  cmd->add_option("--settle-kinetic", a->pour.settle_kinetic, "... and <E_kin> per sphere / (m g d) below this")
      ->capture_default_str();
  cmd->add_option("--output-unit", a->unit, "Length unit of the file: d (floor z = 0, axis at the origin) or m")
      ->check(CLI::IsMember({"d", "m"}))
      ->capture_default_str();
  cmd->add_option("-o,--out", a->out, "Output CSV (id,x,y,z,r); a JSON sidecar OUT.json records the parameters")->required();
  add_overwrite_option(*cmd, a->overwrite);
  return [a] { return run_generate(*a); };
}

}  // namespace packrelax::cli
