// Physics of the explicit integrator: impact, energy conservation, slope (stick/slide), rolling,
// the nest of three spheres, reproducibility across threads and rebuilds, checkpoint/resume.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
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

Packing make_packing(const std::vector<Vec3>& c, const std::vector<bool>& fixed, const std::vector<double>& radii = {}) {
  Packing p;
  p.centres = c;
  p.radii = radii;
  p.nominal_diameter = kD;
  for (std::size_t i = 0; i < c.size(); ++i) {
    p.ids.push_back(static_cast<std::int64_t>(i + 1));
    p.mobility.push_back(fixed[i] ? Mobility::Fixed : Mobility::Mobile);
  }
  p.source = "test";
  return p;
}

// FCC block of nx×ny×nz cubic cells, spacing a·(1+gap) with Gaussian noise σ (in d); spheres within
// `shell` diameters of the block's bounding box are fixed.
Packing fcc_block(int nc, double gap, double noise, double shell, unsigned seed) {
  const double a = std::sqrt(2.0) * kD * (1 + gap);
  const Vec3 basis[4] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::vector<Vec3> c;
  for (int i = 0; i < nc; ++i)
    for (int j = 0; j < nc; ++j)
      for (int k = 0; k < nc; ++k)
        for (const Vec3& b : basis) c.push_back(a * (Vec3(i, j, k) + b));
  Vec3 lo = c[0], hi = c[0];
  for (const Vec3& x : c) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, noise * kD);
  std::vector<bool> fixed;
  for (Vec3& x : c) {
    const double inner = std::min((x - lo).minCoeff(), (hi - x).minCoeff());
    fixed.push_back(inner < shell * kD);
    if (!fixed.back()) x += Vec3(nd(rng), nd(rng), nd(rng));
  }
  return make_packing(c, fixed);
}

}  // namespace

TEST(DemPhysics, HeadOnImpactThroughTheIntegrator) {
  const Material m = Material::preset("acrylic");
  const double v = 0.1;
  const double mass = m.bead_mass(kD);
  const double estar = contact::effective_youngs_modulus(m, m);
  const double tc = 2.87 * std::pow((mass / 2) * (mass / 2) / ((kR / 2) * estar * estar * v), 0.2);
  IntegratorOptions o;
  o.gravity = Vec3::Zero();
  o.damping = contact::DampingOptions::none();
  o.dt = tc / 2000;
  o.skin = 0.1;
  DemSystem s(make_packing({Vec3(0, 0, 0), Vec3(kD + 1e-9, 0, 0)}, {false, false}), m, o);
  s.set_velocity(0, Vec3(0.5 * v, 0, 0));
  s.set_velocity(1, Vec3(-0.5 * v, 0, 0));
  std::int64_t first = -1, last = -1;
  for (int k = 0; k < 20000 && (first < 0 || s.last_events().contacts_lost == 0); ++k) {
    s.step();
    if (s.last_events().contacts_made) first = s.steps();
    if (s.last_events().contacts_lost) last = s.steps();
  }
  ASSERT_GT(first, 0);
  ASSERT_GT(last, first);
  const double duration = static_cast<double>(last - first) * s.dt();
  EXPECT_NEAR(duration / tc, 1.0, 0.01);
  EXPECT_NEAR((s.velocity(1) - s.velocity(0)).x() / v, 1.0, 1e-6);
  // The step resolves the collision well inside the stability bound dt < T_R.
  EXPECT_LT(s.dt() / s.rayleigh_time(), 0.1);
}

