// Frictional beds (acrylic, μ = 0.28). From the input, the frictional implicit route runs the
// pseudo-transient continuation (committed implicit steps with per-sphere drag, the history measured
// from the starting geometry along that path) to a force ratio of 1e-4, then the consistent Newton
// polish with the history frozen there. The one-step path (PseudoTransient::Off: the whole relaxation
// as a single backward-Euler step) stalls on these beds: the tangential displacement since the input
// is ~10³ times the Coulomb slip distance μN/k_t, so about half the contacts slide at its solution,
// spheres on sliding contacts are near-mechanisms, and the iteration cycles. Hybrid: DEM transient,
// then implicit with the DEM springs. Every frictional case is checked on EVERY mobile sphere (no
// frozen sphere), from the state itself. The DISABLED_ tests are measurement runs
// (--gtest_also_run_disabled_tests).
#include <gtest/gtest.h>

#include "static_equilibrium_suite.hpp"

#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>

#include "geometry/container.hpp"
#include "geometry/perturb.hpp"
#include "geometry/region.hpp"
#include "relax/implicit/implicit.hpp"
#include "relax/hybrid/hybrid.hpp"

using namespace packrelax;
using namespace packrelax::implicit;

namespace {

std::filesystem::path data_file() {
  return std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "data" / "voropp_pack_cylinder.txt";
}

// The shipped cylinder, perturbed like `packrelax perturb --polydispersity 0.02 --position-noise
// 0.001 --seed 1`, mobile region selected by the default region options (155 mobile spheres).
Packing shipped_cylinder(const Material& m) {
  std::ifstream in(data_file());
  EXPECT_TRUE(in.good()) << data_file();
  Packing ideal;
  long long id;
  double x, y, z;
  const double d = m.bead_diameter;
  while (in >> id >> x >> y >> z) {
    ideal.ids.push_back(id);
    ideal.centres.emplace_back(x * d, y * d, z * d);
  }
  ideal.nominal_diameter = d;
  PerturbOptions po;
  po.polydispersity = 0.02;
  po.position_noise = 0.001;
  Packing p = perturb(ideal, po);
  select_region(p, fit_container(p), RegionOptions{});
  return p;
}

// The frictional case of the static-equilibrium suite (tests/relax/static_equilibrium_suite.cpp,
// compiled into this binary too): the same packing, not a copy of its construction.
Packing suite_case(const Material& m) {
  const packrelax::suite::SuiteCase c = packrelax::suite::perturbed_cylinder_case();
  EXPECT_EQ(c.material.friction, m.friction);
  return c.packing;
}

ImplicitOptions options() {
  ImplicitOptions o;
  o.target_force_ratio = 1e-10;
  o.friction_stage = FrictionStage::Off;
  return o;
}

// The hybrid route for the suite: silent DEM, no signal handling, the implicit options above.
relax::HybridOptions hybrid_options() {
  relax::HybridOptions ho;
  ho.dem.progress_every_seconds = 0;
  ho.dem.handle_signals = false;
  ho.implicit = options();
  return ho;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

void print(const char* what, const ImplicitSummary& s, double wall) {
  std::printf("%s: %s (%s) | %.2f s, outer %d, newton %d (polish passes %d, steps %d, failed %d) | force %.3e torque %.3e | "
              "%zu contacts, %zu sliding, frozen %zu+%zu\n",
              what, to_string(s.stop_reason), s.message.c_str(), wall, s.outer_iterations, s.newton_iterations,
              s.polish_passes, s.polish_iterations, s.failed_polish_passes, s.max_force_ratio, s.max_torque_ratio,
              s.n_contacts, s.n_sliding, s.frozen_rattlers.size(), s.frozen_few_contacts.size());
  if (s.patch_rounds > 0) std::printf("  local patches: %d rounds, %d spheres in all, %.2f s\n", s.patch_rounds, s.patch_spheres, s.seconds_patches);
  if (std::getenv("PACKRELAX_VERBOSE")) {
    std::printf("  residual history:");
    for (const auto& r : s.residual_history) std::printf(" %.2e", r.ratio);
    std::printf("\n  polish terminations:");
    for (const auto& t : s.outer_steps)
      if (t.stage == Stage::Polish) std::printf(" %s", to_string(t.polish));
    std::printf("\n  polish residuals:");
    for (const auto& t : s.outer_steps)
      if (t.stage == Stage::Polish)
        for (double r : t.residuals) std::printf(" %.2e", r);
    std::printf("\n");
  }
  std::fflush(stdout);
}

ImplicitResult run_implicit(const char* what, const Packing& p, const Material& m, ImplicitOptions o = options()) {
  const auto t0 = std::chrono::steady_clock::now();
  auto r = relax_implicit(p, m, o);
  print(what, r.summary, seconds_since(t0));
  return r;
}

relax::HybridResult run_hybrid(const char* what, const Packing& p, const Material& m, double switch_ratio,
                               ImplicitOptions o = options(), double patch_fraction = relax::HybridOptions{}.patch_fraction) {
  relax::HybridOptions ho;
  ho.patch_fraction = patch_fraction;
  ho.dem.stop.max_steps = 2'000'000;
  ho.dem.progress_every_seconds = 0;
  ho.dem.handle_signals = false;
  ho.implicit = o;
  ho.switch_ratio = switch_ratio;
  const auto t0 = std::chrono::steady_clock::now();
  auto r = relax::relax_hybrid(p, m, ho, nullptr);
  const double wall = seconds_since(t0);
  std::printf("  (DEM transient + implicit: %.2f s total, implicit stage %.2f s)\n", wall, r.implicit.summary.seconds_stage1);
  print(what, r.implicit.summary, r.implicit.summary.seconds_stage1);
  return r;
}

void expect_converged(const ImplicitSummary& s) {
  EXPECT_TRUE(s.converged) << to_string(s.stop_reason) << ": " << s.message;
  EXPECT_LE(s.max_force_ratio, 1e-10);
  EXPECT_LE(s.max_torque_ratio, 1e-10);
}

// Force and torque balance on every mobile sphere, recomputed from the state (frozen spheres are not
// excused), forces inside the Coulomb cone, fixed spheres where they were.
void expect_every_mobile_sphere_balanced(const StaticState& s, double tol = 1e-10) {
  ASSERT_FALSE(s.contacts.empty());
  double fc = 0;
  for (const ContactRecord& k : s.contacts) {
    fc += (k.normal_force * k.normal + k.tangential_force).norm();
    EXPECT_LE(k.tangential_force.norm(), s.material.friction * k.normal_force * (1 + 1e-9));
  }
  fc /= static_cast<double>(s.contacts.size());
  double wf = 0, wt = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.mobility[i] == Mobility::Fixed) {
      EXPECT_EQ(s.positions[i], s.initial_positions[i]);
      continue;
    }
    wf = std::max(wf, s.net_force[i].norm() / fc);
    wt = std::max(wt, s.net_torque[i].norm() / (fc * s.radii[i]));
  }
  EXPECT_LE(wf, tol);
  EXPECT_LE(wt, tol);
  std::printf("  every mobile sphere: max force ratio %.3e, max torque ratio %.3e\n", wf, wt);
}

