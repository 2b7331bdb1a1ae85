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
Impact head_on(const DampingOptions& damping, double v, double dt_fraction_of_tc = 2e-4, const LawOptions& law = {}) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  const PairProperties p = pair_properties(m, kR, kR, mass, mass, damping, 0.0, law);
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

// ---- variants of the law (LawOptions) ----------------------------------------------------------------

namespace {

// One contact of overlap ξ = 4e-8 m sliding (i over a fixed j, along +x at `speed`, approaching along
// −z at `approach` m/s) for `steps` steps with the given law and default damping.
struct Slide {
  ContactForce last;
  ContactHistory history;
  PairProperties p;
  bool slid = false;
};

Slide slide(const LawOptions& law, double approach = 0.0, int steps = 200, double speed = 1e-3) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  Slide r;
  r.p = pair_properties(m, kR, kR, mass, 0.0, DampingOptions{}, 0.0, law);
  const Vec3 xj = Vec3::Zero(), xi(0, 0, 2 * kR - 4e-8), vi(speed, 0, -approach), zero = Vec3::Zero();
  for (int k = 0; k < steps; ++k) {
    r.last = hertz_mindlin_step(r.p, xi, xj, vi, zero, zero, zero, 1e-7, r.history);
    r.slid = r.slid || r.history.sliding;
  }
  return r;
}

}  // namespace

TEST(HertzMindlinLaw, PresetsSetEverySwitchAndTheDefaultIsThePaperLaw) {
  const LawOptions def;
  EXPECT_EQ(def.tangential_dashpot, TangentialDashpot::OutsideCap);
  EXPECT_EQ(def.cap_normal_force, CapNormalForce::Elastic);
  EXPECT_EQ(def.damping_model, DampingModel::CriticalRatio);
  const LawOptions paper = LawOptions::preset("paper");
  EXPECT_EQ(paper.tangential_dashpot, def.tangential_dashpot);
  EXPECT_EQ(paper.cap_normal_force, def.cap_normal_force);
  EXPECT_EQ(paper.damping_model, def.damping_model);
  const LawOptions lig = LawOptions::preset("liggghts", 0.4);
  EXPECT_EQ(lig.tangential_dashpot, TangentialDashpot::OffWhileSliding);
  EXPECT_EQ(lig.cap_normal_force, CapNormalForce::Total);
  EXPECT_EQ(lig.damping_model, DampingModel::Restitution);
  EXPECT_EQ(lig.restitution, 0.4);
  EXPECT_EQ(LawOptions::preset("lammps").tangential_dashpot, TangentialDashpot::InsideCap);
  EXPECT_THROW(LawOptions::preset("hooke"), InputError);
  for (double e : {0.0, -0.1, 1.5, std::nan("")}) {
    LawOptions o;
    o.restitution = e;
    EXPECT_THROW(o.validate(), InputError) << e;
  }
  EXPECT_STREQ(to_string(TangentialDashpot::OffWhileSliding), "off-while-sliding");
}

// At rest (no velocity) every variant gives the force of the paper's law: the switches only change
// the dynamics, so the static states are the same law on every route.
TEST(HertzMindlinLaw, EveryVariantGivesThePaperForcesAtRest) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  const Vec3 xj = Vec3::Zero(), xi(1e-7, -2e-7, 2 * kR - 5e-8), zero = Vec3::Zero();
  for (const char* name : {"paper", "liggghts", "lammps"}) {
    for (const Vec3& spring : {Vec3(3e-9, 1e-9, 0), Vec3(3e-6, 1e-6, 0)}) {  // stick, and beyond the cap
      ContactHistory h0{spring, false}, h1{spring, false};
      const PairProperties p0 = pair_properties(m, kR, kR, mass, 0.0, DampingOptions{});
      const PairProperties p1 = pair_properties(m, kR, kR, mass, 0.0, DampingOptions{}, 0.0, LawOptions::preset(name));
      const ContactForce a = hertz_mindlin_step(p0, xi, xj, zero, zero, zero, zero, 0.0, h0);
      const ContactForce b = hertz_mindlin_step(p1, xi, xj, zero, zero, zero, zero, 0.0, h1);
      EXPECT_LT((a.force_on_i - b.force_on_i).norm(), 1e-12 * a.force_on_i.norm()) << name;
      EXPECT_LT((a.torque_on_i - b.torque_on_i).norm(), 1e-12 * a.torque_on_i.norm() + 1e-30) << name;
      EXPECT_LT((h0.spring - h1.spring).norm(), 1e-12 * h0.spring.norm()) << name;
      EXPECT_EQ(h0.sliding, h1.sliding) << name;
    }
  }
}

