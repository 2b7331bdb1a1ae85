// Frictional beds (acrylic, μ = 0.28). From the input, the frictional implicit route runs the
// pseudo-transient continuation (committed implicit steps with per-sphere drag, the history measured
// from the starting geometry along that path) to a force ratio of 1e-4, then the consistent Newton
// polish with the history frozen there. The one-step path (PseudoTransient::Off: the whole relaxation
// as a single backward-Euler step) stalls on these beds: the tangential displacement since the input
// is ~10³ times the Coulomb slip distance μN/k_t, so about half the contacts slide at its solution,
// spheres on sliding contacts are near-mechanisms, and the iteration cycles
// (benchmarks/bench_frictional_bed.cpp --case one-step measures it). Hybrid: DEM transient, then
// implicit with the DEM springs. Every frictional case is checked on EVERY mobile sphere (no frozen
// sphere), recomputed from the state's contact records by the balance oracle.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "balance_oracle.hpp"
#include "bed_expectations.hpp"
#include "frictional_beds.hpp"
#include "relax/hybrid/hybrid.hpp"
#include "relax/implicit/implicit.hpp"
#include "static_equilibrium_suite.hpp"

using namespace packrelax;
using namespace packrelax::implicit;
using packrelax::beds::count_mobile;
using packrelax::beds::expect_converged;
using packrelax::beds::expect_every_mobile_sphere_balanced;
using packrelax::beds::run_hybrid;
using packrelax::beds::run_implicit;
using packrelax::beds::shipped_cylinder;
using packrelax::beds::shipped_tomography_bed;

namespace {

// The frictional case of the static-equilibrium suite (tests/relax/static_equilibrium_suite.cpp,
// compiled into this binary too): the same packing, not a copy of its construction.
Packing suite_case(const Material& m) {
  const packrelax::suite::SuiteCase c = packrelax::suite::perturbed_cylinder_case();
  EXPECT_EQ(c.material.friction, m.friction);
  return c.packing;
}

ImplicitOptions options() { return packrelax::beds::bed_options(); }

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
// lagged iteration alone stalls near 4e-7 (bench_frictional_bed --case implicit-without-polish
// measures the implicit analogue); the consistent polish takes it to the round-off floor, with every
// mobile sphere balanced and none frozen (the pseudo-transient restart balances the spheres where the
// outer loop stops improving).
TEST(FrictionalBed, HybridSwitchingEarlyConvergesWithTheConsistentPolish) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  const auto r = run_hybrid("cylinder hybrid switch 3e-4", p, m, 3e-4);
  EXPECT_TRUE(r.converged) << r.message;
  expect_converged(r.implicit);
  EXPECT_GT(r.implicit.summary.polish_iterations, 0);
  EXPECT_GT(r.implicit.summary.n_sliding, 0u);  // really frictional, with sliding contacts
  expect_every_mobile_sphere_balanced(r.implicit.state);
  EXPECT_TRUE(r.implicit.summary.frozen_few_contacts.empty());
}

// The same with the active-set polish (PolishBranches::ActiveSet: each pair's stick/slip branch is
// fixed through a step's Jacobian and line search, updated after it): it must reach the same target
// on the kernel's own law, every mobile sphere balanced, with the branch updates counted and
// reported in summary.json.
TEST(FrictionalBed, HybridSwitchingEarlyConvergesWithTheActiveSetPolish) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  ImplicitOptions o = options();
  o.polish.branches = PolishBranches::ActiveSet;
  const auto r = run_hybrid("cylinder hybrid switch 3e-4, active-set polish", p, m, 3e-4, o);
  EXPECT_TRUE(r.converged) << r.message;
  expect_converged(r.implicit);
  EXPECT_GT(r.implicit.summary.polish_iterations, 0);
  const auto j = r.implicit.summary_json();
  EXPECT_EQ(j["consistent_polish"]["branches"], "active_set");
  EXPECT_EQ(j["consistent_polish"]["branch_changes"], r.implicit.summary.polish_branch_changes);
  EXPECT_GT(r.implicit.summary.polish_branch_changes, 0);
  EXPECT_GT(r.implicit.summary.n_sliding, 0u);
  expect_every_mobile_sphere_balanced(r.implicit.state);
  std::printf("  active-set polish: %d steps, %d branch changes\n", r.implicit.summary.polish_iterations,
              r.implicit.summary.polish_branch_changes);
}