// data/voropp_cylinder_tomo.csv as `packrelax relax FILE --length-unit d --diameter 1` reads it
// (x y z in d, the acrylic bead diameter, default region: 155 mobile spheres).
Packing shipped_tomography_bed(const Material& m) {
  const std::filesystem::path file =
      std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "data" / "voropp_cylinder_tomo.csv";
  std::ifstream in(file);
  EXPECT_TRUE(in.good()) << file;
  std::string line;
  std::getline(in, line);  // id,x,y,z,r
  Packing p;
  const double d = m.bead_diameter;
  while (std::getline(in, line)) {
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream ls(line);
    long long id;
    double x, y, z;
    if (!(ls >> id >> x >> y >> z)) continue;
    p.ids.push_back(id);
    p.centres.emplace_back(x * d, y * d, z * d);
  }
  p.nominal_diameter = d;
  select_region(p, fit_container(p), RegionOptions{});
  return p;
}

std::size_t count_mobile(const Packing& p) {
  return static_cast<std::size_t>(std::count(p.mobility.begin(), p.mobility.end(), Mobility::Mobile));
}

// Stage 2's program at a relaxed state, built through the public API (build_friction_problem), warm
// start = the state's own contact forces (force on the problem's sphere i).
friction::FrictionProblem stage2_problem(const StaticState& s, const Material& m) {
  EXPECT_EQ(s.material.friction, m.friction);
  friction::FrictionProblem fp = implicit::friction_problem_at(s);
  EXPECT_EQ(fp.contacts.size(), s.contacts.size());
  for (std::size_t c = 0; c < fp.contacts.size() && c < s.contacts.size(); ++c) EXPECT_EQ(fp.contacts[c].i, s.contacts[c].i);
  return fp;
}

}  // namespace