TEST(DemPhysics, UndampedFrictionlessPackingConservesEnergy) {
  // ~200 mobile spheres caged by fixed spheres, random velocities, no damping, no friction, no
  // gravity: E = kinetic + Hertz elastic must be conserved by velocity Verlet.
  Material m = Material::preset("acrylic");
  m.friction = 0.0;
  Packing p = fcc_block(5, 0.001, 0.0002, 0.6, 3);
  IntegratorOptions o;
  o.gravity = Vec3::Zero();
  o.damping = contact::DampingOptions::none();
  o.skin = 0.02;
  DemSystem s(p, m, o);
  std::mt19937 rng(5);
  std::normal_distribution<double> nd(0.0, 0.005);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (!s.is_fixed(i)) s.set_velocity(i, Vec3(nd(rng), nd(rng), nd(rng)));
  ASSERT_GT(s.n_mobile(), 150u);
  ASSERT_LT(s.n_mobile(), 400u);
  const double e0 = s.kinetic_energy() + s.elastic_energy();
  double worst = 0;
  std::int64_t events = 0;
  for (int block = 0; block < 100; ++block) {
    s.step(1000);
    events += s.last_events().contacts_made;
    const double e = s.kinetic_energy() + s.elastic_energy();
    worst = std::max(worst, std::abs(e - e0) / e0);
  }
  std::printf("mobile %zu, energy drift max %.3e over %lld steps, %lld contacts made, %lld rebuilds\n", s.n_mobile(),
              worst, static_cast<long long>(s.steps()), static_cast<long long>(events),
              static_cast<long long>(s.rebuilds()));
  EXPECT_LT(worst, 1e-4);
  EXPECT_GT(events, 100);  // the test really exercises collisions
  EXPECT_GT(s.elastic_energy(), 0.01 * e0);
}

namespace {

// One mobile sphere resting on top of a large fixed sphere (a locally flat slope), gravity tilted
// by θ in the x–z plane. Returns the system after `time` seconds.
struct SlopeRun {
  double travelled = 0;     // along x [m]
  double acceleration = 0;  // mean, along x [m/s²]
  double spin_y = 0;
  double contact_slip_speed = 0;  // |v + ω × (−R n)| at the contact
  bool sliding = false;
};

SlopeRun slope(double theta, double mu, RotationMode rot, double time) {
  Material m = Material::preset("acrylic");
  m.friction = mu;
  const double big = 200 * kR;
  // Start at the static overlap under the normal load (no impact).
  const double mass = m.bead_mass(kD);
  const double g = 9.81;
  const auto pp = contact::pair_properties(m, kR, big, mass, 0.0, contact::DampingOptions{});
  const double xi = std::pow(mass * g * std::cos(theta) / pp.kn, 2.0 / 3.0);
  IntegratorOptions o;
  // The tangential dashpot −γ_t v_t would act as an extra viscous friction on the sliding sphere:
  // switch it off to test the Coulomb law alone (normal damping kept).
  o.damping = contact::DampingOptions{1.0, 0.0, 10.0};
  o.gravity = g * Vec3(std::sin(theta), 0, -std::cos(theta));
  o.rotations = rot;
  o.radii = RadiusPolicy::Measured;
  o.skin = 0.2;
  DemSystem s(make_packing({Vec3(0, 0, kR + big - xi), Vec3(0, 0, 0)}, {false, true}, {kR, big}), m, o);
  // The acceleration is measured from the velocity over the second half of the run, after the
  // initial loading of the tangential spring (which leaves an undamped velocity offset).
  const auto n = static_cast<std::int64_t>(time / s.dt());
  s.step(n / 2);
  const double v_half = s.velocity(0).x(), t_half = s.time();
  s.step(n - n / 2);
  SlopeRun r;
  r.travelled = s.position(0).x();
  r.acceleration = (s.velocity(0).x() - v_half) / (s.time() - t_half);
  r.spin_y = s.spin(0).y();
  const Vec3 nrm = (s.position(0) - s.position(1)).normalized();
  r.contact_slip_speed = (s.velocity(0) + s.spin(0).cross(-kR * nrm)).norm();
  const auto c = s.contacts();
  r.sliding = !c.empty() && c[0].sliding;
  return r;
}

}  // namespace

TEST(DemPhysics, NonRotatingSphereOnASlopeSticksBelowAndSlidesAboveTheFrictionAngle) {
  const double mu = 0.28, g = 9.81, T = 3e-3;
  for (double tan_theta : {0.8 * mu, 0.95 * mu}) {
    const SlopeRun r = slope(std::atan(tan_theta), mu, RotationMode::Frozen, T);
    // Sticking: only the elastic tangential deflection, nanometres.
    EXPECT_LT(std::abs(r.travelled), 1e-7) << tan_theta;
    EXPECT_FALSE(r.sliding) << tan_theta;
  }
  for (double tan_theta : {1.05 * mu, 1.5 * mu}) {
    const double th = std::atan(tan_theta);
    const SlopeRun r = slope(th, mu, RotationMode::Frozen, T);
    const double expected = g * (std::sin(th) - mu * std::cos(th));
    EXPECT_NEAR(r.acceleration / expected, 1.0, 0.05) << tan_theta;
    EXPECT_TRUE(r.sliding) << tan_theta;
  }
}

