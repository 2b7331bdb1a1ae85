// Stage 1 (lagged Newton on Π) and the whole implicit route on closed-form statics.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <numbers>

#include "contact/hertz_mindlin.hpp"
#include "newton/implicit.hpp"
#include "newton/stage1.hpp"

using namespace packrelax;
using namespace packrelax::implicit;

namespace {

// ---------------------------------------------------------------------------------------------
// Finite-difference checks of the ASSEMBLED stage-1 potential (Hertz + lagged Huber + gravity) in
// the scaled unknowns: 3 mobile spheres and 1 fixed one, all four pairs touching, rotations non-zero.
enum class Regime { Onset, Stick, Slip };

detail::Stage1 make_potential(Regime regime, bool project) {
  detail::Stage1 p;
  p.project_psd = project;
  p.kn = 1.2e8;  // ≈ k_n d^{3/2} / (m g) for acrylic
  p.rsum = 1.0;
  p.lever = 0.5;
  p.mean_force = 3.0;
  p.weight = {Vec3(0, 0, -1), Vec3(0, 0, -1), Vec3(0, 0, -1)};
  // Reference geometry (units of d): overlaps of the order 1e-5 d (1e-8 d at onset).
  const double xi = regime == Regime::Onset ? 1e-8 : 2e-5;
  const std::vector<Vec3> x = {Vec3(0, 0, 0), Vec3(1 - xi, 0, 0), Vec3(0.5, std::sqrt(0.75) * (1 - xi), 0),
                               Vec3(0.5, 0.3, -std::sqrt(1 - 0.25 - 0.09) * (1 - xi))};
  const int dof[4] = {0, 6, 12, -1};  // sphere 3 fixed
  const std::pair<int, int> pr[5] = {{1, 0}, {2, 0}, {2, 1}, {0, 3}, {1, 3}};
  int k = 0;
  for (auto [i, j] : pr) {
    detail::PairTerm t;
    t.i = i;
    t.j = j;
    t.dof_i = dof[i];
    t.dof_j = dof[j];
    t.D = x[i] - x[j];
    const double r = t.D.norm();
    const double ov = 1.0 - r;
    t.lagged = ov > 0;
    if (t.lagged) {
      t.lag.normal = t.D / r;
      t.lag.lever_i = t.lag.lever_j = 0.5 - 0.5 * ov;
      t.lag.stiffness = 1.5 * p.kn * std::sqrt(ov);
      t.lag.normal_force = p.kn * ov * std::sqrt(ov);
      t.lag.mu = 0.3;
      // Spring well inside (stick) or well beyond (slip) the threshold s* = μN̄/k̄.
      const Vec3 tdir = t.lag.normal.cross(Vec3(0.3, -0.7, 0.64)).normalized();
      const double sstar = t.lag.threshold();
      const double frac = regime == Regime::Slip ? 3.0 + k : 0.2 + 0.1 * k;
      t.lag.spring0 = frac * sstar * tdir;
    }
    p.terms.push_back(t);
    ++k;
  }
  return p;
}

newton::Vector small_state(const detail::Stage1& p, double scale) {
  newton::Vector x(p.size());
  for (Eigen::Index k = 0; k < x.size(); ++k) x[k] = scale * std::sin(1.7 * k + 0.3);  // translations & rotations
  return x;
}

void check_fd(Regime regime) {
  auto p = make_potential(regime, /*project=*/false);
  const double scale = regime == Regime::Onset ? 2e-10 : regime == Regime::Stick ? 2e-7 : 2e-6;  // keep every contact in its regime
  const newton::Vector x = small_state(p, scale);
  newton::Vector g;
  newton::SparseAssembler a(p.size());
  a.begin();
  p.evaluate(x, g, &a);
  const Eigen::MatrixXd Hl = Eigen::MatrixXd(a.finish());
  const Eigen::MatrixXd H = Hl + Hl.transpose() - Eigen::MatrixXd(Hl.diagonal().asDiagonal());
  const double h = regime == Regime::Onset ? 1e-11 : 1e-9;
  double gerr = 0, gmax = 0, herr = 0, hmax = 0;
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    newton::Vector xp = x, xm = x;
    xp[k] += h;
    xm[k] -= h;
    const double fd = (p.value(xp) - p.value(xm)) / (2 * h);
    gerr = std::max(gerr, std::abs(fd - g[k]));
    gmax = std::max(gmax, std::abs(g[k]));
    newton::Vector gp, gm;
    p.evaluate(xp, gp, nullptr);
    p.evaluate(xm, gm, nullptr);
    const newton::Vector col = (gp - gm) / (2 * h);
    herr = std::max(herr, (col - H.col(k)).lpNorm<Eigen::Infinity>());
    hmax = std::max(hmax, H.col(k).lpNorm<Eigen::Infinity>());
  }
  EXPECT_LT(gerr / gmax, 1e-6) << "gradient";
  EXPECT_LT(herr / hmax, 1e-5) << "Hessian";
  // Every tangential contact is in the intended regime at x.
  for (const auto& t : p.terms) {
    if (!t.lagged) continue;
    const double s = contact::tangential_displacement(t.lag, detail::Stage1::q_of(x, t)).norm();
    if (regime == Regime::Slip) EXPECT_GT(s, 1.5 * t.lag.threshold());
    else EXPECT_LT(s, 0.9 * t.lag.threshold());
  }
  // The projected Hessian is symmetric PSD and differs from the exact one only by the clamped
  // transverse Hertz part.
  auto pp = make_potential(regime, true);
  a.reset(pp.size());
  a.begin();
  pp.evaluate(x, g, &a);
  const Eigen::MatrixXd Pl = Eigen::MatrixXd(a.finish());
  const Eigen::MatrixXd P = Pl + Pl.transpose() - Eigen::MatrixXd(Pl.diagonal().asDiagonal());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P);
  EXPECT_GT(es.eigenvalues().minCoeff(), -1e-9 * es.eigenvalues().maxCoeff());
}

}  // namespace

