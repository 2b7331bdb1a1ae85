// Finite-difference checks of every gradient and Hessian of contact/energy.hpp: at contact onset
// (ξ → 0⁺), in stick, in slip, with rotations; PSD projection; consistency with the DEM force kernel.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <random>

#include "contact/energy.hpp"
#include "contact/hertz_mindlin.hpp"

using namespace packrelax;
using namespace packrelax::contact;

namespace {

constexpr double kR = 0.795e-3;  // acrylic bead radius [m]

PairProperties acrylic_pair() {
  Material m = Material::preset("acrylic");
  const double mass = m.bead_mass(2 * kR);
  return pair_properties(m, kR, kR, mass, mass, DampingOptions{});
}

// Central-difference gradient of f at q with step h.
template <int N, class F>
Eigen::Matrix<double, N, 1> fd_gradient(F f, const Eigen::Matrix<double, N, 1>& q, double h) {
  Eigen::Matrix<double, N, 1> g;
  for (int k = 0; k < N; ++k) {
    Eigen::Matrix<double, N, 1> qp = q, qm = q;
    qp[k] += h;
    qm[k] -= h;
    g[k] = (f(qp) - f(qm)) / (2 * h);
  }
  return g;
}

template <int N, class G>
Eigen::Matrix<double, N, N> fd_jacobian(G g, const Eigen::Matrix<double, N, 1>& q, double h) {
  Eigen::Matrix<double, N, N> H;
  for (int k = 0; k < N; ++k) {
    Eigen::Matrix<double, N, 1> qp = q, qm = q;
    qp[k] += h;
    qm[k] -= h;
    H.col(k) = (g(qp) - g(qm)) / (2 * h);
  }
  return H;
}

double rel_err(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const double scale = std::max(a.norm(), b.norm());
  return scale > 0 ? (a - b).norm() / scale : 0.0;
}

// Two spheres at a given overlap along a generic direction.
void place(double overlap, Vec3& xi, Vec3& xj) {
  const Vec3 n = Vec3(0.3, -0.5, 0.81).normalized();
  xj = Vec3(1e-3, 2e-3, -0.5e-3);
  xi = xj + (2 * kR - overlap) * n;
}

void check_hertz(double overlap, double step, double tol) {
  const PairProperties p = acrylic_pair();
  Vec3 xi, xj;
  place(overlap, xi, xj);
  Vec6 q;
  q << xi, xj;
  auto f = [&](const Vec6& x) { return hertz_energy(p.kn, 2 * kR, x.head<3>(), x.tail<3>()); };
  auto g = [&](const Vec6& x) {
    return Vec6(hertz_energy_derivatives(p.kn, 2 * kR, x.head<3>(), x.tail<3>()).gradient);
  };
  const EnergyTerm<6> t = hertz_energy_derivatives(p.kn, 2 * kR, xi, xj);
  EXPECT_GT(t.value, 0);
  EXPECT_NEAR(t.value, f(q), 1e-15 * std::abs(t.value));
  EXPECT_LT(rel_err(t.gradient, fd_gradient<6>(f, q, step)), tol) << "overlap " << overlap;
  EXPECT_LT(rel_err(t.hessian, fd_jacobian<6>(g, q, step)), tol) << "overlap " << overlap;
}

}  // namespace

TEST(HertzEnergy, GradientAndHessianMatchFiniteDifferencesInContact) {
  check_hertz(1e-6, 1e-10, 1e-6);
  check_hertz(4e-8, 1e-12, 1e-5);
}

TEST(HertzEnergy, GradientAndHessianMatchFiniteDifferencesAtOnset) {
  // ξ → 0⁺: steps well below the overlap so that the stencil stays in contact.
  check_hertz(1e-10, 1e-14, 1e-4);
  check_hertz(1e-12, 1e-16, 1e-3);
}

