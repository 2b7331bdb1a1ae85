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
  AnalysisCliOptions analysis;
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
  const analysis::AnalysisResult result = analysis::analyze(state, make_analysis_options(a.analysis));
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
  add_analysis_options(*cmd, args->analysis);
  cmd->add_option("-o,--out", args->out, "Output directory")->required();
  return [args] { return run_analyze(*args); };
}

}  // namespace packrelax::cli
