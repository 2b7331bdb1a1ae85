// The history polish's step (friction/history_step.hpp): its linear model against the contact law
// at displaced geometries (first-order agreement, checked by halving the displacement), and solved
// steps on a tripod nest checked from the returned forces through the contact law alone, by each
// of its two solvers, and the two solvers against each other.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "contact/hertz_mindlin.hpp"
#include "friction/history_step.hpp"
#include "model/material.hpp"

namespace packrelax::friction {
namespace {

const Vec3 kGravity(0, 0, -9.81);

// A bed of equal spheres for the law: the nominal acrylic bead.
struct Bed {
  Material material = Material::preset("acrylic");
  double d = 1.59e-3, R = 0.5 * d;
  double mass = material.bead_mass(d);
  contact::PairProperties pp =
      contact::pair_properties(material, R, R, mass, 0.0, contact::DampingOptions::none());
  std::vector<Vec3> x;
  std::vector<bool> mobile;
};

// The contact law at the bed's geometry, with each listed contact's tangential force given (the
// spring set to give it, projected on the current tangent plane with its length kept, as the
// polish sets it): net force (gravity included) and torque per sphere.
struct Net {
  std::vector<Vec3> force, torque;
};
Net law_balance(const Bed& b, const std::vector<std::pair<Index, Index>>& pairs, const std::vector<Vec3>& ft) {
  Net out{std::vector<Vec3>(b.x.size(), Vec3::Zero()), std::vector<Vec3>(b.x.size(), Vec3::Zero())};
  for (std::size_t s = 0; s < b.x.size(); ++s)
    if (b.mobile[s]) out.force[s] = b.mass * kGravity;
  for (std::size_t c = 0; c < pairs.size(); ++c) {
    const auto [i, j] = pairs[c];
    const Vec3 d = b.x[i] - b.x[j];
    const Vec3 n = d.normalized();
    const double xi = 2 * b.R - d.norm();
    Vec3 p = ft[c] - n.dot(ft[c]) * n;
    if (p.squaredNorm() > 0) p *= ft[c].norm() / p.norm();
    contact::ContactHistory h;
    h.spring = -p / (b.pp.kt * std::sqrt(xi));
    const Vec3 z = Vec3::Zero();
    const auto cf = contact::hertz_mindlin_step(b.pp, b.x[i], b.x[j], z, z, z, z, 1.0, h);
    EXPECT_TRUE(cf.in_contact);
    out.force[i] += cf.force_on_i;
    out.force[j] -= cf.force_on_i;
    out.torque[i] += cf.torque_on_i;
    out.torque[j] += cf.torque_on_j;
  }
  return out;
}

// The step's problem at the bed's geometry: every overlapping pair with a mobile sphere, the given
// tangential forces, targets = the current forces.
HistoryStepProblem problem_at(const Bed& b, const std::vector<std::pair<Index, Index>>& pairs,
                              const std::vector<Vec3>& ft) {
  HistoryStepProblem p;
  p.balanced = b.mobile;
  p.external_force.assign(b.x.size(), b.mass * kGravity);
  p.max_displacement.assign(b.x.size(), 1e-3 * b.d);
  p.torque_length = b.R;
  double sum = 0;
  for (std::size_t c = 0; c < pairs.size(); ++c) {
    const auto [i, j] = pairs[c];
    HistoryStepContact k;
    k.i = i;
    k.j = j;
    const Vec3 d = b.x[i] - b.x[j];
    k.normal = d.normalized();
    k.distance = d.norm();
    const double xi = 2 * b.R - k.distance;
    k.lever_i = k.lever_j = b.R - 0.5 * xi;
    k.normal_force = b.pp.kn * std::pow(xi, 1.5);
    k.normal_stiffness = 1.5 * b.pp.kn * std::sqrt(xi);
    k.tangential_force = ft[c] - k.normal.dot(ft[c]) * k.normal;
    k.target_force = k.normal_force * k.normal + k.tangential_force;
    k.friction = b.pp.mu;
    sum += k.normal_force;
    p.contacts.push_back(k);
  }
  p.force_scale = sum / static_cast<double>(pairs.size());
  return p;
}

// A 4 × 3 × 3 simple-cubic block, spacing (1 − 1e-3) d, jittered by 1e-4 d: the two interior
// spheres are mobile (six contacts each, one between them), the rest fixed; random tangential
// forces at 20 % of the normal ones (inside acrylic's cone, μ = 0.28: the law does not cap them).
struct Block {
  Bed bed;
  std::vector<std::pair<Index, Index>> pairs;
  std::vector<Vec3> ft;
};
Block make_block() {
  Block blk;
  Bed& b = blk.bed;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  const double a = (1 - 1e-3) * b.d;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) {
        b.x.push_back(a * Vec3(i, j, k) + 1e-4 * b.d * Vec3(u(rng), u(rng), u(rng)));
        b.mobile.push_back((i == 1 || i == 2) && j == 1 && k == 1);
      }
  for (Index i = 0; i < static_cast<Index>(b.x.size()); ++i)
    for (Index j = i + 1; j < static_cast<Index>(b.x.size()); ++j) {
      if (!(b.mobile[i] || b.mobile[j]) || (b.x[i] - b.x[j]).norm() >= b.d) continue;
      blk.pairs.push_back({i, j});
      const Vec3 n = (b.x[i] - b.x[j]).normalized();
      Vec3 t = Vec3(u(rng), u(rng), u(rng));
      t = (t - n.dot(t) * n).normalized();
      const double xi = b.d - (b.x[i] - b.x[j]).norm();
      blk.ft.push_back(0.2 * b.pp.kn * std::pow(xi, 1.5) * t);
    }
  return blk;
}

TEST(HistoryStep, ModelAtTheLinearisationPointIsTheContactLaw) {
  const Block blk = make_block();
  ASSERT_EQ(blk.pairs.size(), 11u);  // 6 + 6 contacts, one shared
  const HistoryStepProblem p = problem_at(blk.bed, blk.pairs, blk.ft);
  std::vector<double> fn;
  for (const auto& k : p.contacts) fn.push_back(k.normal_force);
  const HistoryStepModel m =
      evaluate_history_step_model(p, fn, blk.ft, std::vector<Vec3>(blk.bed.x.size(), Vec3::Zero()));
  const Net law = law_balance(blk.bed, blk.pairs, blk.ft);
  for (std::size_t s = 0; s < blk.bed.x.size(); ++s) {
    if (!blk.bed.mobile[s]) continue;
    EXPECT_LT((m.force[s] - law.force[s]).norm(), 1e-12 * p.force_scale);
    EXPECT_LT((m.torque[s] - law.torque[s]).norm(), 1e-12 * p.force_scale * blk.bed.R);
  }
  for (double r : m.hertz_residual) EXPECT_LT(std::abs(r), 1e-12 * p.force_scale);
}

// The model's balance rows and Hertz rows at a displacement ε δx, against the law at the displaced
// geometry (normal forces from its overlaps, the same tangential forces turned into the new tangent
// planes): the error is second order, so halving ε divides it by ~4.
TEST(HistoryStep, ModelMatchesTheLawToFirstOrderInTheDisplacement) {
  const Block blk = make_block();
  const HistoryStepProblem p = problem_at(blk.bed, blk.pairs, blk.ft);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3> dir(blk.bed.x.size(), Vec3::Zero());
  for (std::size_t s = 0; s < dir.size(); ++s)
    if (blk.bed.mobile[s]) dir[s] = Vec3(u(rng), u(rng), u(rng));
  auto errors = [&](double eps) {
    Bed moved = blk.bed;
    std::vector<Vec3> dx(dir.size());
    for (std::size_t s = 0; s < dir.size(); ++s) {
      dx[s] = eps * blk.bed.d * dir[s];
      moved.x[s] += dx[s];
    }
    std::vector<double> fn;
    for (const auto& [i, j] : blk.pairs) fn.push_back(moved.pp.kn * std::pow(moved.d - (moved.x[i] - moved.x[j]).norm(), 1.5));
    const HistoryStepModel m = evaluate_history_step_model(p, fn, blk.ft, dx);
    const Net law = law_balance(moved, blk.pairs, blk.ft);
    double ef = 0, et = 0, eh = 0;
    for (std::size_t s = 0; s < dir.size(); ++s) {
      if (!blk.bed.mobile[s]) continue;
      ef = std::max(ef, (m.force[s] - law.force[s]).norm());
      et = std::max(et, (m.torque[s] - law.torque[s]).norm());
    }
    for (double r : m.hertz_residual) eh = std::max(eh, std::abs(r));
    return std::array<double, 3>{ef, et, eh};
  };
  const auto e1 = errors(2e-6), e2 = errors(1e-6);
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE(k);
    EXPECT_GT(e1[k], 0.0);
    EXPECT_NEAR(e1[k] / e2[k], 4.0, 0.4);
  }
  // ... and small against the first-order change itself (the displacement moves a normal force by
  // k' ε d ~ its own size here).
  EXPECT_LT(e1[0], 0.05 * p.force_scale);
}

