// The DEM force kernel: Hertz impact (duration, restitution), damping, Coulomb cap, history
// kinematics (rigid motions create no spring, the spring follows a rotating contact).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include <Eigen/Geometry>

#include "contact/hertz_mindlin.hpp"

using namespace packrelax;
using namespace packrelax::contact;

namespace {

constexpr double kR = 0.795e-3;

struct Impact {
  double duration = 0;
  double rebound_speed = 0;
};

// Head-on impact of two equal free spheres at relative speed v, integrated with velocity Verlet
// (half-step velocities in the dashpot) using nothing but the kernel.
Impact head_on(const DampingOptions& damping, double v, double dt_fraction_of_tc = 2e-4) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  const PairProperties p = pair_properties(m, kR, kR, mass, mass, damping);
  const double estar = effective_youngs_modulus(m, m);
  const double tc = hertz_contact_duration(p.effective_mass, p.effective_radius, estar, v);
  const double dt = dt_fraction_of_tc * tc;
  Vec3 x1(0, 0, 0), x2(2 * kR + 0.5 * v * 10 * dt, 0, 0);  // open gap closed after ~10 steps
  Vec3 v1(0.5 * v, 0, 0), v2(-0.5 * v, 0, 0);
  const Vec3 zero = Vec3::Zero();
  ContactHistory h;
  auto force = [&](const Vec3& a, const Vec3& b, const Vec3& va, const Vec3& vb) {
    return hertz_mindlin_step(p, a, b, va, vb, zero, zero, dt, h);
  };
  ContactForce f = force(x1, x2, v1, v2);
  double t = 0, t_in = -1, t_out = -1;
  bool was = f.in_contact;
  for (long step = 0; step < 200000; ++step) {
    v1 += 0.5 * dt * f.force_on_i / mass;
    v2 -= 0.5 * dt * f.force_on_i / mass;
    x1 += dt * v1;
    x2 += dt * v2;
    t += dt;
    f = force(x1, x2, v1, v2);
    v1 += 0.5 * dt * f.force_on_i / mass;
    v2 -= 0.5 * dt * f.force_on_i / mass;
    if (f.in_contact && !was) {
      // Linear interpolation of the crossing time: the gap closes at speed ~v.
      const double overshoot = f.overlap / v;
      t_in = t - overshoot;
    }
    if (!f.in_contact && was) {
      const double gap = (x2 - x1).norm() - 2 * kR;
      t_out = t - gap / std::max((v2 - v1).x(), 1e-300);
      break;
    }
    was = f.in_contact;
  }
  Impact out;
  out.duration = t_out - t_in;
  out.rebound_speed = (v2 - v1).x();
  return out;
}

}  // namespace

TEST(HertzMindlin, StiffnessesMatchThePaperForEqualSpheres) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  const PairProperties p = pair_properties(m, kR, kR, mass, mass, DampingOptions{});
  const double d = 2 * kR;
  EXPECT_NEAR(p.kn, std::sqrt(d) * m.youngs_modulus / (3 * (1 - m.poisson_ratio * m.poisson_ratio)), 1e-9 * p.kn);
  const double gstar = m.shear_modulus() / (2 * (2 - m.poisson_ratio));
  EXPECT_NEAR(p.kt, 8 * gstar * std::sqrt(kR / 2), 1e-9 * p.kt);
  EXPECT_DOUBLE_EQ(p.effective_mass, mass / 2);
  // A fixed partner: m* = m_i.
  const PairProperties pf = pair_properties(m, kR, kR, mass, std::numeric_limits<double>::infinity(), DampingOptions{});
  EXPECT_DOUBLE_EQ(pf.effective_mass, mass);
}

TEST(HertzMindlin, RayleighTimeOfAcrylicBeads) {
  // DEPENDENCIES.md: dt = 4e-7 s is 0.15 T_R for d = 1.59 mm acrylic.
  const double tr = rayleigh_time(Material::preset("acrylic"), kR);
  EXPECT_NEAR(0.15 * tr, 4e-7, 0.03 * 4e-7);
}

TEST(HertzMindlin, DampingRatioAtTheReferenceOverlapIsTheRequestedOne) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  DampingOptions d{0.7, 0.3, 5.0};
  const PairProperties p = pair_properties(m, kR, kR, mass, mass, d);
  // ξ_ref carries F_ref = 5 bead weights.
  EXPECT_NEAR(p.kn * std::pow(p.reference_overlap, 1.5), 5 * mass * kStandardGravity, 1e-9 * mass);
  // Linearised oscillator at ξ_ref: stiffness (3/2)k_nξ^{1/2}, dashpot γ_nξ^{1/2}.
  const double k_lin = 1.5 * p.kn * std::sqrt(p.reference_overlap);
  const double c_lin = p.gamma_n * std::sqrt(p.reference_overlap);
  EXPECT_NEAR(c_lin / (2 * std::sqrt(p.effective_mass * k_lin)), 0.7, 1e-12);
  const double kt_lin = p.kt * std::sqrt(p.reference_overlap);
  EXPECT_NEAR(p.gamma_t / (2 * std::sqrt(p.effective_mass * kt_lin)), 0.3, 1e-12);
  EXPECT_THROW((DampingOptions{-1, 0, 1}).validate(), InputError);
  EXPECT_THROW((DampingOptions{1, 1, 0}).validate(), InputError);
}

