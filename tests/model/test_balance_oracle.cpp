// The balance oracle (tests/common/balance_oracle.hpp) on hand-built contact records: a sphere
// resting on three fixed spheres, whose forces are known in closed form, passes; every kind of
// perturbed record fails, and the failure names the sphere or the contact.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "balance_oracle.hpp"

using namespace packrelax;
using packrelax::testing::BalanceReport;
using packrelax::testing::recompute_balance;

namespace {

constexpr double kD = 1.59e-3, kR = kD / 2;

// Sphere 0 (mobile, id 10) on spheres 1..3 (fixed, ids 11..13), whose centres form a horizontal
// equilateral triangle of circumradius a; overlap ξ with each. Frictionless (μ = 0): every contact
// carries F_n = W / (3 cos β). With friction, on the verge of slipping: F_t = μ F_n up the meridian
// and F_n = W / (3 (cos β + μ sin β)); the three tangential torques cancel by symmetry.
StaticState nest_state(double mu) {
  const double xi = 2e-4 * kD, a = 1.05 * kD / std::sqrt(3.0), dist = kD - xi;
  const double h = std::sqrt(dist * dist - a * a), cb = h / dist, sb = a / dist;
  StaticState s;
  s.material = Material::preset("acrylic");
  s.material.friction = mu;
  s.diameter = kD;
  s.gravity = Vec3(0, 0, -9.81);
  s.route = "hand-built";
  s.has_forces = true;
  const Vec3 top(0.2e-3, -0.1e-3, h);
  s.positions = {top};
  for (int k = 0; k < 3; ++k) {
    const double ph = 2 * std::numbers::pi * k / 3 + 0.4;
    s.positions.push_back(Vec3(top.x() + a * std::cos(ph), top.y() + a * std::sin(ph), 0.0));
  }
  s.initial_positions = s.positions;
  s.radii.assign(4, kR);
  s.mobility = {Mobility::Mobile, Mobility::Fixed, Mobility::Fixed, Mobility::Fixed};
  s.ids = {10, 11, 12, 13};
  const double W = s.material.bead_mass(kD) * 9.81;
  const double fn = W / (3 * (cb + mu * sb));
  for (Index k = 1; k <= 3; ++k) {
    ContactRecord c;
    c.i = 0;
    c.j = k;
    c.overlap = xi;
    c.normal = (s.positions[0] - s.positions[static_cast<std::size_t>(k)]).normalized();
    const Vec3 up = (Vec3::UnitZ() - c.normal.z() * c.normal).normalized();  // meridional, upwards
    c.normal_force = fn;
    c.tangential_force = mu * fn * up;
    c.mobilisation = mu > 0 ? 1.0 : 0.0;
    c.with_fixed = true;
    s.contacts.push_back(c);
  }
  return s;
}

}  // namespace

TEST(BalanceOracle, ClosedFormNestIsBalancedFrictionlessAndOnTheCone) {
  for (const double mu : {0.0, 0.28}) {
    const StaticState s = nest_state(mu);
    const BalanceReport r = recompute_balance(s);
    EXPECT_EQ(r.mobile, 1u);
    EXPECT_EQ(r.contacts, 3u);
    EXPECT_LT(r.max_force_ratio, 1e-14) << r.describe();
    EXPECT_LT(r.max_torque_ratio, 1e-14) << r.describe();
    EXPECT_EQ(r.worst_force_id, 10);
    EXPECT_TRUE(packrelax::testing::forces_balanced(r, 1e-12));
    EXPECT_TRUE(packrelax::testing::contacts_admissible(r));
    if (mu > 0) {
      EXPECT_NEAR(r.max_mobilisation, 1.0, 1e-14);
    }
    // The fixed spheres carry the reaction, which the oracle does not balance: −F_c each.
    for (std::size_t k = 1; k <= 3; ++k) {
      const ContactRecord& c = s.contacts[k - 1];
      EXPECT_LT((r.net_force[k] + c.normal_force * c.normal + c.tangential_force).norm(), 1e-15 * c.normal_force);
    }
    packrelax::testing::expect_balanced(s, 1e-12);
  }
}

// One normal force 1e-6 too large: the mobile sphere's residual is 1e-6 F_n along that normal, a force
// ratio of 1e-6 (⟨|F_c|⟩ ≈ F_n), and the failure names sphere id 10.
TEST(BalanceOracle, PerturbedNormalForceIsAnImbalance) {
  StaticState s = nest_state(0.0);
  const double fn = s.contacts[1].normal_force;
  s.contacts[1].normal_force *= 1 + 1e-6;
  const BalanceReport r = recompute_balance(s);
  EXPECT_NEAR(r.max_force_ratio, 1e-6 * fn / r.mean_contact_force, 1e-9);
  const auto verdict = packrelax::testing::forces_balanced(r, 1e-10);
  EXPECT_FALSE(verdict);
  EXPECT_NE(std::string(verdict.message()).find("id 10"), std::string::npos) << verdict.message();
  EXPECT_TRUE(packrelax::testing::forces_balanced(r, 1e-5));
}

// A tangential force turned about its normal by 90°: the vertical balance is lost and the turned
// force's torque, (R − ξ/2) |F_t|, is no longer cancelled. The lever arm is the law's, R − ξ/2.
TEST(BalanceOracle, TurnedTangentialForceUnbalancesForceAndTorque) {
  StaticState s = nest_state(0.28);
  ContactRecord& c = s.contacts[2];
  const Vec3 old = c.tangential_force;
  c.tangential_force = c.normal.cross(old);  // same magnitude, still in the tangent plane
  const BalanceReport r = recompute_balance(s);
  EXPECT_NEAR(r.max_force_ratio * r.mean_contact_force, (c.tangential_force - old).norm(), 1e-12 * old.norm());
  const double lever = kR - 0.5 * c.overlap;
  const Vec3 expected = -lever * c.normal.cross(c.tangential_force - old);
  EXPECT_LT((r.net_torque[0] - expected).norm(), 1e-12 * lever * old.norm());
  EXPECT_FALSE(packrelax::testing::forces_balanced(r, 1e-10));
  EXPECT_TRUE(packrelax::testing::contacts_admissible(r));  // each record is admissible; the sum is not
}

