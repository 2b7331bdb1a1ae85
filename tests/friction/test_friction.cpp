// Stage 2 (Ipopt friction-constrained forces): closed-form statics.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <iostream>
#include <sstream>
#include <thread>

#include <Eigen/Geometry>

#include "balance_oracle.hpp"
#include "friction/friction.hpp"

using namespace packrelax;
using namespace packrelax::friction;

namespace {

constexpr double kPi = std::numbers::pi;

// A mobile sphere (index 0) resting on three fixed spheres (1..3) whose centres form an
// equilateral triangle of circumradius `a` in the plane z = 0; the mobile centre is on the axis
// at the height that gives overlap `xi` with each. β = angle between each normal and vertical.
struct Nest {
  std::vector<Vec3> x;
  std::vector<double> r;
  std::vector<BalanceMode> bal;
  std::vector<std::pair<Index, Index>> pairs;
  double cos_beta, sin_beta;
};

Nest make_nest(double R, double a, double xi) {
  Nest n;
  const double dist = 2 * R - xi;
  const double h = std::sqrt(dist * dist - a * a);
  n.x = {Vec3(0, 0, h)};
  for (int k = 0; k < 3; ++k) {
    const double ph = 2 * kPi * k / 3 + 0.3;  // arbitrary azimuth: nothing aligned with the axes
    n.x.emplace_back(a * std::cos(ph), a * std::sin(ph), 0.0);
  }
  n.r.assign(4, R);
  n.bal = {BalanceMode::ForceAndTorque, BalanceMode::Fixed, BalanceMode::Fixed, BalanceMode::Fixed};
  n.pairs = {{0, 1}, {0, 2}, {0, 3}};
  n.cos_beta = h / dist;
  n.sin_beta = a / dist;
  return n;
}

Material acrylic(double mu) {
  Material m;
  m.friction = mu;
  return m;
}

const Vec3 g(0, 0, -9.81);

// The upward meridional unit tangent at contact k of the nest (in the vertical plane of n).
Vec3 meridional(const Vec3& n) {
  const Vec3 ez(0, 0, 1);
  return (ez - n.dot(ez) * n).normalized();
}

double weight(const FrictionProblem& p) { return p.external_force[0].norm(); }

// A solved problem as a StaticState for the balance oracle (tests/common/balance_oracle.hpp): the
// problem's geometry (radii, overlaps from the centres), mobile = the balanced spheres, one contact
// record per problem contact with the returned forces. The oracle recomputes every balanced sphere's
// force and torque from these records and the weight of a sphere of diameter 2 radii[0].
StaticState as_state(const FrictionProblem& p, const std::vector<double>& radii, const FrictionResult& res, double mu,
                     const Vec3& gravity) {
  StaticState s;
  s.positions = p.centres;
  s.initial_positions = p.centres;
  s.radii = radii;
  for (std::size_t i = 0; i < p.centres.size(); ++i) {
    s.ids.push_back(static_cast<std::int64_t>(i));
    s.mobility.push_back(p.balance[i] == BalanceMode::Fixed ? Mobility::Fixed : Mobility::Mobile);
  }
  s.diameter = 2 * radii[0];
  s.material = acrylic(mu);
  s.gravity = gravity;
  s.has_forces = true;
  for (std::size_t c = 0; c < p.contacts.size(); ++c) {
    const FrictionContact& k = p.contacts[c];
    const auto i = static_cast<std::size_t>(k.i), j = static_cast<std::size_t>(k.j);
    ContactRecord rec;
    rec.i = k.i;
    rec.j = k.j;
    rec.overlap = radii[i] + radii[j] - (p.centres[i] - p.centres[j]).norm();
    rec.normal = k.normal;
    rec.normal_force = res.forces[c].normal;
    rec.tangential_force = res.forces[c].tangential;
    s.contacts.push_back(rec);
  }
  return s;
}

}  // namespace

