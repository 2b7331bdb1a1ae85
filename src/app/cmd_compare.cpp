// `packrelax compare A B`: two relaxed states of the same packing (run directories written by
// `relax`, `run` or a benchmark) compared contact by contact (analysis/compare.hpp): shared
// contacts, the change of the normal forces, the contacts that left the slipping threshold, q(ε)
// of both, and how far the spheres moved from A to B.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "analysis/compare.hpp"
#include "commands.hpp"
#include "io/json_io.hpp"
#include "io/state_io.hpp"
#include "model/types.hpp"
#include "relax/run_dir.hpp"

namespace packrelax::cli {
namespace {

struct CompareArgs {
  std::string a, b, out;
  analysis::CompareOptions options;
};

StaticState read_run(const std::string& dir) {
  if (!std::filesystem::is_directory(dir)) throw InputError("compare: " + dir + " is not a run directory");
  relax::require_complete_run_directory(dir);
  return read_state(dir);
}

void print(const analysis::StateComparison& r, const CompareArgs& a, const StaticState& sa, const StaticState& sb) {
  std::printf("A %s (%s), B %s (%s)\n", a.a.c_str(), sa.route.c_str(), a.b.c_str(), sb.route.c_str());
  std::printf("contacts        A %zu  B %zu  common %zu: %.4f of A, %.4f of B, %.4f of the union\n", r.contacts_a,
              r.contacts_b, r.common, r.common_of_a, r.common_of_b, r.common_over_union);
  std::printf("bearing         (F_n >= %g <F_n>) A %zu  B %zu  common %zu: %.4f of the union\n", a.options.bearing_fraction,
              r.bearing_a, r.bearing_b, r.bearing_common, r.bearing_common_over_union);
  std::printf("normal force    sum|dF_n|/sum F_n %.3e, max |dF_n|/<F_n> %.3e over the common contacts\n",
              r.mean_normal_change, r.max_normal_change);
  std::printf("threshold       %zu common contacts at it in A (eps %g), %zu of them at it in B; median 1 - mobilisation in B "
              "of the others %.2e\n",
              r.threshold_a, a.options.q_epsilon, r.threshold_kept, r.threshold_left_median_gap);
  std::printf("q(eps)          eps:");
  for (double e : r.epsilons) std::printf(" %9.0e", e);
  std::printf("\n                A:  ");
  for (double q : r.q_a) std::printf(" %9.4f", q);
  std::printf("\n                B:  ");
  for (double q : r.q_b) std::printf(" %9.4f", q);
  std::printf("\ndisplacement    A to B over %zu spheres: mean %.3e d, max %.3e d (id %lld)\n", r.spheres_compared,
              r.mean_displacement, r.max_displacement, static_cast<long long>(r.max_displacement_id));
  std::fflush(stdout);
  if (r.mobility_differs > 0)
    std::fprintf(stderr, "compare: note: %zu spheres are fixed in one state and mobile in the other (another region or shell)\n",
                 r.mobility_differs);
  if (r.max_start_difference > 1e-9)
    std::fprintf(stderr, "compare: note: the initial positions differ by up to %.2e d: these are relaxations of two inputs\n",
                 r.max_start_difference);
}

int run_compare(const CompareArgs& a) {
  const StaticState sa = read_run(a.a), sb = read_run(a.b);
  const analysis::StateComparison r = analysis::compare_states(sa, sb, a.options);
  print(r, a, sa, sb);
  if (!a.out.empty()) {
    nlohmann::json j = r.to_json();
    j["a"] = {{"dir", a.a}, {"route", sa.route}};
    j["b"] = {{"dir", a.b}, {"route", sb.route}};
    j["options"] = {{"bearing_fraction", a.options.bearing_fraction}, {"q_epsilon", a.options.q_epsilon}};
    write_json(a.out, j);
    std::cerr << "compare: wrote " << a.out << "\n";
  }
  return 0;
}

}  // namespace

Command add_compare_command(CLI::App& app) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* cmd = app.add_subcommand("compare", "Compare two relaxed states of the same packing contact by contact (run dirs)");
  cmd->add_option("a", args->a, "First run directory (the reference, e.g. the DEM state)")->required();
  cmd->add_option("b", args->b, "Second run directory")->required();
  cmd->add_option("-o,--out", args->out, "Also write the comparison as JSON to this file");
  cmd->add_option("--bearing", args->options.bearing_fraction,
                  "Load-bearing contacts: F_n at least this fraction of their state's mean F_n")
      ->capture_default_str();
  cmd->add_option("--q-epsilon", args->options.q_epsilon, "Slipping threshold |F_t| >= mu F_n (1 - E) of the threshold counts")
      ->capture_default_str();
  return [args] { return run_compare(*args); };
}

}  // namespace packrelax::cli
