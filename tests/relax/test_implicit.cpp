// Stage 1 (lagged Newton on Π) and the whole implicit route on closed-form statics.
#include <gtest/gtest.h>

#include <limits>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <numbers>
#include <cstdio>
#include <sstream>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>

#include "contact/hertz_mindlin.hpp"
#include "geometry/container.hpp"
#include "geometry/perturb.hpp"
#include "geometry/region.hpp"
#include "relax/implicit/implicit.hpp"
#include "relax/implicit/lagged_potential.hpp"

#include "balance_oracle.hpp"
#include "nest.hpp"
#include "testing.hpp"

using namespace packrelax;
using namespace packrelax::implicit;

namespace {

// ---------------------------------------------------------------------------------------------
// Finite-difference checks of the ASSEMBLED stage-1 potential (Hertz + lagged Huber + gravity) in
// the scaled unknowns: 3 mobile spheres and 1 fixed one, all four pairs touching, rotations non-zero.
enum class Regime { Onset, Stick, Slip };

detail::LaggedPotential make_potential(Regime regime, bool project) {
  detail::LaggedPotential p;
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

newton::Vector small_state(const detail::LaggedPotential& p, double scale) {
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
    const double s = contact::tangential_displacement(t.lag, detail::LaggedPotential::q_of(x, t)).norm();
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
// The nest (nest.hpp): one mobile sphere on three fixed ones. Its closed forms on every route are in
// test_nest_routes.cpp; here, what only the implicit route has (stage 2, load steps, the one-step
// and pseudo-transient paths, carried-over springs, rattlers, summary.json).
using packrelax::nest::acrylic;
using packrelax::nest::hertz_kn;
using packrelax::nest::kD;
using packrelax::nest::kG;
using packrelax::nest::nest_packing;
using packrelax::nest::weight;

namespace {

ImplicitOptions nest_options() {
  ImplicitOptions o;
  o.gravity = Vec3(0, 0, -kG);
  return o;
}

// Converged to the target, as the route reports it and as the balance oracle recomputes it from the
// contact records; fixed spheres never move.
void expect_balanced(const ImplicitResult& r) {
  EXPECT_TRUE(r.summary.converged) << r.summary.message;
  EXPECT_LE(r.summary.max_force_ratio, 1e-10);
  EXPECT_LE(r.summary.max_torque_ratio, 1e-10);
  packrelax::testing::BalanceOptions o;
  o.excused = r.summary.frozen_rattlers;
  packrelax::testing::expect_balanced(r.state, 1e-10, o);
  for (std::size_t i = 0; i < r.state.size(); ++i) {
    if (r.state.mobility[i] == Mobility::Fixed) {
      EXPECT_EQ(r.state.positions[i], r.state.initial_positions[i]);
    }
  }
}

}  // namespace

// The frictionless nest's stage 2 and summary (its closed form: NestOnEveryRoute in
// test_nest_routes.cpp).
TEST(ImplicitNest, FrictionlessStage2AgreesAndTheSummaryIsComplete) {
  const double a = packrelax::nest::circumradius();
  const Material m = acrylic(0.0);
  auto r = relax_implicit(nest_packing(a, 1e-3 * kD), m, nest_options());
  expect_balanced(r);
  ASSERT_EQ(r.state.contacts.size(), 3u);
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

namespace {

// Geometry of a nest contact record: cos β = |n_z|, sin β.
struct NestContact {
  double fn, ft, cb, sb;
};
std::vector<NestContact> nest_contacts(const ImplicitResult& r) {
  std::vector<NestContact> out;
  for (const auto& c : r.state.contacts) {
    const double cb = std::abs(c.normal.z());
    out.push_back({c.normal_force, c.tangential_force.norm(), cb, std::sqrt(1 - cb * cb)});
  }
  return out;
}

// Friction acting on the mobile sphere points up the slope (it holds the sphere up).
void expect_friction_holds_up(const ImplicitResult& r) {
  for (const auto& c : r.state.contacts) {
    const double sign = r.state.mobility[c.i] == Mobility::Mobile ? 1.0 : -1.0;
    EXPECT_GT(sign * c.tangential_force.z(), 0.0);
  }
}

// Slip on the loading path (μ = 0.28 < (k_t/k_n) tan β ≈ 0.94: every contact slips while the sphere
// descends from first touch). Closed form: F_t = μ F_n and vertical balance 3 F_n (cos β + μ sin β) = W.
// The lagging path leaves no trace (history frozen within a load step): the same answer with 1 and
// with 4 load steps of the gravity ramp. This is the closed form of a MONOTONE descent, which the
// backward-Euler load steps are; the pseudo-transient path (the default with friction) is not
// monotone (its Newton steps overshoot the Hertz equilibrium and come back, unloading the springs
// into stick), so it is off here and checked with path-independent assertions below.
void check_slip_closed_form(int load_steps) {
  const double a = packrelax::nest::circumradius(), mu = 0.28;
  const Material m = acrylic(mu);
  const double W = weight(m);
  ImplicitOptions o = nest_options();
  o.load_steps = load_steps;
  o.transient.mode = PseudoTransient::Off;
  auto r = relax_implicit(nest_packing(a, 0.0), m, o);
  expect_balanced(r);
  ASSERT_EQ(r.state.contacts.size(), 3u);
  for (const auto& c : nest_contacts(r)) {
    EXPECT_NEAR(c.fn * 3 * (c.cb + mu * c.sb) / W, 1.0, 1e-6);
    EXPECT_NEAR(c.ft / (mu * c.fn), 1.0, 1e-6);
  }
  for (const auto& c : r.state.contacts) EXPECT_TRUE(c.sliding);
  expect_friction_holds_up(r);
  EXPECT_EQ(r.summary.n_sliding, 3u);
  EXPECT_EQ(r.summary.load_steps, load_steps);
  EXPECT_EQ(static_cast<int>(r.summary.outer_iterations_per_load_step.size()), load_steps);
  // Stage 2 (history-free network at this geometry) is on the cone too: same closed form.
  ASSERT_TRUE(r.friction.has_value());
  EXPECT_TRUE(r.friction->ok()) << r.friction->summary.message;
  EXPECT_EQ(r.friction->summary.n_sliding, 3u);
  for (std::size_t c = 0; c < 3; ++c) EXPECT_NEAR(r.friction->forces[c].normal / r.state.contacts[c].normal_force, 1.0, 1e-6);
}

}  // namespace

TEST(ImplicitNest, SlipFromFirstTouchGivesTheClosedForm) { check_slip_closed_form(1); }
TEST(ImplicitNest, SlipWithFourLoadStepsGivesTheSameClosedForm) { check_slip_closed_form(4); }

// The same nest on the pseudo-transient path (the default with friction from the input): a true
// static state of the law whatever the path — balanced, the three contacts equivalent (the path is
// symmetric), inside the cone, friction holding the sphere up, the vertical balance
// 3 (F_n cos β + |F_t| sin β) = W — reached by committed implicit steps, then the polish.
TEST(ImplicitNest, PseudoTransientPathGivesABalancedSymmetricStateInsideTheCone) {
  const double a = packrelax::nest::circumradius(), mu = 0.28;
  const Material m = acrylic(mu);
  const double W = weight(m);
  ImplicitOptions o = nest_options();
  ASSERT_EQ(o.transient.mode, PseudoTransient::Auto);
  int calls = 0, transient_calls = 0;
  o.on_progress = [&](const ImplicitProgress& p) {
    ++calls;
    transient_calls += p.transient_step >= 0;
  };
  std::ostringstream lines;
  o.progress = &lines;
  auto r = relax_implicit(nest_packing(a, 0.0), m, o);
  expect_balanced(r);
  EXPECT_TRUE(r.summary.transient_used);
  EXPECT_GT(r.summary.transient_steps, 0);
  EXPECT_EQ(r.summary_json()["residual_history"].size(), r.summary_json()["residual_seconds"].size());
  EXPECT_EQ(calls, static_cast<int>(r.summary.residual_history.size()));
  EXPECT_EQ(transient_calls, r.summary.transient_steps + 1);  // the start and every accepted step
  EXPECT_NE(lines.str().find("implicit: transient"), std::string::npos) << lines.str();
  // Long runs show their rate and remaining time: the transient's to its switch, the outer loop's to
  // the target.
  EXPECT_NE(lines.str().find("steps/s, switch ETA "), std::string::npos) << lines.str();
  EXPECT_NE(lines.str().find("outer/s, ETA "), std::string::npos) << lines.str();
  EXPECT_EQ(r.summary.transient_passes.size(), 1u);
  ASSERT_EQ(r.state.contacts.size(), 3u);
  const auto cs = nest_contacts(r);
  double vertical = 0;
  for (const auto& c : cs) {
    // Equivalent up to the round-off of the path (the nest is statically indeterminate with friction:
    // the tangential forces follow the springs, which record every asymmetric 1e-13 d of the path).
    EXPECT_NEAR(c.fn / cs[0].fn, 1.0, 1e-6);
    EXPECT_NEAR(c.ft / cs[0].ft, 1.0, 1e-5);
    EXPECT_LE(c.ft, mu * c.fn * (1 + 1e-12));
    vertical += c.fn * c.cb + c.ft * c.sb;
  }
  EXPECT_NEAR(vertical / W, 1.0, 1e-9);
  expect_friction_holds_up(r);
  std::printf("pseudo-transient nest: |F_t|/(mu F_n) = %.4f (one-step path: 1), %d steps (%d rejected)\n",
              cs[0].ft / (mu * cs[0].fn), r.summary.transient_steps, r.summary.transient_rejections);
  const auto j = r.summary_json();
  EXPECT_EQ(j["pseudo_transient"]["used"], true);
  EXPECT_EQ(j["pseudo_transient"]["steps"], r.summary.transient_steps);
  EXPECT_EQ(j["options"]["pseudo_transient"], "auto");
  // Off gives the closed form of the monotone one-step path (above): a different, equally static state.
  o.transient.mode = PseudoTransient::Off;
  o.on_progress = nullptr;
  o.progress = nullptr;
  const auto r_off = relax_implicit(nest_packing(a, 0.0), m, o);
  expect_balanced(r_off);
  EXPECT_FALSE(r_off.summary.transient_used);
  EXPECT_EQ(r_off.summary.transient_steps, 0);
}

// Slip, hybrid-style start: the sphere is half as deep as its frictionless depth, touching, with
// carried-over springs beyond the Coulomb cap pointing the way a descending sphere loads them. The
// sphere keeps descending and the contacts keep slipping: the closed form holds for stage 1 (a lagging
// that committed the history within the step would unload the contacts into stick here).
TEST(ImplicitNest, SlipWithCarriedOverHistoryGivesTheClosedForm) {
  const double a = packrelax::nest::circumradius(), mu = 0.28;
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
  for (const auto& c : nest_contacts(r)) {
    EXPECT_NEAR(c.fn * 3 * (c.cb + mu * c.sb) / W, 1.0, 1e-6);
    EXPECT_NEAR(c.ft / (mu * c.fn), 1.0, 1e-6);
  }
  expect_friction_holds_up(r);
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
  EXPECT_EQ(j["n_sliding"], 3);
}

// Stick (μ = 1.2 > (k_t/k_n) tan β ≈ 0.94) from first touch. Path-independent assertions: force and
// torque balance, the three contacts are equivalent (same F_n, |F_t|, overlap to 1e-8), every contact
// strictly inside the cone, friction holds the sphere up, and the vertical balance
// 3 (F_n cos β + |F_t| sin β) = W. On this monotonic path the loading-path closed form also holds:
// |F_t|/F_n = (k_t/k_n) tan β (history from touch, vertical descent), checked to 1e-4 (the tangent
// plane turns by ~ξ/d during the descent).
TEST(ImplicitNest, StickFromFirstTouchIsBalancedSymmetricAndInsideTheCone) {
  const double a = packrelax::nest::circumradius(), mu = 1.2;
  const Material m = acrylic(mu);
  const double W = weight(m);
  auto r = relax_implicit(nest_packing(a, 0.0), m, nest_options());
  expect_balanced(r);
  ASSERT_EQ(r.state.contacts.size(), 3u);
  const auto cs = nest_contacts(r);
  double vertical = 0;
  for (const auto& c : cs) {
    EXPECT_NEAR(c.fn / cs[0].fn, 1.0, 1e-8);
    EXPECT_NEAR(c.ft / cs[0].ft, 1.0, 1e-8);
    EXPECT_LT(c.ft, 0.99 * mu * c.fn);
    vertical += c.fn * c.cb + c.ft * c.sb;
  }
  EXPECT_NEAR(vertical / W, 1.0, 1e-9);
  for (const auto& c : r.state.contacts) {
    EXPECT_NEAR(c.overlap / r.state.contacts[0].overlap, 1.0, 1e-8);
    EXPECT_FALSE(c.sliding);
    EXPECT_LT(c.mobilisation, 1.0);
  }
  expect_friction_holds_up(r);
  const auto pp = contact::pair_properties(m, kD / 2, kD / 2, m.bead_mass(kD), 0, contact::DampingOptions::none());
  EXPECT_NEAR(cs[0].ft / cs[0].fn / (pp.kt / pp.kn * cs[0].sb / cs[0].cb), 1.0, 1e-4);
  EXPECT_EQ(r.summary.n_sliding, 0u);
  ASSERT_TRUE(r.friction.has_value());
  EXPECT_TRUE(r.friction->ok()) << r.friction->summary.message;
  EXPECT_EQ(r.friction->summary.n_sliding, 0u);
}

// Rattlers: an isolated mobile sphere (no neighbour in reach) and one balanced on a single contact
// (exactly on top of a fixed sphere) next to the nest. Both are handled and reported; the nest still
// converges to its closed form.
TEST(ImplicitNest, RattlersAreHandledAndReported) {
  const double a = packrelax::nest::circumradius(), mu = 0.0;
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
  const double a = packrelax::nest::circumradius();
  ImplicitOptions o;
  o.max_outer_iterations = 1;
  o.transient.max_steps = 1;
  o.friction_stage = FrictionStage::Off;
  auto r = relax_implicit(nest_packing(a, 1e-3 * kD), acrylic(0.28), o);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_EQ(r.summary.stop_reason, StopReason::MaxOuterIterations);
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
  o.rattlers.policy = RattlerPolicy::Error;
  Packing q = nest_packing(packrelax::nest::circumradius(), 1e-3 * kD);
  q.centres.push_back(Vec3(10 * kD, 0, 0));
  q.mobility.push_back(Mobility::Mobile);
  q.ids.push_back(999);
  EXPECT_THROW(relax_implicit(q, acrylic(0.3), o), InputError);
  o = {};
  o.transient.mode = PseudoTransient::On;
  o.load_steps = 2;  // the transient is a load path of its own
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.transient.creep_factor = 1.0;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.transient.reject_growth = 1.0;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.transient.switch_ratio = 0;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.max_wall_seconds = -1;
  EXPECT_THROW(o.validate(), InputError);
  for (const double f : {-0.1, 1.0, std::numeric_limits<double>::quiet_NaN()}) {
    o = {};
    o.patches.fraction = f;
    EXPECT_THROW(o.validate(), InputError) << f;
  }
  o = {};
  o.patches.radius = 0;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.patches.rounds = -1;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.polish.branches = static_cast<PolishBranches>(7);
  EXPECT_THROW(o.validate(), InputError);
}

// What the CLI writes: summary.json fields, a complete StaticState, progress reports.
TEST(ImplicitApi, SummaryStateAndProgressAreComplete) {
  const double a = packrelax::nest::circumradius(), mu = 0.28;
  const Material m = acrylic(mu);
  ImplicitOptions o = nest_options();
  int calls = 0;
  double last_ratio = -1;
  ImplicitProgress last;
  std::vector<ImplicitProgress> reports;
  o.on_progress = [&](const ImplicitProgress& p) {
    ++calls;
    last_ratio = std::max(p.max_force_ratio, p.max_torque_ratio);
    EXPECT_EQ(p.load_steps, 2);
    if (!reports.empty()) {
      // In order: a monotonic clock, counters that only grow, load steps taken one after the other.
      EXPECT_GE(p.elapsed_seconds, reports.back().elapsed_seconds);
      EXPECT_GE(p.newton_iterations, reports.back().newton_iterations);
      EXPECT_GE(p.outer_iteration, reports.back().outer_iteration);
      EXPECT_GE(p.load_step, reports.back().load_step);
      // The outer loop's rate, from the reports before this one: iterations were done, time passed.
      EXPECT_GT(p.rate_per_second, 0.0) << "report " << reports.size();
    }
    reports.push_back(p);
    last = p;
  };
  std::ostringstream lines;
  o.progress = &lines;
  o.load_steps = 2;
  Packing p = nest_packing(a, 0.0);
  auto r = relax_implicit(p, m, o);
  expect_balanced(r);
  EXPECT_EQ(calls, static_cast<int>(r.summary.residual_history.size()));
  EXPECT_EQ(last_ratio, r.summary.residual_history.back().ratio);
  // The converged reference is reported at its target, not as "0 s to go".
  EXPECT_TRUE(last.at_target);
  EXPECT_EQ(last.eta_seconds, 0.0);
  EXPECT_NE(lines.str().find("implicit: step 2/2"), std::string::npos) << lines.str();
  EXPECT_NE(lines.str().find("ETA at target"), std::string::npos) << lines.str();
  // StaticState
  const StaticState& st = r.state;
  EXPECT_EQ(st.route, "implicit");
  EXPECT_TRUE(st.has_forces);
  EXPECT_EQ(st.positions.size(), p.size());
  EXPECT_EQ(st.initial_positions, p.centres);
  EXPECT_EQ(st.radii, std::vector<double>(p.size(), kD / 2));
  EXPECT_EQ(st.mobility, p.mobility);
  EXPECT_EQ(st.ids, p.ids);
  EXPECT_EQ(st.net_force.size(), p.size());
  EXPECT_EQ(st.net_torque.size(), p.size());
  EXPECT_EQ(st.diameter, kD);
  ASSERT_EQ(st.contacts.size(), 3u);
  for (const auto& c : st.contacts) {
    EXPECT_LT(c.i, c.j);
    EXPECT_GT(c.overlap, 0.0);
    EXPECT_GT(c.normal_force, 0.0);
    EXPECT_NEAR(c.normal.norm(), 1.0, 1e-14);
    EXPECT_NEAR(c.tangential_force.dot(c.normal), 0.0, 1e-12 * c.normal_force);
    EXPECT_NEAR(c.mobilisation, 1.0, 1e-9);
    EXPECT_TRUE(c.sliding);
    EXPECT_TRUE(c.with_fixed);
  }
  // The state's own net forces are those of its contact records and the weight.
  const packrelax::testing::BalanceReport b = packrelax::testing::recompute_balance(st);
  for (std::size_t i = 0; i < st.size(); ++i) {
    EXPECT_LT((st.net_force[i] - b.net_force[i]).norm(), 1e-10 * b.mean_contact_force) << i;
    EXPECT_LT((st.net_torque[i] - b.net_torque[i]).norm(), 1e-10 * b.mean_contact_force * kD) << i;
  }
  // summary.json
  const auto j = r.summary_json();
  for (const char* k : {"route", "converged", "stop_reason", "message", "iterations", "residual", "residual_history",
                        "residual_seconds", "n_mobile", "n_fixed", "n_contacts", "z_mean", "sliding_fraction", "q",
                        "rattlers", "seconds", "options", "material", "friction_stage", "newton_terminations",
                        "lag_relaxation_history", "pseudo_transient", "worst_spheres"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["route"], "implicit");
  EXPECT_EQ(j["stop_reason"], "converged");
  EXPECT_EQ(j["n_mobile"], 1);
  EXPECT_EQ(j["n_fixed"], 3);
  EXPECT_EQ(j["n_contacts"], 3);
  EXPECT_DOUBLE_EQ(j["z_mean"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(j["sliding_fraction"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j["q"]["newton"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j["q"]["ipopt"].get<double>(), 1.0);
  EXPECT_LE(j["residual"]["max_force_ratio"].get<double>(), 1e-10);
  EXPECT_TRUE(j["residual"].contains("mean_force_ratio"));
  EXPECT_EQ(j["iterations"]["load_steps"], 2);
  EXPECT_EQ(j["iterations"]["outer_per_load_step"].size(), 2u);
  EXPECT_TRUE(j["friction_stage"].contains("sliding_by_mobilisation"));
  EXPECT_TRUE(j["friction_stage"].contains("sliding_by_slip_ratio"));
  EXPECT_GE(j["seconds"]["total"].get<double>(), j["seconds"]["stage1"].get<double>());
  EXPECT_LE(last.elapsed_seconds, j["seconds"]["stage1"].get<double>());
  EXPECT_EQ(last.newton_iterations, r.summary.newton_iterations);
  EXPECT_EQ(j["options"]["load_steps"], 2);
}

TEST(ImplicitApi, FrictionStageIsSkippedAndReportedWhenStage1DidNotConverge) {
  ImplicitOptions o;
  o.max_outer_iterations = 1;
  o.transient.max_steps = 1;
  auto r = relax_implicit(nest_packing(packrelax::nest::circumradius(), 1e-3 * kD), acrylic(0.28), o);
  EXPECT_FALSE(r.summary.converged);
  EXPECT_FALSE(r.friction.has_value());
  EXPECT_EQ(r.summary.friction_stage_text().rfind("skipped", 0), 0u) << r.summary.friction_stage_text();
  EXPECT_EQ(r.summary_json()["friction_stage"]["status"], r.summary.friction_stage_text());
  o.friction_stage = FrictionStage::Always;
  r = relax_implicit(nest_packing(packrelax::nest::circumradius(), 1e-3 * kD), acrylic(0.28), o);
  EXPECT_TRUE(r.friction.has_value());
}

// The shipped cylinder sample (2300 spheres, 155 mobile 4 d inside the fitted cylinder), made
// tomography-like (S = 0.02, E = 0.001 d: initial overlaps up to ~5e-3 d, forces ~1e3 m g),
// frictionless: contact-set changes, large initial unbalance, force and torque balance to 1e-10.
// (The frictional beds: tests/relax/test_frictional_bed.cpp.)
TEST(ImplicitBed, FrictionlessCylinderSampleConvergesToTheTarget) {
  const std::filesystem::path file = packrelax::testing::source_dir() / "data" / "voropp_pack_cylinder.txt";
  std::ifstream in(file);
  ASSERT_TRUE(in.good()) << file;
  Packing ideal;
  long long id;
  double x, y, z;
  while (in >> id >> x >> y >> z) {
    ideal.ids.push_back(id);
    ideal.centres.emplace_back(x * kD, y * kD, z * kD);
  }
  ASSERT_EQ(ideal.size(), 2300u);
  ideal.nominal_diameter = kD;
  PerturbOptions po;
  po.polydispersity = 0.02;
  po.position_noise = 0.001;
  Packing p = perturb(ideal, po);
  const ContainerFit fit = fit_container(p);
  ASSERT_EQ(fit.kind, ContainerKind::Cylinder);
  select_region(p, fit, RegionOptions{});
  ImplicitOptions o;
  o.friction_stage = FrictionStage::Off;
  const auto t0 = std::chrono::steady_clock::now();
  auto r = relax_implicit(p, acrylic(0.0), o);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "cylinder bed, frictionless: " << r.summary.message << "; " << wall << " s, " << r.summary.newton_iterations
            << " Newton iterations, " << r.summary.n_contacts << " contacts, z_mean " << r.summary.z_mean << "\n";
  EXPECT_TRUE(r.summary.converged) << r.summary.message;
  EXPECT_LE(r.summary.max_force_ratio, 1e-10);
  EXPECT_LE(r.summary.max_torque_ratio, 1e-10);
  EXPECT_GT(r.summary.residual_history.front().ratio, 1.0);  // it really started far from balance
  EXPECT_GT(r.summary.z_mean, 4.0);  // (wall time is printed, never asserted)
  // Every mobile sphere but the frozen ones balanced, recomputed from the contact records.
  packrelax::testing::BalanceOptions bo;
  bo.excused = r.summary.frozen_rattlers;
  bo.excused.insert(bo.excused.end(), r.summary.frozen_few_contacts.begin(), r.summary.frozen_few_contacts.end());
  const auto b = packrelax::testing::expect_balanced(r.state, 1e-10, bo);
  std::cout << "  recomputed: " << b.describe() << " (" << bo.excused.size() << " frozen spheres excused)\n";
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.mobility[i] == Mobility::Fixed) {
      EXPECT_EQ(r.state.positions[i], p.centres[i]);
      continue;
    }
    if (std::find(bo.excused.begin(), bo.excused.end(), static_cast<Index>(i)) != bo.excused.end()) continue;
    EXPECT_LT((r.state.positions[i] - p.centres[i]).norm(), 0.05 * kD);  // a relaxation, not a re-packing
  }
}