TEST(FrictionNest, FrictionlessGivesWeightOverThreeCosBeta) {
  const double R = 0.795e-3;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 4e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(0.0), g);
  ASSERT_EQ(p.contacts.size(), 3u);
  auto res = solve_friction(p);
  ASSERT_TRUE(res.ok()) << res.summary.message;
  const double expected = weight(p) / (3 * n.cos_beta);
  for (const auto& f : res.forces) {
    EXPECT_NEAR(f.normal / expected, 1.0, 1e-8);
    EXPECT_EQ(f.tangential.norm(), 0.0);
  }
  packrelax::testing::expect_balanced(as_state(p, n.r, res, 0.0, g), 1e-10);  // recomputed from the forces
  EXPECT_EQ(res.summary.n_sliding, 0u);
}

// Stick: the minimiser of the complementary energy is compatible with a rigid vertical
// displacement λ of the sphere: (f_n/k)^{2/3} = λ cos β, f_t / K_t = λ sin β, and
// 3 (f_n cos β + f_t sin β) = W. This is *not* the frictionless answer: f_n stays free and
// friction carries part of the weight (the DESIGN.md trap: a min-norm f_t would give 0 here).
TEST(FrictionNest, StickMatchesRigidDisplacementCompatibility) {
  const double R = 0.795e-3;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 1e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(1.2), g);
  const double k = p.contacts[0].normal_stiffness, Kt = p.contacts[0].tangential_stiffness;
  const double W = weight(p), cb = n.cos_beta, sb = n.sin_beta;
  auto load = [&](double lam) { return 3 * (k * std::pow(lam * cb, 1.5) * cb + Kt * lam * sb * sb) - W; };
  double lo = 0, hi = 1e-3;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (load(mid) > 0 ? hi : lo) = mid;
  }
  const double lam = 0.5 * (lo + hi);
  const double fn = k * std::pow(lam * cb, 1.5), ft = Kt * lam * sb;
  ASSERT_LT(ft, 1.2 * fn) << "test set-up: must be inside the cone";
  ASSERT_GT(ft, 0.3 * fn) << "test set-up: friction must matter";

  auto res = solve_friction(p);
  ASSERT_TRUE(res.ok()) << res.summary.message;
  for (std::size_t c = 0; c < 3; ++c) {
    const auto& f = res.forces[c];
    EXPECT_NEAR(f.normal / fn, 1.0, 1e-8);
    EXPECT_LT((f.tangential - ft * meridional(p.contacts[c].normal)).norm() / ft, 1e-8);
    EXPECT_FALSE(f.sliding);
    EXPECT_LT(f.mobilisation, 0.99);
  }
  EXPECT_EQ(res.summary.n_sliding, 0u);
  for (const auto& tc : res.summary.sliding_by_slip_ratio) EXPECT_EQ(tc.count, 0u);
}

// Slip: the unconstrained optimum lies outside the cone, so f_t = μ f_n on every contact and the
// vertical balance alone fixes f_n = W / (3 (cos β + μ sin β)).
TEST(FrictionNest, SlipSitsOnTheConeWithClosedFormForces) {
  const double R = 0.795e-3, mu = 0.28;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 4e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(mu), g);
  auto res = solve_friction(p);
  ASSERT_TRUE(res.ok()) << res.summary.message;
  std::cout << res.summary.message << "\n";
  const double fn = weight(p) / (3 * (n.cos_beta + mu * n.sin_beta));
  for (std::size_t c = 0; c < 3; ++c) {
    const auto& f = res.forces[c];
    EXPECT_NEAR(f.normal / fn, 1.0, 1e-8);
    EXPECT_LT((f.tangential - mu * fn * meridional(p.contacts[c].normal)).norm() / (mu * fn), 1e-8);
    EXPECT_NEAR(f.mobilisation, 1.0, 1e-8);
    EXPECT_TRUE(f.sliding);
    EXPECT_GT(f.slip_ratio, 1e-2);
  }
  EXPECT_EQ(res.summary.n_sliding, 3u);
  for (const auto& tc : res.summary.sliding_by_mobilisation) EXPECT_EQ(tc.count, 3u);
}

