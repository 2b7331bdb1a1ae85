// `packrelax relax`: the virtual-packing protocol (paper §IV) — nominal diameter, mobile/fixed
// selection, relaxation to a static state by the chosen route — and the run directory.
//   --mode explicit : Hertz–Mindlin DEM, event-driven, to a quasi-static stop (src/relax)
//   --mode implicit : sparse Newton (CHOLMOD) + Ipopt friction stage (solvers/newton, friction)
#include <iostream>

#include "cli_common.hpp"
#include "commands.hpp"
#include "output_dir.hpp"
#include "route_runner.hpp"

namespace packrelax::cli {
namespace {

struct RelaxArgs {
  PackingInputOptions input;
  MaterialCliOptions material;
  RegionCliOptions region;
  RouteCliOptions route;
  std::string out;
  bool overwrite = false;
};

int run_relax(const RelaxArgs& a) {
  const relax::RouteOptions options = route_options(a.route, a.out);
  const Material material = make_material(a.material);
  prepare_output_directory(a.out);
  LoadedPacking lp = load_packing(a.input, material, 2);
  Packing& p = lp.packing;
  const ContainerFit fit = fit_container(p, make_container_options(a.region));
  const RegionSummary region = select_region(p, fit, make_region_options(a.region));
  std::cerr << "relax: " << p.size() << " spheres, d = " << p.nominal_diameter << " m (" << lp.diameter_source
            << ")\n"
            << region.describe() << "\n";
  prepare_run_directory(a.out, a.overwrite, options.dem.resume_from);
  relax::ProgressSink sink;
  const relax::Outcome r = relax::relax(p, material, options, &sink);
  relax::write_outcome(a.out, r);
  std::cerr << "relax: " << r.message << "\nrelax: wrote " << a.out << "\n";
  return exit_code(r.status);
}

}  // namespace

Command add_relax_command(CLI::App& app) {
  auto args = std::make_shared<RelaxArgs>();
  CLI::App* cmd = app.add_subcommand("relax", "Relax the mobile spheres to a static state (explicit DEM or implicit)");
  add_packing_options(*cmd, args->input);
  add_material_options(*cmd, args->material);
  add_region_options(*cmd, args->region);
  add_route_options(*cmd, args->route);
  cmd->add_option("-o,--out", args->out, "Run directory")->required();
  add_overwrite_option(*cmd, args->overwrite);
  return [args] { return run_relax(*args); };
}

}  // namespace packrelax::cli
