// Implicit-route run on the shipped cylinder sample (data/voropp_pack_cylinder.txt, 2300 spheres,
// id x y z in units of d), made tomography-like with geometry/perturb (S = 0.02, E = 0.001, seed 1),
// acrylic, d = 1.59 mm, 1 g; mobile = spheres at least 4 d inside the fitted cylinder (wall, floor,
// top). Prints wall time, iterations, the force/torque ratios, n_contacts, z_mean, sliding
// fractions (Newton and Ipopt) and the rattler report; with --json also the summary.json block.
//
// Usage: bench_implicit [FILE] [--target R] [--no-friction-stage] [--mu MU] [--json] [--quiet]
//                       [--noise E] [--poly S] [--load-steps K] [--max-step D] [--damping C]
//                       [--inner-rel R] [--omega W]
//                       [--ipopt-print-level L] [--ipopt-cold-start] [--ipopt-tol T]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "geometry/container.hpp"
#include "geometry/perturb.hpp"
#include "geometry/region.hpp"
#include "relax/implicit/implicit.hpp"

using namespace packrelax;

int main(int argc, char** argv) {
  std::string file = (std::filesystem::path(__FILE__).parent_path().parent_path() / "data" / "voropp_pack_cylinder.txt").string();
  double target = 1e-10, mu = -1, noise = 0.001, poly = 0.02;
  bool stage2 = true, json = false, quiet = false, ipopt_cold = false;
  int load_steps = -1;
  double max_step = -1, damping = -1, inner_rel = -1, omega = -1;
  int ipopt_print = 0;
  double ipopt_tol = -1;
  for (int a = 1; a < argc; ++a) {
    const std::string s = argv[a];
    auto next = [&]() -> const char* {
      if (a + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", s.c_str());
        std::exit(2);
      }
      return argv[++a];
    };
    if (s == "--target") target = std::atof(next());
    else if (s == "--mu") mu = std::atof(next());
    else if (s == "--noise") noise = std::atof(next());
    else if (s == "--poly") poly = std::atof(next());
    else if (s == "--load-steps") load_steps = std::atoi(next());
    else if (s == "--max-step") max_step = std::atof(next());
    else if (s == "--damping") damping = std::atof(next());
    else if (s == "--omega") omega = std::atof(next());
    else if (s == "--inner-rel") inner_rel = std::atof(next());
    else if (s == "--no-friction-stage") stage2 = false;
    else if (s == "--ipopt-print-level") ipopt_print = std::atoi(next());
    else if (s == "--ipopt-cold-start") ipopt_cold = true;
    else if (s == "--ipopt-tol") ipopt_tol = std::atof(next());
    else if (s == "--json") json = true;
    else if (s == "--quiet") quiet = true;
    else file = s;
  }
  const double d = 1.59e-3;
  std::ifstream in(file);
  if (!in) {
    std::fprintf(stderr, "cannot open %s\n", file.c_str());
    return 2;
  }
  Packing ideal;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    long long id;
    double x, y, z;
    if (!(ls >> id >> x >> y >> z)) continue;
    ideal.ids.push_back(id);
    ideal.centres.emplace_back(x * d, y * d, z * d);
  }
  ideal.nominal_diameter = d;
  ideal.source = file;
  try {
    PerturbOptions po;
    po.polydispersity = poly;
    po.position_noise = noise;
    PerturbSummary ps;
    Packing p = perturb(ideal, po, &ps);
    const ContainerFit fit = fit_container(p);
    RegionOptions ro;
    ro.shell = 4.0;
    const RegionSummary rs = select_region(p, fit, ro);
    Material m = Material::preset("acrylic");
    if (mu >= 0) m.friction = mu;
    std::printf("packing %s: %zu spheres; perturb S = %g, E = %g (%s)\n", file.c_str(), p.size(), poly, noise,
                ps.describe().c_str());
    std::printf("container: %s, wall radius %.3f d; region: %s\n", to_string(fit.kind), fit.wall_radius, rs.describe().c_str());
    implicit::ImplicitOptions o;
    o.target_force_ratio = target;
    o.friction_stage = stage2 ? implicit::FrictionStage::On : implicit::FrictionStage::Off;
    if (load_steps > 0) o.load_steps = load_steps;
    if (max_step > 0) o.max_step = max_step;
    if (damping >= 0) o.step_damping = damping;
    if (omega > 0) o.lagged.relaxation = omega, o.lagged.relaxation_min = std::min(o.lagged.relaxation_min, omega);
    if (inner_rel > 0) o.lagged.inner_relative_tolerance = inner_rel;
    o.friction.print_level = ipopt_print;
    if (ipopt_cold) o.friction.warm_start = friction::WarmStart::None;
    if (ipopt_tol > 0) o.friction.tolerance = ipopt_tol;
    if (!quiet) o.progress = &std::cout;
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = implicit::relax_implicit(p, m, o);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto& S = r.summary;
    std::printf("\nimplicit: %s (%s) — %s\n", S.converged ? "CONVERGED" : "NOT CONVERGED", implicit::to_string(S.stop_reason),
                S.message.c_str());
    std::printf("wall %.2f s (stage 1 %.2f s: newton %.2f s, neighbours %.2f s; stage 2 %.2f s)\n", wall, S.seconds_stage1,
                S.seconds_newton, S.seconds_neighbors, S.seconds_stage2);
    std::printf("load steps %d, outer iterations %d, newton iterations %d, factorisations %d (symbolic %d, shifted %d)\n",
                S.load_steps, S.outer_iterations, S.newton_iterations, S.factorizations, S.symbolic_analyses,
                S.shifted_factorizations);
    std::printf("max force ratio %.3e, mean force ratio %.3e, max torque ratio %.3e\n", S.max_force_ratio,
                S.mean_force_ratio, S.max_torque_ratio);
    std::printf("n_mobile %zu, n_fixed %zu, n_contacts %zu, z_mean %.4f, Newton sliding fraction %.4f (%zu)\n", S.n_mobile,
                S.n_fixed, S.n_contacts, S.z_mean, S.sliding_fraction, S.n_sliding);
    std::printf("rattlers: %zu frozen (no contact), %zu with one or two contacts frozen, %zu under-constrained reported\n",
                S.frozen_rattlers.size(), S.frozen_few_contacts.size(), S.underconstrained.size());
    if (r.friction) {
      const auto& f = r.friction->summary;
      std::printf("stage 2 (Ipopt): %s, %d iterations, %.2f s, max imbalance %.2e, sliding %zu / %zu contacts", friction::to_string(f.status),
                  f.iterations, f.seconds, f.max_imbalance_ratio, f.n_sliding, f.n_contacts);
      for (const auto& t : f.sliding_by_mobilisation) std::printf("; mob tol %.0e: %zu", t.threshold, t.count);
      std::printf("\n");
    }
    if (json) std::cout << r.summary_json().dump(1) << "\n";
    return S.converged ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