TEST(FrictionNest, WarmStartGivesTheSameForces) {
  const double R = 0.795e-3, mu = 0.28;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 4e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(mu), g);
  auto cold = solve_friction(p);
  ASSERT_TRUE(cold.ok());
  for (const auto& f : cold.forces) p.initial_forces.push_back(1.1 * f.normal * Vec3(0, 0, 1));  // a rough guess
  auto warm = solve_friction(p);
  ASSERT_TRUE(warm.ok()) << warm.summary.message;
  EXPECT_TRUE(warm.summary.warm_started);
  for (std::size_t c = 0; c < 3; ++c) EXPECT_NEAR(warm.forces[c].normal / cold.forces[c].normal, 1.0, 1e-8);
}

// WarmStart::Auto (the default) starts from the given forces only when they are at the load's scale:
// stage-1 forces of a bed held by its fixed shell carry a trapped self-stress ~10³ times the load,
// which the history-free solution does not. The same nest's solution times 2 000 (a network ~1 000 F0
// per contact) is refused as a start and the cold start is used; the solution itself is used. Every
// start gives the same forces (the program is strictly convex), and the choice is reported.
TEST(FrictionNest, AutoStartRefusesForcesFarAboveTheLoad) {
  const double R = 0.795e-3, mu = 0.28;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 4e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(mu), g);
  FrictionOptions cold_only;
  cold_only.warm_start = WarmStart::None;
  const auto ref = solve_friction(p, cold_only);
  ASSERT_TRUE(ref.ok()) << ref.summary.message;
  EXPECT_FALSE(ref.summary.warm_started);
  EXPECT_NE(ref.summary.start_choice.find("no initial forces"), std::string::npos) << ref.summary.start_choice;
  auto with_start = [&](double scale) {
    FrictionProblem q = p;
    for (std::size_t k = 0; k < ref.forces.size(); ++k)
      q.initial_forces.push_back(scale * (ref.forces[k].normal * q.contacts[k].normal + ref.forces[k].tangential));
    return q;
  };
  const FrictionProblem self_stressed = with_start(2000.0), at_load = with_start(1.0);
  const auto a = solve_friction(self_stressed);  // default options: Auto
  ASSERT_TRUE(a.ok()) << a.summary.message;
  std::printf("  x2000: %s (%d iterations)\n", a.summary.start_choice.c_str(), a.summary.iterations);
  EXPECT_FALSE(a.summary.warm_started);
  EXPECT_GT(a.summary.initial_force_scale, 100.0);
  EXPECT_NE(a.summary.start_choice.find("self-stress"), std::string::npos) << a.summary.start_choice;
  EXPECT_NE(a.summary.message.find("from the cold start"), std::string::npos) << a.summary.message;
  const auto b = solve_friction(at_load);
  ASSERT_TRUE(b.ok()) << b.summary.message;
  std::printf("  x1: %s (%d iterations)\n", b.summary.start_choice.c_str(), b.summary.iterations);
  EXPECT_TRUE(b.summary.warm_started);
  EXPECT_LT(b.summary.initial_force_scale, 100.0);
  EXPECT_NE(b.summary.start_choice.find("load's scale"), std::string::npos) << b.summary.start_choice;
  FrictionOptions forced;
  forced.warm_start = WarmStart::Primal;  // the stage-1 forces whatever their scale
  const auto c = solve_friction(self_stressed, forced);
  ASSERT_TRUE(c.ok()) << c.summary.message;
  EXPECT_TRUE(c.summary.warm_started);
  const auto d = solve_friction(at_load, cold_only);
  ASSERT_TRUE(d.ok()) << d.summary.message;
  EXPECT_FALSE(d.summary.warm_started);
  EXPECT_NE(d.summary.start_choice.find("warm start off"), std::string::npos) << d.summary.start_choice;
  for (std::size_t k = 0; k < 3; ++k)
    for (const auto* r : {&a, &b, &c, &d}) EXPECT_NEAR(r->forces[k].normal / ref.forces[k].normal, 1.0, 1e-8);
  FrictionOptions bad;
  bad.warm_start_max_scale = 0;
  EXPECT_THROW(bad.validate(), InputError);
}

// A non-rotating body (BalanceMode::ForceOnly, rotation held) on a single fixed sphere whose
// contact normal is tilted by θ from the vertical: the tangent plane is a slope of angle θ.
// Statics: f_n = W cos θ, f_t = W sin θ up the slope; admissible iff tan θ ≤ μ. Above the
// friction angle φ = atan μ the least achievable imbalance is the distance from −W to the cone,
// W sin(θ − φ).
struct Slope {
  FrictionProblem p;
  Vec3 n, up_slope;
};

