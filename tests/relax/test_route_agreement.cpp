// Explicit and implicit routes from the same perturbed input reach the same static state: the
// contact sets and the forces agree: at least 95 % of the contacts in common (of the larger
// set) and the mean normal force within 5 %, frictionless (where the static state is unique for a
// given contact set) and with friction (where it depends on the load path; see below); explicit and
// hybrid (the same DEM path) share the network to 99.5 %.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "static_equilibrium_suite.hpp"

using namespace packrelax;
using namespace packrelax::suite;

namespace {

struct Agreement {
  std::size_t explicit_contacts = 0, implicit_contacts = 0, common = 0;
  double share = 0;              // common / max(contacts of either route)
  double fn_explicit = 0, fn_implicit = 0;  // mean normal force [N]
};

Agreement compare(const StaticState& e, const StaticState& i, const char* what) {
  auto key_set = [](const StaticState& s) {
    std::set<std::pair<Index, Index>> k;
    for (const auto& ct : s.contacts) k.insert({ct.i, ct.j});
    return k;
  };
  auto mean_fn = [](const StaticState& s) {
    double f = 0;
    for (const auto& ct : s.contacts) f += ct.normal_force;
    return f / static_cast<double>(s.contacts.size());
  };
  const auto ke = key_set(e), ki = key_set(i);
  Agreement a;
  a.explicit_contacts = ke.size();
  a.implicit_contacts = ki.size();
  for (const auto& k : ke) a.common += ki.count(k);
  a.share = static_cast<double>(a.common) / static_cast<double>(std::max(ke.size(), ki.size()));
  a.fn_explicit = mean_fn(e);
  a.fn_implicit = mean_fn(i);
  std::printf("%s, explicit vs implicit: contacts %zu vs %zu, %zu in common (%.2f %%), mean F_n %.6e vs %.6e N "
              "(%.3f %% apart)\n",
              what, a.explicit_contacts, a.implicit_contacts, a.common, 100.0 * a.share, a.fn_explicit, a.fn_implicit,
              100.0 * std::abs(a.fn_explicit - a.fn_implicit) / a.fn_implicit);
  return a;
}

}  // namespace

TEST(RouteAgreement, FrictionlessExplicitAndImplicitShareContactsAndForces) {
  const SuiteCase c = perturbed_cylinder_case(Friction::None);
  const RouteOutcome e = relax_with(Route::Explicit, c);
  const RouteOutcome i = relax_with(Route::Implicit, c);
  ASSERT_TRUE(e.converged) << e.description;
  ASSERT_TRUE(i.converged) << i.description;
  const Agreement a = compare(e.state, i.state, "frictionless");
  EXPECT_GE(a.share, 0.95);
  EXPECT_NEAR(a.fn_explicit, a.fn_implicit, 0.05 * a.fn_implicit);
}

// With friction the static state depends on the load path, and the implicit path (overdamped
// pseudo-transient steps) is not the DEM's: more contacts end at the Coulomb cap on the implicit path
// (printed: sliding fraction 0.006 explicit, 0.20 implicit on this case). The contact network and the
// load level (the mean normal force, set by the stress the noise traps) are asserted to the same
// criterion as without friction: measured 96.4 % of the contacts in common, F_n 0.02 % apart.
TEST(RouteAgreement, FrictionalExplicitAndImplicitShareContactsAndForces) {
  const SuiteCase c = perturbed_cylinder_case();
  ASSERT_GT(c.material.friction, 0.0);
  const RouteOutcome e = relax_with(Route::Explicit, c);
  const RouteOutcome i = relax_with(Route::Implicit, c);
  ASSERT_TRUE(e.converged) << e.description;
  ASSERT_TRUE(i.converged) << i.description;
  const Agreement a = compare(e.state, i.state, "frictional");
  auto sliding = [](const StaticState& s) {
    std::size_t k = 0;
    for (const auto& ct : s.contacts) k += ct.sliding;
    return static_cast<double>(k) / static_cast<double>(s.contacts.size());
  };
  std::printf("frictional, sliding fraction: explicit %.4f, implicit %.4f\n", sliding(e.state), sliding(i.state));
  EXPECT_GE(a.share, 0.95);
  EXPECT_NEAR(a.fn_explicit, a.fn_implicit, 0.05 * a.fn_implicit);
}

// The hybrid route polishes the DEM's state; from the same polydisperse input the explicit route
// stops on that DEM path too. Both states must have the same contact network to 99.5 % of the
// union of their contacts, and the same normal forces on the contacts they share: mean |ΔF_n| over
// the common contacts below 1e-3 of the mean F_n.
TEST(RouteAgreement, FrictionalExplicitAndHybridShareTheContactNetwork) {
  const SuiteCase c = perturbed_cylinder_case();
  ASSERT_GT(c.material.friction, 0.0);
  const RouteOutcome e = relax_with(Route::Explicit, c);
  const RouteOutcome h = relax_with(Route::Hybrid, c);
  ASSERT_TRUE(e.converged) << e.description;
  ASSERT_TRUE(h.converged) << h.description;
  std::map<std::pair<Index, Index>, double> fe;
  for (const auto& ct : e.state.contacts) fe[{ct.i, ct.j}] = ct.normal_force;
  std::size_t common = 0;
  double dfn = 0, fn = 0;
  for (const auto& ct : h.state.contacts) {
    fn += ct.normal_force;
    const auto it = fe.find({ct.i, ct.j});
    if (it == fe.end()) continue;
    ++common;
    dfn += std::abs(ct.normal_force - it->second);
  }
  const std::size_t n_union = fe.size() + h.state.contacts.size() - common;
  const double share = static_cast<double>(common) / static_cast<double>(n_union);
  const double mean_fn = fn / static_cast<double>(h.state.contacts.size());
  const double rel_dfn = dfn / static_cast<double>(common) / mean_fn;
  // A polish, not a replacement: the implicit stage never takes the bed above 10 × the ratio of the
  // DEM state it starts from.
  ASSERT_FALSE(h.implicit_trace.empty());
  const double top = *std::max_element(h.implicit_trace.begin(), h.implicit_trace.end());
  const double growth = top / h.implicit_trace.front();
  std::printf("frictional, explicit vs hybrid: contacts %zu vs %zu, %zu in common (%.3f %% of the union), "
              "mean |dF_n| / <F_n> %.3e; hybrid implicit stage from %.3e, at most %.3e (%.2f x)\n",
              fe.size(), h.state.contacts.size(), common, 100.0 * share, rel_dfn, h.implicit_trace.front(), top, growth);
  EXPECT_GE(share, 0.995);
  EXPECT_LT(rel_dfn, 1e-3);
  EXPECT_LE(growth, 10.0);
}