// A sphere on three fixed spheres (a tripod nest) with its normal forces from its overlaps and no
// tangential force: unbalanced in force. The steps, each applied to the geometry and evaluated by
// the contact law alone, take it to balance, every force inside its cone.
class HistoryStepMethods : public ::testing::TestWithParam<HistoryStepMethod> {};

TEST_P(HistoryStepMethods, StepsBalanceATripodNestCheckedThroughTheLaw) {
  Bed b;
  // The base spheres below the mobile one along irregular directions, overlaps 1.5, 2, 2.5 × 1e-6 d
  // (normal forces of the order of the weight).
  const Vec3 top(0, 0, 0);
  const double phi[3] = {0.1, 2.3, 4.0}, theta[3] = {0.60, 0.55, 0.70};
  for (int k = 0; k < 3; ++k) {
    const Vec3 u(std::sin(theta[k]) * std::cos(phi[k]), std::sin(theta[k]) * std::sin(phi[k]), std::cos(theta[k]));
    b.x.push_back(top - (1 - 1e-6 * (1.5 + 0.5 * k)) * b.d * u);
    b.mobile.push_back(false);
  }
  b.x.push_back(top);
  b.mobile.push_back(true);
  std::vector<std::pair<Index, Index>> pairs;
  for (Index j = 0; j < 3; ++j)
    if ((b.x[3] - b.x[j]).norm() < b.d) pairs.push_back({3, j});
  ASSERT_EQ(pairs.size(), 3u);
  std::vector<Vec3> ft(pairs.size(), Vec3::Zero());
  double r_prev = law_balance(b, pairs, ft).force[3].norm();
  ASSERT_GT(r_prev, b.mass * 9.81 * 1e-2);
  int steps = 0;
  for (; steps < 12 && r_prev > 1e-10 * b.mass * 9.81; ++steps) {
    HistoryStepProblem p = problem_at(b, pairs, ft);
    p.max_displacement[3] = 0.1 * 1.5e-6 * b.d;  // the polish's trust region: 0.1 of the smallest overlap
    HistoryStepOptions o;
    o.method = GetParam();
    const HistoryStepResult res = solve_history_step(p, o);
    ASSERT_TRUE(res.ok()) << res.solver_status;
    b.x[3] += res.displacement[3];
    ft = res.tangential_force;
    for (std::size_t c = 0; c < pairs.size(); ++c) {
      const double fn = b.pp.kn * std::pow(b.d - (b.x[3] - b.x[pairs[c].second]).norm(), 1.5);
      EXPECT_LE(ft[c].norm(), b.pp.mu * fn * (1 + 1e-12)) << "contact " << c;
    }
    const Net law = law_balance(b, pairs, ft);
    const double r = std::max(law.force[3].norm(), law.torque[3].norm() / b.R);
    EXPECT_LT(r, r_prev) << "step " << steps;
    r_prev = r;
  }
  EXPECT_LT(r_prev, 1e-10 * b.mass * 9.81);
  EXPECT_LT(steps, 12);
}