Slope make_slope(double theta, double mu, BalanceMode mode) {
  const double R = 0.795e-3, xi = 1e-7;
  const Vec3 n(std::sin(theta), 0.0, std::cos(theta));
  Slope s;
  s.n = n;
  s.up_slope = Vec3(-std::cos(theta), 0, std::sin(theta));
  std::vector<Vec3> x = {Vec3(0.1e-3, -0.2e-3, 0.3e-3), Vec3::Zero()};
  x[1] = x[0] - (2 * R - xi) * n;
  s.p = build_friction_problem(x, {R, R}, {mode, BalanceMode::Fixed}, {{0, 1}}, acrylic(mu), g);
  return s;
}

TEST(FrictionSlope, BelowFrictionAngleGivesClosedFormForces) {
  const double mu = 0.28, theta = 0.8 * std::atan(mu);
  Slope s = make_slope(theta, mu, BalanceMode::ForceOnly);
  auto res = solve_friction(s.p);
  ASSERT_TRUE(res.ok()) << res.summary.message;
  const double W = weight(s.p);
  EXPECT_NEAR(res.forces[0].normal / (W * std::cos(theta)), 1.0, 1e-8);
  EXPECT_LT((res.forces[0].tangential - W * std::sin(theta) * s.up_slope).norm() / (W * std::sin(theta)), 1e-8);
  EXPECT_NEAR(res.forces[0].mobilisation, std::tan(theta) / mu, 1e-8);
  EXPECT_FALSE(res.forces[0].sliding);
}

TEST(FrictionSlope, AboveFrictionAngleIsReportedInfeasibleWithTheLeastImbalance) {
  const double mu = 0.28, theta = 1.3 * std::atan(mu);
  Slope s = make_slope(theta, mu, BalanceMode::ForceOnly);
  FrictionResult res;
  ASSERT_NO_THROW(res = solve_friction(s.p));
  EXPECT_EQ(res.summary.status, FrictionStatus::Infeasible) << res.summary.message;
  EXPECT_FALSE(res.ok());
  EXPECT_TRUE(res.summary.diagnosed);
  EXPECT_EQ(res.summary.worst_sphere, 0);
  EXPECT_NEAR(res.summary.least_imbalance_ratio, std::sin(theta - std::atan(mu)), 1e-6);
  EXPECT_NE(res.summary.message.find("infeasible"), std::string::npos);
  // The least-imbalance network sits on the cone.
  EXPECT_NEAR(res.forces[0].mobilisation, 1.0, 1e-6);
}

// A *free* sphere on one tilted contact cannot be balanced for any μ: the tangential force it
// needs exerts a torque about the centre (it rolls). Reported, not thrown.
TEST(FrictionSlope, FreeSphereOnOneContactRollsWhateverTheFriction) {
  Slope s = make_slope(0.1, 5.0, BalanceMode::ForceAndTorque);
  auto res = solve_friction(s.p);
  EXPECT_EQ(res.summary.status, FrictionStatus::Infeasible) << res.summary.message;
  EXPECT_GT(res.summary.least_imbalance_ratio, 1e-3);
  // The same contact with the rotation held is admissible.
  Slope held = make_slope(0.1, 5.0, BalanceMode::ForceOnly);
  EXPECT_TRUE(solve_friction(held.p).ok());
}

TEST(FrictionSlope, NoContactAtAllIsInfeasible) {
  FrictionProblem p;
  p.centres = {Vec3::Zero()};
  p.balance = {BalanceMode::ForceAndTorque};
  p.external_force = {Vec3(0, 0, -1e-5)};
  auto res = solve_friction(p);
  EXPECT_EQ(res.summary.status, FrictionStatus::Infeasible) << res.summary.message;
  EXPECT_NEAR(res.summary.least_imbalance_ratio, 1.0, 1e-9);
}

