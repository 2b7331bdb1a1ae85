// Explicit and implicit routes from the same perturbed input reach the same static state: the
// contact sets and the forces agree (issue 4). Frictionless, where the static state is unique for a
// given contact set. With friction both routes converge, but to different static states of the same
// law: the state depends on the load path (history), and the implicit path is not the DEM's (92 % of
// the contacts in common on the shipped cylinder; README).
#include <gtest/gtest.h>

#include <cstdio>
#include <set>

#include "static_equilibrium_suite.hpp"

using namespace packrelax;
using namespace packrelax::suite;

TEST(RouteAgreement, FrictionlessExplicitAndImplicitShareContactsAndForces) {
  const SuiteCase c = perturbed_cylinder_case(Friction::None);
  const RouteOutcome e = relax_with(Route::Explicit, c);
  const RouteOutcome i = relax_with(Route::Implicit, c);
  ASSERT_TRUE(e.converged) << e.description;
  ASSERT_TRUE(i.converged) << i.description;
  expect_static_equilibrium(e, c);  // the suite's assertions, for the explicit route on this case

  auto key_set = [](const StaticState& s) {
    std::set<std::pair<Index, Index>> k;
    for (const auto& ct : s.contacts) k.insert({ct.i, ct.j});
    return k;
  };
  const auto ke = key_set(e.state), ki = key_set(i.state);
  std::size_t common = 0;
  for (const auto& k : ke) common += ki.count(k);
  const double share = static_cast<double>(common) / static_cast<double>(std::max(ke.size(), ki.size()));
  auto mean_fn = [](const StaticState& s) {
    double f = 0;
    for (const auto& ct : s.contacts) f += ct.normal_force;
    return f / static_cast<double>(s.contacts.size());
  };
  const double fe = mean_fn(e.state), fi = mean_fn(i.state);
  std::printf("explicit vs implicit: contacts %zu vs %zu, %zu in common (%.2f %%), mean F_n %.6e vs %.6e N "
              "(%.3f %% apart)\n",
              ke.size(), ki.size(), common, 100.0 * share, fe, fi, 100.0 * std::abs(fe - fi) / fi);
  EXPECT_GE(share, 0.95);
  EXPECT_NEAR(fe, fi, 0.05 * fi);
}