// The same bed from the perturbed input (initial force ratio ~7): the pseudo-transient path, then
// the polish, to the target on every mobile sphere, none frozen (the one-step path reaches its
// target here only by freezing unbalanced spheres: bench_frictional_bed --case one-step).
TEST(FrictionalBed, ImplicitFromTheInputConvergesOnEveryMobileSphere) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_cylinder(m);
  const auto r = run_implicit("cylinder implicit", p, m);
  expect_converged(r);
  expect_every_mobile_sphere_balanced(r.state);
  EXPECT_TRUE(r.summary.transient_used);
  EXPECT_GT(r.summary.residual_history.front().ratio, 1.0);
  EXPECT_GT(r.summary.n_sliding, 0u);
  EXPECT_TRUE(r.summary.frozen_few_contacts.empty());
  EXPECT_TRUE(r.summary.frozen_rattlers.empty());
}

// The bed the CLI relaxes in the README (`packrelax relax data/voropp_cylinder_tomo.csv --length-unit d
// --diameter 1 --mode implicit`: ~465 contacts), where the one-step path ends near 6.6e-4. The 155
// mobile spheres are the count data/README.md documents for this file with the default 4 d shell:
// asserted so that a change of the file or of the default region is seen here.
TEST(FrictionalBed, ImplicitOnTheShippedTomographyBedConvergesOnEveryMobileSphere) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_tomography_bed(m);
  ASSERT_EQ(count_mobile(p), 155u);
  const auto r = run_implicit("tomography bed implicit", p, m);
  expect_converged(r);
  expect_every_mobile_sphere_balanced(r.state);
  EXPECT_TRUE(r.summary.frozen_few_contacts.empty());
  EXPECT_GT(r.summary.n_sliding, 0u);
}

// A stop request (ImplicitOptions::stop_requested: what the CLI's SIGINT/SIGTERM handler sets) ends
// a lagged Newton solve in progress, and so does the wall-time limit, which is polled at the same
// places. Counted polls make this deterministic whatever the machine's speed (a wall limit would
// land at a different poll on a faster machine). The frictionless route has no pseudo-transient
// path: its polls are one per outer iteration and one per Newton iteration.
TEST(FrictionalBed, StopRequestEndsTheNewtonSolveInProgress) {
  Material m = Material::preset("acrylic");
  m.friction = 0;
  const Packing p = shipped_tomography_bed(m);
  ImplicitOptions o = options();
  int polls = 0;
  o.stop_requested = [&polls] { return ++polls < 0; };  // counts, never stops
  const auto ref = run_implicit("tomography bed frictionless, polls counted", p, m, o);
  expect_converged(ref);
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
// compare routes at a budget): not converged, said so, every sphere still in the state. The limit is
// the smallest positive double, which any elapsed time of one clock tick or more exceeds. The stop
// request is polled just before the wall limit (relax/implicit/context.hpp); here it stops nothing
// but returns only once the steady clock has ticked, so at the first poll the elapsed time is at
// least one tick for certain, whatever the machine's speed or the clock's resolution.
TEST(FrictionalBed, WallTimeLimitReturnsTheStateReachedNotConverged) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_tomography_bed(m);
  ImplicitOptions o = options();
  o.max_wall_seconds = std::numeric_limits<double>::denorm_min();
  o.stop_requested = [] {
    const auto t = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() == t) {
    }
    return false;
  };
  const auto r = run_implicit("tomography bed, wall limit reached at the first poll", p, m, o);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_EQ(r.summary.stop_reason, StopReason::WallTimeLimit);
  EXPECT_GT(r.summary.max_force_ratio, o.target_force_ratio);
  EXPECT_NE(r.summary.message.find("max_wall_seconds"), std::string::npos) << r.summary.message;
  EXPECT_EQ(r.state.positions.size(), p.centres.size());
  EXPECT_EQ(r.state.net_force.size(), p.centres.size());
  EXPECT_FALSE(r.state.contacts.empty());
  EXPECT_EQ(r.summary_json()["converged"], false);
  EXPECT_EQ(r.summary_json()["options"]["max_wall_seconds"], o.max_wall_seconds);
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
  expect_converged(r.implicit);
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

