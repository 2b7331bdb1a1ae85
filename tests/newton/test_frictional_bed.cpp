// Frictional beds (acrylic, μ = 0.28): the lagged outer iteration alone converges linearly and
// stalls there (Coulomb friction is non-associated); the consistent Newton polish
// (ImplicitOptions::polish) takes them to the target. Implicit from the input and hybrid (DEM
// transient, then implicit with the DEM springs) on the perturbed shipped cylinder.
// The DISABLED_ tests are measurement runs (--gtest_also_run_disabled_tests).
#include <gtest/gtest.h>

#include "static_equilibrium_suite.hpp"

#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "geometry/container.hpp"
#include "geometry/perturb.hpp"
#include "geometry/region.hpp"
#include "newton/implicit.hpp"
#include "relax/hybrid.hpp"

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

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

void print(const char* what, const ImplicitSummary& s, double wall) {
  std::printf("%s: %s (%s) | %.2f s, outer %d, newton %d (polish passes %d, steps %d, failed %d) | force %.3e torque %.3e | "
              "%zu contacts, %zu sliding, frozen %zu+%zu\n",
              what, s.stop_reason.c_str(), s.message.c_str(), wall, s.outer_iterations, s.newton_iterations,
              s.polish_passes, s.polish_iterations, s.failed_polish_passes, s.max_force_ratio, s.max_torque_ratio,
              s.n_contacts, s.n_sliding, s.frozen_rattlers.size(), s.frozen_few_contacts.size());
  if (std::getenv("PACKRELAX_VERBOSE")) {
    std::printf("  residual history:");
    for (double r : s.residual_history) std::printf(" %.2e", r);
    std::printf("\n  polish terminations:");
    for (const auto& t : s.polish_terminations) std::printf(" %s", t.c_str());
    std::printf("\n  polish residuals:");
    for (double r : s.polish_residual_history) std::printf(" %.2e", r);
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
                               ImplicitOptions o = options()) {
  relax::HybridOptions ho;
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
  EXPECT_TRUE(s.converged) << s.stop_reason << ": " << s.message;
  EXPECT_LE(s.max_force_ratio, 1e-10);
  EXPECT_LE(s.max_torque_ratio, 1e-10);
}

}  // namespace

// Hybrid on the shipped cylinder (155 mobile), frictional, switching from the DEM at 3e-4: the
// lagged iteration alone stalled at 4e-7; the consistent polish takes it to the round-off floor.
TEST(FrictionalBed, HybridSwitchingEarlyConvergesWithTheConsistentPolish) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = run_hybrid("cylinder hybrid switch 3e-4", p, m, 3e-4);
  EXPECT_TRUE(r.converged) << r.message;
  expect_converged(r.implicit.summary);
  EXPECT_GT(r.implicit.summary.polish_iterations, 0);
  EXPECT_GT(r.implicit.summary.n_sliding, 0u);  // really frictional, with sliding contacts
  EXPECT_LT(seconds_since(t0), 30.0);
}

// The same bed from the perturbed input (one load step, initial force ratio ~7): the lagged
// iteration alone stalled at ~5e-4; with the polish (and the spheres that cannot be balanced —
// ≤ 2 contacts, or 3 sliding ones — frozen and reported) it reaches the target.
TEST(FrictionalBed, ImplicitFromTheInputConvergesWithTheConsistentPolish) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = run_implicit("cylinder implicit", p, m);
  expect_converged(r.summary);
  EXPECT_GT(r.summary.residual_history.front(), 1.0);
  EXPECT_GT(r.summary.polish_iterations, 0);
  EXPECT_GT(r.summary.n_sliding, 0u);
  EXPECT_LE(r.summary.frozen_few_contacts.size(), 10u);  // of 155 mobile; every one reported
  EXPECT_LT(seconds_since(t0), 30.0);
}

TEST(FrictionalBed, DISABLED_ImplicitWithoutPolishStalls) {
  const Material m = Material::preset("acrylic");
  ImplicitOptions o = options();
  o.polish = ConsistentPolish::Off;
  run_implicit("cylinder implicit, no polish", shipped_cylinder(m), m, o);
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

TEST(FrictionalBed, DISABLED_SuiteCaseImplicit) {
  const Material m = Material::preset("acrylic");
  ImplicitOptions o = options();
  if (const char* v = std::getenv("PACKRELAX_POLISH_MAX")) o.polish_max_ratio = std::atof(v);
  if (const char* v = std::getenv("PACKRELAX_POLISH_COOLDOWN")) o.polish_cooldown = std::atoi(v);
  run_implicit("suite implicit", suite_case(m), m, o);
}