TEST(Stage1Potential, FiniteDifferencesAtOnset) { check_fd(Regime::Onset); }
TEST(Stage1Potential, FiniteDifferencesInStickWithRotations) { check_fd(Regime::Stick); }
TEST(Stage1Potential, FiniteDifferencesInSlipWithRotations) { check_fd(Regime::Slip); }

// ---------------------------------------------------------------------------------------------
// The nest: one mobile sphere on three fixed ones (equilateral triangle of circumradius a, z = 0).
namespace {

constexpr double kD = 1.59e-3;

Packing nest_packing(double a, double gap) {
  Packing p;
  p.nominal_diameter = kD;
  const double h = std::sqrt(kD * kD - a * a) + gap;  // gap > 0: starts just above touching
  p.centres.push_back(Vec3(0.2e-3, -0.1e-3, h));
  for (int k = 0; k < 3; ++k) {
    const double ph = 2 * std::numbers::pi * k / 3 + 0.4;
    p.centres.push_back(Vec3(0.2e-3 + a * std::cos(ph), -0.1e-3 + a * std::sin(ph), 0.0));
  }
  p.mobility = {Mobility::Mobile, Mobility::Fixed, Mobility::Fixed, Mobility::Fixed};
  for (std::size_t i = 0; i < p.centres.size(); ++i) p.ids.push_back(static_cast<std::int64_t>(100 + i));
  return p;
}

Material acrylic(double mu) {
  Material m;
  m.friction = mu;
  return m;
}

// The nest tests use 100 g: overlaps ξ/d ~ 2e-4 put the round-off floor of the force ratio,
// ≈ (3/2) ε d / ξ, near 1e-12, well below the 1e-10 asserted (at 1 g, ξ/d ~ 1e-5, the floor is ~1e-10).
constexpr double kG = 100 * 9.81;
double weight(const Material& m) { return m.bead_mass(kD) * kG; }
ImplicitOptions nest_options() {
  ImplicitOptions o;
  o.gravity = Vec3(0, 0, -kG);
  return o;
}
double hertz_kn(const Material& m) {
  return contact::pair_properties(m, kD / 2, kD / 2, m.bead_mass(kD), 0, contact::DampingOptions::none()).kn;
}

double cos_beta(const StaticState& s, const ContactRecord& c) { return std::abs(c.normal.z()); }

void expect_balanced(const ImplicitResult& r) {
  EXPECT_TRUE(r.summary.converged) << r.summary.message;
  EXPECT_LE(r.summary.max_force_ratio, 1e-10);
  EXPECT_LE(r.summary.max_torque_ratio, 1e-10);
  for (std::size_t i = 0; i < r.state.size(); ++i) {
    if (r.state.mobility[i] == Mobility::Fixed) {
      EXPECT_EQ(r.state.positions[i], r.state.initial_positions[i]);  // fixed spheres never move
    }
  }
}

}  // namespace