// Hybrid on the shipped cylinder (155 mobile), frictional, switching from the DEM at 3e-4: the
// lagged iteration alone stalled at 4e-7; the consistent polish takes it to the round-off floor.
// Where the outer loop stopped improving it used to freeze 4 spheres that it could not balance; the
// pseudo-transient restart now balances them too (every mobile sphere, none frozen).
TEST(FrictionalBed, HybridSwitchingEarlyConvergesWithTheConsistentPolish) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  const auto r = run_hybrid("cylinder hybrid switch 3e-4", p, m, 3e-4);
  EXPECT_TRUE(r.converged) << r.message;
  expect_converged(r.implicit.summary);
  EXPECT_GT(r.implicit.summary.polish_iterations, 0);
  EXPECT_GT(r.implicit.summary.n_sliding, 0u);  // really frictional, with sliding contacts
  expect_every_mobile_sphere_balanced(r.implicit.state);
  EXPECT_TRUE(r.implicit.summary.frozen_few_contacts.empty());
}

// The same with the active-set polish (PolishBranches::ActiveSet: each pair's stick/slip branch is
// fixed through a step's Jacobian and line search, updated after it): it must reach the same target
// on the kernel's own law, every mobile sphere balanced, with the branch updates counted.
TEST(FrictionalBed, HybridSwitchingEarlyConvergesWithTheActiveSetPolish) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  ImplicitOptions o = options();
  o.polish.branches = PolishBranches::ActiveSet;
  const auto r = run_hybrid("cylinder hybrid switch 3e-4, active-set polish", p, m, 3e-4, o);
  EXPECT_TRUE(r.converged) << r.message;
  expect_converged(r.implicit.summary);
  EXPECT_GT(r.implicit.summary.polish_iterations, 0);
  EXPECT_GE(r.implicit.summary.polish_branch_changes, 0);
  EXPECT_EQ(r.implicit.summary_json()["consistent_polish"]["branches"], "active_set");
  EXPECT_GT(r.implicit.summary.n_sliding, 0u);
  expect_every_mobile_sphere_balanced(r.implicit.state);
  std::printf("  active-set polish: %d steps, %d branch changes\n", r.implicit.summary.polish_iterations,
              r.implicit.summary.polish_branch_changes);
}

// The same bed from the perturbed input (initial force ratio ~7): the pseudo-transient path, then
// the polish, to the target on every mobile sphere, none frozen. (The one-step path reported 4e-12
// here only after freezing 5 unbalanced spheres, whose imbalance was 1.5e-3.)
TEST(FrictionalBed, ImplicitFromTheInputConvergesOnEveryMobileSphere) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  const auto r = run_implicit("cylinder implicit", p, m);
  expect_converged(r.summary);
  expect_every_mobile_sphere_balanced(r.state);
  EXPECT_TRUE(r.summary.transient_used);
  EXPECT_GT(r.summary.residual_history.front().ratio, 1.0);
  EXPECT_GT(r.summary.n_sliding, 0u);
  EXPECT_TRUE(r.summary.frozen_few_contacts.empty());
  EXPECT_TRUE(r.summary.frozen_rattlers.empty());
}

// The bed the CLI relaxes in the README (`packrelax relax data/voropp_cylinder_tomo.csv --length-unit d
// --diameter 1 --mode implicit`: 155 mobile spheres, ~465 contacts), which the one-step path left at 6.6e-4.
TEST(FrictionalBed, ImplicitOnTheShippedTomographyBedConvergesOnEveryMobileSphere) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_tomography_bed(m);
  ASSERT_EQ(count_mobile(p), 155u);
  const auto r = run_implicit("tomography bed implicit", p, m);
  expect_converged(r.summary);
  expect_every_mobile_sphere_balanced(r.state);
  EXPECT_TRUE(r.summary.frozen_few_contacts.empty());
  EXPECT_GT(r.summary.n_sliding, 0u);
}

// A stop request (ImplicitOptions::stop_requested: what the CLI's SIGINT/SIGTERM handler sets) ends
// a lagged Newton solve in progress, and so does the wall-time limit, which is polled at the same
// places. Counted polls make this deterministic: a 50 ms wall limit once meant to land inside the
// first Newton solve of this bed landed after it on a faster machine. The frictionless route has no
// pseudo-transient path: its polls are one per outer iteration and one per Newton iteration.
TEST(FrictionalBed, StopRequestEndsTheNewtonSolveInProgress) {
  Material m = Material::preset("acrylic");
  m.friction = 0;
  const Packing p = shipped_tomography_bed(m);
  ImplicitOptions o = options();
  int polls = 0;
  o.stop_requested = [&polls] { return ++polls < 0; };  // counts, never stops
  const auto ref = run_implicit("tomography bed frictionless, polls counted", p, m, o);
  expect_converged(ref.summary);
  ASSERT_FALSE(ref.summary.outer_steps.empty());
  ASSERT_GE(ref.summary.newton_iterations, 6);
  std::cout << "  " << polls << " polls, " << ref.summary.newton_iterations << " Newton iterations\n";

  int left = 4;  // true from the fifth poll on: inside the first Newton solve
  o.stop_requested = [&left] { return --left < 0; };
  o.friction_stage = FrictionStage::Always;  // even so, no stage 2 after a stop request
  const auto r = run_implicit("tomography bed frictionless, stop requested at the 5th poll", p, m, o);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_EQ(r.summary.stop_reason, StopReason::Interrupted);
  EXPECT_NE(r.summary.message.find("stop requested"), std::string::npos) << r.summary.message;
  ASSERT_EQ(r.summary.outer_steps.size(), 1u);
  EXPECT_EQ(r.summary.outer_steps.back().termination(), "interrupted");
  EXPECT_LT(r.summary.newton_iterations, ref.summary.newton_iterations);
  EXPECT_EQ(r.summary.friction_stage, FrictionStageStatus::SkippedInterrupted);
  EXPECT_FALSE(r.friction.has_value());
  EXPECT_EQ(r.state.positions.size(), p.size());
  EXPECT_GT(r.summary.max_force_ratio, ref.summary.max_force_ratio);
}

