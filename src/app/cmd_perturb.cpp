// `packrelax perturb`: a tomography-like input from an ideal packing (polydisperse radii, jittered
// centres), reproducible for a seed. Lengths stay in the input file's units.
#include <iostream>

#include "cli_common.hpp"
#include "commands.hpp"
#include "geometry/perturb.hpp"
#include "io/packing_writer.hpp"

namespace packrelax::cli {
namespace {

struct PerturbArgs {
  PackingInputOptions input;
  PerturbOptions perturb;
  std::string jitter = "per-coordinate";
  std::string out;
};

int run_perturb(PerturbArgs& a) {
  a.perturb.jitter = a.jitter == "isotropic" ? JitterModel::Isotropic : JitterModel::PerCoordinate;
  a.perturb.validate();
  LoadedPacking lp = load_packing_file_units(a.input, 1);
  PerturbSummary s;
  Packing out = perturb(lp.packing, a.perturb, &s);
  write_packing_csv(a.out, out);
  std::cerr << "perturb: " << out.size() << " spheres, d = " << lp.file_diameter << " file units ("
            << lp.diameter_source << ")\n"
            << s.describe() << "\nwrote " << a.out << "\n";
  return 0;
}

}  // namespace

Command add_perturb_command(CLI::App& app) {
  auto args = std::make_shared<PerturbArgs>();
  CLI::App* cmd = app.add_subcommand(
      "perturb",
      "Make a tomography-like input: rewrite the radius column and jitter the centres. The geometry stays "
      "the input's plus the jitter: read at the nominal diameter (as the relaxation reads it: it ignores "
      "the radius column) neighbours overlap by ~E d, not by ~0.56 S d as in a polydisperse pour "
      "(generate --polydispersity)");
  add_packing_options(*cmd, args->input);
  cmd->add_option("--polydispersity", args->perturb.polydispersity,
                  "Relative spread S of the radii written, r = (d/2)(1 + S g) with g standard normal redrawn "
                  "beyond +-4; it replaces every input radius (S = 0 writes d/2 for all) and moves no sphere")
      ->capture_default_str();
  cmd->add_option("--position-noise", args->perturb.position_noise,
                  "Centre jitter E, in units of d: sd per axis (--jitter isotropic: rms of the displacement length)")
      ->capture_default_str();
  cmd->add_option("--jitter", args->jitter, "Jitter model")
      ->check(CLI::IsMember({"per-coordinate", "isotropic"}))
      ->capture_default_str();
  cmd->add_option("--seed", args->perturb.seed, "Random seed")->capture_default_str();
  cmd->add_option("-o,--out", args->out, "Output file (CSV id,x,y,z,r in the input's units)")->required();
  return [args] { return run_perturb(*args); };
}

}  // namespace packrelax::cli
