#pragma once
// Static-equilibrium regression suite, shared by every relaxation route (one suite, several back
// ends). A route plugs in by adding an enumerator to relax::Route, a case to `relax_with` (in
// static_equilibrium_suite.cpp) and its value to the INSTANTIATE_TEST_SUITE_P list in
// test_static_equilibrium.cpp; the assertions in `expect_static_equilibrium` are the same for all.
//
// The case: the shipped Voro++ poured cylinder (data/voropp_pack_cylinder.txt, d = 1) cut to
// z < 8.5 d, perturbed like tomography data (geometry/perturb: 2 % polydispersity, 0.1 % d position
// noise per axis, seed 2024), acrylic beads of d = 1.59 mm; mobile = centres with r ≤ 4 d and
// 1.5 d ≤ z ≤ 7 d (334 spheres), every other sphere fixed (a shell ≥ 1.5 d thick). The packing is
// frictional_beds.hpp's perturbed_cylinder_packing, which the robustness runs use at other seeds.
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "model/material.hpp"
#include "model/packing.hpp"
#include "model/static_state.hpp"
#include "relax/route.hpp"

namespace packrelax::suite {

// The route layer's enum (GoogleTest prints it by name, through its operator<<).
using Route = relax::Route;
std::string route_name(Route r);

struct SuiteCase {
  Packing packing;
  Material material;
  double tolerance = 1e-4;  // force and torque ratio every mobile sphere must reach
};

// The perturbed poured-cylinder case described above (deterministic), with the material's
// friction (acrylic, μ = 0.28) or, for `Friction::None`, μ = 0.
enum class Friction { Material, None };
SuiteCase perturbed_cylinder_case(Friction friction = Friction::Material);

struct RouteOutcome {
  StaticState state;
  bool converged = false;
  double reported_max_force_ratio = 0;  // as the route's summary states it
  std::string description;              // summary line for the test log
  // The implicit stage's trace (implicit and hybrid routes): its max force-or-torque ratio at
  // every evaluation, the first at the state it starts from (hybrid: the DEM's). Empty: explicit.
  std::vector<double> implicit_trace;
};

// Runs `route` on the case to the case's tolerance (the implicit and hybrid routes to their own,
// tighter target as well: `tight_tolerance`).
RouteOutcome relax_with(Route route, const SuiteCase& c);
// The residual a route promises beyond the shared tolerance (explicit: the shared one).
double tight_tolerance(Route route, const SuiteCase& c);

// The shared assertions (GoogleTest EXPECTs): converged; every mobile sphere's |F_i + m g| and
// |T_i|/R below tolerance·⟨|F_c|⟩, recomputed from the contact records by the balance oracle
// (tests/common/balance_oracle.hpp), not read from the route's net forces; the reported residual
// agrees with the recomputed one; fixed spheres did not move; forces repulsive, in the tangent plane
// and inside the Coulomb cone; contacts exist, mean displacement < 5 % d.
void expect_static_equilibrium(const RouteOutcome& out, const SuiteCase& c);

}  // namespace packrelax::suite