TEST(ImplicitNest, FrictionlessForcesAreWeightOverThreeCosBeta) {
  const double a = kD / std::sqrt(3.0) * 1.05;
  const Material m = acrylic(0.0);
  auto r = relax_implicit(nest_packing(a, 1e-3 * kD), m, nest_options());
  expect_balanced(r);
  ASSERT_EQ(r.state.contacts.size(), 3u);
  const double W = weight(m);
  // Independent 1-D solve of the vertical balance for the overlap ξ: 3 k_n ξ^{3/2} cos β(ξ) = W with
  // cos β = h/(d − ξ), h = √((d − ξ)² − a²).
  const double kn = hertz_kn(m);
  auto bal = [&](double xi) {
    const double dist = kD - xi, h = std::sqrt(dist * dist - a * a);
    return 3 * kn * std::pow(xi, 1.5) * h / dist - W;
  };
  double lo = 0, hi = 1e-5 * kD;
  while (bal(hi) < 0) hi *= 2;
  for (int it = 0; it < 200; ++it) (bal(0.5 * (lo + hi)) > 0 ? hi : lo) = 0.5 * (lo + hi);
  const double xi = 0.5 * (lo + hi);
  for (const auto& c : r.state.contacts) {
    EXPECT_NEAR(c.normal_force * 3 * cos_beta(r.state, c) / W, 1.0, 1e-10);
    EXPECT_NEAR(c.overlap / xi, 1.0, 1e-9);
    EXPECT_LT(c.tangential_force.norm(), 1e-12 * W);
  }
  // Stage 2 agrees (frictionless: the network is unique).
  ASSERT_TRUE(r.friction.has_value());
  EXPECT_TRUE(r.friction->ok()) << r.friction->summary.message;
  for (std::size_t c = 0; c < 3; ++c)
    EXPECT_NEAR(r.friction->forces[c].normal / r.state.contacts[c].normal_force, 1.0, 1e-8);
  const auto j = r.summary_json();
  EXPECT_EQ(j["route"], "implicit");
  EXPECT_EQ(j["converged"], true);
  EXPECT_EQ(j["n_contacts"], 3);
  EXPECT_TRUE(j["residual_history"].is_array());
}

// Slip, hybrid-style start: the sphere is half as deep as its frictionless depth, touching, with
// carried-over springs at the Coulomb cap pointing the way a descending sphere loads them.
// What stage 1 guarantees: a static state of the DEM law (force and torque balance to 1e-10, every
// contact inside the cone, friction pushing the sphere up). What it does NOT reproduce: the
// loading-path answer F_t = μF_n, F_n = W/(3(cos β + μ sin β)) — the first lagged solve uses the small
// starting N̄, overshoots, and the contacts then unload elastically into stick (a different static
// state; the lagging path is not a loading path, see the report). Stage 2 at the stage-1 geometry
// gives the history-free network, which here is on the cone: its closed form is asserted to 1e-8.
TEST(ImplicitNest, SlipStartGivesAnAdmissibleStaticStateAndStage2ClassifiesSliding) {
  const double a = kD / std::sqrt(3.0) * 1.05, mu = 0.28;
  const Material m = acrylic(mu);
  const double W = weight(m), kn = hertz_kn(m);
  const double cb0 = std::sqrt(kD * kD - a * a) / kD;
  const double xi0 = 0.5 * std::pow(W / (3 * kn * cb0), 2.0 / 3.0);  // half the frictionless depth
  Packing p = nest_packing(a, 0.0);
  const double dist = kD - xi0;
  p.centres[0].z() = std::sqrt(dist * dist - a * a);
  TangentialHistory carry;
  const auto pp = contact::pair_properties(m, kD / 2, kD / 2, m.bead_mass(kD), 0, contact::DampingOptions::none());
  const double sstar = mu * kn * xi0 / pp.kt;
  for (Index k = 1; k <= 3; ++k) {
    const Vec3 n = (p.centres[0] - p.centres[k]).normalized();
    const Vec3 up = (Vec3::UnitZ() - n.z() * n).normalized();
    carry.springs[{0, k}] = -2.0 * sstar * up;
  }
  auto r = relax_implicit(p, m, nest_options(), &carry);
  expect_balanced(r);
  ASSERT_EQ(r.state.contacts.size(), 3u);
  for (const auto& c : r.state.contacts) {
    EXPECT_LE(c.tangential_force.norm(), mu * c.normal_force * (1 + 1e-12));
    const double sign = r.state.mobility[c.i] == Mobility::Mobile ? 1.0 : -1.0;
    EXPECT_GT(sign * c.tangential_force.z(), 0.0);
  }
  ASSERT_TRUE(r.friction.has_value());
  EXPECT_TRUE(r.friction->ok()) << r.friction->summary.message;
  EXPECT_TRUE(r.friction->summary.warm_started);
  EXPECT_EQ(r.friction->summary.n_sliding, 3u);
  for (std::size_t c = 0; c < 3; ++c) {
    const auto& rec = r.state.contacts[c];
    const double cb = std::abs(rec.normal.z()), sb = std::sqrt(1 - cb * cb);
    EXPECT_NEAR(r.friction->forces[c].normal * 3 * (cb + mu * sb) / W, 1.0, 1e-8);
  }
  const auto j = r.summary_json();
  EXPECT_EQ(j["friction_stage"]["n_sliding"], 3);
  std::cout << j.dump(1).substr(0, 1200) << "\n";
}