INSTANTIATE_TEST_SUITE_P(Methods, HistoryStepMethods,
                         ::testing::Values(HistoryStepMethod::DualNewton, HistoryStepMethod::Ipopt),
                         [](const auto& info) { return std::string(to_string(info.param)); });

// Both solvers of one step on the block, with every force pushed to 0.99 of its cone so that
// cones are active at the solution: the same program (the trust region inactive, the slacks zero) gives the same forces and
// displacements, and each result meets the linear rows (evaluate_history_step_model) and the cones.
TEST(HistoryStep, DualNewtonAndIpoptGiveTheSameStep) {
  Block blk = make_block();
  for (std::size_t c = 0; c < blk.pairs.size(); ++c) {  // every force at 0.99 of its cone
    const auto [i, j] = blk.pairs[c];
    const double fn = blk.bed.pp.kn * std::pow(blk.bed.d - (blk.bed.x[i] - blk.bed.x[j]).norm(), 1.5);
    blk.ft[c] *= 0.99 * blk.bed.pp.mu * fn / blk.ft[c].norm();
  }
  const HistoryStepProblem p = problem_at(blk.bed, blk.pairs, blk.ft);
  HistoryStepOptions dual, ipopt;
  ipopt.method = HistoryStepMethod::Ipopt;
  dual.method = HistoryStepMethod::DualNewton;
  dual.dual_relative_tolerance = 1e-14;  // to round-off (~1e-12 of the O(1) scaled forces here; the polish asks 1e-4 r0)
  const HistoryStepResult a = solve_history_step(p, dual), b = solve_history_step(p, ipopt);
  ASSERT_TRUE(a.ok()) << a.solver_status << " residual " << a.residual << " after " << a.iterations;
  ASSERT_TRUE(b.ok()) << b.solver_status;
  EXPECT_LE(a.residual, 1e-11);
  double fmax = 0, dx = 0;
  for (const auto& k : p.contacts) fmax = std::max(fmax, k.normal_force);
  for (std::size_t s = 0; s < p.balanced.size(); ++s) dx = std::max(dx, b.displacement[s].norm());
  int on_cone = 0;
  for (std::size_t c = 0; c < p.contacts.size(); ++c) {
    on_cone += a.tangential_force[c].norm() >= p.contacts[c].friction * a.normal_force[c] * (1 - 1e-9);
    EXPECT_NEAR(a.normal_force[c], b.normal_force[c], 1e-6 * fmax) << "contact " << c;
    EXPECT_LT((a.tangential_force[c] - b.tangential_force[c]).norm(), 1e-6 * fmax) << "contact " << c;
    EXPECT_LE(a.tangential_force[c].norm(), p.contacts[c].friction * a.normal_force[c] * (1 + 1e-12));
  }
  EXPECT_GE(on_cone, 1);  // the cone is active: the projection's third branch is exercised
  for (std::size_t s = 0; s < p.balanced.size(); ++s)
    EXPECT_LT((a.displacement[s] - b.displacement[s]).norm(), 1e-4 * dx + 1e-15) << "sphere " << s;
  const HistoryStepModel m = evaluate_history_step_model(p, a.normal_force, a.tangential_force, a.displacement);
  for (std::size_t s = 0; s < p.balanced.size(); ++s) {
    EXPECT_LT(m.force[s].norm(), 1e-11 * p.force_scale) << "sphere " << s;
    EXPECT_LT(m.torque[s].norm(), 1e-11 * p.force_scale * p.torque_length) << "sphere " << s;
  }
  for (const double h : m.hertz_residual) EXPECT_LT(std::abs(h), 1e-11 * p.force_scale);
}