TEST(HertzMindlinLaw, SlidingContactCarriesTheCapPlusTheDashpotOnlyInThePaperLaw) {
  LawOptions paper, off, inside;
  off.tangential_dashpot = TangentialDashpot::OffWhileSliding;
  inside.tangential_dashpot = TangentialDashpot::InsideCap;
  const Slide a = slide(paper), b = slide(off), c = slide(inside);
  ASSERT_TRUE(a.slid && b.slid && c.slid);
  const double fn_el = a.last.normal_force_elastic, cap = a.p.mu * fn_el, damp = a.p.gamma_t * 1e-3;
  ASSERT_GT(damp, 1e-3 * cap);  // the dashpot is not negligible at this speed
  // Paper: capped spring plus the dashpot, both against the motion.
  EXPECT_NEAR(a.last.spring_force.norm(), cap, 1e-12 * cap);
  EXPECT_NEAR(a.last.tangential_force.x(), -(cap + damp), 1e-12 * cap);
  // LIGGGHTS: the capped spring alone.
  EXPECT_NEAR(b.last.tangential_force.x(), -cap, 1e-12 * cap);
  EXPECT_NEAR(b.last.tangential_force.norm(), cap, 1e-12 * cap);
  // LAMMPS: spring + dashpot scaled to the cap, the spring rewound so that −k_t ξ^{1/2} ξ_t − γ_t v_t is it.
  EXPECT_NEAR(c.last.tangential_force.norm(), cap, 1e-12 * cap);
  EXPECT_NEAR(c.last.tangential_force.x(), -cap, 1e-12 * cap);
  const double kt_eff = c.p.kt * std::sqrt(4e-8);
  EXPECT_NEAR(-kt_eff * c.history.spring.x() - c.p.gamma_t * 1e-3, -cap, 1e-9 * cap);
  EXPECT_NEAR(c.history.spring.norm() * kt_eff, std::abs(cap - damp), 1e-9 * cap);  // here γ_t v_t > μF_n
  // Below the cap (slowly, first steps) the three are one law.
  for (const LawOptions& law : {off, inside}) {
    const Slide s0 = slide(paper, 0.0, 3, 1e-6), s1 = slide(law, 0.0, 3, 1e-6);
    ASSERT_FALSE(s0.slid || s1.slid);
    EXPECT_LT((s0.last.force_on_i - s1.last.force_on_i).norm(), 1e-12 * s0.last.force_on_i.norm());
  }
}

TEST(HertzMindlinLaw, CapOnTheTotalNormalForceIncludesTheNormalDashpot) {
  LawOptions elastic, total;
  total.cap_normal_force = CapNormalForce::Total;
  const double approach = 1e-3;  // closing: the dashpot adds to F_n
  const Slide a = slide(elastic, approach), b = slide(total, approach);
  ASSERT_TRUE(a.slid && b.slid);
  ASSERT_GT(b.last.normal_force, 1.01 * b.last.normal_force_elastic);
  EXPECT_NEAR(a.last.spring_force.norm(), a.p.mu * a.last.normal_force_elastic, 1e-12 * a.last.normal_force);
  EXPECT_NEAR(b.last.spring_force.norm(), b.p.mu * b.last.normal_force, 1e-12 * b.last.normal_force);
}

