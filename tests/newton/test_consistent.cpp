// The static pair law of a load step and its exact Jacobian (newton/consistent.hpp) against central
// finite differences of the kernel itself (contact::hertz_mindlin_step through static_pair_force):
// stick and slip with a carried-over spring, rotations, a pair that closed during the step (frac),
// a spring that must be re-projected, frictionless.
#include <gtest/gtest.h>

#include <cmath>

#include "contact/hertz_mindlin.hpp"
#include "newton/consistent.hpp"

using namespace packrelax;
using namespace packrelax::implicit::detail;

namespace {

constexpr double kD = 1.59e-3, kR = 0.5 * kD;

contact::PairProperties props(double mu) {
  Material m;
  m.friction = mu;
  return contact::pair_properties(m, kR, kR, m.bead_mass(kD), 0.0, contact::DampingOptions::none());
}

Eigen::Matrix<double, 9, 1> output(const contact::PairProperties& p, const StaticPairInput& in) {
  Vec3 s;
  const auto cf = static_pair_force(p, in, s);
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

void check(Case c) {
  const auto p = props(c == Case::Frictionless ? 0.0 : 0.28);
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
  Mat9x12 J;
  bool sliding = false;
  const auto cf = static_pair_jacobian(p, in, J, &sliding);
  ASSERT_TRUE(cf.in_contact);
  if (c == Case::Slip) {
    EXPECT_TRUE(sliding);
  }
  if (c == Case::Stick || c == Case::FixedPartner) {
    EXPECT_FALSE(sliding);
  }
  Vec3 spring;
  const auto cf2 = static_pair_force(p, in, spring);
  EXPECT_EQ(cf.force_on_i, cf2.force_on_i);  // the same law
  Mat9x12 Jfd;
  for (int k = 0; k < 12; ++k) {
    const double h = (k / 3) % 2 == 0 ? 1e-3 * xi : 1e-3 * xi / kR;  // translations, rotations
    Jfd.col(k) = (output(p, perturbed(in, k, h)) - output(p, perturbed(in, k, -h))) / (2 * h);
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
