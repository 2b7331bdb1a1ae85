// Container walls (a floor plane, the inside of a vertical cylinder) in the shared contact law and in
// the integrator: Hertz impact on a wall in closed form, rest on a floor and in a corner (static
// overlaps in closed form), Coulomb sliding on a floor, energy conservation with walls, thread
// independence and checkpoints with wall histories.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <sstream>

#include "contact/hertz_mindlin.hpp"
#include "explicit/dem.hpp"

using namespace packrelax;
using namespace packrelax::dem;

namespace {

constexpr double kD = 1.59e-3;
constexpr double kR = 0.5 * kD;

Packing mobile_packing(const std::vector<Vec3>& c) {
  Packing p;
  p.centres = c;
  p.nominal_diameter = kD;
  for (std::size_t i = 0; i < c.size(); ++i) {
    p.ids.push_back(static_cast<std::int64_t>(i + 1));
    p.mobility.push_back(Mobility::Mobile);
  }
  p.source = "test";
  return p;
}

double wall_kn(const Material& m) { return 4.0 / 3.0 * contact::effective_youngs_modulus(m, m) * std::sqrt(kR); }

}  // namespace

TEST(WallKernel, PlaneAndCylinderGeometry) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(kD);
  const contact::PairProperties p = contact::wall_properties(m, kR, mass, contact::DampingOptions::none());
  EXPECT_DOUBLE_EQ(p.effective_radius, kR);
  EXPECT_DOUBLE_EQ(p.effective_mass, mass);
  EXPECT_NEAR(p.kn, wall_kn(m), 1e-9 * p.kn);
  // Floor at z = 0: a centre at height R − ξ feels k_n ξ^{3/2} upwards.
  const double xi = 1e-6;
  contact::ContactHistory h;
  auto c = contact::hertz_mindlin_wall_step(p, contact::Wall::floor(0.0), Vec3(0.3, -0.2, kR - xi), Vec3::Zero(),
                                            Vec3::Zero(), 0.0, h);
  ASSERT_TRUE(c.in_contact);
  EXPECT_NEAR(c.overlap, xi, 1e-15);
  EXPECT_NEAR((c.force_on_i - Vec3(0, 0, p.kn * std::pow(xi, 1.5))).norm(), 0.0, 1e-12 * c.normal_force);
  // Just above the floor: no contact, history cleared.
  h.spring = Vec3(1e-7, 0, 0);
  c = contact::hertz_mindlin_wall_step(p, contact::Wall::floor(0.0), Vec3(0, 0, kR + 1e-9), Vec3::Zero(), Vec3::Zero(),
                                       0.0, h);
  EXPECT_FALSE(c.in_contact);
  EXPECT_EQ(h.spring.norm(), 0.0);
  // Inside a cylinder of radius 10 d about (1, 2): a sphere pushed into the wall along (3, 4)/5 is
  // pushed back towards the axis.
  const double rc = 10 * kD;
  const Vec3 axis(1e-3, 2e-3, 0), u(0.6, 0.8, 0);
  const Vec3 x = axis + (rc - kR + xi) * u + Vec3(0, 0, 0.05);
  c = contact::hertz_mindlin_wall_step(p, contact::Wall::cylinder(axis.x(), axis.y(), rc), x, Vec3::Zero(),
                                       Vec3::Zero(), 0.0, h);
  ASSERT_TRUE(c.in_contact);
  EXPECT_NEAR(c.overlap, xi, 1e-12);
  EXPECT_NEAR((c.normal + u).norm(), 0.0, 1e-12);
  EXPECT_NEAR(c.normal_force, p.kn * std::pow(xi, 1.5), 1e-6 * c.normal_force);
}

TEST(WallKernel, EnergyGradientIsTheWallForce) {
  // −d/dh of (2/5) k_n ξ^{5/2} along the floor normal equals the normal force (finite differences).
  const Material m = Material::preset("glass");
  const contact::PairProperties p = contact::wall_properties(m, kR, m.bead_mass(kD), contact::DampingOptions::none());
  auto energy = [&](double z) {
    const double xi = kR - z;
    return xi > 0 ? 0.4 * p.kn * std::pow(xi, 2.5) : 0.0;
  };
  const double z = kR - 3e-7, h = 1e-11;
  contact::ContactHistory hist;
  const auto c = contact::hertz_mindlin_wall_step(p, contact::Wall::floor(0.0), Vec3(0, 0, z), Vec3::Zero(), Vec3::Zero(),
                                                  0.0, hist);
  const double fd = -(energy(z + h) - energy(z - h)) / (2 * h);
  EXPECT_NEAR(c.force_on_i.z(), fd, 1e-6 * std::abs(fd));
}