// The hybrid switch holds: the DEM hands over only after the switch ratio has held at
// switch_hold_checks successive checks, so with a hold of 10 its transient is at least 9 checks
// longer than with a hold of 1 (same deterministic DEM path), and it still converges.
TEST(FrictionalBed, HybridSwitchHoldsForSuccessiveChecks) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_tomography_bed(m);
  relax::HybridOptions ho = hybrid_options();
  ho.switch_hold_checks = 1;
  const auto once = relax::relax_hybrid(p, m, ho, nullptr);
  ho.switch_hold_checks = 10;
  const auto held = relax::relax_hybrid(p, m, ho, nullptr);
  ASSERT_EQ(once.dem.summary.stop_reason, relax::StopReason::Equilibrium);
  ASSERT_EQ(held.dem.summary.stop_reason, relax::StopReason::Equilibrium);
  EXPECT_GE(held.dem.summary.steps, once.dem.summary.steps + 9 * ho.dem.stop.check_every);
  EXPECT_LE(held.dem.summary.residual.max_force_ratio, ho.switch_ratio);
  EXPECT_TRUE(held.converged) << held.message;
  ho.switch_hold_checks = 0;
  EXPECT_THROW(relax::relax_hybrid(p, m, ho, nullptr), InputError);
  ho.switch_hold_checks = 10;
  ho.max_wall_seconds = -1;
  EXPECT_THROW(relax::relax_hybrid(p, m, ho, nullptr), InputError);
}

// A wall-time limit stops the solve where it is and returns that state (what bench_routes needs to
// compare routes at a budget): not converged, said so, every sphere still in the state.
TEST(FrictionalBed, WallTimeLimitReturnsTheStateReachedNotConverged) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_tomography_bed(m);
  ImplicitOptions o = options();
  o.max_wall_seconds = 1e-3;  // far less than the ~1 s the bed needs
  const auto r = run_implicit("tomography bed, 1 ms wall limit", p, m, o);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_EQ(r.summary.stop_reason, StopReason::WallTimeLimit);
  EXPECT_GT(r.summary.max_force_ratio, o.target_force_ratio);
  EXPECT_NE(r.summary.message.find("max_wall_seconds"), std::string::npos) << r.summary.message;
  EXPECT_EQ(r.state.positions.size(), p.centres.size());
  EXPECT_EQ(r.state.net_force.size(), p.centres.size());
  EXPECT_FALSE(r.state.contacts.empty());
  EXPECT_EQ(r.summary_json()["converged"], false);
  EXPECT_EQ(r.summary_json()["options"]["max_wall_seconds"], 1e-3);
}

TEST(FrictionalBed, DISABLED_ImplicitWithoutPolishStalls) {
  const Material m = Material::preset("acrylic");
  ImplicitOptions o = options();
  o.polish.mode = ConsistentPolish::Off;
  o.transient.mode = PseudoTransient::Off;
  run_implicit("cylinder implicit, no polish", shipped_cylinder(m), m, o);
}

// The one-step path (the route before the pseudo-transient continuation) on the three beds.
TEST(FrictionalBed, DISABLED_OneStepPathFromTheInput) {
  const Material m = Material::preset("acrylic");
  ImplicitOptions o = options();
  o.transient.mode = PseudoTransient::Off;
  for (const auto& [what, p] : {std::pair<const char*, Packing>{"cylinder one-step", shipped_cylinder(m)},
                                {"tomography bed one-step", shipped_tomography_bed(m)},
                                {"suite case one-step", suite_case(m)}}) {
    const auto r = run_implicit(what, p, m, o);
    expect_every_mobile_sphere_balanced(r.state, 1e300);  // prints the all-sphere residual
  }
}