TEST(HertzEnergy, ZeroOutsideContactAndContinuousAtOnset) {
  const PairProperties p = acrylic_pair();
  Vec3 xi, xj;
  place(-1e-9, xi, xj);
  const auto t = hertz_energy_derivatives(p.kn, 2 * kR, xi, xj);
  EXPECT_EQ(t.value, 0.0);
  EXPECT_EQ(t.gradient.norm(), 0.0);
  EXPECT_EQ(t.hessian.norm(), 0.0);
  // Hessian → 0 as ξ → 0⁺ (C² at onset): ‖H‖ ∝ ξ^{1/2}.
  place(1e-14, xi, xj);
  const auto small = hertz_energy_derivatives(p.kn, 2 * kR, xi, xj);
  place(1e-12, xi, xj);
  const auto larger = hertz_energy_derivatives(p.kn, 2 * kR, xi, xj);
  EXPECT_NEAR(larger.hessian.norm() / small.hessian.norm(), 10.0, 0.01);
}

TEST(HertzEnergy, HessianBlockHasTheStatedEigenvaluesAndPsdProjection) {
  const PairProperties p = acrylic_pair();
  Vec3 xi, xj;
  const double overlap = 2e-7;
  place(overlap, xi, xj);
  const double r = 2 * kR - overlap;
  const Mat3 h = hertz_hessian_block(p.kn, 2 * kR, xi, xj);
  Eigen::SelfAdjointEigenSolver<Mat3> es(h);
  const double transverse = -p.kn * std::pow(overlap, 1.5) / r;
  const double along = 1.5 * p.kn * std::sqrt(overlap);
  EXPECT_NEAR(es.eigenvalues()[0], transverse, 1e-6 * along);
  EXPECT_NEAR(es.eigenvalues()[1], transverse, 1e-6 * along);
  EXPECT_NEAR(es.eigenvalues()[2], along, 1e-9 * along);
  // The analytic projection equals the numerical eigen-clamp of the full 6×6 Hessian.
  const Mat6 full = hertz_energy_derivatives(p.kn, 2 * kR, xi, xj).hessian;
  const Mat6 projected = hertz_energy_derivatives(p.kn, 2 * kR, xi, xj, true).hessian;
  EXPECT_LT(rel_err(project_psd<6>(full), projected), 1e-9);
  Eigen::SelfAdjointEigenSolver<Mat6> es6(projected);
  EXPECT_GE(es6.eigenvalues().minCoeff(), -1e-9 * along);
}

TEST(ProjectPsd, ClampsNegativeEigenvaluesAndKeepsPsdInput) {
  std::mt19937 rng(7);
  std::normal_distribution<double> nd;
  Mat12 a;
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) a(i, j) = nd(rng);
  const Mat12 sym = 0.5 * (a + a.transpose());
  const Mat12 p = project_psd<12>(sym);
  Eigen::SelfAdjointEigenSolver<Mat12> before(sym), after(p);
  EXPECT_LT(before.eigenvalues().minCoeff(), 0);  // the input really was indefinite
  EXPECT_GE(after.eigenvalues().minCoeff(), -1e-12);
  // Positive eigenvalues and their eigenvectors are kept.
  for (int k = 0; k < 12; ++k) {
    const double lam = before.eigenvalues()[k];
    if (lam > 0) {
      const Eigen::Matrix<double, 12, 1> v = before.eigenvectors().col(k);
      EXPECT_NEAR(v.dot(p * v), lam, 1e-10);
    }
  }
  const Mat12 spd = a * a.transpose();
  EXPECT_EQ((project_psd<12>(spd) - spd).norm(), 0.0);
}