TEST(FrictionApi, OptionsAndProblemAreValidated) {
  FrictionOptions o;
  o.tolerance = -1;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.mobilisation_tolerances = {1.5};
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.max_seconds = -1;
  EXPECT_THROW(o.validate(), InputError);
  o.max_seconds = std::nan("");
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.progress_every_seconds = 0;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.progress_every_iterations = -1;
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.ordering = static_cast<KktOrdering>(5);  // METIS: not in Debian's MUMPS
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  o.cone_curvature = static_cast<ConeCurvature>(2);
  EXPECT_THROW(o.validate(), InputError);
  o = {};
  for (const double delta : {0.0, -1e-8, 0.1, std::nan("")}) {
    o.cone_smoothing = delta;
    EXPECT_THROW(o.validate(), InputError) << delta;
  }
  o = {};
  EXPECT_NO_THROW(o.validate());
  Slope s = make_slope(0.1, 0.3, BalanceMode::ForceOnly);
  auto p = s.p;
  p.contacts[0].normal *= 2.0;
  EXPECT_THROW(solve_friction(p), InputError);
  p = s.p;
  p.contacts[0].j = 7;
  EXPECT_THROW(solve_friction(p), InputError);
  p = s.p;
  p.balance.pop_back();
  EXPECT_THROW(solve_friction(p), InputError);
}

// The KKT ordering is a back end of the same program: every one MUMPS offers here must give the
// closed-form slip forces of the nest.
class FrictionOrdering : public ::testing::TestWithParam<KktOrdering> {};
TEST_P(FrictionOrdering, SlipNestGivesTheClosedFormForces) {
  const double R = 0.795e-3, mu = 0.28;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 4e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(mu), g);
  FrictionOptions o;
  o.ordering = GetParam();
  auto res = solve_friction(p, o);
  ASSERT_TRUE(res.ok()) << to_string(GetParam()) << ": " << res.summary.message;
  const double fn = weight(p) / (3 * (n.cos_beta + mu * n.sin_beta));
  for (const auto& f : res.forces) {
    EXPECT_NEAR(f.normal / fn, 1.0, 1e-8);
    EXPECT_NEAR(f.mobilisation, 1.0, 1e-8);
  }
}
INSTANTIATE_TEST_SUITE_P(AllOrderings, FrictionOrdering,
                         ::testing::Values(KktOrdering::Scotch, KktOrdering::Automatic, KktOrdering::Amd,
                                           KktOrdering::Amf, KktOrdering::Pord, KktOrdering::Qamd),
                         [](const auto& info) { return std::string(to_string(info.param)); });

// The cone rows' Hessian treatment (contact_terms.hpp) changes Ipopt's path, never the program:
// both give the closed forms of the slip nest, of the slope below the friction angle, and the same
// least imbalance above it; the Hessian evaluations are counted.
class FrictionCurvature : public ::testing::TestWithParam<ConeCurvature> {
 protected:
  FrictionOptions options() const {
    FrictionOptions o;
    o.cone_curvature = GetParam();
    return o;
  }
};
TEST_P(FrictionCurvature, SlipNestGivesTheClosedFormForces) {
  const double R = 0.795e-3, mu = 0.28;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 4e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(mu), g);
  auto res = solve_friction(p, options());
  ASSERT_TRUE(res.ok()) << res.summary.message;
  const double fn = weight(p) / (3 * (n.cos_beta + mu * n.sin_beta));
  for (const auto& f : res.forces) {
    EXPECT_NEAR(f.normal / fn, 1.0, 1e-8);
    EXPECT_NEAR(f.mobilisation, 1.0, 1e-8);
  }
  ASSERT_EQ(res.summary.attempt_log.size(), 1u);
  const auto& at = res.summary.attempt_log[0];
  EXPECT_GE(at.hessian_evaluations, at.iterations);
  EXPECT_LE(at.positive_multiplier_hessians, at.hessian_evaluations);
}
TEST_P(FrictionCurvature, SlopeGivesTheClosedFormsOnBothSidesOfTheFrictionAngle) {
  const double mu = 0.28;
  const double below = 0.8 * std::atan(mu), above = 1.3 * std::atan(mu);
  Slope s = make_slope(below, mu, BalanceMode::ForceOnly);
  auto res = solve_friction(s.p, options());
  ASSERT_TRUE(res.ok()) << res.summary.message;
  const double W = weight(s.p);
  EXPECT_NEAR(res.forces[0].normal / (W * std::cos(below)), 1.0, 1e-8);
  EXPECT_NEAR(res.forces[0].mobilisation, std::tan(below) / mu, 1e-8);
  s = make_slope(above, mu, BalanceMode::ForceOnly);
  res = solve_friction(s.p, options());
  EXPECT_EQ(res.summary.status, FrictionStatus::Infeasible) << res.summary.message;
  EXPECT_NEAR(res.summary.least_imbalance_ratio, std::sin(above - std::atan(mu)), 1e-6);
}
INSTANTIATE_TEST_SUITE_P(BothCurvatures, FrictionCurvature,
                         ::testing::Values(ConeCurvature::Convex, ConeCurvature::Exact),
                         [](const auto& info) { return std::string(to_string(info.param)); });