// The DEM settling stops at SettleOptions::polish_ratio and leaves the rest to the Newton stages;
// when they have not converged within polish_outer_iterations, the settled state returns and a last
// pass takes it to the target (ImplicitSolver::try_settle_tail). Patches off, so that the Newton
// stages also have the spheres on ≤ 2 contacts to balance and do not finish at once. Checked from
// the contact records; with polish_ratio 0 the passes go to the target themselves and no tail runs.
TEST(FrictionalBed, HybridSettlingFinishesByTheDemWhenNewtonDoesNot) {
  const Material m = Material::preset("acrylic");
  const Packing p = suite_case(m);
  ImplicitOptions o = options();
  o.settle.polish_outer_iterations = 1;
  const auto r = run_hybrid("suite hybrid, settling tail", p, m, 1e-4, o, 0.0);
  ASSERT_TRUE(r.converged) << r.message;
  const auto& s = r.implicit.summary.settle;
  ASSERT_TRUE(s.ran);
  EXPECT_DOUBLE_EQ(s.goal_ratio, implicit::SettleOptions{}.polish_ratio);
  EXPECT_TRUE(s.tail);
  EXPECT_GT(s.tail_steps, 0);
  EXPECT_LE(s.tail_steps, s.steps);
  expect_every_mobile_sphere_balanced(r.implicit.state);
  const auto j = r.implicit.summary_json();
  EXPECT_EQ(j["settle"]["tail"], true);
  EXPECT_EQ(j["options"]["settle_polish_ratio"], implicit::SettleOptions{}.polish_ratio);
  o.settle.polish_ratio = 0;
  const auto direct = run_hybrid("suite hybrid, settling to the target", p, m, 1e-4, o, 0.0);
  ASSERT_TRUE(direct.converged) << direct.message;
  EXPECT_FALSE(direct.implicit.summary.settle.tail);
  EXPECT_DOUBLE_EQ(direct.implicit.summary.settle.goal_ratio, o.target_force_ratio);
  expect_every_mobile_sphere_balanced(direct.implicit.state);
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
  expect_converged(r);
  expect_every_mobile_sphere_balanced(r.state);
  const auto& s = r.summary;
  EXPECT_EQ(r.summary_json()["consistent_polish"]["krylov_iterations"], s.polish_krylov_iterations);
  EXPECT_GT(s.polish_iterations, 0);
  EXPECT_GT(s.polish_krylov_iterations, 0);
  EXPECT_LT(s.polish_factorizations, s.polish_iterations);
  std::printf("  polish: %d steps, %d factorisations, %d GMRES iterations\n", s.polish_iterations, s.polish_factorizations,
              s.polish_krylov_iterations);
}