// Above the friction angle, with the tangential dashpot on (the default damping), a non-rotating
// sphere does not accelerate for ever: the paper's law adds the dashpot −γ_t v_t outside the Coulomb
// cap, so the sphere slides at the terminal speed v = m g (sin θ − μ cos θ) / γ_t, where its net
// force — dashpot included — is zero. It is not a static state: in the static law (no dashpot) the
// excess load is unbalanced, ratio (tan θ − μ)/√(1 + μ²) of the contact force. The explicit route's
// stop criterion therefore balances the static law (relax::StopCriteria::forces).
TEST(DemPhysics, SphereSlidingAtItsDashpotTerminalSpeedIsBalancedOnlyInTheDynamicForces) {
  const double mu = 0.28, g = 9.81, th = std::atan(1.5 * mu);
  Material m = Material::preset("acrylic");
  m.friction = mu;
  const double big = 200 * kR, mass = m.bead_mass(kD);
  const auto pp = contact::pair_properties(m, kR, big, mass, 0.0, contact::DampingOptions{});
  const double xi = std::pow(mass * g * std::cos(th) / pp.kn, 2.0 / 3.0);
  IntegratorOptions o;
  o.gravity = g * Vec3(std::sin(th), 0, -std::cos(th));
  o.rotations = RotationMode::Frozen;
  o.radii = RadiusPolicy::Measured;
  o.skin = 0.2;
  DemSystem s(make_packing({Vec3(0, 0, kR + big - xi), Vec3(0, 0, 0)}, {false, true}, {kR, big}), m, o);
  s.step(static_cast<std::int64_t>(2e-3 / s.dt()));
  const double v_terminal = mass * g * (std::sin(th) - mu * std::cos(th)) / pp.gamma_t;
  EXPECT_NEAR(s.velocity(0).x() / v_terminal, 1.0, 0.02);
  const Residuals dyn = s.residuals(ResidualForces::Dynamic), st = s.residuals(ResidualForces::Static);
  const double expected = (std::tan(th) - mu) / std::sqrt(1 + mu * mu);
  EXPECT_NEAR(st.max_force_ratio / expected, 1.0, 0.02) << st.max_force_ratio;
  EXPECT_LT(dyn.max_force_ratio, 1e-3 * st.max_force_ratio) << dyn.max_force_ratio;
  // The written contact (static law) is on the cone; with the dashpot it is outside.
  const auto cs = s.contacts(ResidualForces::Static), cd = s.contacts(ResidualForces::Dynamic);
  ASSERT_EQ(cs.size(), 1u);
  ASSERT_EQ(cd.size(), 1u);
  EXPECT_TRUE(cs[0].sliding);
  EXPECT_NEAR(cs[0].tangential_force.norm() / (mu * cs[0].normal_force), 1.0, 1e-9);
  EXPECT_GT(cd[0].tangential_force.norm(), 1.2 * mu * cd[0].normal_force);
  // The explicit route's report of where the residual sits names it, moving, on its sliding contact.
  const auto worst = s.worst_spheres(3);
  ASSERT_EQ(worst.size(), 1u);  // one mobile sphere
  EXPECT_EQ(worst[0].id, 1);
  EXPECT_DOUBLE_EQ(worst[0].force_ratio, st.max_force_ratio);
  EXPECT_LT(worst[0].dynamic_force_ratio, 1e-3 * worst[0].force_ratio);  // (over the static ⟨|F_c|⟩)
  EXPECT_EQ(worst[0].contacts, 1);
  EXPECT_EQ(worst[0].sliding, 1);
  EXPECT_NEAR(worst[0].speed / v_terminal, 1.0, 0.02);
  std::printf("terminal speed %.4e m/s (closed form %.4e); force ratio dynamic %.3e, static %.4f (closed form %.4f)\n",
              s.velocity(0).x(), v_terminal, dyn.max_force_ratio, st.max_force_ratio, expected);
}