// Progress lines name the solve, its iteration and rate and a bound on the time left, and printing
// them does not change the result. Counted (progress_every_iterations), so which iterations print is
// fixed whatever the machine's speed.
TEST(FrictionApi, ProgressLinesReportEachSolveWithoutChangingIt) {
  const double R = 0.795e-3;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 4e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(0.28), g);
  const FrictionResult quiet = solve_friction(p);
  std::ostringstream os;
  FrictionOptions o;
  o.progress = &os;
  o.progress_every_iterations = 1;  // every iteration
  const FrictionResult loud = solve_friction(p, o);
  ASSERT_TRUE(loud.ok()) << loud.summary.message;
  std::istringstream in(os.str());
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) {
    ++lines;
    EXPECT_NE(line.find("stage 2 (Ipopt, main solve, cold start): iteration "), std::string::npos) << line;
    EXPECT_NE(line.find(" s/iteration; at most "), std::string::npos) << line;
    EXPECT_NE(line.find("(CPU cap 120 s)"), std::string::npos) << line;
  }
  EXPECT_EQ(lines, loud.summary.iterations) << os.str();
  for (std::size_t c = 0; c < 3; ++c) EXPECT_EQ(quiet.forces[c].normal, loud.forces[c].normal);

  // Every 2nd iteration: the even ones, whatever the (here never due) wall-time interval.
  std::ostringstream every2;
  o.progress = &every2;
  o.progress_every_iterations = 2;
  o.progress_every_seconds = 1e9;
  const FrictionResult half = solve_friction(p, o);
  ASSERT_EQ(half.summary.iterations, loud.summary.iterations);
  std::istringstream in2(every2.str());
  std::vector<int> printed;
  while (std::getline(in2, line)) {
    const auto at = line.find("): iteration ");
    ASSERT_NE(at, std::string::npos) << line;
    printed.push_back(std::stoi(line.substr(at + 13)));
  }
  ASSERT_EQ(static_cast<int>(printed.size()), half.summary.iterations / 2) << every2.str();
  for (std::size_t k = 0; k < printed.size(); ++k) EXPECT_EQ(printed[k], 2 * static_cast<int>(k + 1));
}