// A sphere on one contact whose normal is 45° from the vertical cannot be balanced under gravity
// by any force inside acrylic's cone (μ = 0.28 < 1). The dual's multipliers then grow without
// bound: the solve ends early as "diverged" and gives no step, where Ipopt's exact penalty keeps the
// imbalance in its slacks and returns forces inside the cone.
TEST(HistoryStep, DualNewtonReportsASphereItCannotBalance) {
  Bed b;
  const Vec3 n = Vec3(1, 0, 1).normalized();
  b.x = {Vec3::Zero(), (1 - 2e-6) * b.d * n};
  b.mobile = {false, true};
  const std::vector<std::pair<Index, Index>> pairs{{1, 0}};
  const HistoryStepProblem p = problem_at(b, pairs, {Vec3::Zero()});
  const HistoryStepResult dual = solve_history_step(p);
  EXPECT_EQ(dual.status, HistoryStepStatus::Failed);
  EXPECT_EQ(dual.solver_status, "diverged");
  EXPECT_LT(dual.iterations, 50);
  HistoryStepOptions o;
  o.method = HistoryStepMethod::Ipopt;
  const HistoryStepResult ipopt = solve_history_step(p, o);
  ASSERT_TRUE(ipopt.ok()) << ipopt.solver_status;
  EXPECT_LE(ipopt.tangential_force[0].norm(), b.pp.mu * ipopt.normal_force[0] * (1 + 1e-9));
}

TEST(HistoryStep, InvalidProblemsAreRejected) {
  Block blk = make_block();
  HistoryStepProblem p = problem_at(blk.bed, blk.pairs, blk.ft);
  HistoryStepProblem q = p;
  q.contacts[0].normal *= 2;
  EXPECT_THROW(solve_history_step(q), InputError);
  q = p;
  q.balanced.assign(q.balanced.size(), false);
  EXPECT_THROW(solve_history_step(q), InputError);
  q = p;
  q.max_displacement.assign(q.max_displacement.size(), 0.0);
  EXPECT_THROW(solve_history_step(q), InputError);
  HistoryStepOptions o;
  o.imbalance_penalty = 0;
  EXPECT_THROW(solve_history_step(p, o), InputError);
  o = HistoryStepOptions{};
  o.dual_relative_tolerance = 2;
  EXPECT_THROW(solve_history_step(p, o), InputError);
}

}  // namespace
}  // namespace packrelax::friction