TEST(FrictionalBed, DISABLED_HybridOnTheCylinderAtSeveralSwitchRatios) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  for (double sw : {1e-4, 3e-4, 1e-3}) {
    char what[64];
    std::snprintf(what, sizeof what, "cylinder hybrid switch %.0e", sw);
    run_hybrid(what, p, m, sw);
  }
}

TEST(FrictionalBed, DISABLED_SuiteCaseHybrid) {
  const Material m = Material::preset("acrylic");
  const Packing p = suite_case(m);
  run_hybrid("suite hybrid", p, m, 1e-4);
}

// Local patches (HybridOptions::patch_fraction, on by default): at the DEM's switch the residual sits
// on a few spheres (on the 10 000-sphere bed 24 of 2 836 above 1e-6 at 1.1e-4, the bulk below 1e-7),
// which the global polish cannot balance in place. They are relaxed in their neighbourhood first.
// On the suite's case (334 mobile) that must still give a converged state, every mobile sphere
// balanced, with the patch reported; without patches the route converges too (the comparison is
// printed).
TEST(FrictionalBed, HybridPatchesTheSpheresHoldingTheDemResidual) {
  const Material m = Material::preset("acrylic");
  const Packing p = suite_case(m);
  const auto r = run_hybrid("suite hybrid, local patches", p, m, 1e-4);
  EXPECT_TRUE(r.converged) << r.message;
  expect_converged(r.implicit.summary);
  expect_every_mobile_sphere_balanced(r.implicit.state);
  const auto& s = r.implicit.summary;
  EXPECT_GE(s.patch_rounds, 1);
  EXPECT_GT(s.patch_spheres, 0);
  EXPECT_LE(2 * s.patch_spheres, static_cast<int>(s.n_mobile) * s.patch_rounds);  // local, not the whole bed
  EXPECT_TRUE(s.frozen_few_contacts.empty());
  const auto j = r.implicit.summary_json();
  EXPECT_EQ(j["local_patches"]["rounds"], s.patch_rounds);
  EXPECT_EQ(j["local_patches"]["fraction"], relax::HybridOptions{}.patch_fraction);
  EXPECT_NE(r.message.find("local patch"), std::string::npos) << r.message;
  const auto off = run_hybrid("suite hybrid, no patches", p, m, 1e-4, options(), 0.0);
  EXPECT_TRUE(off.converged) << off.message;
  EXPECT_EQ(off.implicit.summary.patch_rounds, 0);
  expect_every_mobile_sphere_balanced(off.implicit.state);
}

// The polish's linear solves by GMRES on a stale LU (polish.krylov_iterations > 0, an inexact Newton
// with forcing term polish_krylov_tolerance): the same target on every mobile sphere, with fewer
// factorisations than polish steps.
// (The hybrid route's default; here on the implicit route, whose default is an LU every step.)
TEST(FrictionalBed, PolishWithStaleLuGmresConverges) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  ImplicitOptions o = options();
  o.polish.krylov_iterations = 20;
  const auto r = run_implicit("cylinder implicit, polish by GMRES on a stale LU", p, m, o);
  expect_converged(r.summary);
  expect_every_mobile_sphere_balanced(r.state);
  const auto& s = r.summary;
  EXPECT_EQ(r.summary_json()["consistent_polish"]["krylov_iterations"], s.polish_krylov_iterations);
  EXPECT_GT(s.polish_iterations, 0);
  EXPECT_GT(s.polish_krylov_iterations, 0);
  EXPECT_LT(s.polish_factorizations, s.polish_iterations);
  std::printf("  polish: %d steps, %d factorisations, %d GMRES iterations\n", s.polish_iterations, s.polish_factorizations,
              s.polish_krylov_iterations);
}

TEST(FrictionalBed, DISABLED_SuiteCaseImplicit) {
  const Material m = Material::preset("acrylic");
  ImplicitOptions o = options();
  const auto r = run_implicit("suite implicit", suite_case(m), m, o);
  expect_every_mobile_sphere_balanced(r.state);
}

// Robustness: the suite construction with other perturbation seeds and friction coefficients.
TEST(FrictionalBed, DISABLED_SuiteConstructionAtOtherSeedsAndFrictions) {
  for (const double mu : {0.1, 0.28, 0.5, 1.0}) {
    Material m = Material::preset("acrylic");
    m.friction = mu;
    for (const std::uint64_t seed : {1, 2, 3, 4, 5, 6, 2024}) {
      if (mu != 0.28 && seed != 2024) continue;
      const Packing p = packrelax::suite::perturbed_cylinder_packing(seed);
      char what[64];
      std::snprintf(what, sizeof what, "suite construction, seed %llu, mu %.2f", static_cast<unsigned long long>(seed), mu);
      const auto r = run_implicit(what, p, m);
      expect_converged(r.summary);
      expect_every_mobile_sphere_balanced(r.state);
    }
  }
}

