// `packrelax analyze`: every structural (and, for a relaxed state, force) quantity of the paper
// from one StaticState — a run directory written by `relax`, or a raw packing file (geometry only).
#include <filesystem>
#include <iostream>

#include "analysis/analysis.hpp"
#include "cli_common.hpp"
#include "commands.hpp"
#include "io/state_io.hpp"
#include "output_dir.hpp"
#include "relax/run_dir.hpp"

namespace packrelax::cli {
namespace {

struct AnalyzeArgs {
  PackingInputOptions input;  // input.path is a run directory or a packing file
  MaterialCliOptions material;
  RegionCliOptions region;
  double margin = 4.0;
  double mobile_margin = 0.0;
  double q_epsilon = kSlipThresholdEpsilon;  // the routes' `sliding` flag uses the same
  std::string out;
};

int run_analyze(const AnalyzeArgs& a) {
  prepare_output_directory(a.out);
  StaticState state;
  if (std::filesystem::is_directory(a.input.path)) {
    relax::require_complete_run_directory(a.input.path);
    state = read_state(a.input.path);
    std::cerr << "analyze: run directory " << a.input.path << " (route " << state.route << ", "
              << state.size() << " spheres, " << state.contacts.size() << " contacts)\n";
  } else {
    const Material material = make_material(a.material);
    LoadedPacking lp = load_packing(a.input, material, 2);
    const ContainerFit fit = fit_container(lp.packing, make_container_options(a.region));
    const RegionSummary region = select_region(lp.packing, fit, make_region_options(a.region));
    std::cerr << "analyze: raw packing " << a.input.path << " (" << lp.packing.size() << " spheres; "
              << region.describe() << ")\n"
              << "analyze: no forces in a raw packing: q, z_iso, l* and the force quantities are unavailable\n";
    state = raw_state(lp.packing, material);
  }
  analysis::AnalysisOptions opt;
  opt.margin = a.margin;
  opt.mobile_margin = a.mobile_margin;
  opt.q_epsilon = a.q_epsilon;
  opt.validate();
  const analysis::AnalysisResult result = analysis::analyze(state, opt);
  analysis::write_analysis(a.out, result);
  analysis::write_analysis_vtk(a.out, state, result);
  std::cerr << "analyze: wrote " << a.out << "/analysis.json, tables.md, the curves and spheres.vtp/contacts.vtp\n";
  return 0;
}

}  // namespace

Command add_analyze_command(CLI::App& app) {
  auto args = std::make_shared<AnalyzeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "analyze", "Structure, contacts, isostaticity and forces of a relaxed state (run dir) or a raw packing");
  add_packing_options(*cmd, args->input);
  add_material_options(*cmd, args->material);
  add_region_options(*cmd, args->region);
  cmd->add_option("--margin", args->margin,
                  "Raw input without fixed spheres: analyse spheres this deep inside the hull [d]")
      ->capture_default_str();
  cmd->add_option("--mobile-margin", args->mobile_margin,
                  "Shrink the analysed mobile region by this distance from the fixed spheres [d]")
      ->capture_default_str();
  cmd->add_option("--q-epsilon", args->q_epsilon,
                  "q counts contacts with |Ft| >= mu Fn (1 - eps); the default is the definition of the routes' "
                  "sliding flag")
      ->capture_default_str();
  cmd->add_option("-o,--out", args->out, "Output directory")->required();
  return [args] { return run_analyze(*args); };
}

}  // namespace packrelax::cli