namespace {

TangentialLag test_lag(double spring_over_threshold) {
  const PairProperties p = acrylic_pair();
  Vec3 xi, xj;
  place(3e-8, xi, xj);
  TangentialLag lag = lag_from_contact(p, xi, xj, Vec3::Zero());
  // A tangential spring of the requested size relative to the slip threshold.
  const Vec3 t = lag.normal.cross(Vec3(1, 0.2, -0.4)).normalized();
  lag.spring0 = spring_over_threshold * lag.threshold() * t;
  return lag;
}

Vec12 random_q(double du, double dtheta, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Vec12 q;
  for (int k = 0; k < 12; ++k) q[k] = u(rng) * ((k % 6) < 3 ? du : dtheta);
  return q;
}

void check_tangential(const TangentialLag& lag, const Vec12& q, bool expect_sliding) {
  bool sliding = !expect_sliding;
  const EnergyTerm<12> t = tangential_energy(lag, q, &sliding);
  EXPECT_EQ(sliding, expect_sliding);
  auto f = [&](const Vec12& x) { return tangential_energy(lag, x).value; };
  auto g = [&](const Vec12& x) { return Vec12(tangential_energy(lag, x).gradient); };
  // Step: a small fraction of the slip threshold in displacement (and of it / R in rotation).
  const double h = 1e-4 * lag.threshold();
  EXPECT_LT(rel_err(t.gradient, fd_gradient<12>(f, q, h)), 1e-6);
  EXPECT_LT(rel_err(t.hessian, fd_jacobian<12>(g, q, h)), 1e-6);
  Eigen::SelfAdjointEigenSolver<Mat12> es(t.hessian);
  EXPECT_GE(es.eigenvalues().minCoeff(), -1e-9 * lag.stiffness);
}

}  // namespace

TEST(TangentialEnergy, StickMatchesFiniteDifferencesWithRotations) {
  const TangentialLag lag = test_lag(0.3);
  const double s = lag.threshold();
  check_tangential(lag, random_q(0.1 * s, 0.1 * s / kR, 1), false);
  check_tangential(lag, Vec12::Zero(), false);
}

TEST(TangentialEnergy, SlipMatchesFiniteDifferencesWithRotations) {
  const TangentialLag lag = test_lag(2.5);
  const double s = lag.threshold();
  check_tangential(lag, random_q(0.2 * s, 0.2 * s / kR, 2), true);
  // Slip reached through rotations alone.
  TangentialLag lag0 = test_lag(0.0);
  Vec12 q = Vec12::Zero();
  q.segment<3>(3) = Vec3(1.7, -0.4, 0.9) * (3 * s / kR);
  check_tangential(lag0, q, true);
}

TEST(TangentialEnergy, OnsetAndZeroCapAreHandled) {
  // ξ → 0⁺: k̄ and N̄ tiny, threshold tiny, still consistent.
  const PairProperties p = acrylic_pair();
  Vec3 xi, xj;
  place(1e-13, xi, xj);
  TangentialLag lag = lag_from_contact(p, xi, xj, Vec3::Zero());
  ASSERT_GT(lag.threshold(), 0);
  check_tangential(lag, random_q(0.3 * lag.threshold(), 0.3 * lag.threshold() / kR, 3), false);
  check_tangential(lag, random_q(30 * lag.threshold(), 30 * lag.threshold() / kR, 4), true);
  lag.mu = 0;  // frictionless: ψ ≡ 0
  const auto t = tangential_energy(lag, random_q(1e-9, 1e-6, 5));
  EXPECT_EQ(t.value, 0.0);
  EXPECT_EQ(t.gradient.norm(), 0.0);
}

TEST(TangentialEnergy, ValueIsContinuousAndConvexAcrossTheThreshold) {
  TangentialLag lag = test_lag(0.0);
  const Vec3 e = lag.normal.cross(Vec3::UnitX()).normalized();
  const double s = lag.threshold();
  const double below = huber_value(lag, (1 - 1e-9) * s * e), above = huber_value(lag, (1 + 1e-9) * s * e);
  EXPECT_NEAR(below, above, 1e-7 * below);
  EXPECT_NEAR(below, 0.5 * lag.mu * lag.normal_force * s, 1e-7 * below);
  // Gradient magnitude never exceeds μN̄ (the Coulomb cap).
  for (double f : {0.5, 1.0, 2.0, 10.0})
    EXPECT_LE(huber_gradient(lag, f * s * e).norm(), lag.mu * lag.normal_force * (1 + 1e-12));
}

