// The static pair law of a load step and its exact Jacobian (contact/static_law.hpp) against central
// finite differences of the kernel itself (contact::hertz_mindlin_step through static_pair_force):
// stick and slip with a carried-over spring, rotations, a pair that closed during the step (frac),
// a spring that must be re-projected, frictionless.
#include <gtest/gtest.h>

#include <cmath>

#include "contact/hertz_mindlin.hpp"
#include "contact/static_law.hpp"

using namespace packrelax;
using namespace packrelax::contact;

namespace {

constexpr double kD = 1.59e-3, kR = 0.5 * kD;

contact::PairProperties props(double mu) {
  Material m;
  m.friction = mu;
  return contact::pair_properties(m, kR, kR, m.bead_mass(kD), 0.0, contact::DampingOptions::none());
}

Eigen::Matrix<double, 9, 1> output(const contact::PairProperties& p, const StaticPairInput& in, SlipBranch branch) {
  Vec3 s;
  const auto cf = static_pair_force_on(p, in, branch, s);
  Eigen::Matrix<double, 9, 1> o;
  o << cf.force_on_i, cf.torque_on_i, cf.torque_on_j;
  return o;
}

StaticPairInput perturbed(StaticPairInput in, int k, double h) {
  Vec3* v[4] = {&in.xi, &in.thi, &in.xj, &in.thj};
  (*v[k / 3])[k % 3] += h;
  return in;
}

enum class Case { Stick, Slip, Closing, Frictionless, FixedPartner };

// Builds the case's pair input (and its Coulomb slip distance s* = μ k_n ξ / k_t).
StaticPairInput case_input(Case c, const contact::PairProperties& p, double& xi_out) {
  StaticPairInput in;
  const Vec3 n = Vec3(0.3, -0.4, 0.866).normalized();
  const double xi = 2e-5 * kD;
  in.xj = Vec3(1e-3, -2e-3, 0.5e-3);
  in.xi = in.xj + (kD - xi) * n;
  in.xi0 = in.xi - Vec3(1e-7, -2e-7, 0.5e-7) * kD;
  in.xj0 = in.xj - Vec3(-0.5e-7, 1e-7, 0.3e-7) * kD;
  in.thi = Vec3(2e-7, -1e-7, 3e-7);
  in.thj = Vec3(-1e-7, 2e-7, 1e-7);
  const double sstar = p.mu * p.kn * xi / p.kt;  // μ k_n ξ^{3/2} / (k_t ξ^{1/2})
  // A spring not quite in the current tangent plane (re-projected by the kernel).
  const Vec3 t = n.cross(Vec3(0.2, 0.9, -0.1)).normalized();
  in.has_history = true;
  if (c == Case::Stick) in.history = 0.3 * sstar * t + 0.05 * sstar * n;
  if (c == Case::Slip) in.history = 2.5 * sstar * t + 0.1 * sstar * n;
  if (c == Case::Frictionless) in.history = 1e-7 * kD * t;
  if (c == Case::FixedPartner) {
    in.mobile_j = false;
    in.xj0 = in.xj;
    in.thj.setZero();
    in.history = 0.6 * sstar * t;
  }
  if (c == Case::Closing) {  // no history, open at the step start: frac = ξ/(g₀ + ξ)
    in.has_history = false;
    in.xi0 = in.xj + (kD + 3e-5 * kD) * n + Vec3(2e-6, 1e-6, -1e-6) * kD;
  }
  xi_out = xi;
  return in;
}

// The Jacobian on `branch` (Kernel: the kernel's own choice) against central differences of the law
// on that branch.
// The finite-difference step is hrel·ξ: the slip branch turns with the spring over lengths of |s|
// (0.3 s* in the stick case), so off the kernel's branch the step must be ≪ |s| (1e-5 ξ; 1e-3 ξ
// leaves a 1.5e-4 truncation error there).
void check(Case c, SlipBranch branch = SlipBranch::Kernel, double hrel = 1e-3) {
  const auto p = props(c == Case::Frictionless ? 0.0 : 0.28);
  double xi = 0;
  const StaticPairInput in = case_input(c, p, xi);
  Mat9x12 J;
  bool sliding = false;
  const auto cf = static_pair_jacobian(p, in, J, &sliding, branch);
  ASSERT_TRUE(cf.in_contact);
  if (branch == SlipBranch::Kernel) {
    if (c == Case::Slip) {
      EXPECT_TRUE(sliding);
    }
    if (c == Case::Stick || c == Case::FixedPartner) {
      EXPECT_FALSE(sliding);
    }
  } else {
    EXPECT_EQ(sliding, branch == SlipBranch::Slip);
  }
  Vec3 spring;
  const auto cf2 = static_pair_force_on(p, in, branch, spring);
  EXPECT_EQ(cf.force_on_i, cf2.force_on_i);  // the same law
  Mat9x12 Jfd;
  for (int k = 0; k < 12; ++k) {
    const double h = (k / 3) % 2 == 0 ? hrel * xi : hrel * xi / kR;  // translations, rotations
    Jfd.col(k) = (output(p, perturbed(in, k, h), branch) - output(p, perturbed(in, k, -h), branch)) / (2 * h);
  }
  const double fscale = cf.force_on_i.norm() / xi;  // force per length
  for (int a = 0; a < 9; ++a)
    for (int k = 0; k < 12; ++k) {
      const double scale = fscale * (a >= 3 ? kR : 1.0) * ((k / 3) % 2 ? kR : 1.0);
      EXPECT_NEAR(J(a, k), Jfd(a, k), 2e-5 * scale) << "row " << a << " col " << k;
    }
}

}  // namespace