// Stage 2 (Ipopt) at the stage-1 geometry of the shipped tomography bed (155 mobile, ~465
// contacts): it used to end at its 1000-iteration limit (forces were scaled by the bead weight while
// the trapped stress makes them ~10³ times larger, and the quadratic cone μ²f_n² − |f_t|² ≥ 0 is not
// a concave function). Checked from the returned forces, not from the solver's report: balance on
// every balanced sphere, every force inside its cone, and optimality against a known admissible
// network — the stage-1 forces themselves — whose complementary energy it must not exceed.
TEST(FrictionalBed, FrictionStageCertifiesAnAdmissibleNetworkOnTheShippedBed) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_tomography_bed(m);
  const auto r = run_implicit("tomography bed implicit (for stage 2)", p, m);
  expect_converged(r.summary);
  const StaticState& s = r.state;

  const friction::FrictionProblem fp = stage2_problem(s, m);
  ASSERT_EQ(fp.contacts.size(), s.contacts.size());
  auto energy = [&](const std::vector<Vec3>& forces) {
    double e = 0;
    for (std::size_t c = 0; c < forces.size(); ++c) {
      const auto& k = fp.contacts[c];
      const double fn = forces[c].dot(k.normal);
      const Vec3 ft = forces[c] - fn * k.normal;
      e += 0.6 * std::pow(k.normal_stiffness, -2.0 / 3.0) * std::pow(std::max(fn, 0.0), 5.0 / 3.0) +
           ft.squaredNorm() / (2.0 * k.tangential_stiffness);
    }
    return e;
  };

  const auto t0 = std::chrono::steady_clock::now();
  friction::FrictionOptions warm;
  warm.warm_start = friction::WarmStart::Primal;  // from the stage-1 forces, whatever their scale
  const friction::FrictionResult res = friction::solve_friction(fp, warm);
  std::printf("  stage 2 warm: %s | %s | %.2f s\n", friction::to_string(res.summary.status), res.summary.message.c_str(),
              seconds_since(t0));
  ASSERT_TRUE(res.ok()) << res.summary.message;
  EXPECT_EQ(res.summary.status, friction::FrictionStatus::Solved);

  std::vector<Vec3> F(s.size(), Vec3::Zero()), T(s.size(), Vec3::Zero()), stage2(fp.contacts.size());
  double mean_stage1 = 0, mean_stage2 = 0;
  for (std::size_t c = 0; c < fp.contacts.size(); ++c) {
    const auto& k = fp.contacts[c];
    const auto& f = res.forces[c];
    EXPECT_GE(f.normal, 0.0);
    EXPECT_LE(f.tangential.norm(), k.friction * f.normal * (1 + 1e-9)) << "contact " << c << " outside its cone";
    EXPECT_LT(std::abs(f.tangential.dot(k.normal)), 1e-12 * (f.normal + f.tangential.norm()) + 1e-300);
    stage2[c] = f.normal * k.normal + f.tangential;
    F[k.i] += stage2[c];
    F[k.j] -= stage2[c];
    T[k.i] += (k.point - fp.centres[k.i]).cross(stage2[c]);
    T[k.j] -= (k.point - fp.centres[k.j]).cross(stage2[c]);
    mean_stage1 += fp.initial_forces[c].norm();
    mean_stage2 += stage2[c].norm();
  }
  mean_stage1 /= static_cast<double>(fp.contacts.size());
  mean_stage2 /= static_cast<double>(fp.contacts.size());
  double worst = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (fp.balance[i] == friction::BalanceMode::Fixed) continue;
    const double w = fp.external_force[i].norm();  // the bead weight: the scale of this network
    worst = std::max(worst, (F[i] + fp.external_force[i]).norm() / w);
    worst = std::max(worst, T[i].norm() / (w * s.radii[i]));
  }
  EXPECT_LE(worst, 1e-9);
  const double e1 = energy(fp.initial_forces), e2 = energy(stage2);
  EXPECT_LE(e2, e1 * (1 + 1e-9));
  EXPECT_NEAR(res.summary.complementary_energy, e2, 1e-9 * e1);
  // The history-free minimiser carries no self-stress: the stress that the noise traps behind the
  // fixed boundary (stage 1: ~10³ bead weights per contact) is gone, leaving the weight-carrying network.
  std::printf("  max imbalance %.2e of the bead weight; complementary energy %.4e J vs stage 1 %.4e J; mean |F_c| %.4e vs "
              "%.4e N; sliding %zu of %zu\n",
              worst, e2, e1, mean_stage2, mean_stage1, res.summary.n_sliding, res.forces.size());

  // The default start (WarmStart::Auto) refuses the stage-1 forces on this bed: they carry the
  // trapped self-stress (~10³ bead weights per contact, printed above), so it starts cold. A failed
  // start must never certify a feasible problem infeasible (the squared-slack diagnosis once did, at
  // an imbalance of 4e-6).
  friction::FrictionOptions cold;
  const friction::FrictionResult rc = friction::solve_friction(fp, cold);
  std::printf("  stage 2 default: %s | %s | %s\n", friction::to_string(rc.summary.status), rc.summary.start_choice.c_str(),
              rc.summary.message.c_str());
  EXPECT_GT(rc.summary.initial_force_scale, cold.warm_start_max_scale);
  EXPECT_EQ(rc.summary.attempt_log.front().start, "cold start");
  EXPECT_NE(rc.summary.status, friction::FrictionStatus::Infeasible) << rc.summary.message;
  if (!rc.ok()) {
    EXPECT_TRUE(rc.summary.diagnosed);
    EXPECT_LE(rc.summary.least_imbalance_ratio, cold.feasibility_threshold);
  } else {
    EXPECT_NEAR(rc.summary.complementary_energy / e2, 1.0, 1e-6);
  }
}