TEST(DemPhysics, RotatingSphereRollsWithoutSlipBelowTanThetaOf3Point5MuAndSlipsAbove) {
  // A free sphere on an incline rolls; rolling without slip needs f = (2/7) m g sinθ ≤ μ m g cosθ.
  const double mu = 0.1, g = 9.81, T = 3e-3;
  {
    const double th = std::atan(0.8 * 3.5 * mu);
    const SlopeRun r = slope(th, mu, RotationMode::Free, T);
    EXPECT_NEAR(r.acceleration / (5.0 / 7.0 * g * std::sin(th)), 1.0, 0.03);
    EXPECT_GT(r.spin_y, 0);  // rolling down +x on a floor below: ω along +y
    EXPECT_LT(r.contact_slip_speed, 1e-3 * std::abs(r.spin_y) * kR);
    EXPECT_FALSE(r.sliding);
  }
  {
    const double th = std::atan(1.5 * 3.5 * mu);
    const SlopeRun r = slope(th, mu, RotationMode::Free, T);
    EXPECT_NEAR(r.acceleration / (g * (std::sin(th) - mu * std::cos(th))), 1.0, 0.03);
    EXPECT_GT(r.spin_y, 0);
    // Spin-up from the friction torque μ m g cosθ R: α = (5/2) μ g cosθ / R.
    EXPECT_NEAR(r.spin_y / (2.5 * mu * g * std::cos(th) / kR * T), 1.0, 0.05);
    EXPECT_TRUE(r.sliding);
  }
}

TEST(DemPhysics, SlidingSphereWithoutSpinEndsRollingAtFiveSeventhsTheSpeed) {
  // Sphere on a (locally flat) huge fixed sphere, launched along +x without spin: friction
  // decelerates it and spins it up (torque sign) until it rolls at v = (5/7) v0, ω = v/R about +y.
  Material m = Material::preset("acrylic");
  m.friction = 0.5;
  const double big = 1000 * kR, mass = m.bead_mass(kD), g = 9.81;
  const auto pp = contact::pair_properties(m, kR, big, mass, 0.0, contact::DampingOptions{});
  const double xi = std::pow(mass * g / pp.kn, 2.0 / 3.0);
  IntegratorOptions o;
  o.radii = RadiusPolicy::Measured;
  DemSystem s(make_packing({Vec3(0, 0, kR + big - xi), Vec3(0, 0, 0)}, {false, true}, {kR, big}), m, o);
  const double v0 = 2e-3;
  s.set_velocity(0, Vec3(v0, 0, 0));
  s.step(20);
  // Early: friction opposes the sliding (force −x) and its torque spins the sphere up about +y.
  EXPECT_LT(s.net_force(0).x(), 0);
  EXPECT_GT(s.net_torque(0).y(), 0);
  EXPECT_GT(s.spin(0).y(), 0);
  EXPECT_LT(s.velocity(0).x(), v0);
  s.step(static_cast<std::int64_t>(2e-3 / s.dt()));  // ≫ the rolling time 2v0/(7μg) = 0.12 ms
  EXPECT_NEAR(s.velocity(0).x() / v0, 5.0 / 7.0, 0.01);
  EXPECT_NEAR(s.spin(0).y() * kR / s.velocity(0).x(), 1.0, 0.01);
}