TEST(ConsistentJacobian, StickWithRotationsAndReprojectedSpring) { check(Case::Stick); }
TEST(ConsistentJacobian, SlipWithRotationsAndReprojectedSpring) { check(Case::Slip); }
TEST(ConsistentJacobian, PairClosingDuringTheStep) { check(Case::Closing); }
TEST(ConsistentJacobian, Frictionless) { check(Case::Frictionless); }
TEST(ConsistentJacobian, FixedPartner) { check(Case::FixedPartner); }

// The active-set polish fixes each pair's branch; on the other branch the law is the smooth
// continuation of that branch, and its Jacobian must still be exact.
TEST(ConsistentJacobian, StickCaseForcedOntoTheSlipBranch) { check(Case::Stick, SlipBranch::Slip, 1e-5); }
TEST(ConsistentJacobian, SlipCaseForcedOntoTheStickBranch) { check(Case::Slip, SlipBranch::Stick, 1e-5); }
TEST(ConsistentJacobian, ClosingPairOnBothForcedBranches) {
  check(Case::Closing, SlipBranch::Stick, 1e-5);
  check(Case::Closing, SlipBranch::Slip, 1e-5);
}

// On the branch the kernel itself takes, the forced law IS the kernel (bit for bit); on the other
// branch it is the uncapped trial spring (stick) or the trial direction at the cap μ k_n ξ^{3/2} (slip).
TEST(ConsistentJacobian, ForcedBranchesAgreeWithTheKernelOnItsOwnBranch) {
  const auto p = props(0.28);
  for (const Case c : {Case::Stick, Case::Slip}) {
    double xi = 0;
    const StaticPairInput in = case_input(c, p, xi);
    Vec3 sk, sf, so;
    bool slip = false;
    double over = 0;
    const auto kern = static_pair_force(p, in, sk);
    const auto own = static_pair_force_on(p, in, SlipBranch::Kernel, sk, &slip, &over);
    EXPECT_EQ(slip, c == Case::Slip);
    EXPECT_EQ(slip, over > 1.0) << "trial / cap " << over;
    const SlipBranch same = c == Case::Slip ? SlipBranch::Slip : SlipBranch::Stick;
    const SlipBranch other = c == Case::Slip ? SlipBranch::Stick : SlipBranch::Slip;
    const auto forced = static_pair_force_on(p, in, same, sf);
    EXPECT_EQ(forced.force_on_i, kern.force_on_i);
    EXPECT_EQ(forced.torque_on_i, kern.torque_on_i);
    EXPECT_EQ(forced.torque_on_j, kern.torque_on_j);
    EXPECT_EQ(own.force_on_i, kern.force_on_i);
    EXPECT_EQ(sf, sk);
    const auto off = static_pair_force_on(p, in, other, so);
    const double cap = p.mu * off.normal_force_elastic, ft = off.tangential_force.norm();
    if (c == Case::Slip) {
      EXPECT_NEAR(ft / cap, over, 1e-12);  // the uncapped trial
    } else {
      EXPECT_NEAR(ft / cap, 1.0, 1e-14);   // on the cap, along the trial
      EXPECT_NEAR(off.tangential_force.normalized().dot(kern.tangential_force.normalized()), 1.0, 1e-14);
    }
    EXPECT_EQ(off.normal_force_elastic, kern.normal_force_elastic);  // the normal law never changes
  }
}
