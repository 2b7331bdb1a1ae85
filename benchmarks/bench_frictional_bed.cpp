// Measurement runs on the frictional beds of the relaxation tests (tests/relax/frictional_beds.hpp:
// the shipped cylinder, the shipped tomography bed, the static-equilibrium suite's case; acrylic,
// μ = 0.28). Nothing is asserted: each case prints how the route ended (the same lines as the tests'
// runs) and the balance of every mobile sphere recomputed from the contact records by the tests'
// balance oracle (tests/common/balance_oracle.hpp).
//
// Cases (--case, repeatable; default all):
//   implicit-without-polish  the shipped cylinder, implicit, one-step path without the consistent
//                            polish: where the lagged iteration alone stalls
//   one-step                 the one-step path (PseudoTransient::Off) on the three beds
//   hybrid-switch-ratios     the shipped cylinder, hybrid, switching from the DEM at 1e-4, 3e-4, 1e-3
//   suite-hybrid             the suite's case, hybrid, switch at 1e-4
//   friction-stage-starts    stage 2 (Ipopt) on four relaxed beds from the cold and the warm start,
//                            per cone curvature and KKT ordering
// Options: --histories prints each solve's residual, polish-termination and polish-residual
// histories; --ipopt-print L sets Ipopt's print level and --ipopt-seconds S its CPU cap per solve
// (friction-stage-starts).
#include <chrono>
#include <cstdio>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "balance_oracle.hpp"
#include "frictional_beds.hpp"
#include "relax/hybrid/hybrid.hpp"
#include "relax/implicit/implicit.hpp"

using namespace packrelax;
using namespace packrelax::beds;

namespace {

struct Settings {
  bool histories = false;
  int ipopt_print = 0;
  double ipopt_seconds = friction::FrictionOptions{}.max_seconds;
};

void print_balance(const StaticState& s) {
  std::printf("  every mobile sphere (recomputed): %s\n", packrelax::testing::recompute_balance(s).describe().c_str());
  std::fflush(stdout);
}

void implicit_without_polish(const Settings& set) {
  const Material m = Material::preset("acrylic");
  implicit::ImplicitOptions o = bed_options();
  o.polish.mode = implicit::ConsistentPolish::Off;
  o.transient.mode = implicit::PseudoTransient::Off;
  print_balance(run_implicit("cylinder implicit, no polish", shipped_cylinder(m), m, o, set.histories).state);
}

void one_step(const Settings& set) {
  const Material m = Material::preset("acrylic");
  implicit::ImplicitOptions o = bed_options();
  o.transient.mode = implicit::PseudoTransient::Off;
  for (const auto& [what, p] : {std::pair<const char*, Packing>{"cylinder one-step", shipped_cylinder(m)},
                                {"tomography bed one-step", shipped_tomography_bed(m)},
                                {"suite case one-step", perturbed_cylinder_packing()}})
    print_balance(run_implicit(what, p, m, o, set.histories).state);
}

void hybrid_switch_ratios(const Settings& set) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  for (const double sw : {1e-4, 3e-4, 1e-3}) {
    char what[64];
    std::snprintf(what, sizeof what, "cylinder hybrid switch %.0e", sw);
    print_balance(run_hybrid(what, p, m, sw, bed_options(), relax::HybridOptions{}.patch_fraction, set.histories).implicit.state);
  }
}

void suite_hybrid(const Settings& set) {
  const Material m = Material::preset("acrylic");
  print_balance(run_hybrid("suite hybrid", perturbed_cylinder_packing(), m, 1e-4, bed_options(),
                           relax::HybridOptions{}.patch_fraction, set.histories)
                    .implicit.state);
}

void friction_stage_starts(const Settings& set) {
  const Material m = Material::preset("acrylic");
  std::vector<std::pair<std::string, StaticState>> states;
  {
    const Packing p = shipped_tomography_bed(m);
    states.emplace_back("tomo implicit", run_implicit("tomo implicit", p, m).state);
    states.emplace_back("tomo hybrid", run_hybrid("tomo hybrid", p, m, 1e-4).implicit.state);
    states.emplace_back("cyl implicit", run_implicit("cyl implicit", shipped_cylinder(m), m).state);
    states.emplace_back("suite implicit", run_implicit("suite implicit", perturbed_cylinder_packing(), m).state);
  }
  for (const auto& [name, s] : states) {
    const friction::FrictionProblem fp = implicit::friction_problem_at(s);
    // Per cone curvature and KKT ordering: the cold start (then the warm one if it fails), the warm
    // start (then the cold one).
    for (const auto curvature : {friction::ConeCurvature::Convex, friction::ConeCurvature::Exact})
      for (const auto ordering : {friction::KktOrdering::Amd, friction::KktOrdering::Scotch})
        for (int start = 0; start < 2; ++start) {
          friction::FrictionOptions o;
          o.ordering = ordering;
          o.cone_curvature = curvature;
          o.print_level = set.ipopt_print;
          o.max_seconds = set.ipopt_seconds;
          static const char* names[] = {"cold", "warm"};
          o.warm_start = start ? friction::WarmStart::Primal : friction::WarmStart::None;
          const auto r = friction::solve_friction(fp, o);
          std::printf("%-16s %-6s %-6s %-5s: %s it %d %.2f s, %zu dependent rows |", name.c_str(),
                      friction::to_string(curvature), friction::to_string(ordering), names[start],
                      friction::to_string(r.summary.status), r.summary.iterations, r.summary.seconds,
                      r.summary.dependent_rows);
          for (const auto& at : r.summary.attempt_log)
            std::printf(" [%s: %s %d it %.2f s]", at.start.c_str(), at.ipopt_status.c_str(), at.iterations, at.seconds);
          std::printf("\n");
          std::fflush(stdout);
        }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::pair<std::string, void (*)(const Settings&)>> cases = {
      {"implicit-without-polish", implicit_without_polish},
      {"one-step", one_step},
      {"hybrid-switch-ratios", hybrid_switch_ratios},
      {"suite-hybrid", suite_hybrid},
      {"friction-stage-starts", friction_stage_starts}};
  std::vector<std::string> names;
  for (const auto& c : cases) names.push_back(c.first);
  CLI::App app{"Measurement runs on the frictional beds of the relaxation tests (nothing is asserted)."};
  std::vector<std::string> chosen;
  Settings set;
  app.add_option("--case", chosen, "Case to run (repeatable; default: all)")->check(CLI::IsMember(names));
  app.add_flag("--histories", set.histories, "Print every solve's residual and polish histories");
  app.add_option("--ipopt-print", set.ipopt_print, "friction-stage-starts: Ipopt print level")->check(CLI::Range(0, 12));
  app.add_option("--ipopt-seconds", set.ipopt_seconds, "friction-stage-starts: Ipopt CPU cap per solve [s] (0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // help: 0; a bad option: an input error
  }
  const std::set<std::string> run(chosen.begin(), chosen.end());
  try {
    for (const auto& [name, fn] : cases) {
      if (!run.empty() && !run.count(name)) continue;
      std::printf("== %s\n", name.c_str());
      const auto t0 = std::chrono::steady_clock::now();
      fn(set);
      std::printf("== %s: %.1f s\n", name.c_str(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
  } catch (const InputError& e) {
    std::fprintf(stderr, "bench_frictional_bed: %s\n", e.what());
    return 2;
  }
  return 0;
}