namespace {

struct NestRun {
  std::vector<ContactRecord> contacts;
  double cos_beta = 0;
  double weight = 0;
  Residuals res;
};

NestRun nest(double mu) {
  Material m = Material::preset("acrylic");
  m.friction = mu;
  // Three fixed spheres at the vertices of a horizontal triangle, circumradius ρ; the mobile sphere
  // placed at the touching height above the centre.
  const double rho = 1.2 * kR;
  std::vector<Vec3> c;
  for (int k = 0; k < 3; ++k) {
    const double a = 2 * std::numbers::pi * k / 3 + 0.3;
    c.emplace_back(rho * std::cos(a), rho * std::sin(a), 0.0);
  }
  const double h = std::sqrt(kD * kD - rho * rho);
  c.emplace_back(0, 0, h);
  IntegratorOptions o;
  o.skin = 0.1;
  DemSystem s(make_packing(c, {true, true, true, false}), m, o);
  NestRun r;
  for (int k = 0; k < 200; ++k) {
    s.step(1000);
    r.res = s.residuals();
    if (r.res.max_force_ratio < 1e-7) break;
  }
  r.contacts = s.contacts();
  const Vec3 top = s.position(3);
  r.cos_beta = (top - s.position(0)).normalized().z();
  r.weight = s.mass(3) * 9.81;
  return r;
}

}  // namespace

TEST(DemPhysics, FrictionlessNestOfThreeSettlesToTheClosedFormForces) {
  const NestRun r = nest(0.0);
  ASSERT_EQ(r.contacts.size(), 3u);
  EXPECT_LT(r.res.max_force_ratio, 1e-6);
  const double expected = r.weight / (3 * r.cos_beta);
  for (const ContactRecord& c : r.contacts) EXPECT_NEAR(c.normal_force / expected, 1.0, 1e-4);
}

TEST(DemPhysics, FrictionalNestBalancesWithTangentialForcesInsideTheCone) {
  const NestRun r = nest(0.5);
  ASSERT_EQ(r.contacts.size(), 3u);
  EXPECT_LT(r.res.max_force_ratio, 1e-6);
  // Vertical balance with the tangential forces: Σ (F_n n + F_t)·ẑ = m g (n from the lower sphere j
  // to the top sphere i, i.e. records with i = the mobile sphere).
  double vertical = 0;
  for (const ContactRecord& c : r.contacts) {
    const double sign = c.i == 3 ? 1.0 : -1.0;  // force on the mobile sphere
    vertical += sign * (c.normal_force * c.normal + c.tangential_force).z();
    EXPECT_LE(c.mobilisation, 1.0);
    EXPECT_LE(c.tangential_force.norm(), 0.5 * c.normal_force * (1 + 1e-4));
  }
  EXPECT_NEAR(vertical / r.weight, 1.0, 1e-6);
}

TEST(DemParallel, ResultsAreBitIdenticalForOneAndTwoThreadsAndAcrossRebuilds) {
  Packing p = fcc_block(4, 0.0, 0.003, 0.6, 9);
  const Material m = Material::preset("acrylic");
  auto run = [&](int threads, double skin) {
    IntegratorOptions o;
    o.threads = threads;
    o.min_parallel_pairs = 0;  // really run the loops in parallel on this small system
    o.adapt_threads = false;   // on the team at every call, whatever the machine's load
    o.skin = skin;
    DemSystem s(p, m, o);
    s.step(3000);
    std::vector<double> out;
    for (std::size_t i = 0; i < p.size(); ++i)
      for (int k = 0; k < 3; ++k) out.push_back(s.position(i)[k]), out.push_back(s.spin(i)[k]);
    return std::make_pair(out, s.rebuilds());
  };
  const auto a = run(1, 0.05), b = run(2, 0.05), c = run(2, 0.0005);
  EXPECT_EQ(a.first, b.first);
  EXPECT_GT(c.second, a.second + 2);  // the tiny skin really rebuilt, with histories carried
  EXPECT_EQ(a.first, c.first);
}

TEST(DemCheckpoint, SaveLoadContinuesBitForBit) {
  Packing p = fcc_block(4, 0.0, 0.003, 0.6, 11);
  const Material m = Material::preset("acrylic");
  IntegratorOptions o;
  DemSystem ref(p, m, o);
  ref.step(2000);
  DemSystem first(p, m, o);
  first.step(1000);
  std::stringstream buf;
  first.save(buf);
  DemSystem resumed(p, m, o);
  resumed.load(buf);
  EXPECT_EQ(resumed.steps(), 1000);
  resumed.step(1000);
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(resumed.position(i), ref.position(i));
    EXPECT_EQ(resumed.velocity(i), ref.velocity(i));
    EXPECT_EQ(resumed.spin(i), ref.spin(i));
  }
  // A checkpoint of another system is refused.
  std::stringstream buf2;
  first.save(buf2);
  IntegratorOptions other = o;
  other.dt_fraction = 0.1;
  DemSystem wrong(p, m, other);
  EXPECT_THROW(wrong.load(buf2), InputError);
}