// The same stage-2 problem solved twice in one process gives the same network, bit for bit, with
// the default ordering (AMD) and with SCOTCH. SCOTCH's orderings used to differ from solve to solve
// (111 and 116 iterations; 77 and 90 on this bed): its threads and its pseudo-random generator. The
// friction stage now runs it on one thread and resets the generator before every solve.
TEST(FrictionalBed, FrictionStageIsReproducibleWithinAProcess) {
  const Material m = Material::preset("acrylic");
  const auto r = run_implicit("tomography bed implicit (stage 2 twice)", shipped_tomography_bed(m), m);
  expect_converged(r.summary);
  const friction::FrictionProblem fp = stage2_problem(r.state, m);
  for (const auto ordering : {friction::KktOrdering::Amd, friction::KktOrdering::Scotch}) {
    friction::FrictionOptions fo;
    fo.ordering = ordering;
    const friction::FrictionResult a = friction::solve_friction(fp, fo), b = friction::solve_friction(fp, fo);
    for (const auto* r : {&a, &b})
      for (const auto& at : r->summary.attempt_log)
        std::printf("  %s, %s: %s, %d iterations\n", friction::to_string(ordering), at.start.c_str(), at.ipopt_status.c_str(),
                    at.iterations);
    ASSERT_TRUE(a.ok()) << a.summary.message;
    std::printf("stage 2 twice (%s): %d and %d Ipopt iterations\n", friction::to_string(ordering), a.summary.iterations,
                b.summary.iterations);
    EXPECT_EQ(a.summary.iterations, b.summary.iterations) << friction::to_string(ordering);
    ASSERT_EQ(a.forces.size(), b.forces.size());
    std::size_t differ = 0;
    for (std::size_t c = 0; c < a.forces.size(); ++c)
      differ += a.forces[c].normal != b.forces[c].normal || a.forces[c].tangential != b.forces[c].tangential;
    EXPECT_EQ(differ, 0u) << "contacts whose force differs between the two solves, " << friction::to_string(ordering);
  }
}

// A stage 2 stopped by the CPU cap on every start is reported failed for that reason, with what would
// help, and without an infeasibility diagnosis, which would solve a program of the same size under
// the same cap (the 6 980-mobile bed: ~9 s per Ipopt iteration against the default 120 s).
TEST(FrictionalBed, FrictionStageAtItsCpuCapSaysSoAndSkipsTheDiagnosis) {
  const Material m = Material::preset("acrylic");
  const auto r = run_implicit("tomography bed implicit (stage 2 capped)", shipped_tomography_bed(m), m);
  expect_converged(r.summary);
  const friction::FrictionProblem fp = stage2_problem(r.state, m);
  friction::FrictionOptions fo;
  fo.max_seconds = 0.02;  // the solve needs ~0.4 s of CPU
  fo.warm_start = friction::WarmStart::Primal;  // then the cold start: both are tried
  const friction::FrictionResult res = friction::solve_friction(fp, fo);
  std::printf("  %s\n", res.summary.message.c_str());
  EXPECT_EQ(res.summary.status, friction::FrictionStatus::Failed);
  EXPECT_FALSE(res.summary.diagnosed);
  ASSERT_EQ(res.summary.attempt_log.size(), 2u);
  for (const auto& at : res.summary.attempt_log) EXPECT_EQ(at.ipopt_status, "Maximum_CpuTime_Exceeded");
  EXPECT_NE(res.summary.message.find("reached the CPU cap of 0.02 s per solve"), std::string::npos) << res.summary.message;
  EXPECT_NE(res.summary.message.find("--friction-stage off"), std::string::npos) << res.summary.message;
  EXPECT_NE(res.summary.message.find("no infeasibility diagnosis"), std::string::npos) << res.summary.message;
}

