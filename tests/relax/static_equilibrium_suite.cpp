#include "static_equilibrium_suite.hpp"

#include <gtest/gtest.h>

#include <cstdio>

#include "balance_oracle.hpp"
#include "frictional_beds.hpp"
#include "relax/explicit/explicit_relax.hpp"
#include "relax/hybrid/hybrid.hpp"

namespace packrelax::suite {

std::string route_name(Route r) { return relax::to_string(r); }

SuiteCase perturbed_cylinder_case(Friction friction) {
  SuiteCase c;
  c.material = Material::preset("acrylic");
  if (friction == Friction::None) c.material.friction = 0.0;
  c.packing = beds::perturbed_cylinder_packing(2024);
  return c;
}

double tight_tolerance(Route route, const SuiteCase& c) {
  return route == Route::Explicit ? c.tolerance : 1e-9;
}

RouteOutcome relax_with(Route route, const SuiteCase& c) {
  RouteOutcome out;
  const implicit::ImplicitOptions io = beds::bed_options();  // target 1e-10, no friction stage
  switch (route) {
    case Route::Implicit: {
      const implicit::ImplicitResult r = implicit::relax_implicit(c.packing, c.material, io);
      out.state = r.state;
      for (const auto& pt : r.summary.residual_history) out.implicit_trace.push_back(pt.ratio);
      out.converged = r.summary.converged;
      out.reported_max_force_ratio = r.summary.max_force_ratio;
      out.description = std::string(implicit::to_string(r.summary.stop_reason)) + ": " + r.summary.message;
      break;
    }
    case Route::Hybrid: {
      relax::HybridOptions ho;
      ho.dem.stop.max_steps = 2'000'000;
      ho.dem.progress_every_seconds = 0;
      ho.dem.handle_signals = false;
      ho.implicit = io;
      const relax::HybridResult r = relax::relax_hybrid(c.packing, c.material, ho, nullptr);
      out.state = r.implicit.state;
      for (const auto& pt : r.implicit.summary.residual_history) out.implicit_trace.push_back(pt.ratio);
      out.converged = r.converged;
      out.reported_max_force_ratio = r.implicit.summary.max_force_ratio;
      out.description = r.message;
      break;
    }
    case Route::Explicit: {
      relax::ExplicitOptions o;
      o.stop.max_force_ratio = 0.5 * c.tolerance;  // the route's own criterion, with margin
      o.stop.mean_force_ratio = 0.05 * c.tolerance;
      o.stop.max_steps = 2'000'000;
      o.progress_every_seconds = 0;
      o.handle_signals = false;
      const relax::ExplicitResult r = relax::relax_explicit(c.packing, c.material, o, nullptr);
      out.state = r.state;
      out.converged = r.summary.converged;
      out.reported_max_force_ratio = r.summary.residual.max_force_ratio;
      out.description = r.summary.message + "; steps " + std::to_string(r.summary.steps) + ", wall " +
                        std::to_string(r.summary.wall_seconds) + " s";
      break;
    }
  }
  return out;
}

void expect_static_equilibrium(const RouteOutcome& out, const SuiteCase& c) {
  const StaticState& s = out.state;
  ASSERT_EQ(s.size(), c.packing.size());
  ASSERT_TRUE(s.has_forces);
  EXPECT_TRUE(out.converged) << out.description;
  ASSERT_FALSE(s.contacts.empty());
  for (const ContactRecord& k : s.contacts) {
    EXPECT_GT(k.overlap, 0.0);
    EXPECT_LE(k.mobilisation, 1.0 + 1e-9);
  }
  // Balance and admissibility recomputed from the contact records (tests/common/balance_oracle.hpp):
  // inside the Coulomb cone up to the force tolerance of the state (tolerance · ⟨|F_c|⟩).
  packrelax::testing::BalanceOptions bo;
  bo.cone_tolerance = 0.0;
  bo.cone_slack = c.tolerance;
  const packrelax::testing::BalanceReport b = packrelax::testing::recompute_balance(s, bo);
  EXPECT_TRUE(packrelax::testing::contacts_admissible(b)) << out.description;
  const bool below = b.max_force_ratio < c.tolerance && b.max_torque_ratio < c.tolerance;
  EXPECT_TRUE(below) << packrelax::testing::forces_balanced(b, c.tolerance).message() << "; " << out.description;
  double disp = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.mobility[i] == Mobility::Fixed) {
      EXPECT_EQ(s.positions[i], s.initial_positions[i]) << "fixed sphere " << s.ids[i] << " moved";
      EXPECT_EQ(s.positions[i], c.packing.centres[i]);
      continue;
    }
    disp += (s.positions[i] - s.initial_positions[i]).norm() / s.diameter;
  }
  EXPECT_GT(b.mobile, 200u);
  // The route's own residual is the one recomputed here from the records (same definition).
  EXPECT_NEAR(out.reported_max_force_ratio, b.max_force_ratio, 0.05 * b.max_force_ratio + 1e-12);
  EXPECT_LT(disp / static_cast<double>(b.mobile), 0.05);
  std::printf("[%s] %s, mean displacement %.4f d; %s\n", s.route.c_str(), b.describe().c_str(),
              disp / static_cast<double>(b.mobile), out.description.c_str());
}

}  // namespace packrelax::suite