// set_springs is the inverse of contact_histories: a system built at another's positions, given its
// springs, has the same static-law forces (the implicit route's DEM settling starts so from its own
// state), with the mobility changed as the settling changes it. A record of a pair that is not
// listed is refused.
TEST(DemSystem, SetSpringsRestoresTheStaticForcesOfAnotherSystem) {
  Packing p = fcc_block(4, 0.0, 0.003, 0.6, 11);
  const Material m = Material::preset("acrylic");
  IntegratorOptions o;
  DemSystem first(p, m, o);
  first.step(3000);
  Packing at = p;
  for (std::size_t i = 0; i < p.size(); ++i) at.centres[i] = first.position(i);
  const auto springs = first.contact_histories();
  ASSERT_FALSE(springs.empty());
  DemSystem second(at, m, o);
  second.set_springs(springs);
  const auto a = first.contacts(dem::ResidualForces::Static), b = second.contacts(dem::ResidualForces::Static);
  ASSERT_EQ(a.size(), b.size());
  double fmax = 0;
  for (const auto& c : a) fmax = std::max(fmax, c.normal_force);
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].i, b[k].i);
    EXPECT_EQ(a[k].j, b[k].j);
    EXPECT_LE(std::abs(a[k].normal_force - b[k].normal_force), 1e-12 * fmax) << "contact " << k;
    EXPECT_LE((a[k].tangential_force - b[k].tangential_force).norm(), 1e-12 * fmax) << "contact " << k;
  }
  // Half the mobile spheres fixed: the springs of their pairs with mobile partners are still set
  // (one of them flips its internal order), those between two fixed spheres are skipped.
  Packing half = at;
  std::size_t k = 0;
  for (std::size_t i = 0; i < half.size(); ++i)
    if (half.mobility[i] == Mobility::Mobile && (k++ % 2 == 0)) half.mobility[i] = Mobility::Fixed;
  DemSystem third(half, m, o);
  third.set_springs(springs);
  std::map<std::pair<Index, Index>, Vec3> fa;
  for (const auto& c : a) fa[{c.i, c.j}] = c.tangential_force;
  std::size_t compared = 0;
  for (const auto& c : third.contacts(dem::ResidualForces::Static)) {
    const auto it = fa.find({c.i, c.j});
    ASSERT_NE(it, fa.end());
    EXPECT_LE((it->second - c.tangential_force).norm(), 1e-12 * fmax);
    ++compared;
  }
  EXPECT_GT(compared, 0u);
  // A pair farther apart than the list reaches.
  std::vector<DemSystem::HistoryRecord> bad = {{0, static_cast<Index>(p.size() - 1), Vec3(1e-9, 0, 0), false}};
  if (second.is_fixed(0)) bad[0].i = static_cast<Index>(std::find(p.mobility.begin(), p.mobility.end(), Mobility::Mobile) - p.mobility.begin());
  EXPECT_THROW(second.set_springs(bad), InputError);
  EXPECT_THROW(second.set_springs({{0, 0, Vec3::Zero(), false}}), InputError);
}