// A stop request (FrictionOptions::stop_requested, polled once per Ipopt iteration) ends the solve in
// progress: status Interrupted, the last iterate reported but not as a certified network, and no
// other start or diagnosis tried. Counted polls, so the point of interruption is deterministic.
TEST(FrictionApi, StopRequestEndsTheSolveInProgressAndTriesNothingElse) {
  const double R = 0.795e-3;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 4e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(0.28), g);
  FrictionOptions o;
  int polls = 0;
  o.stop_requested = [&polls] { return ++polls < 0; };  // counts, never stops
  const FrictionResult ref = solve_friction(p, o);
  ASSERT_TRUE(ref.ok()) << ref.summary.message;
  ASSERT_GE(ref.summary.iterations, 6);
  EXPECT_EQ(polls, ref.summary.iterations + 1);  // iterations 0..N

  int left = 3;
  o.stop_requested = [&left] { return --left < 0; };
  const FrictionResult cut = solve_friction(p, o);
  EXPECT_EQ(cut.summary.status, FrictionStatus::Interrupted) << cut.summary.message;
  EXPECT_STREQ(to_string(cut.summary.status), "interrupted");
  EXPECT_FALSE(cut.ok());
  EXPECT_EQ(cut.summary.ipopt_status_name, "User_Requested_Stop");
  EXPECT_EQ(cut.summary.iterations, 3);
  ASSERT_EQ(cut.summary.attempt_log.size(), 1u);
  EXPECT_FALSE(cut.summary.diagnosed);
  EXPECT_NE(cut.summary.message.find("interrupted (stop requested) after 3 Ipopt iterations"), std::string::npos)
      << cut.summary.message;
  EXPECT_EQ(cut.forces.size(), p.contacts.size());

  // Warm-started: the cold retry that follows a failed warm start is not tried either.
  p.initial_forces.assign(p.contacts.size(), Vec3::Zero());
  for (std::size_t c = 0; c < p.contacts.size(); ++c) p.initial_forces[c] = ref.forces[c].normal * p.contacts[c].normal;
  left = 2;
  const FrictionResult warm = solve_friction(p, o);
  EXPECT_EQ(warm.summary.status, FrictionStatus::Interrupted) << warm.summary.message;
  ASSERT_EQ(warm.summary.attempt_log.size(), 1u);
  EXPECT_EQ(warm.summary.attempt_log.front().start, "warm start");
}

// Infeasible: the stop request also ends the diagnosis, and the run says so instead of claiming a
// certificate it did not finish.
TEST(FrictionApi, StopRequestDuringTheDiagnosisIsReported) {
  const double mu = 0.28, theta = 1.3 * std::atan(mu);
  Slope s = make_slope(theta, mu, BalanceMode::ForceOnly);
  FrictionOptions o;
  int polls = 0;
  o.stop_requested = [&polls] { return ++polls < 0; };
  const FrictionResult ref = solve_friction(s.p, o);
  ASSERT_EQ(ref.summary.status, FrictionStatus::Infeasible) << ref.summary.message;
  const int main_polls = ref.summary.iterations + 1;
  ASSERT_GT(polls, main_polls + 2);  // the diagnosis iterates too

  int left = main_polls + 1;  // the main solve runs out; the diagnosis is stopped at its 2nd iteration
  o.stop_requested = [&left] { return --left < 0; };
  const FrictionResult cut = solve_friction(s.p, o);
  EXPECT_EQ(cut.summary.status, FrictionStatus::Interrupted) << cut.summary.message;
  EXPECT_TRUE(cut.summary.diagnosed);
  EXPECT_NE(cut.summary.message.find("interrupted (stop requested) during the infeasibility diagnosis"),
            std::string::npos)
      << cut.summary.message;
  EXPECT_EQ(cut.summary.least_imbalance_ratio, 0.0);  // no certificate claimed
}

TEST(FrictionApi, ConcurrentSolvesAreSerialisedAndAgree) {
  const double R = 0.795e-3;
  Nest n = make_nest(R, 2 * R / std::sqrt(3.0) * 1.05, 4e-9);
  auto p = build_friction_problem(n.x, n.r, n.bal, n.pairs, acrylic(0.28), g);
  FrictionResult a, b;
  std::thread ta([&] { a = solve_friction(p); });
  std::thread tb([&] { b = solve_friction(p); });
  ta.join();
  tb.join();
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  for (std::size_t c = 0; c < 3; ++c) EXPECT_EQ(a.forces[c].normal, b.forces[c].normal);
}

TEST(FrictionApi, TangentFrameIsOrthonormal) {
  for (const Vec3& n : {Vec3(0, 0, 1), Vec3(1, 2, 3).normalized(), Vec3(-1, 0, 0), Vec3(0.3, -0.9, 0.1).normalized()}) {
    auto [t1, t2] = tangent_frame(n);
    EXPECT_NEAR(t1.norm(), 1.0, 1e-15);
    EXPECT_NEAR(t2.norm(), 1.0, 1e-15);
    EXPECT_NEAR(t1.dot(n), 0.0, 1e-15);
    EXPECT_NEAR(t2.dot(n), 0.0, 1e-15);
    EXPECT_NEAR(t1.cross(t2).dot(n), 1.0, 1e-15);
  }
}

