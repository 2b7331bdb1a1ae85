// The nest (nest.hpp: one mobile sphere on three fixed ones, 100 g) on every relaxation route, one
// test body per case, parameterised by route (explicit, implicit, hybrid). The assertions are the
// same for all; only the balance the route is run to differs (`nest_tolerance`).
//   Frictionless: the closed form, F_n = W / (3 cos β) on each contact at the overlap of the 1-D
//   vertical balance, no tangential force.
//   Frictional (μ = 0.28): the static state depends on the load path, so only what holds on every
//   path: balanced, inside the cone, the three contacts equivalent (the path is symmetric), friction
//   holding the sphere up.
// Balance and admissibility are recomputed from the contact records by the balance oracle.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "balance_oracle.hpp"
#include "frictional_beds.hpp"
#include "nest.hpp"
#include "relax/explicit/explicit_relax.hpp"
#include "relax/hybrid/hybrid.hpp"
#include "relax/implicit/implicit.hpp"
#include "static_equilibrium_suite.hpp"

using namespace packrelax;
using namespace packrelax::nest;
using packrelax::suite::Route;
using packrelax::suite::route_name;

namespace {

// The balance each route is run to and asserted at: the implicit stages' target, 1e-10; the DEM
// stops on its own criterion, 1e-9: below ~3e-10 on this nest its sphere creeps by less than the
// round-off of its position per step (measured: 20 million steps at 3.0e-10 for a 1e-10 target),
// which it reaches in ~2 000 steps.
double nest_tolerance(Route route) { return route == Route::Explicit ? 1e-9 : 1e-10; }

struct NestOutcome {
  StaticState state;
  bool converged = false;
  std::string description;
};

relax::ExplicitOptions explicit_options(double tolerance) {
  relax::ExplicitOptions o;
  o.integrator.gravity = Vec3(0, 0, -kG);
  o.stop.max_force_ratio = tolerance;
  o.stop.mean_force_ratio = tolerance;
  o.progress_every_seconds = 0;
  o.handle_signals = false;
  return o;
}

NestOutcome relax_nest(Route route, const Packing& p, const Material& m) {
  NestOutcome out;
  implicit::ImplicitOptions io = beds::bed_options();
  io.gravity = Vec3(0, 0, -kG);
  switch (route) {
    case Route::Explicit: {
      const relax::ExplicitResult r = relax::relax_explicit(p, m, explicit_options(nest_tolerance(route)));
      out.state = r.state;
      out.converged = r.summary.converged;
      out.description = r.summary.message + "; " + std::to_string(r.summary.steps) + " steps";
      break;
    }
    case Route::Implicit: {
      const implicit::ImplicitResult r = implicit::relax_implicit(p, m, io);
      out.state = r.state;
      out.converged = r.summary.converged;
      out.description = std::string(implicit::to_string(r.summary.stop_reason)) + ": " + r.summary.message;
      break;
    }
    case Route::Hybrid: {
      relax::HybridOptions ho;
      ho.dem = explicit_options(ho.switch_ratio);
      ho.implicit = io;
      const relax::HybridResult r = relax::relax_hybrid(p, m, ho, nullptr);
      out.state = r.implicit.state;
      out.converged = r.converged;
      out.description = r.message;
      break;
    }
  }
  return out;
}

// What every case asserts: converged, three contacts with the fixed spheres, every mobile sphere
// balanced to the route's tolerance and every contact admissible (recomputed), fixed spheres unmoved.
packrelax::testing::BalanceReport expect_static_nest(const NestOutcome& out, const Packing& p, double tolerance) {
  EXPECT_TRUE(out.converged) << out.description;
  EXPECT_EQ(out.state.contacts.size(), 3u) << out.description;
  for (const ContactRecord& c : out.state.contacts) {
    EXPECT_EQ(c.i, 0);
    EXPECT_TRUE(c.with_fixed);
  }
  for (std::size_t i = 1; i < p.size(); ++i) EXPECT_EQ(out.state.positions[i], p.centres[i]);
  const packrelax::testing::BalanceReport b = packrelax::testing::expect_balanced(out.state, tolerance);
  std::printf("[%s] %s; %s\n", out.state.route.c_str(), b.describe().c_str(), out.description.c_str());
  return b;
}

class NestOnEveryRoute : public ::testing::TestWithParam<Route> {};

}  // namespace

TEST_P(NestOnEveryRoute, FrictionlessForcesAreWeightOverThreeCosBeta) {
  const double a = circumradius(), tol = nest_tolerance(GetParam());
  const Material m = acrylic(0.0);
  const Packing p = nest_packing(a, 1e-3 * kD);
  const NestOutcome out = relax_nest(GetParam(), p, m);
  expect_static_nest(out, p, tol);
  const double W = weight(m), xi = frictionless_overlap(m, a);
  for (const ContactRecord& c : out.state.contacts) {
    EXPECT_NEAR(c.normal_force * 3 * std::abs(c.normal.z()) / W, 1.0, tol);
    EXPECT_NEAR(c.overlap / xi, 1.0, 10 * tol);
    EXPECT_LT(c.tangential_force.norm(), 1e-12 * W);
  }
}

TEST_P(NestOnEveryRoute, FrictionalStateIsBalancedSymmetricAndInsideTheCone) {
  const double tol = nest_tolerance(GetParam()), mu = 0.28;
  const Material m = acrylic(mu);
  const Packing p = nest_packing(circumradius(), 0.0);
  const NestOutcome out = relax_nest(GetParam(), p, m);
  expect_static_nest(out, p, tol);
  const auto& cs = out.state.contacts;
  ASSERT_EQ(cs.size(), 3u);
  for (const ContactRecord& c : cs) {
    // Equivalent up to the round-off of the path: the nest is statically indeterminate with
    // friction, and the tangential forces follow springs that record every asymmetric 1e-13 d of it.
    EXPECT_NEAR(c.normal_force / cs[0].normal_force, 1.0, 1e-6);
    EXPECT_NEAR(c.tangential_force.norm() / cs[0].tangential_force.norm(), 1.0, 1e-5);
    EXPECT_GT(c.tangential_force.z(), 0.0) << "friction on the mobile sphere (i) holds it up";
  }
  std::printf("  |F_t|/(mu F_n) = %.6f\n", cs[0].tangential_force.norm() / (mu * cs[0].normal_force));
}

INSTANTIATE_TEST_SUITE_P(Routes, NestOnEveryRoute, ::testing::Values(Route::Explicit, Route::Implicit, Route::Hybrid),
                         [](const ::testing::TestParamInfo<Route>& i) { return route_name(i.param); });