TEST(TangentialEnergy, LinearisedKinematicsMatchRigidRotationToFirstOrder) {
  // Exact contact-point displacement under finite rotations R(θ) vs J q: error is O(|θ|²).
  const TangentialLag lag = test_lag(0.0);
  const Vec3& n = lag.normal;
  const Mat3 P = Mat3::Identity() - n * n.transpose();
  auto exact = [&](const Vec12& q) {
    auto rot = [](const Vec3& th) {
      const double a = th.norm();
      return a > 0 ? Eigen::AngleAxisd(a, th / a).toRotationMatrix() : Mat3::Identity();
    };
    const Vec3 pi = q.segment<3>(0) + rot(q.segment<3>(3)) * (-lag.lever_i * n) + lag.lever_i * n;
    const Vec3 pj = q.segment<3>(6) + rot(q.segment<3>(9)) * (lag.lever_j * n) - lag.lever_j * n;
    return Vec3(P * (pi - pj));
  };
  const Vec12 q1 = random_q(1e-7, 1e-4, 11);
  const double e1 = (exact(q1) - tangential_jacobian(lag) * q1).norm();
  const double e2 = (exact(0.1 * q1) - tangential_jacobian(lag) * (0.1 * q1)).norm();
  EXPECT_GT((tangential_jacobian(lag) * q1).norm(), 100 * e1);  // first order dominates
  EXPECT_NEAR(e1 / e2, 100.0, 5.0);                             // remainder is quadratic
}

TEST(EnergyVsForce, GradientIsMinusTheDemForceAndTorqueInStickAndSlip) {
  const PairProperties p = acrylic_pair();
  Vec3 xi, xj;
  place(5e-8, xi, xj);
  for (double ratio : {0.4, 3.0}) {  // stick, then slip (DEM caps the stored spring)
    TangentialLag lag = lag_from_contact(p, xi, xj, Vec3::Zero());
    const Vec3 t = lag.normal.cross(Vec3(0.2, 1, 0.1)).normalized();
    const Vec3 spring = ratio * lag.threshold() * t;
    lag.spring0 = spring;
    ContactHistory h{spring, false};
    const Vec3 zero = Vec3::Zero();
    const ContactForce f = hertz_mindlin_step(p, xi, xj, zero, zero, zero, zero, 0.0, h);
    ASSERT_TRUE(f.in_contact);
    EXPECT_EQ(h.sliding, ratio > 1);
    const auto en = hertz_energy_derivatives(p.kn, p.radius_i + p.radius_j, xi, xj);
    const auto et = tangential_energy(lag, Vec12::Zero());
    const Vec3 force_i = -(en.gradient.head<3>() + et.gradient.segment<3>(0));
    const Vec3 force_j = -(en.gradient.tail<3>() + et.gradient.segment<3>(6));
    const Vec3 torque_i = -et.gradient.segment<3>(3), torque_j = -et.gradient.segment<3>(9);
    const double fs = f.force_on_i.norm();
    EXPECT_LT((force_i - f.force_on_i).norm(), 1e-12 * fs) << ratio;
    EXPECT_LT((force_j + f.force_on_i).norm(), 1e-12 * fs) << ratio;
    EXPECT_LT((torque_i - f.torque_on_i).norm(), 1e-12 * fs * kR) << ratio;
    EXPECT_LT((torque_j - f.torque_on_j).norm(), 1e-12 * fs * kR) << ratio;
    EXPECT_GT(f.torque_on_i.norm(), 0.1 * p.mu * f.normal_force * kR * std::min(ratio, 1.0));
  }
}