// A mobile sphere resting on two fixed spheres side by side (a V-groove), its centre in their
// vertical plane. Its six balance rows have rank 5 (a sphere on two contacts: nothing balances a
// torque in the normals' plane, so no force across it either) with friction, 2 without; solve_friction
// replaces them by a basis of their row space (FrictionSummary::dependent_rows), which Ipopt needs:
// without friction the six rows on two unknowns would be "too few degrees of freedom".
struct Groove {
  FrictionProblem p;
  std::vector<double> radii;
  double cos_beta;
};

Groove make_groove(double mu, const Vec3& gravity) {
  const double R = 0.795e-3, xi = 1e-7, a = 0.8 * R;
  const double dist = 2 * R - xi, h = std::sqrt(dist * dist - a * a);
  const Vec3 o(0.2e-3, -0.1e-3, 0.05e-3);
  const std::vector<Vec3> x = {o + Vec3(0, 0, h), o + Vec3(-a, 0, 0), o + Vec3(a, 0, 0)};
  Groove gr;
  gr.radii = {R, R, R};
  gr.p = build_friction_problem(x, gr.radii, {BalanceMode::ForceAndTorque, BalanceMode::Fixed, BalanceMode::Fixed},
                                {{0, 1}, {0, 2}}, acrylic(mu), gravity);
  gr.cos_beta = h / dist;
  return gr;
}

TEST(FrictionGroove, FrictionlessSphereOnTwoContactsGetsTheClosedFormForces) {
  const Groove gr = make_groove(0.0, g);
  const auto res = solve_friction(gr.p);
  ASSERT_TRUE(res.ok()) << res.summary.message;
  EXPECT_EQ(res.summary.dependent_rows, 4u);
  ASSERT_EQ(res.summary.reduced_spheres.size(), 1u);
  EXPECT_EQ(res.summary.reduced_spheres[0], 0);
  const double W = weight(gr.p);
  for (const auto& f : res.forces) EXPECT_NEAR(f.normal / (W / (2 * gr.cos_beta)), 1.0, 1e-9);
  packrelax::testing::expect_balanced(as_state(gr.p, gr.radii, res, 0.0, g), 1e-9);  // recomputed from the forces
}

TEST(FrictionGroove, FrictionalSphereOnTwoContactsIsBalancedSymmetrically) {
  const Groove gr = make_groove(0.28, g);
  const auto res = solve_friction(gr.p);
  ASSERT_TRUE(res.ok()) << res.summary.message;
  EXPECT_EQ(res.summary.dependent_rows, 1u);
  // All six rows, recomputed from the returned forces.
  packrelax::testing::expect_balanced(as_state(gr.p, gr.radii, res, 0.28, g), 1e-9);
  ASSERT_EQ(res.forces.size(), 2u);
  // mirror symmetry of the groove: equal normal forces, mirrored tangential ones
  EXPECT_NEAR(res.forces[0].normal / res.forces[1].normal, 1.0, 1e-7);
  EXPECT_NEAR(res.forces[0].tangential.x(), -res.forces[1].tangential.x(), 1e-7 * weight(gr.p));
  EXPECT_NEAR(res.forces[0].tangential.z(), res.forces[1].tangential.z(), 1e-7 * weight(gr.p));
  EXPECT_LT(std::abs(res.forces[0].tangential.y()), 1e-9 * weight(gr.p));
  EXPECT_LT(res.forces[0].mobilisation, 1.0);
}

// Gravity out of the groove's plane: no forces at two contacts can balance it (a real imbalance,
// not a dependency). The rows are kept, and the infeasibility is reported with its size.
TEST(FrictionGroove, LoadOutOfTheGroovePlaneIsInfeasibleNotReduced) {
  const double tilt = 0.05;
  const Groove gr = make_groove(0.28, Vec3(0, 9.81 * std::sin(tilt), -9.81 * std::cos(tilt)));
  const auto res = solve_friction(gr.p);
  EXPECT_EQ(res.summary.status, FrictionStatus::Infeasible) << res.summary.message;
  EXPECT_EQ(res.summary.dependent_rows, 0u);
  EXPECT_GT(res.summary.least_imbalance_ratio, 1e-3);
}
