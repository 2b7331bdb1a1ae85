#include "static_equilibrium_suite.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "geometry/perturb.hpp"
#include "relax/explicit/explicit_relax.hpp"
#include "relax/hybrid/hybrid.hpp"
#include "testing.hpp"

namespace packrelax::suite {

std::string route_name(Route r) {
  switch (r) {
    case Route::Explicit: return "explicit";
    case Route::Implicit: return "implicit";
    case Route::Hybrid: return "hybrid";
  }
  return "unknown";
}

Packing perturbed_cylinder_packing(std::uint64_t seed) {
  const double d = Material::preset("acrylic").bead_diameter;
  std::ifstream in(packrelax::testing::source_dir() / "data" / "voropp_pack_cylinder.txt");
  EXPECT_TRUE(in.good()) << "data/voropp_pack_cylinder.txt not found";
  Packing ideal;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::int64_t id;
    double x, y, z;
    if (!(ls >> id >> x >> y >> z)) continue;
    if (z >= 8.5) continue;
    ideal.ids.push_back(id);
    ideal.centres.emplace_back(x * d, y * d, z * d);
    const double r = std::hypot(x, y);
    ideal.mobility.push_back(r <= 4.0 && z >= 1.5 && z <= 7.0 ? Mobility::Mobile : Mobility::Fixed);
  }
  ideal.nominal_diameter = d;
  ideal.source = "data/voropp_pack_cylinder.txt (z < 8.5 d)";
  PerturbOptions po;
  po.polydispersity = 0.02;
  po.position_noise = 0.001;
  po.seed = seed;
  return perturb(ideal, po);
}

SuiteCase perturbed_cylinder_case(Friction friction) {
  SuiteCase c;
  c.material = Material::preset("acrylic");
  if (friction == Friction::None) c.material.friction = 0.0;
  c.packing = perturbed_cylinder_packing(2024);
  return c;
}

double tight_tolerance(Route route, const SuiteCase& c) {
  return route == Route::Explicit ? c.tolerance : 1e-9;
}

RouteOutcome relax_with(Route route, const SuiteCase& c) {
  RouteOutcome out;
  implicit::ImplicitOptions io;
  io.target_force_ratio = 1e-10;
  io.friction_stage = implicit::FrictionStage::Off;
  switch (route) {
    case Route::Implicit: {
      const implicit::ImplicitResult r = implicit::relax_implicit(c.packing, c.material, io);
      out.state = r.state;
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
      const relax::RelaxResult r = relax::relax_explicit(c.packing, c.material, o, nullptr);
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
  double fc = 0;
  for (const ContactRecord& k : s.contacts) fc += (k.normal_force * k.normal + k.tangential_force).norm();
  fc /= static_cast<double>(s.contacts.size());
  for (const ContactRecord& k : s.contacts) {
    EXPECT_GE(k.normal_force, 0.0);
    EXPECT_GT(k.overlap, 0.0);
    // Inside the Coulomb cone up to the force tolerance of the state (tolerance · ⟨|F_c|⟩).
    EXPECT_LE(k.tangential_force.norm(), s.material.friction * k.normal_force + c.tolerance * fc);
    EXPECT_LE(k.mobilisation, 1.0 + 1e-9);
  }
  double worst_f = 0, worst_t = 0, disp = 0;
  std::size_t nm = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.mobility[i] == Mobility::Fixed) {
      EXPECT_EQ(s.positions[i], s.initial_positions[i]) << "fixed sphere " << s.ids[i] << " moved";
      EXPECT_EQ(s.positions[i], c.packing.centres[i]);
      continue;
    }
    ++nm;
    worst_f = std::max(worst_f, s.net_force[i].norm() / fc);
    worst_t = std::max(worst_t, s.net_torque[i].norm() / (fc * s.radii[i]));
    disp += (s.positions[i] - s.initial_positions[i]).norm() / s.diameter;
  }
  EXPECT_GT(nm, 200u);
  EXPECT_LT(worst_f, c.tolerance) << out.description;
  EXPECT_LT(worst_t, c.tolerance) << out.description;
  // The route's own residual is the one recomputed here from the state (same definition).
  EXPECT_NEAR(out.reported_max_force_ratio, worst_f, 0.05 * worst_f + 1e-12);
  EXPECT_LT(disp / static_cast<double>(nm), 0.05);
  std::printf("[%s] %zu mobile, %zu contacts, max force ratio %.3e, max torque ratio %.3e, mean displacement %.4f d; %s\n",
              s.route.c_str(), nm, s.contacts.size(), worst_f, worst_t, disp / static_cast<double>(nm),
              out.description.c_str());
}

}  // namespace packrelax::suite