// Measurement run: stage 2 from the warm (stage-1 forces) and the default (cold) start on four
// relaxed beds, per KKT ordering and cone curvature (friction/contact_terms.hpp). PACKRELAX_IPOPT_PRINT=L prints Ipopt's log, PACKRELAX_IPOPT_SECONDS=S caps each solve.
TEST(FrictionalBed, DISABLED_FrictionStageStarts) {
  const Material m = Material::preset("acrylic");
  std::vector<std::pair<std::string, StaticState>> states;
  {
    const Packing p = shipped_tomography_bed(m);
    states.emplace_back("tomo implicit", run_implicit("tomo implicit", p, m).state);
    states.emplace_back("tomo hybrid", run_hybrid("tomo hybrid", p, m, 1e-4).implicit.state);
    const Packing q = shipped_cylinder(m);
    states.emplace_back("cyl implicit", run_implicit("cyl implicit", q, m).state);
    const Packing sc = suite_case(m);
    states.emplace_back("suite implicit", run_implicit("suite implicit", sc, m).state);
  }
  for (const auto& [name, s] : states) {
    const friction::FrictionProblem fp = stage2_problem(s, m);
    // per KKT ordering: the cold start (then the warm one if it fails); the warm start (then the cold one)
    for (const auto curvature : {friction::ConeCurvature::Convex, friction::ConeCurvature::Exact})
    for (const auto ordering : {friction::KktOrdering::Amd, friction::KktOrdering::Scotch})
    for (int start = 0; start < 2; ++start) {
      friction::FrictionOptions o;
      o.ordering = ordering;
      o.cone_curvature = curvature;
      if (const char* pl = std::getenv("PACKRELAX_IPOPT_PRINT")) o.print_level = std::atoi(pl);
      if (const char* ms = std::getenv("PACKRELAX_IPOPT_SECONDS")) o.max_seconds = std::atof(ms);
      static const char* names[] = {"cold", "warm"};
      o.warm_start = start ? friction::WarmStart::Primal : friction::WarmStart::None;
      const auto r = friction::solve_friction(fp, o);
      std::printf("%-16s %-6s %-6s %-5s: %s it %d %.2f s, %zu dependent rows |", name.c_str(), friction::to_string(curvature),
                  ordering == friction::KktOrdering::Amd ? "amd" : "scotch", names[start], friction::to_string(r.summary.status),
                  r.summary.iterations, r.summary.seconds, r.summary.dependent_rows);
      for (const auto& at : r.summary.attempt_log)
        std::printf(" [%s: %s %d it %.2f s]", at.start.c_str(), at.ipopt_status.c_str(), at.iterations, at.seconds);
      std::printf("\n");
    }
  }
}

// The hybrid never returns a state further from balance than the DEM left it (on the 10 000-sphere
// sample the implicit stage ended at 1.75e-3 from the DEM's 1.1e-4; too slow for the suite). Here
// the implicit stage is made to fail by construction: it is given twice the DEM's gravity and 1 ms,
// so it stops where it starts, unbalanced by the extra weight. The route must report not converged,
// return the DEM's state (positions and contacts) and say so in its message and summary.
TEST(FrictionalBed, HybridReturnsTheDemStateWhenTheImplicitStageEndsWorse) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_tomography_bed(m);
  relax::HybridOptions ho = hybrid_options();
  ho.implicit.gravity = 2.0 * ho.dem.integrator.gravity;
  ho.implicit.max_wall_seconds = 1e-3;
  const auto r = relax::relax_hybrid(p, m, ho, nullptr);
  std::printf("  %s\n", r.message.c_str());
  ASSERT_FALSE(r.dem_failed);
  const double dem_ratio = r.dem.summary.residual.max_force_ratio;
  EXPECT_FALSE(r.converged);
  EXPECT_GT(r.implicit_end_force_ratio, dem_ratio);  // the premise: the implicit stage made it worse
  EXPECT_EQ(r.final_state, relax::HybridFinalState::Dem);
  EXPECT_EQ(r.implicit.state.positions, r.dem.state.positions);
  ASSERT_EQ(r.implicit.state.contacts.size(), r.dem.state.contacts.size());
  EXPECT_EQ(r.implicit.state.route, "hybrid");
  EXPECT_NE(r.message.find("the DEM's state is returned"), std::string::npos);
  const nlohmann::json j = r.summary_json();
  EXPECT_EQ(j.at("final_state"), "dem_transient");
  EXPECT_FALSE(j.at("converged").get<bool>());
  EXPECT_TRUE(j.contains("implicit_attempt"));
}