// Restitution of the restitution model, from its dimensionless equation of motion: with ξ = L u and
// t = T s, T² = m*/(k_n L^{1/2}), the head-on impact is u'' = −u^{3/2} − C u^{1/4} u' with
// C = γ_n/√(m* k_n) = √5 |β| for every impact speed (u(0) = 0, u'(0) = 1; e = −u' when u returns to 0).
// `limit`: the force is clamped at zero, as limit_normal_force does. Integrated by RK4, independently
// of the kernel.
double restitution_of_the_ode(double e_requested, bool limit) {
  const double le = std::log(e_requested);
  const double c = std::sqrt(5.0) * std::abs(le) / std::sqrt(le * le + std::numbers::pi * std::numbers::pi);
  auto acc = [&](double u, double v) {
    if (u <= 0) return 0.0;
    const double f = std::pow(u, 1.5) + c * std::pow(u, 0.25) * v;
    return limit && f < 0 ? 0.0 : -f;
  };
  double u = 0, v = 1;
  const double h = 1e-4;
  for (long k = 0; k < 100'000'000; ++k) {
    const double k1u = v, k1v = acc(u, v);
    const double k2u = v + 0.5 * h * k1v, k2v = acc(u + 0.5 * h * k1u, v + 0.5 * h * k1v);
    const double k3u = v + 0.5 * h * k2v, k3v = acc(u + 0.5 * h * k2u, v + 0.5 * h * k2v);
    const double k4u = v + h * k3v, k4v = acc(u + h * k3u, v + h * k3v);
    u += h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (u < 0) return -v;
  }
  return std::nan("");
}

// The restitution model's dashpots are those of LIGGGHTS's Hertz model, recomputed here from their
// definition, and its restitution does not depend on the impact speed (c ∝ ξ^{1/4}, Tsuji et al.).
TEST(HertzMindlinLaw, RestitutionModelHasTheLiggghtsDashpotsAndASpeedIndependentRestitution) {
  const Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR), e = 0.5;
  LawOptions law;
  law.damping_model = DampingModel::Restitution;
  law.restitution = e;
  const PairProperties p = pair_properties(m, kR, kR, mass, mass, DampingOptions{}, 0.0, law);
  const double xi = 3e-8, rstar = kR / 2, mstar = mass / 2;
  const double beta = std::log(e) / std::sqrt(std::log(e) * std::log(e) + std::numbers::pi * std::numbers::pi);
  const double sn = 2 * effective_youngs_modulus(m, m) * std::sqrt(rstar * xi);
  const double st = 8 * effective_shear_modulus(m, m) * std::sqrt(rstar * xi);
  EXPECT_NEAR(p.gamma_n * std::pow(xi, 0.25), -2 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(sn * mstar), 1e-9 * p.gamma_n);
  EXPECT_NEAR(p.gamma_t * std::pow(xi, 0.25), -2 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(st * mstar), 1e-9 * p.gamma_t);
  // The normal force of an approaching contact is k_n ξ^{3/2} + c_n |v_n|.
  ContactHistory h;
  const Vec3 zero = Vec3::Zero();
  const ContactForce f =
      hertz_mindlin_step(p, Vec3(0, 0, 2 * kR - xi), zero, Vec3(0, 0, -1e-3), zero, zero, zero, 1e-7, h);
  EXPECT_NEAR(f.normal_force, p.kn * std::pow(xi, 1.5) + p.gamma_n * std::pow(xi, 0.25) * 1e-3, 1e-9 * f.normal_force);
  double e_slow = 0;
  for (double v : {0.01, 0.1, 1.0}) {
    const double measured = head_on(DampingOptions{}, v, 2e-4, law).rebound_speed / v;
    if (v == 0.01) e_slow = measured;
    EXPECT_NEAR(measured, e_slow, 1e-3) << v;
  }
}

// Without the F_n ≥ 0 limit (as in LIGGGHTS and LAMMPS by default) the rebound speed is the requested
// e times the impact speed; with it, the faster rebound of the clamped equation of motion.
TEST(HertzMindlinLaw, RestitutionModelReboundsAtTheRequestedRestitutionWithoutTheForceLimit) {
  for (double e : {0.3, 0.5, 0.8, 0.95}) {
    LawOptions law = LawOptions::preset("liggghts", e);
    ASSERT_FALSE(law.limit_normal_force);
    const double free = head_on(DampingOptions{}, 0.1, 2e-4, law).rebound_speed / 0.1;
    EXPECT_NEAR(free, e, 2e-3 * e) << e;
    EXPECT_NEAR(restitution_of_the_ode(e, false), e, 1e-6) << e;
    law.limit_normal_force = true;
    const double limited = head_on(DampingOptions{}, 0.1, 2e-4, law).rebound_speed / 0.1;
    const double ode = restitution_of_the_ode(e, true);
    EXPECT_NEAR(limited, ode, 2e-3 * ode) << e;
    EXPECT_GT(limited, e) << e;
    std::printf("restitution model, requested e = %.2f: %.4f without the F_n >= 0 limit, %.4f with it (ODE %.4f)\n", e,
                free, limited, ode);
  }
}