TEST(WallKernel, SlidingOnTheFloorIsCappedAtCoulomb) {
  // A sphere pressed into the floor and dragged along x (no spin): after enough steps the spring sits
  // at the Coulomb cap and the tangential force opposes the motion with magnitude μ F_n (no dashpot).
  Material m = Material::preset("acrylic");
  m.friction = 0.3;
  const contact::PairProperties p = contact::wall_properties(m, kR, m.bead_mass(kD), contact::DampingOptions::none());
  const double xi = 2e-7;
  contact::ContactHistory h;
  contact::ContactForce c;
  for (int k = 0; k < 200; ++k)
    c = contact::hertz_mindlin_wall_step(p, contact::Wall::floor(0.0), Vec3(0, 0, kR - xi), Vec3(1e-3, 0, 0),
                                         Vec3::Zero(), 1e-6, h);
  ASSERT_TRUE(h.sliding);
  EXPECT_NEAR(c.tangential_force.x(), -0.3 * c.normal_force, 1e-9 * c.normal_force);
  EXPECT_NEAR(c.tangential_force.y(), 0.0, 1e-15);
  // The friction torque −a n × F_t at the bottom point spins the sphere about +y: it starts to roll
  // forwards, which reduces the slip.
  EXPECT_GT(c.torque_on_i.y(), 0.0);
  const double a = kR - 0.5 * xi;
  EXPECT_NEAR(c.torque_on_i.y(), -a * (Vec3(0, 0, 1).cross(c.tangential_force)).y(), 1e-18);
}

TEST(WallDem, ImpactOnTheFloorMatchesHertz) {
  // Undamped head-on impact on a rigid-partner wall: m* = m, R* = R. Contact duration equals the
  // closed form and the rebound speed equals the impact speed.
  const Material m = Material::preset("acrylic");
  const double v = 0.2, mass = m.bead_mass(kD);
  const double tc = contact::hertz_contact_duration(mass, kR, contact::effective_youngs_modulus(m, m), v);
  IntegratorOptions o;
  o.gravity = Vec3::Zero();
  o.damping = contact::DampingOptions::none();
  o.dt = tc / 4000;
  o.walls = {contact::Wall::floor(0.0)};
  DemSystem s(mobile_packing({Vec3(0, 0, kR + 1e-9)}), m, o);
  s.set_velocity(0, Vec3(0, 0, -v));
  std::int64_t first = -1, last = -1;
  for (int k = 0; k < 20000; ++k) {
    s.step();
    const bool touching = s.position(0).z() < kR;
    if (touching && first < 0) first = s.steps();
    if (!touching && first >= 0) {
      last = s.steps();
      break;
    }
  }
  ASSERT_GT(first, 0);
  ASSERT_GT(last, first);
  const double duration = static_cast<double>(last - first) * o.dt;
  EXPECT_NEAR(duration / tc, 1.0, 2e-3);
  EXPECT_NEAR(s.velocity(0).z() / v, 1.0, 1e-6);
  EXPECT_NEAR(s.velocity(0).x(), 0.0, 1e-12);
}

TEST(WallDem, RestOnTheFloorAndInTheCorner) {
  // At rest on the floor: k_n ξ^{3/2} = m g. In the corner of the floor and the cylinder wall with
  // gravity tilted towards the wall: each wall carries its component of m g (normals orthogonal).
  // Frictionless: with friction the corner is statically indeterminate (the approach leaves tangential
  // springs that share the load).
  Material m = Material::preset("acrylic");
  m.friction = 0.0;
  const double mass = m.bead_mass(kD), kn = wall_kn(m);
  const double rc = 8 * kD;
  IntegratorOptions o;
  o.gravity = Vec3(4.0, 0, -9.0);
  o.walls = {contact::Wall::floor(0.0), contact::Wall::cylinder(0, 0, rc)};
  DemSystem s(mobile_packing({Vec3(rc - kR - 1e-6, 0, kR + 1e-6)}), m, o);
  for (int k = 0; k < 400 && !(k > 10 && s.residuals().max_force_ratio < 1e-9); ++k) s.step(1000);
  const double xi_floor = std::cbrt(std::pow(mass * 9.0 / kn, 2.0));
  const double xi_wall = std::cbrt(std::pow(mass * 4.0 / kn, 2.0));
  EXPECT_NEAR(kR - s.position(0).z(), xi_floor, 1e-6 * xi_floor);
  EXPECT_NEAR(s.position(0).x() - (rc - kR), xi_wall, 1e-6 * xi_wall);
  EXPECT_NEAR(s.position(0).y(), 0.0, 1e-15);
  EXPECT_LT(s.net_force(0).norm(), 1e-9 * mass * 9.81);
  EXPECT_EQ(s.residuals().n_wall_contacts, 2);
}

