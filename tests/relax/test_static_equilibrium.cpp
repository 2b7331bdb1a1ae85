// The static-equilibrium regression suite, instantiated for every route (see static_equilibrium_suite.hpp).
#include <gtest/gtest.h>

#include "static_equilibrium_suite.hpp"

using namespace packrelax::suite;

// Frictional (acrylic, μ = 0.28): all three routes (the implicit one from the input by its
// pseudo-transient path, relax/implicit/implicit.hpp), every mobile sphere to the route's own
// tolerance, recomputed from the contact records.
class StaticEquilibrium : public ::testing::TestWithParam<Route> {};
// Frictionless (μ = 0): the same assertions on all three routes.
class StaticEquilibriumFrictionless : public ::testing::TestWithParam<Route> {};

TEST_P(StaticEquilibriumFrictionless, PerturbedCylinderRelaxesToBalancedForcesAndTorques) {
  const SuiteCase c = perturbed_cylinder_case(Friction::None);
  const RouteOutcome out = relax_with(GetParam(), c);
  expect_static_equilibrium(out, c);
  SuiteCase tight = c;
  tight.tolerance = tight_tolerance(GetParam(), c);
  if (tight.tolerance < c.tolerance) expect_static_equilibrium(out, tight);
}

TEST_P(StaticEquilibrium, PerturbedCylinderRelaxesToBalancedForcesAndTorques) {
  const SuiteCase c = perturbed_cylinder_case();
  const RouteOutcome out = relax_with(GetParam(), c);
  expect_static_equilibrium(out, c);
  // The implicit and hybrid routes promise more: their own target on every mobile sphere.
  SuiteCase tight = c;
  tight.tolerance = tight_tolerance(GetParam(), c);
  if (tight.tolerance < c.tolerance) expect_static_equilibrium(out, tight);
}

INSTANTIATE_TEST_SUITE_P(Routes, StaticEquilibrium, ::testing::Values(Route::Explicit, Route::Implicit, Route::Hybrid),
                         [](const ::testing::TestParamInfo<Route>& i) { return route_name(i.param); });
INSTANTIATE_TEST_SUITE_P(Routes, StaticEquilibriumFrictionless, ::testing::Values(Route::Explicit, Route::Implicit, Route::Hybrid),
                         [](const ::testing::TestParamInfo<Route>& i) { return route_name(i.param); });