// Stick (μ = 1.2) from first touch. The loading-path closed form (history from touch, vertical descent:
// 3 ξ^{3/2} (k_n cos β + k_t sin β tan β) = W) is NOT reproduced by the lagged route: the first solve
// forms the contacts without friction and the springs then partly unload (path dependence, see the
// report). Asserted here: a balanced static state with every contact strictly inside the cone.
TEST(ImplicitNest, StickStartGivesABalancedStateInsideTheCone) {
  const double a = kD / std::sqrt(3.0) * 1.05, mu = 1.2;
  const Material m = acrylic(mu);
  auto r = relax_implicit(nest_packing(a, 0.0), m, nest_options());
  expect_balanced(r);
  ASSERT_EQ(r.state.contacts.size(), 3u);
  for (const auto& c : r.state.contacts) {
    EXPECT_FALSE(c.sliding);
    EXPECT_LT(c.mobilisation, 1.0);
  }
  EXPECT_EQ(r.summary.n_sliding, 0u);
  ASSERT_TRUE(r.friction.has_value());
  EXPECT_TRUE(r.friction->ok()) << r.friction->summary.message;
  EXPECT_EQ(r.friction->summary.n_sliding, 0u);
}

// Rattlers: an isolated mobile sphere (no neighbour in reach) and one balanced on a single contact
// (exactly on top of a fixed sphere) next to the nest. Both are handled and reported; the nest still
// converges to its closed form.
TEST(ImplicitNest, RattlersAreHandledAndReported) {
  const double a = kD / std::sqrt(3.0) * 1.05, mu = 0.0;
  const Material m = acrylic(mu);
  Packing p = nest_packing(a, 1e-3 * kD);
  const Vec3 far(10 * kD, 0, 0);
  p.centres.push_back(far);  // 4: isolated rattler
  p.mobility.push_back(Mobility::Mobile);
  p.centres.push_back(Vec3(-10 * kD, 0, 0));  // 5: fixed base
  p.mobility.push_back(Mobility::Fixed);
  p.centres.push_back(Vec3(-10 * kD, 0, kD * (1 + 1e-4)));  // 6: on top of 5 (falls onto it)
  p.mobility.push_back(Mobility::Mobile);
  p.ids = {100, 101, 102, 103, 104, 105, 106};
  auto r = relax_implicit(p, m, nest_options());
  expect_balanced(r);
  EXPECT_EQ(r.summary.frozen_rattlers, std::vector<Index>{4});
  EXPECT_EQ(r.summary.underconstrained, std::vector<Index>{6});
  EXPECT_EQ(r.state.positions[4], p.centres[4]);  // frozen, not fallen for ever
  // The one-contact sphere carries its weight on its single contact.
  int found = 0;
  const double W = weight(m);
  for (const auto& c : r.state.contacts) {
    if (c.i == 5 && c.j == 6) {
      EXPECT_NEAR(c.normal_force / W, 1.0, 1e-10);
      ++found;
    }
    if (c.i == 0 || c.j == 0) {
      EXPECT_NEAR(c.normal_force * 3 * std::abs(c.normal.z()) / W, 1.0, 1e-10);  // frictionless nest
    }
  }
  EXPECT_EQ(found, 1);
  const auto j = r.summary_json();
  EXPECT_EQ(j["rattlers"]["frozen"].size(), 1u);
  EXPECT_EQ(j["rattlers"]["fewer_than_two_contacts"].size(), 1u);
}

TEST(ImplicitApi, NeverReportsAnUnconvergedStateAsConverged) {
  const double a = kD / std::sqrt(3.0) * 1.05;
  ImplicitOptions o;
  o.max_outer_iterations = 1;
  o.friction_stage = FrictionStage::Off;
  auto r = relax_implicit(nest_packing(a, 1e-3 * kD), acrylic(0.28), o);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_EQ(r.summary.stop_reason, "max_outer_iterations");
  EXPECT_GT(r.summary.max_force_ratio, o.target_force_ratio);
  EXPECT_FALSE(r.friction.has_value());
  EXPECT_EQ(r.summary_json()["converged"], false);
}

TEST(ImplicitApi, InputsAndOptionsAreValidated) {
  Packing p = nest_packing(kD / std::sqrt(3.0), 0);
  p.mobility.clear();
  EXPECT_THROW(relax_implicit(p, acrylic(0.3)), InputError);
  ImplicitOptions o;
  o.skin = -1;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.rattlers = RattlerPolicy::Error;
  Packing q = nest_packing(kD / std::sqrt(3.0) * 1.05, 1e-3 * kD);
  q.centres.push_back(Vec3(10 * kD, 0, 0));
  q.mobility.push_back(Mobility::Mobile);
  q.ids.push_back(999);
  EXPECT_THROW(relax_implicit(q, acrylic(0.3), o), InputError);
}
