// The explicit route's guards: what it refuses up front (a time step above the Rayleigh time, a
// packing in which no mobile sphere touches another) and the divergence it reports by name (a stray
// sphere in free fall, energy made by an unstable integration).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "fcc_block.hpp"
#include "relax/explicit/explicit_relax.hpp"

using namespace packrelax;
using namespace packrelax::relax;

namespace {

constexpr double kD = 1.59e-3;

// A perturbed FCC block (4×4×4 cells, nearest-neighbour distance kD) with a fixed outer layer:
// ~50 mobile spheres.
Packing fcc_block(unsigned seed) { return packrelax::testing::fcc_block(4, kD, 0.001, seed); }

ExplicitOptions quiet() {
  ExplicitOptions o;
  o.progress_every_seconds = 0;
  o.handle_signals = false;
  return o;
}

std::string input_error(const Packing& p, const ExplicitOptions& o) {
  try {
    relax_explicit(p, Material::preset("acrylic"), o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// Half the real diameter: the centres are 2 d apart, nothing touches. Refused at once, saying why
// and with the spacing, instead of a free fall (which ended in a SIGSEGV reading the pair table).
TEST(ExplicitGuards, NoContactAtTheDiameterIsRefusedWithTheSpacing) {
  Packing p = fcc_block(1);
  p.nominal_diameter = 0.5 * kD;
  const std::string msg = input_error(p, quiet());
  ASSERT_FALSE(msg.empty()) << "a packing without any contact was run";
  EXPECT_NE(msg.find("no mobile sphere touches any other"), std::string::npos) << msg;
  EXPECT_NE(msg.find("diameter is probably wrong"), std::string::npos) << msg;
  EXPECT_NE(msg.find("its nearest neighbour is "), std::string::npos) << msg;
  EXPECT_NE(msg.find(" m = 2 d"), std::string::npos) << msg;
  // The same packing at its real diameter runs.
  ExplicitOptions o = quiet();
  o.stop.max_steps = 200;
  EXPECT_EQ(relax_explicit(fcc_block(1), Material::preset("acrylic"), o).summary.steps, 200);
}

// dt is held to the bound dt_fraction is: at most the Rayleigh time of the smallest sphere.
TEST(ExplicitGuards, TimeStepAboveTheRayleighTimeIsRefused) {
  const Packing p = fcc_block(2);
  const Material m = Material::preset("acrylic");
  const dem::DemSystem probe(p, m, dem::IntegratorOptions{});
  const double tr = probe.rayleigh_time();
  ExplicitOptions o = quiet();
  o.integrator.dt = 1.0;
  std::string msg = input_error(p, o);
  EXPECT_NE(msg.find("Rayleigh time"), std::string::npos) << msg;
  EXPECT_NE(msg.find("must not exceed T_R"), std::string::npos) << msg;
  o.integrator.dt = 1.01 * tr;
  EXPECT_FALSE(input_error(p, o).empty());
  o.integrator.dt = 0.99 * tr;
  o.stop.max_steps = 100;
  EXPECT_EQ(relax_explicit(p, m, o).summary.steps, 100);
}

// A mobile sphere 20 d beside the block, touching nothing, falls for ever. The run ends diverged,
// naming it, long before its step limit.
TEST(ExplicitGuards, StraySphereInFreeFallDivergesByName) {
  Packing p = fcc_block(3);
  p.centres.push_back(p.centres.front() + Vec3(-20 * kD, 0, 0));
  p.mobility.push_back(Mobility::Mobile);
  p.ids.push_back(999);
  ExplicitOptions o = quiet();
  o.stop.max_steps = 2'000'000;
  const ExplicitResult r = relax_explicit(p, Material::preset("acrylic"), o);
  EXPECT_EQ(r.summary.stop_reason, StopReason::Diverged) << r.summary.message;
  EXPECT_EQ(r.summary.events.diverged, 1);
  EXPECT_NE(r.summary.message.find("sphere id 999 is "), std::string::npos) << r.summary.message;
  EXPECT_NE(r.summary.message.find("free flight"), std::string::npos) << r.summary.message;
  EXPECT_LT(r.summary.steps, 300'000);
  EXPECT_STREQ(to_string(r.summary.stop_reason), "diverged");
}

// Masses scaled down 1e4 times make every contact 100 times faster than the time step assumes: the
// integration is unstable and makes energy. With the runaway, overlap and displacement bounds out
// of reach and a check at every step, the energy balance ends the run, naming the fastest sphere,
// before the state turns non-finite.
TEST(ExplicitGuards, EnergyMadeByAnUnstableIntegrationEndsTheRun) {
  const Packing p = fcc_block(4);
  ExplicitOptions o = quiet();
  o.integrator.mass_scaling = 1e-4;
  o.integrator.damping = contact::DampingOptions::none();
  o.divergence.runaway_factor = 1e300;
  o.divergence.max_overlap = 0.99;
  o.divergence.max_displacement = 1e300;
  o.stop.check_every = 1;  // the blow-up goes from sane to non-finite within a few hundred steps
  o.stop.max_steps = 200'000;
  const ExplicitResult r = relax_explicit(p, Material::preset("acrylic"), o);
  EXPECT_EQ(r.summary.stop_reason, StopReason::Diverged) << r.summary.message;
  EXPECT_NE(r.summary.message.find("mechanical energy E_kin + E_el + E_grav grew by"), std::string::npos)
      << r.summary.message;
  EXPECT_NE(r.summary.message.find("fastest sphere id "), std::string::npos) << r.summary.message;
  // A stable run of the same bed gains nothing: it reaches equilibrium.
  ExplicitOptions ok = quiet();
  EXPECT_EQ(relax_explicit(p, Material::preset("acrylic"), ok).summary.stop_reason, StopReason::Equilibrium);
  ExplicitOptions bad = quiet();
  bad.divergence.energy_growth = 0;
  EXPECT_FALSE(input_error(p, bad).empty());
  bad = quiet();
  bad.divergence.max_displacement = -1;
  EXPECT_FALSE(input_error(p, bad).empty());
}