// A mobile sphere on one contact with a tangential force: the torque is exactly −(R − ξ/2) n × F_t on
// each partner, not R n × F_t.
TEST(BalanceOracle, LeverArmIsTheLawsContactPoint) {
  StaticState s;
  s.material = Material::preset("acrylic");
  s.diameter = kD;
  s.gravity = Vec3::Zero();
  s.positions = {Vec3(0, 0, kD - 1e-5), Vec3::Zero()};
  s.initial_positions = s.positions;
  s.radii = {kR, kR};
  s.mobility = {Mobility::Mobile, Mobility::Mobile};
  s.ids = {1, 2};
  ContactRecord c;
  c.i = 0;
  c.j = 1;
  c.overlap = 1e-5;
  c.normal = Vec3::UnitZ();
  c.normal_force = 1.0;
  c.tangential_force = Vec3(0.2, 0, 0);
  s.contacts = {c};
  const BalanceReport r = recompute_balance(s);
  const double a = kR - 0.5e-5;
  EXPECT_LT((r.net_torque[0] - Vec3(0, -0.2 * a, 0)).norm(), 1e-15);
  EXPECT_LT((r.net_torque[1] - Vec3(0, -0.2 * a, 0)).norm(), 1e-15);
  EXPECT_LT((r.net_force[0] - Vec3(0.2, 0, 1)).norm(), 1e-15);
  EXPECT_LT((r.net_force[1] + Vec3(0.2, 0, 1)).norm(), 1e-15);
}

// The weight is the nominal bead's: a state whose route forgot gravity fails by exactly one bead
// weight, |m g| / ⟨|F_c|⟩ = 3 cos β (frictionless nest).
TEST(BalanceOracle, WeightIsTheNominalBeadsTimesTheStatesGravity) {
  StaticState s = nest_state(0.0);
  s.gravity *= 2.0;
  const BalanceReport r = recompute_balance(s);
  const double W = s.material.bead_mass(kD) * 9.81;
  EXPECT_NEAR(r.max_force_ratio * r.mean_contact_force / W, 1.0, 1e-12);
}

// Inadmissible records: a tangential force beyond the cone, a negative normal force, a tangential
// force with a normal component. Each is counted and the first one described.
TEST(BalanceOracle, InadmissibleContactsAreCountedAndNamed) {
  {
    StaticState s = nest_state(0.28);
    s.contacts[0].tangential_force *= 1 + 1e-6;
    const BalanceReport r = recompute_balance(s);
    EXPECT_EQ(r.cone_violations, 1u);
    EXPECT_EQ(r.worst_cone_contact, 0);
    EXPECT_NEAR(r.max_mobilisation, 1 + 1e-6, 1e-12);
    const auto verdict = packrelax::testing::contacts_admissible(r);
    EXPECT_FALSE(verdict);
    EXPECT_NE(std::string(verdict.message()).find("ids 10, 11"), std::string::npos) << verdict.message();
    packrelax::testing::BalanceOptions slack;
    slack.cone_slack = 1e-5;  // of ⟨|F_c|⟩
    EXPECT_EQ(recompute_balance(s, slack).cone_violations, 0u);
  }
  {
    StaticState s = nest_state(0.0);
    s.contacts[2].normal_force = -1e-12;
    const BalanceReport r = recompute_balance(s);
    EXPECT_EQ(r.negative_normal, 1u);
    EXPECT_FALSE(packrelax::testing::contacts_admissible(r));
  }
  {
    StaticState s = nest_state(0.28);
    s.contacts[1].tangential_force += 1e-6 * s.contacts[1].normal_force * s.contacts[1].normal;
    const BalanceReport r = recompute_balance(s);
    EXPECT_EQ(r.off_plane, 1u);
    EXPECT_GT(r.max_off_plane, 5e-7);
    EXPECT_FALSE(packrelax::testing::contacts_admissible(r));
  }
}

// An excused sphere (a frozen rattler) is left out of the ratios, not out of the sums.
TEST(BalanceOracle, ExcusedSpheresAreLeftOutOfTheRatios) {
  StaticState s = nest_state(0.0);
  s.positions.push_back(Vec3(10 * kD, 0, 0));
  s.initial_positions.push_back(s.positions.back());
  s.radii.push_back(kR);
  s.mobility.push_back(Mobility::Mobile);
  s.ids.push_back(99);
  EXPECT_NEAR(recompute_balance(s).max_force_ratio, 3 * std::abs(s.contacts[0].normal.z()), 1e-9);  // its weight
  EXPECT_EQ(recompute_balance(s).worst_force_id, 99);
  packrelax::testing::BalanceOptions o;
  o.excused = {4};
  const BalanceReport r = recompute_balance(s, o);
  EXPECT_EQ(r.mobile, 1u);
  EXPECT_LT(r.max_force_ratio, 1e-14);
}

TEST(BalanceOracle, InconsistentStatesAreRefused) {
  StaticState s = nest_state(0.0);
  s.contacts[0].j = 7;
  EXPECT_THROW(recompute_balance(s), std::invalid_argument);
  s = nest_state(0.0);
  s.radii.pop_back();
  EXPECT_THROW(recompute_balance(s), std::invalid_argument);
}
