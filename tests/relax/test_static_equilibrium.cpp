// The static-equilibrium regression suite, instantiated for every route (see static_equilibrium_suite.hpp).
#include <gtest/gtest.h>

#include "static_equilibrium_suite.hpp"

using namespace packrelax::suite;

class StaticEquilibrium : public ::testing::TestWithParam<Route> {};

TEST_P(StaticEquilibrium, PerturbedCylinderRelaxesToBalancedForcesAndTorques) {
  const SuiteCase c = perturbed_cylinder_case();
  const RouteOutcome out = relax_with(GetParam(), c);
  expect_static_equilibrium(out, c);
}

INSTANTIATE_TEST_SUITE_P(Routes, StaticEquilibrium, ::testing::Values(Route::Explicit),
                         [](const ::testing::TestParamInfo<Route>& i) { return route_name(i.param); });