// The same slope with the LIGGGHTS (dashpot off while sliding) and the LAMMPS (dashpot inside the
// cap) variants of the law: a sliding contact carries exactly μF_n, so the non-rotating sphere has no
// terminal speed and accelerates at g (sin θ − μ cos θ), as a block on an incline does.
// A drag on one sphere (set_sphere_drag_time) decays its velocity and spin as the explicit scheme
// gives, (1 − dt/(2τ))^(2N) after N steps, and leaves a free sphere beside it untouched; it is
// refused on a fixed sphere and below dt/2.
TEST(DemSystem, SphereDragDecaysOnlyItsOwnSphere) {
  IntegratorOptions o;
  o.gravity = Vec3::Zero();
  const Material m = Material::preset("acrylic");
  DemSystem s(make_packing({Vec3(0, 0, 0), Vec3(10 * kD, 0, 0), Vec3(20 * kD, 0, 0)}, {false, false, true}), m, o);
  const Vec3 v0(1e-3, -2e-3, 5e-4), w0(3.0, 0.0, -1.0);
  for (std::size_t i : {0u, 1u}) {
    s.set_velocity(i, v0);
    s.set_spin(i, w0);
  }
  const double tau = 40 * s.dt();
  s.set_sphere_drag_time(0, tau);
  const int n = 100;
  s.step(n);
  const double decay = std::pow(1 - 0.5 * s.dt() / tau, 2 * n);
  EXPECT_NEAR((s.velocity(0) - decay * v0).norm() / v0.norm(), 0.0, 1e-12);
  EXPECT_NEAR((s.spin(0) - decay * w0).norm() / w0.norm(), 0.0, 1e-12);
  EXPECT_NEAR(decay, std::exp(-n * s.dt() / tau), 0.01);
  EXPECT_NEAR((s.velocity(1) - v0).norm() / v0.norm(), 0.0, 1e-12);
  EXPECT_NEAR((s.spin(1) - w0).norm() / w0.norm(), 0.0, 1e-12);
  s.set_sphere_drag_time(0, 0.0);  // off again
  const Vec3 v_off = s.velocity(0);
  s.step(10);
  EXPECT_NEAR((s.velocity(0) - v_off).norm() / v_off.norm(), 0.0, 1e-12);
  EXPECT_THROW(s.set_sphere_drag_time(2, tau), InputError);
  EXPECT_THROW(s.set_sphere_drag_time(3, tau), InputError);
  EXPECT_THROW(s.set_sphere_drag_time(0, 0.4 * s.dt()), InputError);
  EXPECT_THROW(s.set_sphere_drag_time(0, -1.0), InputError);
}

TEST(DemPhysics, SlidingSphereAcceleratesWhenTheDashpotIsOffWhileSlidingOrInsideTheCap) {
  const double mu = 0.28, g = 9.81, th = std::atan(1.5 * mu), T = 2e-3;
  Material m = Material::preset("acrylic");
  m.friction = mu;
  const double big = 200 * kR, mass = m.bead_mass(kD);
  const auto pp = contact::pair_properties(m, kR, big, mass, 0.0, contact::DampingOptions{});
  const double xi = std::pow(mass * g * std::cos(th) / pp.kn, 2.0 / 3.0);
  const double expected = g * (std::sin(th) - mu * std::cos(th));
  for (const auto dashpot : {contact::TangentialDashpot::OffWhileSliding, contact::TangentialDashpot::InsideCap}) {
    IntegratorOptions o;
    o.gravity = g * Vec3(std::sin(th), 0, -std::cos(th));
    o.rotations = RotationMode::Frozen;
    o.radii = RadiusPolicy::Measured;
    o.skin = 0.2;
    o.law.tangential_dashpot = dashpot;
    DemSystem s(make_packing({Vec3(0, 0, kR + big - xi), Vec3(0, 0, 0)}, {false, true}, {kR, big}), m, o);
    const auto n = static_cast<std::int64_t>(T / s.dt());
    s.step(n / 2);
    const double v1 = s.velocity(0).x(), t1 = s.time();
    s.step(n - n / 2);
    const double a = (s.velocity(0).x() - v1) / (s.time() - t1);
    EXPECT_NEAR(a / expected, 1.0, 0.02) << contact::to_string(dashpot);
    // far beyond the paper law's terminal speed m g (sin θ − μ cos θ) / γ_t
    EXPECT_GT(s.velocity(0).x(), 10 * mass * expected / pp.gamma_t) << contact::to_string(dashpot);
  }
}