namespace {
// A few frictionless spheres thrown around inside a cylinder with a floor.
DemSystem bouncing_box(const Material& m, int threads, double dt_over_tr = 0.05) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3> c;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) c.emplace_back((i - 1.5) * 1.3 * kD, (j - 1.5) * 1.3 * kD, (0.6 + 1.3 * k) * kD);
  IntegratorOptions o;
  o.damping = contact::DampingOptions::none();
  o.dt_fraction = dt_over_tr;
  o.threads = threads;
  o.min_parallel_pairs = 0;
  o.walls = {contact::Wall::floor(0.0), contact::Wall::cylinder(0, 0, 3.2 * kD)};
  DemSystem s(mobile_packing(c), m, o);
  for (std::size_t i = 0; i < c.size(); ++i) {
    s.set_velocity(i, 0.05 * Vec3(u(rng), u(rng), u(rng)));
    s.set_spin(i, 20.0 * Vec3(u(rng), u(rng), u(rng)));
  }
  return s;
}
}  // namespace

TEST(WallDem, EnergyIsConservedWithoutDampingOrFriction) {
  Material m = Material::preset("acrylic");
  m.friction = 0.0;
  DemSystem s = bouncing_box(m, 1, 0.0125);  // measured: 4.4e-4 at 0.05 T_R, 1.4e-4 at 0.025, 3.2e-5 here (~dt²)
  auto total = [&] { return s.kinetic_energy() + s.elastic_energy() + s.gravitational_energy(); };
  const double e0 = total();
  double worst = 0;
  int wall_hits = 0;
  for (int k = 0; k < 200; ++k) {
    s.step(500);
    wall_hits += s.residuals().n_wall_contacts > 0;
    worst = std::max(worst, std::abs(total() - e0));
  }
  EXPECT_GT(wall_hits, 20);  // the walls were actually hit
  std::printf("dt %g T_R: worst |E - E0| / KE = %.3e over %d wall-contact checkpoints\n", 0.0125, worst / s.kinetic_energy(), wall_hits);
  EXPECT_LT(worst / s.kinetic_energy(), 1e-4);
}

TEST(WallDem, ThreadCountDoesNotChangeTheResultAndCheckpointsResume) {
  const Material m = Material::preset("acrylic");
  DemSystem a = bouncing_box(m, 1), b = bouncing_box(m, 2);
  a.step(3000);
  b.step(3000);
  std::stringstream ck;
  a.save(ck);
  a.step(2000);
  b.step(2000);
  DemSystem c = bouncing_box(m, 1);
  c.load(ck);
  c.step(2000);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.position(i), b.position(i)) << i;
    EXPECT_EQ(a.spin(i), b.spin(i)) << i;
    EXPECT_EQ(a.position(i), c.position(i)) << i;
    EXPECT_EQ(a.velocity(i), c.velocity(i)) << i;
  }
  // A checkpoint made with walls cannot be loaded into a run without them.
  IntegratorOptions o = a.options();
  o.walls.clear();
  std::vector<Vec3> pos;
  for (std::size_t i = 0; i < a.size(); ++i) pos.push_back(a.initial_position(i));
  DemSystem none(mobile_packing(pos), m, o);
  std::stringstream ck2;
  a.save(ck2);
  EXPECT_THROW(none.load(ck2), InputError);
}

TEST(WallDem, InvalidWallsAreRejected) {
  IntegratorOptions o;
  o.walls = {contact::Wall::cylinder(0, 0, -1.0)};
  EXPECT_THROW(o.validate(), InputError);
  o.walls = {contact::Wall{contact::WallKind::Plane, Vec3::Zero(), Vec3(0, 0, 2), 0}};
  EXPECT_THROW(o.validate(), InputError);
}

TEST(WallDem, ASpherePressedOnTheCylinderWallRollsDownIt) {
  // Gravity tilted into the wall (g_x = 5, g_z = −1 m/s²), no floor contact. Friction cannot hold a
  // free sphere on a single wall: with μ ≥ (2/7) g_z/g_x it rolls without slipping at a = (5/7) g_z
  // (solid sphere, I = (2/5) m R²); below that it slides while spinning up, at a = g_z − μ g_x.
  const double gx = 5.0, gz = 1.0;
  for (const double mu : {0.28, 0.02}) {
    Material m = Material::preset("acrylic");
    m.friction = mu;
    const double rc = 8 * kD;
    IntegratorOptions o;
    o.gravity = Vec3(gx, 0, -gz);
    // No tangential dashpot: the law adds it on top of the capped spring (paper eqs. 3 and 6), so while
    // sliding it would raise the friction above μ F_n.
    o.damping.tangential_ratio = 0.0;
    o.walls = {contact::Wall::floor(0.0), contact::Wall::cylinder(0, 0, rc)};
    DemSystem s(mobile_packing({Vec3(rc - kR - 1e-7, 0, 20 * kD)}), m, o);
    s.step(20000);  // the normal contact settles (damped), the rolling/sliding motion starts
    const double t1 = s.time(), v1 = s.velocity(0).z();
    s.step(20000);
    const double a = -(s.velocity(0).z() - v1) / (s.time() - t1);
    const double expected = mu >= 2.0 / 7.0 * gz / gx ? 5.0 / 7.0 * gz : gz - mu * gx;
    EXPECT_NEAR(a / expected, 1.0, 1e-3) << "mu " << mu;
    EXPECT_GT(s.position(0).z(), kR);  // still above the floor
  }
}