// Stage 2 (Ipopt) at the stage-1 geometry of the shipped tomography bed (155 mobile, ~465
// contacts), whose trapped stress makes the stage-1 forces ~10³ bead weights. Checked from the
// returned forces, not from the solver's report: balance on every balanced sphere (the stage-2
// forces put into the state's contact records and recomputed by the balance oracle, in units of the
// bead weight, the scale of this network), every force inside its cone and in its tangent plane, and
// optimality against a known admissible network — the stage-1 forces themselves — whose
// complementary energy it must not exceed.
TEST(FrictionalBed, FrictionStageCertifiesAnAdmissibleNetworkOnTheShippedBed) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_tomography_bed(m);
  const auto r = run_implicit("tomography bed implicit (for stage 2)", p, m);
  expect_converged(r);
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

  std::vector<Vec3> stage2(fp.contacts.size());
  StaticState network = s;  // the stage-2 forces in the state's records
  double mean_stage1 = 0;
  for (std::size_t c = 0; c < fp.contacts.size(); ++c) {
    const auto& k = fp.contacts[c];
    const auto& f = res.forces[c];
    ASSERT_EQ(network.contacts[c].j, k.j);
    network.contacts[c].normal = k.normal;
    network.contacts[c].normal_force = f.normal;
    network.contacts[c].tangential_force = f.tangential;
    stage2[c] = f.normal * k.normal + f.tangential;
    mean_stage1 += fp.initial_forces[c].norm();
  }
  mean_stage1 /= static_cast<double>(fp.contacts.size());
  packrelax::testing::BalanceOptions bo;
  bo.cone_tolerance = 1e-9;
  bo.plane_tolerance = 1e-12;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.mobility[i] == Mobility::Mobile && fp.balance[i] == friction::BalanceMode::Fixed) bo.excused.push_back(static_cast<Index>(i));
  const packrelax::testing::BalanceReport b = packrelax::testing::recompute_balance(network, bo);
  EXPECT_TRUE(packrelax::testing::contacts_admissible(b));
  const double w = m.bead_mass(s.diameter) * s.gravity.norm();
  const double worst = std::max(b.max_force_ratio, b.max_torque_ratio) * b.mean_contact_force / w;
  EXPECT_LE(worst, 1e-9) << b.describe();
  const double mean_stage2 = b.mean_contact_force;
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
  // start must never certify a feasible problem infeasible.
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
// the default ordering (AMD) and with SCOTCH. SCOTCH's orderings vary from solve to solve with its
// threads and its pseudo-random generator; the friction stage runs it on one thread and resets the
// generator before every solve.
TEST(FrictionalBed, FrictionStageIsReproducibleWithinAProcess) {
  const Material m = Material::preset("acrylic");
  const auto r = run_implicit("tomography bed implicit (stage 2 twice)", shipped_tomography_bed(m), m);
  expect_converged(r);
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
// the same cap (the 6 980-mobile bed: ~9 s per Ipopt iteration against the default 120 s). The cap
// is 1 ns of CPU time. The stop request, polled once per Ipopt iteration, stops nothing here but
// returns only after the process has used 1 ms more CPU time: by the convergence check after the
// first poll at the latest, every start has used a million times its cap, whatever the machine's
// speed or the resolution of its CPU clock.
TEST(FrictionalBed, FrictionStageAtItsCpuCapSaysSoAndSkipsTheDiagnosis) {
  const Material m = Material::preset("acrylic");
  const auto r = run_implicit("tomography bed implicit (stage 2 capped)", shipped_tomography_bed(m), m);
  expect_converged(r);
  const friction::FrictionProblem fp = stage2_problem(r.state, m);
  friction::FrictionOptions fo;
  fo.max_seconds = 1e-9;
  fo.stop_requested = [] {
    const std::clock_t c0 = std::clock();
    while (std::clock() - c0 < CLOCKS_PER_SEC / 1000) {
    }
    return false;
  };
  fo.warm_start = friction::WarmStart::Primal;  // then the cold start: both are tried
  const friction::FrictionResult res = friction::solve_friction(fp, fo);
  std::printf("  %s\n", res.summary.message.c_str());
  EXPECT_EQ(res.summary.status, friction::FrictionStatus::Failed);
  EXPECT_FALSE(res.summary.diagnosed);
  ASSERT_EQ(res.summary.attempt_log.size(), 2u);
  for (const auto& at : res.summary.attempt_log) EXPECT_EQ(at.ipopt_status, "Maximum_CpuTime_Exceeded");
  std::ostringstream cap;
  cap << "reached the CPU cap of " << fo.max_seconds << " s per solve";
  EXPECT_NE(res.summary.message.find(cap.str()), std::string::npos) << res.summary.message;
  EXPECT_NE(res.summary.message.find("--friction-stage off"), std::string::npos) << res.summary.message;
  EXPECT_NE(res.summary.message.find("no infeasibility diagnosis"), std::string::npos) << res.summary.message;
}

// The hybrid never returns a state further from balance than the DEM left it (on the 10 000-sphere
// sample the implicit stage can end at 1.75e-3 from the DEM's 1.1e-4; too slow for the suite). Here
// the implicit stage is made to fail by construction: it is given twice the DEM's gravity and a stop
// request at its first poll, so it stops where it starts, unbalanced by the extra weight. After a
// stop request the DEM does not run on: the route must report not converged, return the DEM's state
// at the switch (positions and contacts) and say so in its message and summary.
TEST(FrictionalBed, HybridReturnsTheDemStateWhenTheImplicitStageEndsWorse) {
  const Material m = Material::preset("acrylic");
  const Packing p = shipped_tomography_bed(m);
  relax::HybridOptions ho = hybrid_options();
  ho.implicit.gravity = 2.0 * ho.dem.integrator.gravity;
  int polls = 0;
  ho.implicit.stop_requested = [&polls] { return ++polls >= 1; };
  const auto r = relax::relax_hybrid(p, m, ho, nullptr);
  EXPECT_EQ(polls, 1);
  EXPECT_EQ(r.implicit.summary.stop_reason, implicit::StopReason::Interrupted);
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

// When the implicit stage neither converges nor halves the DEM's static-law ratio, the DEM runs on
// from its switch (its checkpoint: here a temporary file) to the explicit route's own stop, and the
// route returns that state. Forced here by a single outer iteration, without patches, transient
// restarts or DEM settling. The DEM's run on is the explicit route's path: the same steps and the same positions as
// relax_explicit with the same options (the switch only stops the DEM, it changes none of its
// dynamics). The state is balanced to the explicit tolerance, recomputed from its contact records.
TEST(FrictionalBed, HybridRunsTheDemOnWhenTheImplicitStageCannotBalance) {
  const Material m = Material::preset("acrylic");
  const Packing p = suite_case(m);
  relax::HybridOptions ho = hybrid_options();
  ho.implicit.max_outer_iterations = 1;
  ho.patch_fraction = 0;
  ho.transient_restarts = 0;
  ho.implicit.settle.rounds = 0;
  const auto r = relax::relax_hybrid(p, m, ho, nullptr);
  std::printf("  %s\n", r.message.c_str());
  ASSERT_FALSE(r.dem_failed);
  const double dem_static = r.dem_switch.static_residual.max_force_ratio;
  ASSERT_FALSE(r.implicit.summary.converged);
  ASSERT_GT(r.implicit_end_force_ratio, 0.5 * dem_static);  // the premise: no real gain
  EXPECT_EQ(r.final_state, relax::HybridFinalState::DemFinished);
  EXPECT_FALSE(r.converged);  // the hybrid's target, 1e-10, is not met
  EXPECT_GT(r.dem.summary.steps, r.dem_switch.steps);
  EXPECT_EQ(r.dem.summary.stop_reason, relax::StopReason::Equilibrium);
  EXPECT_EQ(r.implicit.state.positions, r.dem.state.positions);
  EXPECT_EQ(r.implicit.state.route, "hybrid");
  EXPECT_TRUE(packrelax::testing::forces_balanced(packrelax::testing::recompute_balance(r.implicit.state),
                                                 ho.dem.stop.max_force_ratio));
  EXPECT_NE(r.message.find("the DEM ran on from the switch"), std::string::npos) << r.message;
  const nlohmann::json j = r.summary_json();
  EXPECT_EQ(j.at("final_state"), "dem_finished");
  EXPECT_TRUE(j.contains("implicit_attempt"));
  EXPECT_EQ(j.at("dem_finished").at("steps").get<std::int64_t>(), r.dem.summary.steps);
  EXPECT_EQ(j.at("dem_transient").at("steps").get<std::int64_t>(), r.dem_switch.steps);
  const relax::ExplicitResult e = relax::relax_explicit(p, m, ho.dem);
  EXPECT_EQ(e.summary.steps, r.dem.summary.steps);
  EXPECT_EQ(e.state.positions, r.dem.state.positions);
}

// The implicit stage's budget (HybridOptions::implicit_budget): when it runs out, the route goes on
// as when the stage stalls — the DEM runs on to the explicit route's stop — and says why; the
// route's own wall-time limit, in contrast, returns the switch state.
TEST(FrictionalBed, HybridRunsTheDemOnWhenTheImplicitBudgetIsSpent) {
  const Material m = Material::preset("acrylic");
  const Packing p = suite_case(m);
  relax::HybridOptions ho = hybrid_options();
  ho.patch_fraction = 0;
  ho.implicit_budget = 1e-12;
  ho.implicit_budget_floor_seconds = 1e-6;
  const auto r = relax::relax_hybrid(p, m, ho, nullptr);
  std::printf("  %s\n", r.message.c_str());
  ASSERT_FALSE(r.dem_failed);
  ASSERT_EQ(r.implicit.summary.stop_reason, implicit::StopReason::WallTimeLimit);  // the premise
  EXPECT_DOUBLE_EQ(r.implicit_budget_seconds, 1e-6);
  EXPECT_TRUE(r.implicit_budget_spent);
  EXPECT_EQ(r.final_state, relax::HybridFinalState::DemFinished);
  EXPECT_NE(r.message.find("its budget"), std::string::npos) << r.message;
  EXPECT_EQ(r.dem.summary.stop_reason, relax::StopReason::Equilibrium);
  EXPECT_TRUE(packrelax::testing::forces_balanced(packrelax::testing::recompute_balance(r.implicit.state),
                                                 ho.dem.stop.max_force_ratio));
  const nlohmann::json j = r.summary_json();
  EXPECT_EQ(j.at("implicit_budget").at("spent"), true);
  const relax::ExplicitResult e = relax::relax_explicit(p, m, ho.dem);
  EXPECT_EQ(e.summary.steps, r.dem.summary.steps);
  EXPECT_EQ(e.state.positions, r.dem.state.positions);

  // No budget: the stage runs to its own end (on this bed it converges).
  ho.implicit_budget = 0;
  const auto u = relax::relax_hybrid(p, m, ho, nullptr);
  EXPECT_EQ(u.implicit_budget_seconds, 0.0);
  EXPECT_FALSE(u.implicit_budget_spent);
  EXPECT_NE(u.implicit.summary.stop_reason, implicit::StopReason::WallTimeLimit);

  // The route's wall-time limit binds before the budget: the switch state is returned.
  ho.implicit_budget = 1;
  ho.implicit_budget_floor_seconds = 10;
  ho.max_wall_seconds = 1e-3;
  const auto w = relax::relax_hybrid(p, m, ho, nullptr);
  if (w.dem_failed) GTEST_SKIP() << "the DEM did not reach the switch within the limit";
  EXPECT_FALSE(w.implicit_budget_spent);
  EXPECT_EQ(w.final_state, relax::HybridFinalState::Dem);
}

TEST(FrictionalBed, HybridOptionsRefuseABadImplicitBudget) {
  relax::HybridOptions ho;
  ho.implicit_budget = -1;
  EXPECT_THROW(ho.validate(), InputError);
  ho.implicit_budget = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ho.validate(), InputError);
  ho.implicit_budget = 1;
  ho.implicit_budget_floor_seconds = -1;
  EXPECT_THROW(ho.validate(), InputError);
}

namespace packrelax::beds {
namespace {

// The history polish on a polydisperse bed: the shipped pour's 270-mobile crop (8 d shell), whose
// DEM stop the Newton stages cannot balance (the pseudo-transient restarts replace the state). The
// polish solves for the springs: every sphere on ≥ 3 contacts balanced to the target with the DEM's
// contact network and its forces kept, the spheres on two contacts (a finite swing from balance)
// frozen and listed. Checked from the contact records: the balance (the frozen spheres excused),
// the network against the DEM's state at the switch, the normal forces' change, and the residual
// trace of the whole implicit stage, which never rises above 10 × the DEM's ratio.
TEST(FrictionalBed, HybridHistoryPolishKeepsTheDemNetworkOnAPolydisperseCrop) {
  const Material m = Material::preset("acrylic");
  const Packing p = polydisperse_crop(m, 8.0);
  ASSERT_EQ(count_mobile(p), 270u);
  const relax::HybridResult r = relax::relax_hybrid(p, m, hybrid_options(), nullptr);
  std::printf("  %s\n", r.message.c_str());
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_EQ(r.final_state, relax::HybridFinalState::Implicit);
  const implicit::ImplicitSummary& s = r.implicit.summary;
  EXPECT_EQ(s.history_polish.end, implicit::HistoryPolishEnd::Target);
  EXPECT_GE(s.history_polish.steps, 1);
  EXPECT_LE(s.max_force_ratio, 1e-10);
  EXPECT_LE(s.max_torque_ratio, 1e-10);
  // Recomputed from the records: the frozen spheres (on ≤ 2 contacts) are not balanced, every
  // other mobile sphere is.
  testing::BalanceOptions bo;
  bo.excused = s.frozen_few_contacts;
  EXPECT_TRUE(testing::forces_balanced(testing::recompute_balance(r.implicit.state, bo), 1e-10));
  EXPECT_EQ(s.frozen_few_contacts.size(), s.history_polish.held);
  // The DEM's network, with its forces within 1e-3 of their mean.
  const StaticState& dem = r.dem.state;
  std::map<std::pair<std::int64_t, std::int64_t>, double> dem_fn;
  for (const auto& c : dem.contacts) dem_fn[{c.i, c.j}] = c.normal_force;
  std::size_t common = 0;
  double dfn = 0, fn = 0;
  for (const auto& c : r.implicit.state.contacts) {
    const auto it = dem_fn.find({c.i, c.j});
    if (it == dem_fn.end()) continue;
    ++common;
    dfn += std::abs(c.normal_force - it->second);
    fn += it->second;
  }
  const std::size_t union_size = dem.contacts.size() + r.implicit.state.contacts.size() - common;
  std::printf("  contacts: %zu common of %zu (DEM %zu); mean |dF_n| / <F_n> = %.3e\n", common, union_size,
              dem.contacts.size(), dfn / fn);
  EXPECT_GE(static_cast<double>(common), 0.995 * static_cast<double>(union_size));
  EXPECT_LT(dfn / fn, 1e-3);
  // The trace, against the DEM's force-or-torque ratio in the static law at the switch.
  const auto& sw = r.dem_switch.static_residual;
  const double start = std::max(sw.max_force_ratio, sw.max_torque_ratio);
  ASSERT_FALSE(s.residual_history.empty());
  for (const auto& pt : s.residual_history) EXPECT_LE(pt.ratio, 10 * start) << "at " << pt.seconds << " s";
}

// The same crop as a large bed is relaxed, the history polish not run (max_spheres 0): the DEM
// settling passes (SettleOptions; the first moves every sphere, those on ≤ 2 contacts under a
// drag) balance every sphere on ≥ 3 contacts to the polish ratio and the Newton stages take them to
// the target; the unbalanced ones on fewer end frozen. Checked from
// the contact records: the balance (the frozen spheres excused, and each of them on ≤ 2 contacts),
// the network against the DEM's state at the switch, and how far the passes moved the spheres.
TEST(FrictionalBed, HybridSettlesAPolydisperseCropByTheDem) {
  const Material m = Material::preset("acrylic");
  const Packing p = polydisperse_crop(m, 8.0);
  relax::HybridOptions ho = hybrid_options();
  ho.implicit.history_polish.max_spheres = 0;
  const relax::HybridResult r = relax::relax_hybrid(p, m, ho, nullptr);
  std::printf("  %s\n", r.message.c_str());
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_EQ(r.final_state, relax::HybridFinalState::Implicit);
  const implicit::ImplicitSummary& s = r.implicit.summary;
  EXPECT_EQ(s.history_polish.end, implicit::HistoryPolishEnd::TooLarge);
  ASSERT_TRUE(s.settle.ran);
  EXPECT_TRUE(s.settle.balanced);
  EXPECT_GE(s.settle.passes, 1);
  EXPECT_LE(s.settle.frozen, s.frozen_few_contacts.size());
  testing::BalanceOptions bo;
  bo.excused = s.frozen_few_contacts;
  EXPECT_TRUE(testing::forces_balanced(testing::recompute_balance(r.implicit.state, bo), 1e-10));
  std::map<std::int64_t, int> contacts;
  for (const auto& c : r.implicit.state.contacts) ++contacts[c.i], ++contacts[c.j];
  for (const std::int64_t id : s.frozen_few_contacts) EXPECT_LE(contacts[id], 2) << "frozen sphere " << id;
  // The DEM's network: its contacts kept, and the contacts gained light — the first pass lets the
  // spheres on ≤ 2 contacts come to rest on a new one, at the scale of their weight (here ~4e-5 of
  // the mean normal force), as the DEM does when it runs on.
  std::map<std::pair<std::int64_t, std::int64_t>, double> dem;
  for (const auto& c : r.dem.state.contacts) dem[{c.i, c.j}] = c.normal_force;
  double fn = 0;
  for (const auto& c : r.implicit.state.contacts) fn += c.normal_force;
  const double mean_fn = fn / static_cast<double>(r.implicit.state.contacts.size());
  std::size_t common = 0, bearing = 0, bearing_common = 0;
  double fn_new = 0;
  for (const auto& c : r.implicit.state.contacts) {
    const auto it = dem.find({c.i, c.j});
    const bool shared = it != dem.end();
    common += shared;
    if (!shared) fn_new = std::max(fn_new, c.normal_force);
    if (c.normal_force >= 1e-3 * mean_fn || (shared && it->second >= 1e-3 * mean_fn)) {
      ++bearing;
      bearing_common += shared;
    }
  }
  double fn_lost = 0;
  for (const auto& [key, f] : dem) {  // bearing DEM contacts the hybrid lost
    bool kept = false;
    for (const auto& c : r.implicit.state.contacts) kept = kept || (c.i == key.first && c.j == key.second);
    bearing += !kept && f >= 1e-3 * mean_fn;
    if (!kept) fn_lost = std::max(fn_lost, f);
  }
  std::printf("  settling: %d passes (free first: %d), %lld steps, %zu spheres, %zu frozen, max displacement %.3e d; "
              "contacts: DEM %zu, hybrid %zu, %zu common; bearing (F_n >= 1e-3 <F_n>) %zu of %zu in both; gained ones "
              "at most %.2e <F_n>, lost ones at most %.2e\n",
              s.settle.passes, s.settle.free_pass, static_cast<long long>(s.settle.steps), s.settle.spheres, s.settle.frozen,
              s.settle.max_displacement, dem.size(), r.implicit.state.contacts.size(), common, bearing_common, bearing,
              fn_new / mean_fn, fn_lost / mean_fn);
  EXPECT_TRUE(s.settle.free_pass);
  EXPECT_GE(static_cast<double>(common), 0.995 * static_cast<double>(dem.size()));
  // The contacts lost, like those gained, are light: spheres on few contacts at the scale of their
  // weight.
  EXPECT_LT(fn_lost, 1e-3 * mean_fn);
  EXPECT_GE(static_cast<double>(bearing_common), 0.995 * static_cast<double>(bearing));
  EXPECT_LT(fn_new, 1e-3 * mean_fn);
  EXPECT_LT(s.settle.max_displacement, 0.1);
  // The stage's own account of the change agrees: the DEM's contacts, their normal forces kept. It
  // is taken where the passes end (at SettleOptions::polish_ratio), before the Newton stages finish.
  EXPECT_EQ(s.settle.contacts_in, dem.size());
  EXPECT_EQ(s.settle.contacts_common, common);
  EXPECT_LT(s.settle.mean_normal_change, 1e-3);
}

}  // namespace
}  // namespace packrelax::beds