// The dashpot limiter binds a contact's normal dashpot exactly above the overlap where γ_n ξ^{1/2}
// reaches κ m*/dt, and dashpot_limiter_share() counts the contacts it binds (summary.json reports it).
TEST(DemPhysics, DashpotLimiterShareCountsTheContactsAboveTheCapOverlap) {
  const Material m = Material::preset("acrylic");
  auto share_at = [&](double overlap_over_cap, double kappa, double beta_t) {
    IntegratorOptions o;
    o.gravity = Vec3::Zero();
    o.dashpot_stability = kappa;
    o.damping.tangential_ratio = beta_t;
    // The cap overlap of this pair: γ_n ξ_c^{1/2} = κ m*/dt (from a probe system at the same options).
    DemSystem probe(make_packing({Vec3(0, 0, 0), Vec3(0.99 * kD, 0, 0)}, {true, false}), m, o);
    const contact::PairProperties& pp = probe.mobile_pair_properties();
    const double cap = kappa > 0 ? pp.max_normal_dashpot : 0.15 * pp.effective_mass / probe.dt();
    const double xi_c = std::pow(cap / pp.gamma_n, 2.0);
    const double xi = overlap_over_cap * xi_c;
    DemSystem s(make_packing({Vec3(0, 0, 0), Vec3(kD - xi, 0, 0)}, {true, false}), m, o);
    return s.dashpot_limiter_share();
  };
  const auto above = share_at(2.0, 0.15, 0.5), below = share_at(0.5, 0.15, 0.5), off = share_at(2.0, 0.0, 0.5);
  EXPECT_EQ(above.contacts, 1);
  EXPECT_EQ(above.normal_capped, 1);
  EXPECT_EQ(below.contacts, 1);
  EXPECT_EQ(below.normal_capped, 0);
  EXPECT_EQ(off.normal_capped, 0);  // κ = 0: no limiter
  // β_t = 0.5 stays below the tangential cap κ (2/7) m*/dt; β_t = 50 is above it at any overlap.
  EXPECT_EQ(above.tangential_capped, 0);
  EXPECT_EQ(share_at(0.5, 0.15, 50.0).tangential_capped, 1);
}

// The dashpots' load on the explicit scheme (dt Σ c (1 + [partner mobile]) / m over a sphere's
// contacts): with every contact capped it is κ per contact, whether the partner is fixed (c ≤ κ m/dt)
// or mobile (c ≤ κ (m/2)/dt, counted twice); below the cap it is the law's coefficients, recomputed here.
TEST(DemPhysics, DashpotLoadIsKappaPerCappedContact) {
  const Material m = Material::preset("acrylic");
  IntegratorOptions o;
  o.gravity = Vec3::Zero();
  o.dashpot_stability = 0.25;
  const double deep = 0.01 * kD;  // far above the cap overlap of acrylic at the default dt
  // One mobile sphere pressed by fixed spheres on ±x and ±y: four capped contacts.
  DemSystem cross(make_packing({Vec3(0, 0, 0), Vec3(kD - deep, 0, 0), Vec3(-(kD - deep), 0, 0), Vec3(0, kD - deep, 0),
                                Vec3(0, -(kD - deep), 0)},
                               {false, true, true, true, true}),
                  m, o);
  const auto four = cross.dashpot_limiter_share();
  EXPECT_EQ(four.normal_capped, 4);
  EXPECT_NEAR(four.normal_load, 4 * 0.25, 1e-12);
  EXPECT_EQ(four.normal_load_id, cross.id(0));
  // Two mobile spheres touching each other only: one capped contact, counted for both.
  DemSystem pair(make_packing({Vec3(0, 0, 0), Vec3(kD - deep, 0, 0)}, {false, false}), m, o);
  EXPECT_NEAR(pair.dashpot_limiter_share().normal_load, 0.25, 1e-12);
  // Without the limiter the load is the law's: dt γ_n ξ^{1/2} / m* for one contact with a fixed sphere.
  o.dashpot_stability = 0;
  DemSystem free(make_packing({Vec3(0, 0, 0), Vec3(kD - deep, 0, 0)}, {false, true}), m, o);
  const contact::PairProperties& pp = free.mobile_pair_properties();
  const auto law = free.dashpot_limiter_share();
  EXPECT_EQ(law.normal_capped, 0);
  EXPECT_NEAR(law.normal_load, free.dt() * pp.gamma_n * std::sqrt(deep) / free.mass(0), 1e-12 * law.normal_load);
  EXPECT_NEAR(law.tangential_load, 3.5 * free.dt() * pp.gamma_t / free.mass(0), 1e-12 * law.tangential_load);
}