TEST(HertzMindlin, UndampedHeadOnImpactHasTheHertzDurationAndFullRebound) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  const double estar = effective_youngs_modulus(m, m);
  for (double v : {0.01, 0.3}) {
    const Impact imp = head_on(DampingOptions::none(), v);
    const double tc = 2.87 * std::pow((mass / 2) * (mass / 2) / ((kR / 2) * estar * estar * v), 0.2);
    EXPECT_NEAR(imp.duration / tc, 1.0, 0.01) << v;
    std::printf("v=%g duration/tc=%.6f rebound=%.9f\n", v, imp.duration / tc, imp.rebound_speed / v);
    EXPECT_NEAR(imp.rebound_speed / v, 1.0, 1e-6) << v;
    // The exact constant 2.868 of hertz_contact_duration, far tighter than 1 %.
    EXPECT_NEAR(imp.duration / hertz_contact_duration(mass / 2, kR / 2, estar, v), 1.0, 1e-3) << v;
  }
}

TEST(HertzMindlin, DampedRestitutionIsBelowOneAndDecreasesWithGammaN) {
  double previous = 1.0;
  for (double beta : {0.02, 0.05, 0.1, 0.2, 0.4}) {
    const Impact imp = head_on(DampingOptions{beta, 0.0, 10.0}, 0.05);
    const double e = imp.rebound_speed / 0.05;
    EXPECT_LT(e, previous) << beta;
    std::printf("beta_n=%g e=%.4f\n", beta, e);
    EXPECT_GT(e, 0.0) << beta;
    previous = e;
  }
  EXPECT_LT(previous, 0.9);
}

TEST(HertzMindlin, CoulombCapOnTheElasticNormalForceWithSpringRescaled) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  const PairProperties p = pair_properties(m, kR, kR, mass, mass, DampingOptions::none());
  const Vec3 xj = Vec3::Zero(), xi(0, 0, 2 * kR - 4e-8);
  const Vec3 zero = Vec3::Zero();
  ContactHistory h;
  const double dt = 1e-7;
  const Vec3 vi(1e-3, 0, 0);  // sliding i over j along +x
  bool slid = false;
  double fn_el = 0;
  for (int k = 0; k < 200; ++k) {
    const ContactForce f = hertz_mindlin_step(p, xi, xj, vi, zero, zero, zero, dt, h);
    fn_el = f.normal_force_elastic;
    EXPECT_LE(f.spring_force.norm(), p.mu * fn_el * (1 + 1e-12));
    EXPECT_LE(f.spring_force.x(), 0.0);  // opposes the relative motion
    if (h.sliding) {
      slid = true;
      EXPECT_NEAR(f.spring_force.norm(), p.mu * fn_el, 1e-12 * fn_el);
      EXPECT_NEAR(h.spring.norm() * p.kt * std::sqrt(4e-8), p.mu * fn_el, 1e-9 * fn_el);  // rescaled
    }
  }
  EXPECT_TRUE(slid);
  // Reversing the motion: the spring unloads elastically first (slip → stick).
  const ContactForce back = hertz_mindlin_step(p, xi, xj, -vi, zero, zero, zero, dt, h);
  EXPECT_FALSE(h.sliding);
  EXPECT_LT(back.spring_force.norm(), p.mu * fn_el);
  // Opening the contact resets the history.
  hertz_mindlin_step(p, Vec3(0, 0, 2 * kR + 1e-9), xj, vi, zero, zero, zero, dt, h);
  EXPECT_EQ(h.spring.norm(), 0.0);
  EXPECT_FALSE(h.sliding);
}

TEST(HertzMindlin, RigidBodyRotationOfThePairCreatesNoSpringAndCarriesTheStoredOne) {
  // Both spheres rotate rigidly about the z axis through the origin at Ω: v = Ω × x, ω = Ω.
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  const PairProperties p = pair_properties(m, kR, kR, mass, mass, DampingOptions::none());
  const Vec3 omega(0, 0, 200.0);  // rad/s
  const double overlap = 5e-8;
  Vec3 xi(0.5 * (2 * kR - overlap), 0, 0), xj = -xi;
  ContactHistory h;
  const double s0 = 1e-9;
  h.spring = Vec3(0, 0, s0);  // stored along z (tangent, and stays tangent under a z rotation)
  const double dt = 1e-7;
  ContactForce f;
  for (int k = 0; k < 2000; ++k) {
    f = hertz_mindlin_step(p, xi, xj, omega.cross(xi), omega.cross(xj), omega, omega, dt, h);
    const Eigen::AngleAxisd rot(omega.norm() * dt, omega.normalized());
    xi = rot * xi;
    xj = rot * xj;
  }
  EXPECT_NEAR(h.spring.norm(), s0, 1e-6 * s0);
  EXPECT_NEAR(h.spring.z(), s0, 1e-6 * s0);
  // Now a spring stored in-plane (along the initial tangent y) must turn with the contact.
  xi = Vec3(0.5 * (2 * kR - overlap), 0, 0);
  xj = -xi;
  h.spring = Vec3(0, s0, 0);
  const double turns = 0.25;  // a quarter turn
  const int steps = 4000;
  const double dt2 = turns * 2 * std::numbers::pi / omega.norm() / steps;
  for (int k = 0; k < steps; ++k) {
    hertz_mindlin_step(p, xi, xj, omega.cross(xi), omega.cross(xj), omega, omega, dt2, h);
    const Eigen::AngleAxisd rot(omega.norm() * dt2, omega.normalized());
    xi = rot * xi;
    xj = rot * xj;
  }
  // After a quarter turn the normal is ~ +y and the tangent that was y is now −x.
  EXPECT_NEAR(h.spring.norm(), s0, 1e-6 * s0);
  EXPECT_NEAR(h.spring.x() / s0, -1.0, 2e-3);
  EXPECT_LT(std::abs(h.spring.dot((xi - xj).normalized())), 1e-12);
}
